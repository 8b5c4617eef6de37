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
