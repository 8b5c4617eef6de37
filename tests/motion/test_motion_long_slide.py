"""A part longer than ``MotionOptions.max_extraction_m`` that slides along its support.

A 0.40 m plank lies on a 0.50 m floor plate and leaves along +x, toward the arm at +x: it
touches the floor (0.1 mm into it, as meshes of real CAD do; the structure level's contact
tolerance does not count that as blocking) until its -x end passes the floor's +x end, 0.45 m
later. The extraction
must go on that far (``MotionContext.slide_clearance``); with the fixed 0.35 m cap alone the
plank was never clear of the floor and stayed in place.
"""

from __future__ import annotations

import numpy as np
from motion_fixtures import PX, Spec, build

from planning_core.assembly.model import PartKind, Tool
from planning_core.cell import Cell
from planning_core.motion import MotionOptions, plan_motions, recheck_plan
from planning_core.motion.context import MotionContext
from planning_core.sequence.result import RemovalStep
from planning_core.task.model import Allocation, TaskObjectives

FLOOR = ((-0.25, -0.12, 0.0), (0.25, 0.12, 0.02))
PLANK = ((-0.20, -0.02, 0.0199), (0.20, 0.02, 0.05))


def _product():  # type: ignore[no-untyped-def]
    asm, s = build(
        [
            Spec("floor", [FLOOR], PartKind.BASE, Tool.GRIPPER),
            Spec("plank", [PLANK], PartKind.REGULAR, Tool.GRIPPER),
        ],
        "long-slide",
    )
    plank, floor = asm.index_of("plank"), asm.index_of("floor")
    s.blocking[PX, plank, floor] = False  # touching, not blocking (see the module docstring)
    return asm, s


def test_slide_clearance_is_the_travel_past_the_support(stage_cell: Cell) -> None:
    asm, s = _product()
    ctx = MotionContext.build(asm, s, stage_cell, MotionOptions())
    plank, floor = asm.index_of("plank"), asm.index_of("floor")
    # along +x: from the plank's -x end (-0.20) to the floor's +x end (0.25)
    assert abs(ctx.slide_clearance(plank, s.directions[PX], [floor]) - 0.45) < 1e-12
    # along -x: from the plank's +x end (0.20) to the floor's -x end (-0.25)
    assert abs(ctx.slide_clearance(plank, -s.directions[PX], [floor]) - 0.45) < 1e-12
    # along +z it leaves the floor's top (0.02) at once: its bottom (0.0199) is 0.1 mm below
    assert abs(ctx.slide_clearance(plank, np.array([0.0, 0.0, 1.0]), [floor]) - 1e-4) < 1e-9
    assert ctx.slide_clearance(plank, s.directions[PX], []) == 0.0


def test_a_plank_longer_than_the_cap_slides_out_in_full(stage_cell: Cell) -> None:
    asm, s = _product()
    plank = asm.index_of("plank")
    steps = [RemovalStep(plank, PX)]
    allocation = Allocation(
        arms=[1], tools=[Tool.GRIPPER], objectives=TaskObjectives(0, 0, 0), tool_changes=0
    )
    options = MotionOptions(seed=1)
    assert options.max_extraction_m < 0.45  # the case this test is about
    plan = plan_motions(asm, s, steps, allocation, stage_cell, options)
    task = plan.tasks[0]
    assert task.planned, task.reason
    assert recheck_plan(asm, s, steps, plan, stage_cell) == []
