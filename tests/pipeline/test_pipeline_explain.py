"""A step no arm can do says why for every arm, not only that its arm lacks the tool."""

from __future__ import annotations

import numpy as np

from planning_core.assembly.model import Tool
from planning_core.cell import paper_cell
from planning_core.levels import _explain_unreachable
from planning_core.motion.model import MotionPlan, TaskMotion
from planning_core.options import PlanOptions
from planning_core.plan import Plan
from planning_core.samples import fig3_example
from planning_core.structure import analyze


def _task(step: int, part: int, name: str, arm: int, reason: str | None) -> TaskMotion:
    return TaskMotion(
        step=step,
        part=part,
        name=name,
        arm=arm,
        tool=Tool.DRIVER,
        stage_angle_rad=0.0,
        stage_offset_m=(0.0, 0.0, 0.0),
        grasp_pose=None,
        trajectory=[],
        duration_s=0.0,
        operation_s=0.0,
        reason=reason,
    )


def test_no_arm_can_do_it_names_each_arms_reason() -> None:
    asm = fig3_example()
    s = analyze(asm)
    p = Plan(assembly=asm, cell=paper_cell(False), options=PlanOptions(), structure=s)
    names = s.part_names
    p.reachable = np.ones((s.n, 2), dtype=bool)
    p.reachable[1] = False  # part 1: neither arm
    p.reachable[2, 1] = False  # part 2: arm a can, arm b cannot
    p.reachability_reasons = {
        f"{names[1]}@kr16_a": "stage: fastener head faces no camera",
        f"{names[1]}@kr16_b": "tool: no driver",
    }
    no_tool = "tool: arm 'kr16_b' has no driver tool"
    p.motion = MotionPlan(
        tasks=[_task(0, 1, names[1], 1, no_tool), _task(1, 2, names[2], 1, no_tool)],
        tool_changes=[],
        pose_adjustments=[],
    )
    _explain_unreachable(p)
    first, second = p.motion.tasks
    assert first.reason == (
        "no arm can do it: kr16_a: stage: fastener head faces no camera; kr16_b: tool: no driver"
    )
    assert second.reason == no_tool  # another arm could: the allocation's choice, said as it is


def test_a_step_no_arm_reaches_goes_to_an_arm_with_its_tool() -> None:
    from planning_core.levels import _assignable

    asm = fig3_example()
    s = analyze(asm)
    # kr16_a keeps only drivers, kr16_b only hand tools: each step has one arm with its tool
    cell = paper_cell(False).model_copy(deep=True)
    kinds = {t.name: t.kind for t in cell.tools}
    cell.arms[0].tools = [n for n in cell.arms[0].tools if kinds[n] is Tool.DRIVER]
    cell.arms[1].tools = [n for n in cell.arms[1].tools if kinds[n] is not Tool.DRIVER]
    cell.arms[1].initial_tool = cell.arms[1].tools[0]
    p = Plan(assembly=asm, cell=cell, options=PlanOptions(), structure=s)
    p.reachable = np.ones((s.n, 2), dtype=bool)
    driver = next(i for i in range(s.n) if s.tools[i] is Tool.DRIVER)
    suction = [i for i in range(s.n) if s.tools[i] is Tool.SUCTION]
    p.reachable[driver] = False  # the pre-check found no arm: kr16_a has the drivers
    p.reachable[driver - 1 if driver else driver + 1, 0] = False  # a reachable row stays as it is
    for i in suction:
        p.reachable[i] = False
    reach = _assignable(p)
    assert reach[driver].tolist() == [True, False]
    other = driver - 1 if driver else driver + 1
    assert reach[other].tolist() == p.reachable[other].tolist()
    for i in suction:  # kr16_b holds the suction cup
        assert reach[i].tolist() == [False, True]
    assert not p.reachable[driver].any()  # the plan's own matrix is untouched
    # the paper cell: a driver on both arms, and kr16_a's gripper stands in for suction
    p.cell, p.cell_runtime = paper_cell(False), None  # the runtime cell is built from it again
    reach = _assignable(p)
    assert reach[driver].tolist() == [True, True]
    for i in suction:
        assert reach[i].tolist() == [True, True]
