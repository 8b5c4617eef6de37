"""Scheduling level (paper §IV-E): CP-SAT over tool changes, pose adjustments and disassembly.

``problem_from_motion`` builds the jobs from a motion plan, ``solve`` returns the
minimum-makespan, earliest-start schedule, ``check_schedule`` validates any schedule
independently of the solver and ``render_gantt`` draws it.
"""

from planning_core.schedule.build import problem_from_motion, synthetic_problem
from planning_core.schedule.checker import check_schedule
from planning_core.schedule.cpsat import SolveReport, solve, solve_detailed
from planning_core.schedule.gantt import render_gantt
from planning_core.schedule.model import (
    Job,
    Schedule,
    ScheduledTask,
    ScheduleProblem,
    parallel_spans,
    resource_name,
)

__all__ = [
    "Job",
    "Schedule",
    "ScheduleProblem",
    "ScheduledTask",
    "SolveReport",
    "check_schedule",
    "parallel_spans",
    "problem_from_motion",
    "render_gantt",
    "resource_name",
    "solve",
    "solve_detailed",
    "synthetic_problem",
]
