"""problem_from_motion: jobs from a motion plan, failed steps excluded, setups carried over."""

from __future__ import annotations

import math

import pytest

from planning_core.assembly.model import Tool
from planning_core.errors import InputError
from planning_core.motion.model import MotionPlan, PoseAdjustment, TaskMotion, ToolChange
from planning_core.schedule import check_schedule, problem_from_motion, solve
from planning_core.sequence.result import RemovalStep
from planning_core.task.model import Allocation, TaskObjectives

NAMES = [f"part{i}" for i in range(20)]


def motion(
    step: int, part: int, arm: int, tool: Tool, angle: float, dur: float, reason: str | None = None
) -> TaskMotion:
    return TaskMotion(
        step=step,
        part=part,
        name=NAMES[part],
        arm=arm,
        tool=tool,
        stage_angle_rad=angle,
        stage_offset_m=(0.0, 0.0, 0.0),
        grasp_pose=None,
        trajectory=[],
        duration_s=dur if reason is None else 0.0,
        operation_s=1.0,
        reason=reason,
    )


def allocation(arms: list[int], tools: list[Tool]) -> Allocation:
    return Allocation(arms=arms, tools=tools, objectives=TaskObjectives(0, 0, 0), tool_changes=0)


STEPS = [RemovalStep(part=p, direction=0) for p in (10, 11, 12, 13)]


def test_jobs_from_motion_plan() -> None:
    tools = [Tool.GRIPPER, Tool.DRIVER, Tool.DRIVER, Tool.GRIPPER]
    plan = MotionPlan(
        tasks=[
            motion(0, 10, 0, Tool.GRIPPER, 0.0, 8.5),
            motion(1, 11, 1, Tool.DRIVER, 0.0, 6.0),
            motion(2, 12, 0, Tool.DRIVER, math.pi / 2, 5.0),
            motion(3, 13, 0, Tool.GRIPPER, math.pi / 2, 7.25),
        ],
        tool_changes=[
            ToolChange(2, 0, Tool.GRIPPER, Tool.DRIVER, 8.0),
            ToolChange(3, 0, Tool.DRIVER, Tool.GRIPPER, 9.0),
        ],
        pose_adjustments=[PoseAdjustment(2, 0.0, math.pi / 2, 2.0)],
    )
    prob = problem_from_motion(STEPS, allocation([0, 1, 0, 0], tools), plan, NAMES)
    assert [j.step for j in prob.jobs] == [0, 1, 2, 3]
    assert [j.name for j in prob.jobs] == ["part10", "part11", "part12", "part13"]
    assert [j.disassembly_s for j in prob.jobs] == [8.5, 6.0, 5.0, 7.25]
    assert [j.tool_change_s for j in prob.jobs] == [None, None, 8.0, 9.0]
    assert [j.pose_adjust_s for j in prob.jobs] == [None, None, 2.0, None]
    assert prob.excluded == []
    s = solve(prob)
    assert check_schedule(prob, s) == []
    assert s.tool_changes == 2 and s.pose_adjustments == 1


def test_failed_step_excluded_and_its_setups_cancel_out() -> None:
    """Step 2 failed: arm 1 still holds the gripper and the stage is still at 0."""
    tools = [Tool.GRIPPER, Tool.DRIVER, Tool.DRIVER, Tool.GRIPPER]
    plan = MotionPlan(
        tasks=[
            motion(0, 10, 0, Tool.GRIPPER, 0.0, 8.5),
            motion(1, 11, 1, Tool.DRIVER, 0.0, 6.0),
            motion(2, 12, 0, Tool.DRIVER, math.pi / 2, 5.0, reason="no IK solution"),
            motion(3, 13, 0, Tool.GRIPPER, 0.0, 7.25),
        ],
        tool_changes=[
            ToolChange(2, 0, Tool.GRIPPER, Tool.DRIVER, 8.0),
            ToolChange(3, 0, Tool.DRIVER, Tool.GRIPPER, 9.0),
        ],
        pose_adjustments=[PoseAdjustment(2, 0.0, math.pi / 2, 2.0), PoseAdjustment(3, math.pi / 2, 0.0, 2.0)],
    )
    prob = problem_from_motion(
        STEPS, allocation([0, 1, 0, 0], tools), plan, NAMES, independent={(0, 2), (1, 0)}
    )
    assert [j.step for j in prob.jobs] == [0, 1, 3]
    assert prob.excluded == [(2, "no IK solution")]
    job3 = prob.jobs[-1]
    assert job3.tool_change_s is None and job3.pose_adjust_s is None
    assert prob.independent == {(0, 1)}  # the pair naming step 2 is dropped


