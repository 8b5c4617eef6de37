"""Options of the task-level (arm assignment) NSGA-III."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from planning_core.errors import InputError

CrossoverKind = Literal["uniform", "one_point", "two_point"]
ChoiceRule = Literal["min_makespan", "min_total", "ideal", "fewest_changes"]


@dataclass(frozen=True)
class TaskOptions:
    """Search settings of :func:`planning_core.task.optimise_allocation`.

    ``population``: individuals per generation (the number of Das-Dennis reference
    directions is the largest that does not exceed it). ``generations``: generation cap.
    ``seed``: seeds the one ``numpy.random.Generator`` that drives every random choice
    (same input + seed => same result). ``time_budget_s``: wall-clock cap in seconds
    (None: no cap); checked once per generation. ``crossover``: gene-wise operator.
    ``crossover_prob``: probability that a pair is recombined. ``mutation_prob``: per-gene
    probability of re-drawing the arm (None: ``1 / n``). ``segment_mutation_prob``:
    probability per child of giving one random contiguous run of steps to one arm (helps
    to find long same-tool runs). ``choice``: rule that picks the returned allocation
    from the front, see :func:`planning_core.task.ga.choose`.
    """

    population: int = 60
    generations: int = 80
    seed: int = 0
    time_budget_s: float | None = None
    crossover: CrossoverKind = "uniform"
    crossover_prob: float = 0.9
    mutation_prob: float | None = None
    segment_mutation_prob: float = 0.2
    choice: ChoiceRule = "min_total"

    def __post_init__(self) -> None:
        if self.population < 4:
            raise InputError("The task GA needs a population of at least 4.", field="population")
        if self.generations < 0:
            raise InputError("The number of generations cannot be negative.", field="generations")
        if self.time_budget_s is not None and self.time_budget_s <= 0:
            raise InputError("The time budget must be positive seconds.", field="time_budget_s")
        if self.crossover not in ("uniform", "one_point", "two_point"):
            raise InputError(f"Unknown crossover {self.crossover!r}.", field="crossover")
        if self.choice not in ("min_makespan", "min_total", "ideal", "fewest_changes"):
            raise InputError(f"Unknown choice rule {self.choice!r}.", field="choice")
        for name in ("crossover_prob", "segment_mutation_prob"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise InputError(f"{name} must be within [0, 1].", field=name)
        if self.mutation_prob is not None and not 0.0 <= self.mutation_prob <= 1.0:
            raise InputError("mutation_prob must be within [0, 1].", field="mutation_prob")
