"""Structural analysis on small hand-made assemblies with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from structure_builders import box, cylinder, drilled, make_assembly, screw

from planning_core.errors import InputError, PlanningCancelled
from planning_core.structure import (
    StructureOptions,
    analyze,
    ccc_graph,
    direction_name,
    summary,
    summary_text,
)
from planning_core.structure.model import StructureAnalysis


def free(s: StructureAnalysis, name: str) -> set[str]:
    return {direction_name(s.directions[d]) for d in s.free_directions(s.part_names.index(name))}


def idx(s: StructureAnalysis, name: str) -> int:
    return s.part_names.index(name)


@pytest.fixture(scope="module")
def lid_on_box() -> StructureAnalysis:
    shell = drilled(box((0.1, 0.1, 0.05), (0, 0, 0.025)), [box((0.09, 0.09, 0.05), (0, 0, 0.03))])
    lid = box((0.1, 0.1, 0.005), (0, 0, 0.0525))
    return analyze(make_assembly([("box", shell, "base"), ("lid", lid, "regular")], base="box"))


def test_lid_is_free_upward_and_blocked_downward(lid_on_box: StructureAnalysis) -> None:
    s = lid_on_box
    assert s.contact[0, 1] and s.contact[1, 0]
    f = free(s, "lid")
    assert "+z" in f and "-z" not in f
    # The lid slides along the rim: touching faces must not graze.
    assert {"+x", "-x", "+y", "-y"} <= f
    assert s.gravity_blocking[idx(s, "lid"), idx(s, "box")]
    assert not s.gravity_blocking[idx(s, "box"), idx(s, "lid")]
    assert not s.connection.any()
    assert s.constraint_edges == []


def test_blocking_symmetry_holds(lid_on_box: StructureAnalysis) -> None:
    s = lid_on_box
    dirs = s.directions
    for d in range(len(dirs)):
        o = int(np.argmin(dirs @ dirs[d]))
        assert np.array_equal(s.blocking[d], s.blocking[o].T)


def test_peg_in_pocket_is_blocked_sideways_and_free_upward() -> None:
    block = drilled(box((0.06, 0.06, 0.03), (0, 0, 0.015)), [box((0.02, 0.02, 0.02), (0, 0, 0.025))])
    peg = box((0.02, 0.02, 0.025), (0, 0, 0.0275))  # fills the pocket exactly, sticks out 1 cm
    s = analyze(make_assembly([("block", block, "base"), ("peg", peg, "regular")], base="block"))
    assert s.contact[0, 1]
    assert free(s, "peg") == {"+z"}
    # Block moving down leaves the peg behind; sideways it drags against it.
    assert free(s, "block") == {"-z"}


def test_pin_in_differently_faceted_hole_is_free_along_its_axis() -> None:
    r = 0.003
    block = drilled(box((0.03, 0.03, 0.02), (0, 0, 0.01)), [cylinder(r, -0.01, 0.03, sections=48)])
    pin = cylinder(r, -0.005, 0.025, sections=20)  # its vertices poke slightly into the hole wall
    s = analyze(make_assembly([("block", block, "base"), ("pin", pin, "regular")], base="block"))
    assert s.contact[0, 1]
    assert free(s, "pin") == {"+z", "-z"}


def test_screw_through_plate_into_base_is_free_only_along_its_axis() -> None:
    r, rh = 0.0015, 0.00275
    base = box((0.06, 0.06, 0.02), (0, 0, 0.01))  # no hole: the shank overlaps it, as in real CAD
    plate = drilled(box((0.06, 0.06, 0.004), (0, 0, 0.022)), [cylinder(r, 0.0, 0.03)])
    sc = screw((0.0, 0.0), z_tip=0.01, z_head_bottom=0.024, head_h=0.002, r=r, r_head=rh)
    s = analyze(
        make_assembly([("base", base, "base"), ("plate", plate, "regular"), ("screw", sc, "screw")], "base")
    )
    i_s, i_p, i_b = idx(s, "screw"), idx(s, "plate"), idx(s, "base")
    assert free(s, "screw") == {"+z"}
    assert s.connection[i_s, i_p] and s.connection[i_s, i_b]
    assert not s.connection[i_p].any() and not s.connection[i_b].any()
    assert np.allclose(s.fastener_axes[i_s], [0, 0, -1], atol=1e-6)
    assert np.isnan(s.fastener_axes[i_p]).all()
    assert (i_s, i_p) in s.constraint_edges and (i_s, i_b) in s.constraint_edges
    # The plate is held by the screw head above and the base below: not free at all.
    assert free(s, "plate") == set()
    assert s.stuck == []


def test_plate_resting_on_a_screw_head_is_not_fastened_by_it() -> None:
    r, rh = 0.0015, 0.00275
    base = box((0.06, 0.06, 0.02), (0, 0, 0.01))
    sc = screw((0.0, 0.0), z_tip=0.01, z_head_bottom=0.02, head_h=0.002, r=r, r_head=rh)
    bed = box((0.04, 0.04, 0.003), (0, 0, 0.0235))  # lies on the head top only
    s = analyze(
        make_assembly([("base", base, "base"), ("screw", sc, "screw"), ("bed", bed, "regular")], "base")
    )
    i_s, i_bed, i_b = idx(s, "screw"), idx(s, "bed"), idx(s, "base")
    assert s.contact[i_s, i_bed]
    assert s.connection[i_s, i_b]
    assert not s.connection[i_s, i_bed]
    assert "+z" in free(s, "bed")
    # The bed covers the screw: the screw cannot leave before it.
    assert free(s, "screw") == set()
    assert (i_bed, i_s) in s.constraint_edges


def test_side_by_side_boxes_touch_and_slide() -> None:
    a = box((0.02, 0.02, 0.02), (-0.01, 0, 0.01))
    b = box((0.02, 0.02, 0.02), (0.01, 0, 0.01))
    s = analyze(make_assembly([("a", a, "regular"), ("b", b, "base")], base="b"))
    assert s.contact[0, 1]
    assert free(s, "a") == {"-x", "+y", "-y", "+z", "-z"}
    assert free(s, "b") == {"+x", "+y", "-y", "+z", "-z"}


def test_press_fit_overlap_does_not_lock_both_parts() -> None:
    tube = drilled(box((0.03, 0.03, 0.06), (0, 0, 0.03)), [box((0.02, 0.02, 0.08), (0, 0, 0.03))])
    plug = box((0.0204, 0.0204, 0.01), (0, 0, 0.055))  # 0.2 mm oversize: overlaps the walls
    flange = box((0.03, 0.03, 0.003), (0, 0, 0.0615))
    cap = trimesh_union(plug, flange)
    s = analyze(make_assembly([("tube", tube, "base"), ("cap", cap, "regular")], base="tube"))
    assert s.contact[0, 1]
    assert free(s, "cap") == {"+z"}
    assert "-z" in free(s, "tube")


def trimesh_union(*meshes):
    import trimesh

    return trimesh.boolean.union(list(meshes), engine="manifold")


def test_axis26_directions_and_determinism(lid_on_box: StructureAnalysis) -> None:
    shell = drilled(box((0.1, 0.1, 0.05), (0, 0, 0.025)), [box((0.09, 0.09, 0.05), (0, 0, 0.03))])
    lid = box((0.1, 0.1, 0.005), (0, 0, 0.0525))
    asm = make_assembly([("box", shell, "base"), ("lid", lid, "regular")], base="box")
    s1 = analyze(asm, StructureOptions(directions="axis26"))
    s2 = analyze(asm, StructureOptions(directions="axis26"))
    assert s1.blocking.shape == (26, 2, 2)
    assert np.array_equal(s1.blocking, s2.blocking)
    up = [d for d in range(26) if s1.directions[d, 2] > 0]
    down = [d for d in range(26) if s1.directions[d, 2] < 0]
    assert all(not s1.blocking[d, 1, 0] for d in up)
    assert all(s1.blocking[d, 1, 0] for d in down)
    # The six axis directions keep their meaning and results.
    assert np.array_equal(s1.blocking[:6], lid_on_box.blocking)


def test_explicit_directions_get_their_opposites() -> None:
    a = box((0.02, 0.02, 0.02), (-0.01, 0, 0.01))
    b = box((0.02, 0.02, 0.02), (0.01, 0, 0.01))
    s = analyze(
        make_assembly([("a", a, "regular"), ("b", b, "base")], base="b"),
        StructureOptions(directions=[[2.0, 0.0, 0.0]]),
    )
    assert s.directions.tolist() == [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    assert s.blocking[0, 0, 1] and not s.blocking[1, 0, 1]


def test_json_export_round_trip_and_summary(lid_on_box: StructureAnalysis) -> None:
    data = json.loads(json.dumps(lid_on_box.to_json()))
    assert set(data) >= {
        "parts",
        "base",
        "directions",
        "contact",
        "connection",
        "blocking",
        "gravity_blocking",
        "constraint_edges",
        "stuck",
        "timings_s",
        "notes",
    }
    assert data["contact"] == [[0, 1]]
    assert [1, 0] in data["blocking"]["5"]  # lid moving -z hits the box
    assert set(data["timings_s"]) == {"prepare", "contact", "connection", "blocking", "constraints"}
    summ = summary(lid_on_box)
    assert summ["removable_now"] == ["lid"] and summ["greedy_peel_removed"] == 1
    text = summary_text(lid_on_box)
    assert "base 'box'" in text and "removable now: lid" in text
    g = ccc_graph(lid_on_box)
    assert g.undirected.has_edge(0, 1) and g.distance_from(0) == {0: 0, 1: 1}


def test_progress_and_cancel(lid_on_box: StructureAnalysis) -> None:
    a = box((0.02, 0.02, 0.02), (-0.01, 0, 0.01))
    b = box((0.02, 0.02, 0.02), (0.01, 0, 0.01))
    asm = make_assembly([("a", a, "regular"), ("b", b, "base")], base="b")
    seen: list[float] = []
    analyze(asm, progress=lambda f, info: seen.append(f))
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) >= 5
    with pytest.raises(PlanningCancelled):
        analyze(asm, cancel=lambda: True)


def test_bad_options_are_input_errors() -> None:
    with pytest.raises(InputError):
        StructureOptions(tol_contact=-1.0)
    with pytest.raises(InputError):
        StructureOptions(escape_factor=0.0)
    a = box((0.02, 0.02, 0.02), (-0.01, 0, 0.01))
    b = box((0.02, 0.02, 0.02), (0.01, 0, 0.01))
    asm = make_assembly([("a", a, "regular"), ("b", b, "base")], base="b")
    with pytest.raises(InputError) as err:
        analyze(asm, StructureOptions(directions="axis7"))  # type: ignore[arg-type]
    assert err.value.field == "directions"
    with pytest.raises(InputError):
        analyze(asm, StructureOptions(directions=[[0.0, 0.0, 0.0]]))


def test_inside_out_mesh_and_single_part() -> None:
    shell = drilled(box((0.1, 0.1, 0.05), (0, 0, 0.025)), [box((0.09, 0.09, 0.05), (0, 0, 0.03))])
    lid = box((0.1, 0.1, 0.005), (0, 0, 0.0525))
    lid.invert()  # wrong winding, as some exporters write it
    s = analyze(make_assembly([("box", shell, "base"), ("lid", lid, "regular")], base="box"))
    assert free(s, "lid") == {"+x", "-x", "+y", "-y", "+z"}
    assert any("flipped" in n for n in s.notes)
    one = analyze(make_assembly([("box", shell, "base")], base="box"))
    assert one.n == 1 and one.free_directions(0) == list(range(6)) and one.constraint_edges == []


def test_part_inside_closed_box_is_stuck_unless_local_escape() -> None:
    shell = drilled(box((0.1, 0.1, 0.1), (0, 0, 0.05)), [box((0.09, 0.09, 0.09), (0, 0, 0.05))])
    inner = box((0.02, 0.02, 0.02), (0, 0, 0.015))  # rests on the floor, 3.5 cm from the walls
    asm = make_assembly([("shell", shell, "base"), ("inner", inner, "regular")], base="shell")
    s = analyze(asm)
    assert free(s, "inner") == set()
    assert [x.part for x in s.stuck] == [1]
    assert "+z: shell" in s.stuck[0].reason
    local = analyze(asm, StructureOptions(escape_factor=1.0))
    assert free(local, "inner") == {"+x", "-x", "+y", "-y", "+z"}
    assert local.stuck == []
