"""Independent re-checks of a whole plan: every fixture pose's trajectories and the schedule.

``verify_plan(plan) -> list[str]``: the violations :func:`planning_core.motion.recheck_plan`
finds in the first pose and in every pose after a re-fixture (each against its own posed
sub-assembly and cell), plus those :func:`planning_core.schedule.check_schedule` finds in
the schedule. An empty list: the plan is valid as far as both checkers can tell.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from planning_core.plan import Plan


def _pose_violations(p: Plan, label: str) -> list[str]:
    from planning_core.cell import Cell
    from planning_core.motion import recheck_plan

    if p.motion is None or p.sequence is None or p.structure is None:
        return []
    cell = p.cell_runtime if p.cell_runtime is not None else Cell.build(p.cell)
    return [
        f"{label}: {v}"
        for v in recheck_plan(p.assembly, p.structure, p.sequence.chosen.steps, p.motion, cell)
    ]


def verify_plan(plan: Plan) -> list[str]:
    """Violations of ``plan`` (see the module docstring); ``[]`` means valid."""
    from planning_core.schedule import check_schedule

    out = _pose_violations(plan, f"pose {plan.orientation}")
    for ph in plan.phases:
        out += _pose_violations(ph.plan, f"re-fixture {ph.index} ({ph.orientation})")
    if plan.schedule is not None and plan.schedule_problem is not None:
        out += [f"schedule: {v}" for v in check_schedule(plan.schedule_problem, plan.schedule)]
    return out
