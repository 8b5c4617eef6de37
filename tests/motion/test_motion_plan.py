"""plan_motions / reachability end to end on a small product in the default cell.

The demo product (``motion_fixtures.demo_product``): base plate, two screws with their heads
up, a suction cover, a gripper knob and a slider that can only leave along +x (toward the
arm standing at +x). Every planned trajectory is re-checked densely and independently
(``recheck_plan``: nominal geometry, half the planner's joint step).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from motion_fixtures import PX, PZ, demo_product, on_stage_top

from planning_core.assembly.model import Tool
from planning_core.cell import Cell
from planning_core.errors import InputError, PlanningCancelled
from planning_core.motion import MotionOptions, plan_motions, reachability, recheck_plan
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan
from planning_core.motion.stage import facing_camera
from planning_core.samples import fig3_example
from planning_core.sequence import SequenceOptions, plan_sequence
from planning_core.sequence.result import RemovalStep
from planning_core.structure import analyze
from planning_core.task.model import Allocation, TaskObjectives

ORDER = [("screw_a", PZ), ("screw_b", PZ), ("cover", PZ), ("knob", PZ), ("slider", PX)]
OPTIONS = MotionOptions(seed=3)


def _steps(asm) -> list[RemovalStep]:  # type: ignore[no-untyped-def]
    return [RemovalStep(asm.index_of(n), d) for n, d in ORDER]


def _allocation(arms: list[int], structure, steps) -> Allocation:  # type: ignore[no-untyped-def]
    return Allocation(
        arms=arms,
        tools=[structure.tools[s.part] for s in steps],
        objectives=TaskObjectives(0, 0, 0),
        tool_changes=0,
    )


@pytest.fixture(scope="module")
def product():  # type: ignore[no-untyped-def]
    return demo_product()


@pytest.fixture(scope="module")
def stage_plan(product, stage_cell: Cell) -> MotionPlan:  # type: ignore[no-untyped-def]
    asm, s = product
    steps = _steps(asm)
    # arm b (at +x) takes the slider, arms alternate otherwise
    return plan_motions(asm, s, steps, _allocation([0, 1, 0, 1, 1], s, steps), stage_cell, OPTIONS)


def test_every_step_is_planned_and_passes_the_dense_recheck(
    product, stage_cell: Cell, stage_plan: MotionPlan
) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    assert [t.reason for t in stage_plan.tasks] == [None] * len(ORDER)
    assert recheck_plan(asm, s, _steps(asm), stage_plan, stage_cell) == []
    for t in stage_plan.tasks:
        arm = stage_cell.arms[t.arm]
        Q = np.array([w.q for w in t.trajectory])
        assert np.all(arm.lower - 1e-9 <= Q) and np.all(arm.upper + 1e-9 >= Q)
        times = np.array([w.t_s for w in t.trajectory])
        assert times[0] == 0.0 and np.all(np.diff(times) >= 0)
        assert t.duration_s == pytest.approx(times[-1])
        assert t.duration_s > t.operation_s > 0
        # joint speed limits hold on every piece (mean speed over each interval)
        moving = np.diff(times) > 1e-9
        speed = np.abs(np.diff(Q, axis=0))[moving] / np.diff(times)[moving, None]
        assert np.all(speed <= arm.max_velocity * (1 + 1e-6))
        # the trajectory reaches the grasp pose with the task's tool
        tool = stage_cell.tools_for(t.arm, t.tool)[0]
        tcp = arm.fk(Q) @ stage_cell.tool_tcp(tool)
        G = np.asarray(t.grasp_pose)
        assert np.min(np.linalg.norm(tcp[:, :3, 3] - G[:3, 3], axis=1)) < 1e-4


def test_grasp_poses_are_collision_free_with_nominal_geometry(
    product, stage_cell: Cell, stage_plan: MotionPlan
) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    ctx = MotionContext.build(asm, s, stage_cell, OPTIONS, margin=0.0)
    present = np.ones(s.n, dtype=bool)
    arm_q = [a.home_q for a in stage_cell.arms]
    for step, t in zip(_steps(asm), stage_plan.tasks, strict=True):
        T = stage_cell.product_transform(t.stage_angle_rad, np.asarray(t.stage_offset_m))
        remaining = [int(j) for j in np.flatnonzero(present) if j != step.part]
        world = ctx.worlds(remaining, T, t.arm, arm_q).world
        tool = stage_cell.tools_for(t.arm, t.tool)[0]
        assert not ctx.tool(tool, step.part).collides_at_tcp(np.asarray(t.grasp_pose), [world])
        present[step.part] = False
        arm_q[t.arm] = np.asarray(t.trajectory[-1].q)


def test_fastener_heads_face_a_camera_and_angles_change_only_with_adjustments(
    product,
    stage_cell: Cell,
    stage_plan: MotionPlan,  # type: ignore[no-untyped-def]
) -> None:
    asm, s = product
    ctx = MotionContext.build(asm, s, stage_cell, OPTIONS)
    cams = list(stage_cell.config.cameras)
    for t in stage_plan.tasks:
        if t.tool is Tool.DRIVER:
            head = ctx.heads[t.part]
            T = stage_cell.product_transform(t.stage_angle_rad, np.asarray(t.stage_offset_m))
            cam = facing_camera(T[:3, :3] @ head.point + T[:3, 3], T[:3, :3] @ head.normal, cams)
            assert cam is not None and t.camera == cam
        else:
            assert t.camera is None
    adjust = {a.step: a for a in stage_plan.pose_adjustments}
    angle, offset = 0.0, (0.0, 0.0, 0.0)
    for t in stage_plan.tasks:
        moved = max(abs(a - b) for a, b in zip(t.stage_offset_m, offset, strict=True)) > 1e-6
        if abs(t.stage_angle_rad - angle) > 1e-9 or moved:  # a turn or a shift: one S2 task
            a = adjust.pop(t.step)
            assert a.from_angle_rad == pytest.approx(angle) and a.to_angle_rad == pytest.approx(
                t.stage_angle_rad
            )
            assert a.from_offset_m == pytest.approx(offset)
            assert a.to_offset_m == pytest.approx(t.stage_offset_m)
            assert a.duration_s == stage_cell.config.stage.pose_adjust_time_s
            angle, offset = t.stage_angle_rad, t.stage_offset_m
    assert adjust == {}  # no adjustment without a move of the stage
    assert stage_plan.stats["pose_adjustments"] == len(stage_plan.pose_adjustments)


def test_same_seed_same_plan(product, stage_cell: Cell, stage_plan: MotionPlan) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    steps = _steps(asm)[:2]
    again = plan_motions(asm, s, steps, _allocation([0, 1], s, steps), stage_cell, OPTIONS)
    for a, b in zip(again.tasks, stage_plan.tasks[:2], strict=True):
        assert a.stage_angle_rad == b.stage_angle_rad
        np.testing.assert_allclose(
            np.array([w.q for w in a.trajectory]), np.array([w.q for w in b.trajectory])
        )


def test_without_stage_single_arm_parts_and_tool_changes(product, fixed_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    reach = reachability(asm, s, fixed_cell, OPTIONS)
    slider, base = asm.index_of("slider"), asm.index_of("base")
    # the slider leaves along +x: only the arm at +x can take it without the stage
    plus_x = int(np.argmax([a.base_transform[0, 3] for a in fixed_cell.arms]))
    expected = np.zeros(len(fixed_cell.arms), dtype=bool)
    expected[plus_x] = True
    np.testing.assert_array_equal(reach.matrix[slider], expected)
    assert "faces" in reach.reasons[(slider, 1 - plus_x)]
    assert not reach.matrix[base].any()
    assert reach.matrix[asm.index_of("cover")].all()
    # allocate each step to the first arm that reaches it, then plan
    steps = _steps(asm)
    arms = [int(np.flatnonzero(reach.matrix[st.part])[0]) for st in steps]
    plan = plan_motions(asm, s, steps, _allocation(arms, s, steps), fixed_cell, OPTIONS)
    assert all(t.planned for t in plan.tasks), [t.reason for t in plan.tasks]
    assert all(t.stage_angle_rad == 0.0 and t.stage_offset_m == (0.0, 0.0, 0.0) for t in plan.tasks)
    assert plan.pose_adjustments == []
    # tool changes: every switch of tool kind on an arm, counted from the initial tools
    current = {
        a: fixed_cell.config.tool(c.initial_tool).kind
        for a, c in enumerate(fixed_cell.config.arms)
        if c.initial_tool
    }
    expected_changes = 0
    for st, arm in zip(steps, arms, strict=True):
        if current.get(arm) is not s.tools[st.part]:
            expected_changes += 1
            current[arm] = s.tools[st.part]
    assert len(plan.tool_changes) == expected_changes == plan.stats["tool_changes"]
    assert all(
        c.duration_s > fixed_cell.config.arms[c.arm].tool_station.change_time_s for c in plan.tool_changes
    )
    assert recheck_plan(asm, s, steps, plan, fixed_cell) == []


def test_arms_too_far_away_report_reasons_and_plan_nothing(product) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    cfg = on_stage_top(True)
    for arm in cfg.arms:  # move each arm, its tool station and its drop-off 2 m outward
        shift = 2.0 * np.sign(arm.base_pose.xyz[0])
        for pose in (arm.base_pose, arm.tool_station.pose, arm.dropoff):
            pose.xyz = [pose.xyz[0] + shift, pose.xyz[1], pose.xyz[2]]
    far = Cell.build(cfg)
    reach = reachability(asm, s, far, OPTIONS)
    assert not reach.matrix.any()
    cover = asm.index_of("cover")
    assert "IK" in reach.reasons[(cover, 0)]
    steps = _steps(asm)[:2]
    plan = plan_motions(asm, s, steps, _allocation([0, 1], s, steps), far, OPTIONS)
    for t in plan.tasks:
        assert not t.planned and t.trajectory == [] and t.grasp_pose is None and t.duration_s == 0.0
        assert "IK" in (t.reason or "")
    assert plan.stats["planned"] == 0 and plan.stats["failed"] == 2


def test_cancellation_stops_planning(product, stage_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    steps = _steps(asm)
    calls = {"progress": 0}

    def progress(fraction: float, figures: dict) -> None:  # type: ignore[type-arg]
        calls["progress"] += 1
        assert 0.0 < fraction <= 1.0 and figures["step"] == calls["progress"] - 1

    with pytest.raises(PlanningCancelled):
        plan_motions(
            asm,
            s,
            steps,
            _allocation([0, 1, 0, 1, 1], s, steps),
            stage_cell,
            OPTIONS,
            progress=progress,
            cancel=lambda: calls["progress"] >= 1,
        )
    assert calls["progress"] == 1


def test_mismatched_allocation_is_an_input_error(product, stage_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    steps = _steps(asm)
    with pytest.raises(InputError):
        plan_motions(asm, s, steps, _allocation([0, 1], s, steps[:2]), stage_cell, OPTIONS)
    with pytest.raises(InputError):
        plan_motions(asm, s, steps[:1], _allocation([5], s, steps[:1]), stage_cell, OPTIONS)


def test_real_structure_and_sequence_on_the_fig3_product(stage_cell: Cell) -> None:
    """The paper's Fig. 3 example through the real structure and sequence levels."""
    asm = fig3_example()
    s = analyze(asm)
    reach = reachability(asm, s, stage_cell, OPTIONS)
    seq = plan_sequence(s, SequenceOptions(population=12, generations=4, seed=0), reachable=reach.matrix)
    steps = seq.chosen.steps
    arms = [
        int(np.flatnonzero(reach.matrix[st.part])[0]) if reach.matrix[st.part].any() else 0 for st in steps
    ]
    plan = plan_motions(asm, s, steps, _allocation(arms, s, steps), stage_cell, OPTIONS)
    planned = [t for t in plan.tasks if t.planned]
    assert len(planned) >= 2  # at least the two free screws
    for t in plan.tasks:
        if not t.planned:
            assert t.reason and t.trajectory == [] and t.grasp_pose is None
    assert recheck_plan(asm, s, steps, plan, stage_cell) == []
    assert plan.stats["notes"] == []  # the sample sits on the stage


