"""Stage-angle choice and the camera rule for fastener heads (default cell)."""

from __future__ import annotations

import numpy as np

from planning_core.cell import Cell
from planning_core.motion.options import MotionOptions
from planning_core.motion.stage import (
    allowed_angles,
    arm_facing,
    facing_camera,
    fastener_head,
    rank_stage_choices,
)

DIRS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def _screw_vertices(axis: np.ndarray) -> np.ndarray:
    """Vertices of a screw-like point set along ``axis`` (head -> tip), head wider."""
    axis = axis / np.linalg.norm(axis)
    u = np.cross(axis, [0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.outer(np.cos(ang), u) + np.outer(np.sin(ang), w)
    head = np.vstack([0.006 * ring, 0.006 * ring + 0.004 * axis])
    shank = np.vstack([0.003 * ring + 0.004 * axis, 0.003 * ring + 0.02 * axis])
    return np.vstack([head, shank]) + np.array([0.0, 0.0, 0.05])


def test_fastener_head_is_at_the_head_end() -> None:
    axis = np.array([0.0, 0.0, -1.0])
    head = fastener_head(_screw_vertices(axis), axis)
    np.testing.assert_allclose(head.normal, [0.0, 0.0, 1.0])
    assert head.point[2] > 0.045  # head end (top), not the tip (z = 0.03)
    assert abs(head.radius - 0.006) < 1e-3


def test_camera_facing_rule(stage_cell: Cell) -> None:
    cams = list(stage_cell.config.cameras)
    centre = np.array([0.0, 0.0, 0.05])
    assert facing_camera(centre, np.array([0.0, 0.0, 1.0]), cams) == "top"
    assert facing_camera(centre, np.array([0.0, -1.0, 0.0]), cams) == "side"
    assert facing_camera(centre, np.array([1.0, 0.0, 0.0]), cams) is None
    assert facing_camera(centre, np.array([0.0, 0.0, -1.0]), cams) is None


def test_stage_turns_a_sideways_head_to_a_camera(stage_cell: Cell) -> None:
    axis = np.array([-1.0, 0.0, 0.0])  # head faces +x: no camera at angle 0
    head = fastener_head(_screw_vertices(axis), axis)
    choices, reasons = rank_stage_choices(stage_cell, 0, DIRS, [0], head.point, 0.0, MotionOptions(), head)
    assert choices, reasons
    assert all(c.camera is not None for c in choices)
    assert all(abs(c.angle) > 1e-6 for c in choices)  # angle 0 is ruled out
    assert any("faces no camera" in r for r in reasons)
    T = stage_cell.product_transform(choices[0].angle)
    assert facing_camera(
        T[:3, :3] @ head.point + T[:3, 3], T[:3, :3] @ head.normal, list(stage_cell.config.cameras)
    )


def test_removal_side_turns_toward_the_arm_and_keeps_a_working_angle(stage_cell: Cell) -> None:
    point = np.array([0.0, 0.0, 0.05])
    opts = MotionOptions()
    for arm in range(len(stage_cell.arms)):
        choices, _ = rank_stage_choices(stage_cell, arm, DIRS, [0], point, 0.0, opts)
        best = choices[0]
        T = stage_cell.product_transform(best.angle)
        f = arm_facing(T[:3, :3] @ DIRS[0], point, stage_cell.arms[arm].base_transform[:3, 3])
        assert f > 0.9  # +x removal turned to face the arm
    # an upward removal works at every angle: the current one is kept
    for current in allowed_angles(stage_cell):
        choices, _ = rank_stage_choices(stage_cell, 0, DIRS, [4], point, current, opts)
        assert abs(choices[0].angle - current) < 1e-9


def test_no_stage_allows_only_angle_zero(fixed_cell: Cell) -> None:
    assert allowed_angles(fixed_cell) == [0.0]
    choices, _ = rank_stage_choices(fixed_cell, 0, DIRS, [0, 4], np.zeros(3), 0.0, MotionOptions())
    assert {c.angle for c in choices} == {0.0}


def test_a_turn_goes_to_the_angle_the_next_steps_accept(stage_cell: Cell) -> None:
    """An upward removal works at every angle; away from the current angle, the ranking takes
    the one the following steps accept longest, whatever its facing score."""
    point = np.array([0.0, 0.0, 0.05])
    opts = MotionOptions()
    angles = allowed_angles(stage_cell)
    # the current angle is not allowed (the other arm held the product there): every choice turns
    current = 0.123
    plain, _ = rank_stage_choices(stage_cell, 0, DIRS, [4], point, current, opts)
    for favourite in angles:
        ahead = {a: (3 if a == favourite else 0) for a in angles}
        choices, _ = rank_stage_choices(stage_cell, 0, DIRS, [4], point, current, opts, ahead=ahead)
        assert abs(choices[0].angle - favourite) < 1e-9
    # no lookahead: the facing score decides, as before
    assert [c.angle for c in plain] == [
        c.angle for c in rank_stage_choices(stage_cell, 0, DIRS, [4], point, current, opts, ahead=None)[0]
    ]
    # the current angle, when admissible, is kept even against a longer run elsewhere
    ahead = {a: (8 if a != angles[0] else 0) for a in angles}
    choices, _ = rank_stage_choices(stage_cell, 0, DIRS, [4], point, angles[0], opts, ahead=ahead)
    assert abs(choices[0].angle - angles[0]) < 1e-9


def test_turn_lookahead_counts_runs_on_the_assigned_arms() -> None:
    from planning_core.motion.motions import turn_lookahead
    from planning_core.sequence.result import RemovalStep

    steps = [RemovalStep(part=p, direction=4) for p in range(4)]
    masks = np.array([[0b01, 0b10], [0b01, 0b10], [0b11, 0b00], [0b10, 0b01]])
    angles = [0.0, np.pi]
    runs = turn_lookahead(masks, steps, [0, 1, 0, 0], angles)
    # after step 0: step 1 on arm 1 accepts only pi, step 2 both, step 3 on arm 0 pi
    assert runs[0] == {0.0: 0, np.pi: 3}
    assert runs[1] == {0.0: 1, np.pi: 2}
    assert runs[3] == {0.0: 0, np.pi: 0}


def test_a_fixed_stage_may_drop_the_camera_rule() -> None:
    """``stage.inspect_when_fixed``: the paper's comparison cell has no camera rule; the
    default cell without the stage keeps it; with the stage it always holds."""
    from planning_core.assembly.model import Tool
    from planning_core.cell import default_cell, paper_cell
    from planning_core.motion.context import MotionContext
    from planning_core.samples import fig3_example
    from planning_core.structure import analyze

    asm = fig3_example()
    s = analyze(asm)
    screws = [
        p.index for p in asm.parts if p.label.fastener_type is not None and s.tools[p.index] is Tool.DRIVER
    ]
    assert screws

    def needs(cfg: object) -> list[bool]:
        ctx = MotionContext.build(asm, s, Cell.build(cfg), MotionOptions())  # type: ignore[arg-type]
        return [ctx.needs_camera(p) for p in screws]

    assert not any(needs(paper_cell(rotary_stage=False)))
    assert all(needs(paper_cell()))
    assert all(needs(default_cell(rotary_stage=False)))
