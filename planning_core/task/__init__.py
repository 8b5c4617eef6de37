"""Task level: arm assignment for a fixed removal order (paper §IV-C).

``optimise_allocation`` runs NSGA-III over arm assignments; ``make_allocation_evaluator``
is the fast allocation (greedy or a short GA) the sequence level's ``f_allocation`` uses,
so both levels share the objective definitions of :mod:`planning_core.task.objectives`.
"""

from planning_core.task.ga import (
    INNER_GA_OPTIONS,
    AllocationEvaluator,
    choose,
    make_allocation_evaluator,
    optimise_allocation,
)
from planning_core.task.model import Allocation, TaskObjectives
from planning_core.task.objectives import TaskContext, evaluate, greedy_allocation, unreachable_steps
from planning_core.task.options import TaskOptions

__all__ = [
    "INNER_GA_OPTIONS",
    "Allocation",
    "AllocationEvaluator",
    "TaskContext",
    "TaskObjectives",
    "TaskOptions",
    "choose",
    "evaluate",
    "greedy_allocation",
    "make_allocation_evaluator",
    "optimise_allocation",
    "unreachable_steps",
]
