"""Parallel disassembly: which planned motions cannot collide (planning_core.motion.concurrency).

Every pair the module calls disjoint is re-sampled here independently of it: the two
trajectories placed in time at many relative offsets, joint values interpolated in time,
every link (``ArmModel.collision_objects``, nominal geometry), tool piece and part posed
from the cell model and tested pairwise with fcl.
"""

from __future__ import annotations

import numpy as np
import pytest
from motion_fixtures import PX, PZ, demo_product
from resample import Timed, collide_in_time

from planning_core.cell import Cell
from planning_core.motion import MotionOptions, plan_motions
from planning_core.motion.concurrency import SweepCache, sweep_of, sweeps_collide
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan
from planning_core.schedule import check_schedule, problem_from_motion, solve
from planning_core.schedule.parallel import verified_parallel
from planning_core.sequence.result import RemovalStep
from planning_core.task.model import Allocation, TaskObjectives

ORDER = [("screw_a", PZ), ("screw_b", PZ), ("cover", PZ), ("knob", PZ), ("slider", PX)]


@pytest.fixture(scope="module")
def planned(stage_cell: Cell):  # type: ignore[no-untyped-def]
    asm, s = demo_product()
    steps = [RemovalStep(asm.index_of(n), d) for n, d in ORDER]
    alloc = Allocation(
        arms=[0, 1, 0, 0, 1],  # the knob (arm a) and the slider (arm b) can overlap
        tools=[s.tools[st.part] for st in steps],
        objectives=TaskObjectives(0, 0, 0),
        tool_changes=0,
    )
    plan = plan_motions(asm, s, steps, alloc, stage_cell, MotionOptions(seed=3))
    assert all(t.planned for t in plan.tasks)
    return asm, s, plan


def test_placements_found_free_never_collide_when_resampled(planned, stage_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    """Every (pair, offset) the module calls collision-free is free under independent sampling
    in time; and the check does not call everything a collision."""
    asm, s, plan = planned
    sweeps = SweepCache(asm, s, plan, stage_cell, MotionOptions(seed=3))
    free = collide = 0
    for a in range(len(plan.tasks)):
        for b in range(a + 1, len(plan.tasks)):
            if plan.tasks[a].arm == plan.tasks[b].arm:
                continue
            ta, tb = Timed(stage_cell, asm, plan.tasks[a]), Timed(stage_cell, asm, plan.tasks[b])
            for offset in np.linspace(-tb.task.duration_s, ta.task.duration_s, 7):
                hit, _ = sweeps_collide(sweeps[a], sweeps[b], float(offset))
                if hit is False:
                    free += 1
                    assert not collide_in_time(ta, tb, float(offset)), (a, b, offset)
                else:
                    collide += 1
    assert free > 0 and collide > 0, (free, collide)


def test_far_apart_in_time_never_collide(planned, stage_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    """b starting after a ended: only a's drop-off pose meets b; at any offset: all of it."""
    asm, s, plan = planned
    sweeps = SweepCache(asm, s, plan, stage_cell, MotionOptions(seed=3))
    a, b = 0, 1
    late, _ = sweeps_collide(sweeps[a], sweeps[b], sweeps[a].duration_s + 1.0)
    anytime, _ = sweeps_collide(sweeps[a], sweeps[b], None)
    assert anytime is True  # the two arms' whole sweeps meet (both reach over the product)
    assert late is False


def test_a_sweep_collides_with_itself(planned, stage_cell: Cell) -> None:  # type: ignore[no-untyped-def]
    """The same motion twice (as if the other arm did it) occupies the same space: caught."""
    asm, s, plan = planned
    ctx = MotionContext.build(asm, s, stage_cell, MotionOptions(seed=3))
    sw = sweep_of(ctx, plan.tasks[0], 0.05)
    hit, calls = sweeps_collide(sw, sw, 0.0)
    assert hit is True and calls >= 1
    # the near-miss budget: with no fcl call allowed nothing can be decided
    assert sweeps_collide(sw, sw, 0.0, max_narrow_checks=0) == (None, 0)


def test_plans_serial_unless_asked(planned) -> None:  # type: ignore[no-untyped-def]
    _, _, plan = planned
    assert isinstance(plan, MotionPlan)
    assert "parallel" not in plan.stats  # only the schedule level adds it, when parallel S3 is on


def test_verified_parallel_schedule_of_the_demo_is_collision_free_as_placed(
    planned, stage_cell: Cell
) -> None:  # type: ignore[no-untyped-def]
    """The whole loop on real motions: every overlap of the final schedule re-sampled at its
    scheduled offset, independently; never longer than the serial schedule."""
    asm, s, plan = planned
    steps = [RemovalStep(asm.index_of(n), d) for n, d in ORDER]
    alloc = Allocation(
        arms=[t.arm for t in plan.tasks],
        tools=[s.tools[st.part] for st in steps],
        objectives=TaskObjectives(0, 0, 0),
        tool_changes=0,
    )
    cross = {(a, b) for a in range(5) for b in range(a + 1, 5) if plan.tasks[a].arm != plan.tasks[b].arm}
    names = [p.name for p in asm.parts]
    problem = problem_from_motion(steps, alloc, plan, names, allow_parallel_s3=True, independent=cross)
    serial = solve(problem_from_motion(steps, alloc, plan, names))
    sweeps = SweepCache(asm, s, plan, stage_cell, MotionOptions(seed=3))
    final, schedule, report = verified_parallel(
        problem, solve, lambda a, b, off: sweeps_collide(sweeps[a], sweeps[b], off)[0]
    )
    assert check_schedule(final, schedule) == []
    assert report.overlapping, report
    assert schedule.makespan_s < serial.makespan_s - 1.0
    s3 = {t.job: t for t in schedule.tasks if t.stage == 3}
    for a, b in report.overlapping:
        ta, tb = Timed(stage_cell, asm, plan.tasks[a]), Timed(stage_cell, asm, plan.tasks[b])
        assert not collide_in_time(ta, tb, s3[b].start_s - s3[a].start_s), (a, b)