def test_a_product_off_the_stage_is_noted(stage_cell: Cell) -> None:
    asm, s = demo_product()
    assert MotionContext.build(asm, s, stage_cell, OPTIONS).placement_note() is None
    for p in asm.parts:  # CAD coordinates 1 m away from the stage axis and 0.2 m up
        p.mesh = p.mesh.copy()
        p.mesh.apply_translation([1.0, 0.0, 0.2])
    note = MotionContext.build(asm, s, stage_cell, OPTIONS).placement_note()
    assert note is not None and "stage axis" in note and "lowest point" in note


def _cell_without_drivers_on_arm0() -> Cell:
    """The stage-top cell with arm 0's drivers taken away (its initial tool too, if one)."""
    cfg = on_stage_top(True)
    cfg.arms[0].tools = [t for t in cfg.arms[0].tools if cfg.tool(t).kind is not Tool.DRIVER]
    if cfg.arms[0].initial_tool not in cfg.arms[0].tools:
        cfg.arms[0].initial_tool = None
    return Cell.build(cfg)


def test_an_unplanned_fastener_keeps_what_it_fastens_in_place(product) -> None:  # type: ignore[no-untyped-def]
    import copy

    asm, s0 = product
    s = copy.deepcopy(s0)
    cover, screw_a = asm.index_of("cover"), asm.index_of("screw_a")
    s.connection[screw_a, cover] = True  # as if screw_a also fixed the cover
    # arm 0 loses its drivers: screw_a (assigned to it) cannot be planned
    cell = _cell_without_drivers_on_arm0()
    steps = _steps(asm)
    no_failover = dataclasses.replace(OPTIONS, arm_failover=False)
    plan = plan_motions(asm, s, steps, _allocation([0, 1, 0, 1, 1], s, steps), cell, no_failover)
    by_name = {t.name: t for t in plan.tasks}
    assert not by_name["screw_a"].planned and "no driver tool" in (by_name["screw_a"].reason or "")
    cover_task = by_name["cover"]
    assert not cover_task.planned
    expected = "depends on an unplanned step: still fastened by screw_a (step 1, not planned)"
    assert cover_task.reason == expected
    assert not any(c.step == 2 for c in plan.tool_changes)  # nothing is mounted for a skipped step
    assert by_name["screw_b"].planned and by_name["knob"].planned and by_name["slider"].planned
    # the unplanned screw stays in the scene of the later steps, and the re-check agrees
    assert recheck_plan(asm, s, steps, plan, cell) == []
    # a plan that removes the cover anyway is flagged by the independent re-check
    forged = copy.deepcopy(plan)
    forged.tasks[2] = copy.deepcopy(by_name["knob"])
    forged.tasks[2].part = cover
    assert any("still fastened by screw_a" in v for v in recheck_plan(asm, s, steps, forged, cell))


