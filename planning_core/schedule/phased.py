"""Schedules of plans with re-fixtures (manual or robot flips): one CP-SAT solve per fixture
pose, concatenated.

A re-fixture (the operator turns what is left of the product onto another face) is a
barrier: every task before it ends before it starts and every task after it starts after it
ends (nobody works in the cell while the operator handles the product). The minimum
makespan of the whole plan is then exactly the sum of the minimum makespans of the parts
between barriers plus the re-fixture times, so each part is solved on its own with the
ordinary model (:func:`planning_core.schedule.cpsat.solve`) and shifted into place.
"""

from __future__ import annotations

from dataclasses import replace

from planning_core.errors import InputError
from planning_core.schedule.cpsat import solve, task_id
from planning_core.schedule.model import Job, Schedule, ScheduledTask, ScheduleProblem, refixture_resource

_STATUS_RANK = {"OPTIMAL": 0, "FEASIBLE": 1}


def split_at_refixtures(problem: ScheduleProblem) -> list[ScheduleProblem]:
    """The problem cut before every job with a re-fixture (jobs keep their steps)."""
    parts: list[list[Job]] = [[]]
    for j in problem.jobs:
        if j.refixture_s is not None and parts[-1]:
            parts.append([])
        parts[-1].append(j)
    out = []
    for jobs in parts:
        steps = {j.step for j in jobs}
        out.append(
            replace(
                problem,
                jobs=[replace(j, refixture_s=None) for j in jobs],
                independent={p for p in problem.independent if p[0] in steps and p[1] in steps},
                excluded=[],
                notes=[],
            )
        )
    return out


def solve_phased(problem: ScheduleProblem) -> Schedule:
    """Minimum-makespan schedule of ``problem`` whose jobs may carry re-fixtures (see module)."""
    if not any(j.refixture_s is not None for j in problem.jobs):
        return solve(problem)
    offset = 0.0
    tasks: list[ScheduledTask] = []
    bound = 0.0
    statuses: list[str] = []
    second: list[str | None] = []
    solve_time = 0.0
    tool_changes = pose_adjustments = 0
    for part in split_at_refixtures(problem):
        lead = part.jobs[0]
        orig = next(j for j in problem.jobs if j.step == lead.step)
        if orig.refixture_s is not None:
            if not orig.refixture_s >= 0:
                raise InputError(
                    f"Job of step {orig.step}: refixture_s = {orig.refixture_s!r} s.", field="refixture_s"
                )
            tasks.append(
                ScheduledTask(
                    id=task_id(orig.step, 0),
                    job=orig.step,
                    part=orig.part,
                    name=orig.name,
                    stage=0,
                    kind="refixture",
                    resource=refixture_resource(orig.refixture_by),
                    start_s=offset,
                    end_s=offset + orig.refixture_s,
                )
            )
            offset += orig.refixture_s
            bound += orig.refixture_s
        sched = solve(part)
        tasks += [replace(t, start_s=t.start_s + offset, end_s=t.end_s + offset) for t in sched.tasks]
        offset += sched.makespan_s
        bound += sched.lower_bound_s
        statuses.append(sched.solver_status)
        second.append(sched.second_pass_status)
        solve_time += sched.solve_time_s
        tool_changes += sched.tool_changes
        pose_adjustments += sched.pose_adjustments
    status = max(statuses, key=lambda s: _STATUS_RANK.get(s, 9))
    makespan = max((t.end_s for t in tasks), default=0.0)
    return Schedule(
        tasks=tasks,
        makespan_s=makespan,
        solver_status=status,
        lower_bound_s=bound,
        gap=(makespan - bound) / makespan if makespan > 0 else 0.0,
        solve_time_s=solve_time,
        tool_changes=tool_changes,
        pose_adjustments=pose_adjustments,
        second_pass_status=None
        if all(s is None for s in second)
        else max((s or "OPTIMAL" for s in second), key=lambda s: _STATUS_RANK.get(s, 9)),
    )
