"""Sequence level: feasibility/stability of removal orders, four objectives, CCC/CC/random
initialisation, NSGA-III search and an exact oracle for small assemblies.

Orders are removal orders, *first removed first* (the paper's ``O`` reversed).
"""

from planning_core.sequence.exact import exact_optimum
from planning_core.sequence.feasibility import OrderCheck, StepFailure, check_order
from planning_core.sequence.initialise import initialise
from planning_core.sequence.objectives import Decoded, OrderEvaluator
from planning_core.sequence.options import AllocationEvaluator, SequenceOptions
from planning_core.sequence.planner import plan_sequence
from planning_core.sequence.result import (
    GenerationStats,
    LeftInPlace,
    Objectives,
    RemovalStep,
    SequenceCandidate,
    SequenceResult,
)
from planning_core.sequence.state import SequenceModel

__all__ = [
    "AllocationEvaluator",
    "Decoded",
    "GenerationStats",
    "LeftInPlace",
    "Objectives",
    "OrderCheck",
    "OrderEvaluator",
    "RemovalStep",
    "SequenceCandidate",
    "SequenceModel",
    "SequenceOptions",
    "SequenceResult",
    "StepFailure",
    "check_order",
    "exact_optimum",
    "initialise",
    "plan_sequence",
]
