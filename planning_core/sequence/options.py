"""Options of the sequence level (NSGA-III over removal orders).

All orders handled here are *removal orders, first removed first* (the paper's ``O`` is
the reverse: its ``O_1`` is removed last).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

from planning_core.errors import InputError
from planning_core.task.model import TaskObjectives

InitMethod = Literal["ccc", "cc", "random"]
CrossoverName = Literal["ox", "pmx"]
ChoiceRule = Literal["ideal", "weighted"]

AllocationEvaluator = Callable[[Sequence[int]], tuple[TaskObjectives, int]]
"""``(removal order prefix) -> (task objectives, violations)``; violations = steps no arm can do.

The sequence level's ``f_allocation`` is computed through this hook so the sequence and
task levels share one definition (:mod:`planning_core.task.objectives`); the default is
the greedy allocation, the task GA can be plugged in instead.
"""

Progress = Callable[[float, dict[str, object]], None]
Cancel = Callable[[], bool]

INIT_METHODS: tuple[str, ...] = ("ccc", "cc", "random")
OBJECTIVE_NAMES: tuple[str, ...] = ("difficulty", "efficiency", "priority", "allocation")


@dataclass
class SequenceOptions:
    """Settings of :func:`planning_core.sequence.plan_sequence`.

    ``population``/``generations``: NSGA-III size (paper: 100 x 100). Termination is the
    first of: ``generations`` reached, ``time_budget_s`` (seconds, wall clock) spent, or
    ``stagnation_generations`` generations without hypervolume gain (> ``hv_tolerance``).
    ``crossover_rate`` is the probability a mating pair is recombined (else copied);
    ``swap_rate``/``insertion_rate``/``inversion_rate``/``adjacent_swap_rate`` are
    per-child probabilities of each mutation. ``repair``: rewrite every child by priority-list repair
    (:mod:`planning_core.sequence.repair`; the initial population is never repaired).
    ``polish_evaluations``: budget per objective of the final local search on its best
    plans (:mod:`planning_core.sequence.polish`; None =
    :func:`~planning_core.sequence.polish.default_budget`, 0 = off).
    ``targets_only``: selective disassembly, an order ends as soon as every
    target is out. ``stability``: judge X^S (PLANNING: strict; False = feasibility
    only, for cells that can turn the product over or hold loose parts).
    ``choice``: ``"ideal"`` = the front member closest (Euclidean) to the ideal point
    after min-max normalisation over the front; ``"weighted"`` = smallest
    ``weights``-weighted sum of normalised objectives. ``target_weights`` (part index ->
    weight) weight the targets in ``f_priority`` (default: equal).
    """

    init: InitMethod = "ccc"
    population: int = 100
    generations: int = 100
    seed: int = 0
    time_budget_s: float | None = None
    stagnation_generations: int | None = None
    hv_tolerance: float = 1e-9
    crossover: CrossoverName = "ox"
    crossover_rate: float = 0.9
    swap_rate: float = 0.2
    insertion_rate: float = 0.2
    inversion_rate: float = 0.2
    adjacent_swap_rate: float = 0.3
    repair: bool = True
    polish_evaluations: int | None = None
    targets_only: bool = False
    stability: bool = True
    supported: bool = False  # allow supported removals (two-arm cells; see SequenceModel.build)
    choice: ChoiceRule = "ideal"
    weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    target_weights: dict[int, float] | None = None
    cache_size: int = 200_000
    notes: list[str] = field(default_factory=list)

    def validate(self) -> None:
        """Raise :class:`InputError` naming the first bad field."""
        if self.init not in INIT_METHODS:
            raise InputError(
                f"Unknown initialiser {self.init!r}; use one of {', '.join(INIT_METHODS)}.",
                code="invalid-option",
                field="init",
            )
        if self.crossover not in ("ox", "pmx"):
            raise InputError(
                f"Unknown crossover {self.crossover!r}; use 'ox' or 'pmx'.",
                code="invalid-option",
                field="crossover",
            )
        if self.choice not in ("ideal", "weighted"):
            raise InputError(
                f"Unknown choice rule {self.choice!r}; use 'ideal' or 'weighted'.",
                code="invalid-option",
                field="choice",
            )
        if self.population < 4:
            raise InputError("Population must be at least 4.", code="invalid-option", field="population")
        if self.generations < 0:
            raise InputError("Generations must be >= 0.", code="invalid-option", field="generations")
        if self.time_budget_s is not None and self.time_budget_s <= 0:
            raise InputError("Time budget must be positive.", code="invalid-option", field="time_budget_s")
        if self.stagnation_generations is not None and self.stagnation_generations < 1:
            raise InputError(
                "Stagnation window must be >= 1 generation.",
                code="invalid-option",
                field="stagnation_generations",
            )
        for name in ("crossover_rate", "swap_rate", "insertion_rate", "inversion_rate", "adjacent_swap_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise InputError(f"{name} must be within [0, 1], got {v}.", code="invalid-option", field=name)
        if len(self.weights) != 4 or any(w < 0 for w in self.weights) or sum(self.weights) <= 0:
            raise InputError(
                "weights must be four non-negative numbers, not all zero.",
                code="invalid-option",
                field="weights",
            )