def test_a_step_its_arm_cannot_do_goes_to_the_other_arm(product) -> None:  # type: ignore[no-untyped-def]
    asm, s = product
    # arm 0 loses its drivers: screw_a, assigned to it, is planned on arm 1 instead
    cell = _cell_without_drivers_on_arm0()
    steps = _steps(asm)
    allocation = _allocation([0, 1, 0, 1, 1], s, steps)
    plan = plan_motions(asm, s, steps, allocation, cell, OPTIONS)
    screw = next(t for t in plan.tasks if t.name == "screw_a")
    assert screw.planned and screw.arm == 1
    assert allocation.arms[screw.step] == 1  # the allocation says what the motion did
    assert any("screw_a" in n and "instead of" in n and "no driver tool" in n for n in allocation.notes)
    assert all(t.planned for t in plan.tasks)
    assert recheck_plan(asm, s, steps, plan, cell) == []


def test_angle_masks_hold_the_witness_and_follow_the_facing_rule(  # type: ignore[no-untyped-def]
    product, stage_cell: Cell, fixed_cell: Cell
) -> None:
    from planning_core.motion.stage import allowed_angles

    asm, s = product
    fixed = reachability(asm, s, fixed_cell, OPTIONS)
    assert set(np.unique(fixed.angle_masks).tolist()) <= {0, 1}  # one angle without the stage
    np.testing.assert_array_equal(fixed.angle_masks > 0, fixed.matrix)
    staged = reachability(asm, s, stage_cell, OPTIONS)
    angles = allowed_angles(stage_cell)
    for (p, a), angle in staged.angles.items():
        assert staged.angle_masks[p, a] >> angles.index(angle) & 1
    np.testing.assert_array_equal(staged.angle_masks > 0, staged.matrix)
    # the slider leaves along +x: for each arm, the angles at which it may take it are those
    # that turn +x toward it, so the two arms' angle sets differ
    slider = asm.index_of("slider")
    assert staged.matrix[slider].all()
    assert staged.angle_masks[slider, 0] != staged.angle_masks[slider, 1]
