"""Structural analysis on the real third-party CAD in examples/assemblies (read-only)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import load_assembly
from planning_core.assembly.model import Assembly, FastenerType
from planning_core.structure import StructureAnalysis, StructureOptions, analyze, greedy_peel

CR10 = {"units": "mm", "up_axis": "-y"}


def _cr10(shared: Path, name: str) -> Assembly:
    return load_assembly(shared / "cr10" / name, manifest=CR10)


@pytest.fixture(scope="module")
def as1(real_assemblies: Path) -> tuple[Assembly, StructureAnalysis]:
    asm = load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")
    return asm, analyze(asm)


@pytest.fixture(scope="module")
def cr10(real_assemblies: Path) -> dict[str, tuple[Assembly, StructureAnalysis]]:
    out = {}
    for name in ("Y_limit_components", "Sprinkler_assembly", "Controller_Box"):
        asm = _cr10(real_assemblies, name)
        out[name] = (asm, analyze(asm))
    return out


def _fastener_pairs(s: StructureAnalysis) -> list[tuple[int, int]]:
    return [(int(f), int(p)) for f, p in zip(*np.nonzero(s.connection), strict=True)]


def test_as1_bolts_hold_parts_and_nuts_hold_their_bolts(as1: tuple[Assembly, StructureAnalysis]) -> None:
    asm, s = as1
    bolts = [p.index for p in asm.parts if p.label.fastener_type is FastenerType.BOLT]
    nuts = [p.index for p in asm.parts if p.label.fastener_type is FastenerType.NUT]
    assert len(bolts) == 6 and len(nuts) == 8
    for b in bolts:
        regular = [p for p in np.flatnonzero(s.connection[b]) if not s.is_fastener[p]]
        assert len(regular) >= 1, s.part_names[b]
        # Exactly one nut sits on every bolt (a nut fixes its bolt: it comes off first).
        assert sum(s.connection[n, b] for n in nuts) == 1, s.part_names[b]
    rod = s.part_names.index("rod_1")
    for n in nuts:
        held = set(np.flatnonzero(s.connection[n]).tolist())
        assert held & (set(bolts) | {rod}), s.part_names[n]
    # The nut's removal direction is along its bolt's axis, towards the bolt tip.
    for n in nuts:
        for held_part in np.flatnonzero(s.connection[n]):
            if int(held_part) in bolts:
                assert float(s.fastener_axes[n] @ s.fastener_axes[held_part]) < -0.99


def test_as1_everything_but_the_base_can_be_peeled(
    as1: tuple[Assembly, StructureAnalysis], peel: Callable[[StructureAnalysis], int]
) -> None:
    _, s = as1
    assert s.part_names[s.base] == "plate_1"
    assert peel(s) == s.n - 1
    assert s.stuck == []


def test_cr10_every_fastener_holds_something(cr10: dict[str, tuple[Assembly, StructureAnalysis]]) -> None:
    for name, (asm, s) in cr10.items():
        for p in asm.parts:
            if p.is_fastener:
                assert s.connection[p.index].any() or s.connection[:, p.index].any(), (name, p.name)
                assert np.isclose(np.linalg.norm(s.fastener_axes[p.index]), 1.0)


def test_no_fastener_is_locked_by_the_overlap_with_what_it_fixes(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]], as1: tuple[Assembly, StructureAnalysis]
) -> None:
    for _, s in [*cr10.values(), as1]:
        for f, p in _fastener_pairs(s):
            assert not s.blocking[:, f, p].all(), (s.part_names[f], s.part_names[p])
            # ... and it is free from that part along its removal direction (tip -> head).
            u = -s.fastener_axes[f]
            d = int(np.argmax(s.directions @ u))
            assert float(s.directions[d] @ u) > 0.97
            assert not s.blocking[d, f, p], (s.part_names[f], s.part_names[p])


def test_flush_head_screws_fix_radiator_and_heat_block(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]],
) -> None:
    _, s = cr10["Sprinkler_assembly"]
    for screw in ("M3__18_Flush_Head_Screw", "M3__18_Flush_Head_Screw001"):
        f = s.part_names.index(screw)
        held = {s.part_names[p] for p in np.flatnonzero(s.connection[f])}
        assert held == {"Radiator", "Heat_block"}
    # Split washers sit under the M3X16 heads: the screw fixes the washer, the washer the radiator.
    pairs = [
        ("M3X16_Pan_Head_Screw002", "M3_Split_Washer004"),
        ("M3X16_Pan_Head_Screw003", "M3_Split_Washer005"),
    ]
    for screw, washer in pairs:
        f, w = s.part_names.index(screw), s.part_names.index(washer)
        assert s.connection[f, w] and not s.connection[w, f]
        assert s.connection[w, s.part_names.index("Radiator")]


def test_greedy_peeling_matches_the_reference_counts(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]], peel: Callable[[StructureAnalysis], int]
) -> None:
    # Reference: an independent peeling (fasteners first, six axis directions) removes
    # 4 of 6 (Y_limit_components) and 13 of 17 (Sprinkler_assembly).
    y = cr10["Y_limit_components"][1]
    sp = cr10["Sprinkler_assembly"][1]
    assert peel(y) >= 4
    assert peel(sp) >= 13
    for s in (y, sp):
        assert len(greedy_peel(s.blocking, s.connection, s.is_fastener, s.base)) == peel(s)
        assert len(s.stuck) == s.n - 1 - peel(s)
    # The hot-end stack (catheter threaded through radiator and heat block) stays together.
    assert {s.part_names[x.part] for x in sp.stuck} == {"Catheter", "Heat_block", "Radiator"}


def test_controller_box_peeling_out_of_bbox_and_local_escape(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]], peel: Callable[[StructureAnalysis], int]
) -> None:
    asm, s = cr10["Controller_Box"]
    assert s.part_names[s.base] == "Casing"
    # Default: fasteners need their own length plus a driver's approach clear on their axis
    # (they leave on the driver); the independent reference peeling reaches 43 of 49.
    assert peel(s) + 1 >= 43
    stuck = {s.part_names[x.part] for x in s.stuck}
    assert "M3X18_Combination_Screw" not in stuck
    # The inclined LCD screws (45 degrees) got their own removal direction.
    assert len(s.directions) == 8
    lcd_screw = s.part_names.index("M3X8_Pan_Head_Screw")
    assert float(s.directions[6] @ -s.fastener_axes[lcd_screw]) > 0.999
    assert not s.blocking[6, lcd_screw, s.part_names.index("lcd")]
    assert "M3X8_Pan_Head_Screw" not in stuck
    # Straight out of the bounding box for fasteners too (PLANNING.md literally): the fan
    # screws inside the casing run into its far wall ~0.19 m away, so the fan stack and
    # what it covers stay, each with the blockers per direction in its reason.
    straight = analyze(asm, StructureOptions(fastener_approach_m=None))
    assert peel(straight) >= 34
    straight_stuck = {straight.part_names[x.part] for x in straight.stuck}
    assert {"M3X18_Combination_Screw", "5010_Fan", "4025Fan"} <= straight_stuck
    for x in straight.stuck:
        assert "+x:" in x.reason and "-z:" in x.reason
    assert np.array_equal(straight.connection, s.connection)
    assert (s.blocking <= straight.blocking).all()
    # Local escape for every part (each part only has to clear its own footprint).
    local = analyze(asm, StructureOptions(escape_factor=1.0))
    assert peel(local) >= 43
    assert np.array_equal(local.connection, s.connection)
    assert (local.blocking <= straight.blocking).all()


def _axis_direction(s: StructureAnalysis, f: int) -> int:
    u = -s.fastener_axes[f]
    d = int(np.argmax(s.directions @ u))
    assert float(s.directions[d] @ u) > 0.97
    return d


def test_controller_box_fan_screws_fasten_their_fan_and_are_free_along_their_axis(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]],
) -> None:
    _, s = cr10["Controller_Box"]
    name = s.part_names
    cases = {"M3X25-P": {"4025Fan", "Casing"}, "M3X18_Combination_Screw": {"5010_Fan", "Fan_holder"}}
    for prefix, hosts in cases.items():
        screws = [i for i, x in enumerate(name) if x.startswith(prefix)]
        assert len(screws) == 4
        for f in screws:
            held = {name[p] for p in np.flatnonzero(s.connection[f])}
            assert held == hosts, name[f]
            d = _axis_direction(s, f)
            for p in np.flatnonzero(s.connection[f]):
                assert not s.blocking[d, f, p], (name[f], name[p])  # its hosts let it out ...
                assert s.blocking[:, f, p].sum() == len(s.directions) - 1  # ... along its axis only


def test_sprinkler_screws_through_the_washer_thread_into_the_radiator_without_contact(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]],
) -> None:
    _, s = cr10["Sprinkler_assembly"]
    rad = s.part_names.index("Radiator")
    for screw in ("M3X16_Pan_Head_Screw002", "M3X16_Pan_Head_Screw003"):
        f = s.part_names.index(screw)
        assert not s.contact[f, rad]  # ~0.08 mm clearance, above the 0.05 mm tolerance
        assert s.connection[f, rad]
        assert not s.blocking[_axis_direction(s, f), f, rad]
        assert any(screw in n and "'Radiator' surrounds its shank" in n for n in s.notes)


def test_sprinkler_hot_end_stack_is_reported_as_one_interlocked_unit(
    cr10: dict[str, tuple[Assembly, StructureAnalysis]],
) -> None:
    _, s = cr10["Sprinkler_assembly"]
    stuck = sorted(x.part for x in s.stuck)
    assert len(s.units) == 1
    unit = s.units[0]
    assert unit.parts == stuck and len(stuck) == 3
    # The catheter is threaded into the base as well: the stack cannot leave as one either.
    assert unit.directions == [] and s.base in unit.blockers
    exported = s.to_json()["units"]
    assert exported[0]["parts"] == stuck and "interlocked" in exported[0]["reason"]
    # Assemblies that peel completely have no units.
    for name in ("Y_limit_components", "Controller_Box"):
        assert cr10[name][1].units == []
