"""The driver's bit / socket / extension library in the cell configuration (issue 10, item 4)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from planning_core.assembly.model import FastenerType, Tool
from planning_core.cell import Cell, default_cell, load_cell
from planning_core.cell.config import ToolConfig
from planning_core.cell.defaults import driver_library
from planning_core.cell.library import (
    fitting_candidates,
    fitting_geometries,
    fitting_tcp,
    head_style,
    max_reach_m,
)
from planning_core.errors import InputError


def _cfg() -> dict[str, Any]:
    return default_cell().model_dump(mode="json")


def _driver_index(d: dict[str, Any]) -> int:
    return next(i for i, t in enumerate(d["tools"]) if t["kind"] == "driver")


def _field_of(d: dict[str, Any]) -> str:
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.message
    return str(e.value.field)


def test_default_drivers_carry_a_library() -> None:
    cfg = default_cell()
    drivers = [t for t in cfg.tools if t.kind is Tool.DRIVER]
    # a nut-runner, a compact screwdriver and an angle nut-runner per arm, all with a library
    assert len(drivers) == 6 and all(t.library is not None for t in drivers)
    compact = [t for t in drivers if "compact" in t.name]
    assert len(compact) == 2 and all(not t.library.sockets for t in compact if t.library)
    angle = [t for t in drivers if t.geometry.angle_head is not None]
    assert [t.name for t in angle] == ["a_angle_driver", "b_angle_driver"]
    lib = drivers[0].library
    assert lib is not None
    assert {b.drive for b in lib.bits} == {"phillips", "hex", "torx"}
    assert all(0.002 <= b.tip_radius_m <= 0.004 and 0.025 <= b.length_m <= 0.05 for b in lib.bits)
    # M2 (4 mm pan head) to M8 (16 mm) heads have a bit
    for d in (0.004, 0.0055, 0.008, 0.01, 0.013, 0.016):
        assert any(b.head_min_m <= d <= b.head_max_m for b in lib.bits if b.drive == "phillips")
    # sockets up to 46 mm across corners, each wider than the heads it takes
    assert max(s.head_max_m for s in lib.sockets) == pytest.approx(0.046)
    assert all(s.outer_radius_m > s.head_max_m / 2 for s in lib.sockets)
    assert sorted(e.length_m for e in lib.extensions) == [0.0, 0.075, 0.15]
    assert 0 < lib.change_time_s < cfg.arms[0].tool_station.change_time_s


def test_bad_socket_radius_names_the_field() -> None:
    d = _cfg()
    k = _driver_index(d)
    d["tools"][k]["library"]["sockets"][0]["outer_radius_m"] = 0.001  # inside its own head
    assert _field_of(d) == f"tools.{k}.library.sockets.0.outer_radius_m"


def test_negative_and_inverted_values_name_the_field() -> None:
    d = _cfg()
    k = _driver_index(d)
    d["tools"][k]["library"]["bits"][1]["head_max_m"] = 0.001  # below its head_min_m
    assert _field_of(d) == f"tools.{k}.library.bits.1.head_max_m"
    d = _cfg()
    d["tools"][k]["library"]["extensions"][2]["length_m"] = -0.1
    assert _field_of(d) == f"tools.{k}.library.extensions.2.length_m"
    d = _cfg()
    d["tools"][k]["library"]["change_time_s"] = -1.0
    assert _field_of(d) == f"tools.{k}.library.change_time_s"
    d = _cfg()
    d["tools"][k]["library"]["bits"][0]["drive"] = "spanner"
    assert _field_of(d) == f"tools.{k}.library.bits.0.drive"


def test_library_on_a_gripper_is_refused() -> None:
    d = _cfg()
    d["tools"][0]["library"] = {"bits": [], "sockets": []}
    assert _field_of(d) == "tools.0.library"


def test_driver_without_library_is_accepted_and_unchanged() -> None:
    d = _cfg()
    # a cell written before the library: no angle nut-runner either (its head takes the bits)
    d["tools"] = [t for t in d["tools"] if t["geometry"]["angle_head"] is None]
    for arm in d["arms"]:
        arm["tools"] = [n for n in arm["tools"] if "angle" not in n]
    for t in d["tools"]:
        t.pop("library", None)
    cfg = load_cell(d)
    assert all(t.library is None for t in cfg.tools)
    # its rack / bin pedestals are those of the plain tool (reach 0.22 m)
    plain = Cell.build(cfg, check_reachability=False)
    full = Cell.build(default_cell(), check_reachability=False)
    assert plain.static_names == full.static_names


def _driver() -> ToolConfig:
    return next(t for t in default_cell().tools if t.kind is Tool.DRIVER)


def test_fitted_geometry_body_extension_bit_tcp() -> None:
    t = _driver()
    choice = fitting_candidates(t, "M3X16_Pan_Head_Screw", FastenerType.SCREW, 0.0056)
    f = next(f for f in choice.fittings if f.extension_m == pytest.approx(0.075))
    tcp = fitting_tcp(t, f)
    assert tcp[2, 3] == pytest.approx(t.geometry.length_m + 0.075 + f.piece.length_m)
    body, bit, bar, point = fitting_geometries(t, f)
    assert body[0].radius == t.geometry.radius_m
    shank = f.piece.length_m - f.piece.point_length_m
    assert bit[0].radius == f.radius_m and bit[0].lz == pytest.approx(shank)
    assert bar[0].lz == pytest.approx(0.075)
    # the slimmer drive profile ends at the TCP, the shank ends where it starts, the bar starts
    # at the body's end
    # its radius: 0.75 x the shank's, at most 60 % of the head across (here 5.6 mm: 1.68 mm)
    assert point[0].radius == pytest.approx(min(0.75 * f.radius_m, 0.3 * 0.0056)) and point[
        0
    ].lz == pytest.approx(0.008)
    assert point[1][2, 3] + point[0].lz / 2 == pytest.approx(tcp[2, 3])
    assert bit[1][2, 3] + bit[0].lz / 2 == pytest.approx(tcp[2, 3] - 0.008)
    assert bar[1][2, 3] - bar[0].lz / 2 == pytest.approx(t.geometry.length_m)
    assert max_reach_m(t) == pytest.approx(t.geometry.length_m + 0.15 + 0.078)


def test_smallest_fitting_first_then_longer_extensions() -> None:
    t = _driver()
    c = fitting_candidates(t, "M3X6_Pan_Head_Screw", FastenerType.SCREW, 0.0056)
    assert [f.label for f in c.fittings] == [
        "PH1 bit",
        "PH1 bit + 75 mm extension",
        "PH1 bit + 150 mm extension",
    ]
    # a cap screw takes a hex key bit, a Torx screw a Torx bit
    assert fitting_candidates(t, "ISO 4762 M5x12", FastenerType.SCREW, 0.0085).fittings[0].label == "H4 bit"
    assert fitting_candidates(t, "torx_m4", FastenerType.SCREW, 0.007).fittings[0].label == "T20 bit"
    # nameless screw: the slimmest bit of any drive that fits
    f0 = fitting_candidates(t, "screw_17", FastenerType.SCREW, 0.012).fittings[0]
    assert f0.kind == "bit" and f0.radius_m == pytest.approx(0.004)
    # a nut / bolt head: the smallest socket that takes it, a deep one with a bore
    nut = fitting_candidates(t, "nut_3", FastenerType.NUT, 0.0088).fittings[0]
    assert nut.kind == "socket" and nut.piece.name == "8 mm" and nut.bore_m is not None
    # a 40 mm plastic nut takes the 36 mm socket (41.6 mm across corners)
    m30 = fitting_candidates(t, "M30_Plastic_nut", FastenerType.NUT, 0.0401).fittings[0]
    assert m30.piece.head_max_m >= 0.040 and m30.radius_m > 0.02
    # a screw whose head no bit is made for falls back to a socket (a hex-head screw)
    big = fitting_candidates(t, "screw", FastenerType.SCREW, 0.024).fittings[0]
    assert big.kind == "socket" and big.piece.name == "24 mm"


def test_head_larger_than_every_socket_names_both_sizes() -> None:
    c = fitting_candidates(_driver(), "M36_nut", FastenerType.NUT, 0.055)
    assert not c.fittings
    assert "55.0 mm" in c.reason and "46.0 mm" in c.reason and "40 mm" in c.reason


def test_head_style_from_names() -> None:
    assert head_style("M4X6_Pan_Head_Screw002")[:1] == ["phillips"]
    assert "hex" in head_style("M3__18_Flush_Head_Screw")
    assert head_style("M30_Plastic_nut001") == ["socket"]
    assert head_style("part_12") == []
    assert np.isclose(driver_library().change_time_s, 3.0)


def _angle_driver() -> ToolConfig:
    return default_cell().tool("a_angle_driver")


def test_angle_head_bit_leaves_across_the_body() -> None:
    """Body along the flange z axis, the head after it, the bit from the head's housing along
    the TCP z axis (perpendicular), ending at the TCP."""
    t = _angle_driver()
    ah = t.geometry.angle_head
    assert ah is not None
    f = fitting_candidates(t, "M3X4_Pan_Head_Screw", FastenerType.SCREW, 0.0055).fittings[0]
    tcp = fitting_tcp(t, f)
    spindle_z = t.geometry.length_m + ah.length_m / 2
    assert abs(tcp[:3, 2] @ [0.0, 0.0, 1.0]) < 1e-9  # the drive axis is across the body
    assert tcp[2, 3] == pytest.approx(spindle_z)
    assert np.linalg.norm(tcp[:2, 3]) == pytest.approx(ah.radius_m + f.piece.length_m)
    body, bit, point, head = fitting_geometries(t, f)
    assert body[0].radius == t.geometry.radius_m and body[0].lz == t.geometry.length_m
    assert np.allclose(body[1][:3, 3], [0.0, 0.0, t.geometry.length_m / 2])
    assert np.allclose(body[1][:3, 2], [0.0, 0.0, 1.0])  # the body cylinder along flange z
    assert head[0].radius == ah.radius_m and head[0].lz == ah.length_m
    assert head[1][2, 3] == pytest.approx(spindle_z)
    # the shank starts on the housing's surface, the point ends at the TCP, both on TCP z
    u = tcp[:3, 2]
    assert (bit[1][:3, 3] - bit[0].lz / 2 * u) @ u == pytest.approx(ah.radius_m)
    assert np.allclose(point[1][:3, 3] + point[0].lz / 2 * u, tcp[:3, 3])
    assert np.allclose(bit[1][:3, 2], u) and np.allclose(point[1][:3, 2], u)
    assert max_reach_m(t) == pytest.approx(t.geometry.length_m + ah.length_m)


def test_angle_head_config_errors_name_the_tool() -> None:
    d = _cfg()
    k = next(i for i, t in enumerate(d["tools"]) if t["name"] == "a_angle_driver")
    d["tools"][k]["tcp"]["rpy"] = [0.0, 0.0, 0.0]  # spindle along the body: not an angle head
    with pytest.raises(InputError, match=r"a_angle_driver.*perpendicular"):
        load_cell(d)
    d = _cfg()
    d["tools"][k]["library"] = None
    with pytest.raises(InputError, match=r"a_angle_driver.*library"):
        load_cell(d)
    d = _cfg()
    d["tools"][0]["geometry"]["angle_head"] = {"radius_m": 0.01, "length_m": 0.03}  # a gripper
    with pytest.raises(InputError, match=r"a_gripper.*angle_head"):
        load_cell(d)