def test_failed_step_setups_carried_to_next_job() -> None:
    """Step 2 failed, step 3 needs the driver and the turned stage: both setups carry over."""
    tools = [Tool.GRIPPER, Tool.DRIVER, Tool.DRIVER, Tool.DRIVER]
    plan = MotionPlan(
        tasks=[
            motion(0, 10, 0, Tool.GRIPPER, 0.0, 8.5),
            motion(1, 11, 1, Tool.DRIVER, 0.0, 6.0),
            motion(2, 12, 0, Tool.DRIVER, math.pi / 2, 5.0, reason="no path"),
            motion(3, 13, 0, Tool.DRIVER, math.pi / 2, 7.25),
        ],
        tool_changes=[ToolChange(2, 0, Tool.GRIPPER, Tool.DRIVER, 8.0)],
        pose_adjustments=[PoseAdjustment(2, 0.0, math.pi / 2, 2.0)],
    )
    prob = problem_from_motion(STEPS, allocation([0, 1, 0, 0], tools), plan, NAMES)
    job3 = prob.jobs[-1]
    assert job3.tool_change_s == 8.0 and job3.pose_adjust_s == 2.0
    assert prob.notes  # the merge is explained
    assert check_schedule(prob, solve(prob)) == []


def test_a_stage_shift_is_a_pose_adjustment_and_carries_over_like_a_turn() -> None:
    """Step 1 shifts the stage by 2 cm at the same angle: an S2 task. When step 1 fails, the
    stage never shifted: step 2 at the nominal pose needs no move; step 2 at the shifted pose
    does."""
    from dataclasses import replace

    shift = (0.02, 0.0, 0.0)
    tools = [Tool.GRIPPER, Tool.GRIPPER, Tool.GRIPPER, Tool.GRIPPER]
    shifted = replace(motion(1, 11, 1, Tool.GRIPPER, 0.0, 6.0), stage_offset_m=shift)
    back = PoseAdjustment(2, 0.0, 0.0, 2.0, from_offset_m=shift)
    plan = MotionPlan(
        tasks=[motion(0, 10, 0, Tool.GRIPPER, 0.0, 8.5), shifted, motion(2, 12, 0, Tool.GRIPPER, 0.0, 5.0)],
        tool_changes=[],
        pose_adjustments=[PoseAdjustment(1, 0.0, 0.0, 2.0, to_offset_m=shift), back],
    )
    steps = STEPS[:3]
    prob = problem_from_motion(steps, allocation([0, 1, 0], tools[:3]), plan, NAMES)
    assert [j.pose_adjust_s for j in prob.jobs] == [None, 2.0, 2.0]
    s = solve(prob)
    assert check_schedule(prob, s) == [] and s.pose_adjustments == 2
    failed = replace(shifted, reason="no path", duration_s=0.0)
    prob = problem_from_motion(
        steps,
        allocation([0, 1, 0], tools[:3]),
        replace(plan, tasks=[plan.tasks[0], failed, plan.tasks[2]]),
        NAMES,
    )
    assert [j.pose_adjust_s for j in prob.jobs] == [None, None]  # shift and shift back cancel
    stays = replace(plan.tasks[2], stage_offset_m=shift)
    plan2 = replace(plan, tasks=[plan.tasks[0], failed, stays], pose_adjustments=plan.pose_adjustments[:1])
    prob = problem_from_motion(steps, allocation([0, 1, 0], tools[:3]), plan2, NAMES)
    assert [j.pose_adjust_s for j in prob.jobs] == [None, 2.0]  # the shift is still needed


def test_mismatches_are_input_errors() -> None:
    tools = [Tool.GRIPPER] * 4
    plan = MotionPlan(tasks=[motion(0, 11, 0, Tool.GRIPPER, 0.0, 1.0)], tool_changes=[], pose_adjustments=[])
    with pytest.raises(InputError):
        problem_from_motion(STEPS, allocation([0, 0, 0], tools[:3]), plan, NAMES)
    with pytest.raises(InputError):
        problem_from_motion(STEPS, allocation([0, 0, 0, 0], tools), plan, NAMES)  # part 11 at step 0


def test_missing_motion_is_excluded() -> None:
    tools = [Tool.GRIPPER] * 4
    plan = MotionPlan(tasks=[motion(0, 10, 0, Tool.GRIPPER, 0.0, 1.0)], tool_changes=[], pose_adjustments=[])
    prob = problem_from_motion(STEPS, allocation([0, 0, 1, 1], tools), plan, NAMES)
    assert [j.step for j in prob.jobs] == [0]
    assert [k for k, _ in prob.excluded] == [1, 2, 3]
