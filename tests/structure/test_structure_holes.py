"""Fastenings through clearance holes (no contact) and interlocked units, hand-made cases."""

from __future__ import annotations

import numpy as np
import trimesh
from structure_builders import box, cylinder, drilled, make_assembly, screw

from planning_core.structure import analyze, direction_name
from planning_core.structure.model import StructureAnalysis

R, RH = 0.0015, 0.00275  # M3 pan head
GAP = 0.0003  # radial clearance of the hole: 0.3 mm (tolerance here: 0.05 mm)


def free(s: StructureAnalysis, name: str) -> set[str]:
    return {direction_name(s.directions[d]) for d in s.free_directions(s.part_names.index(name))}


def _screw_in_clearance_hole(extra: list) -> StructureAnalysis:
    base = box((0.06, 0.06, 0.02), (0, 0, 0.01))  # no hole: the shank overlaps it, as in real CAD
    plate = drilled(box((0.06, 0.06, 0.004), (0, 0, 0.022)), [cylinder(R + GAP, 0.0, 0.03)])
    # Head 0.1 mm above the plate: the screw touches the plate nowhere.
    sc = screw((0.0, 0.0), z_tip=0.01, z_head_bottom=0.0241, head_h=0.002, r=R, r_head=RH)
    items = [("base", base, "base"), ("plate", plate, "regular"), ("screw", sc, "screw"), *extra]
    return analyze(make_assembly(items, "base"))


def test_screw_in_a_clearance_hole_fastens_the_plate_it_does_not_touch() -> None:
    s = _screw_in_clearance_hole([])
    i_s, i_p, i_b = (s.part_names.index(x) for x in ("screw", "plate", "base"))
    assert not s.contact[i_s, i_p]  # 0.3 mm radial gap, 0.1 mm under the head
    assert s.connection[i_s, i_p] and s.connection[i_s, i_b]
    assert any("'plate' surrounds its shank" in n and "no contact" in n for n in s.notes)
    # Axis model: free along its removal direction (+z) only; the plate waits for it.
    assert free(s, "screw") == {"+z"}
    assert (i_s, i_p) in s.constraint_edges
    assert s.stuck == [] and s.units == []


def test_part_across_the_exit_or_beside_the_head_is_no_host_and_still_blocks() -> None:
    bar = box((0.01, 0.06, 0.003), (0, 0, 0.0291))  # 3 mm above the head top, across the axis
    side = box((0.004, 0.004, 0.003), (RH + GAP + 0.002, 0, 0.0256))  # beside the head, 0.3 mm off
    s = _screw_in_clearance_hole([("bar", bar, "regular"), ("side", side, "regular")])
    i_s, i_bar, i_side = (s.part_names.index(x) for x in ("screw", "bar", "side"))
    assert not s.connection[i_s, i_bar] and not s.connection[i_s, i_side]
    assert s.connection[i_s, s.part_names.index("plate")]
    up = int(np.argmax(s.directions @ np.array([0.0, 0.0, 1.0])))
    assert s.blocking[up, i_s, i_bar]  # the bar lies across the exit path
    assert free(s, "screw") == set()
    assert (i_bar, i_s) in s.constraint_edges


def test_interlocked_pair_is_one_unit() -> None:
    # A block with a tunnel along x and a bar through it with a flange at each end: each
    # is blocked by the other in every direction; the pair leaves as one (not down).
    floor = box((0.1, 0.1, 0.01), (0, 0, -0.005))
    block = drilled(box((0.04, 0.04, 0.04), (0, 0, 0.02)), [box((0.05, 0.01, 0.01), (0, 0, 0.02))])
    bar = trimesh_union(
        box((0.046, 0.0098, 0.0098), (0, 0, 0.02)),
        box((0.004, 0.02, 0.02), (0.023, 0, 0.02)),
        box((0.004, 0.02, 0.02), (-0.023, 0, 0.02)),
    )
    items = [("floor", floor, "base"), ("block", block, "regular"), ("bar", bar, "regular")]
    s = analyze(make_assembly(items, "floor"))
    assert {s.part_names[x.part] for x in s.stuck} == {"block", "bar"}
    assert len(s.units) == 1
    unit = s.units[0]
    assert {s.part_names[i] for i in unit.parts} == {"block", "bar"}
    assert {direction_name(s.directions[d]) for d in unit.directions} == {"+x", "-x", "+y", "-y", "+z"}
    assert unit.blockers == [] and "together free along" in unit.reason
    data = s.to_json()
    assert data["units"][0]["names"] == ["block", "bar"]
    assert data["units"][0]["directions"] == unit.directions


def trimesh_union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")
