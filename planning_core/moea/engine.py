"""The generational loop of the many-objective engine and the protocols it runs on.

Per generation: stop when the time budget is spent; mate random pairs (a permutation of
the population, consecutive pairs, the last one wrapping around) through the injected
:class:`Variation`; evaluate the children (at most one population's worth) as one batch
through the :class:`Problem`; survive parents + children with the injected survival; hand
the new population and the children to ``on_generation``, which updates archives and
statistics and may stop the run (stagnation). Every random choice comes from the one
``numpy.random.Generator`` passed in, in this order, so a run is a function of its seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

import numpy as np


class Member(Protocol):
    """What the engine needs of an evaluated solution."""

    @property
    def genes(self) -> object: ...
    @property
    def key(self) -> object: ...  # identity of the decoded solution (duplicates share it)
    @property
    def violations(self) -> int: ...  # 0: feasible
    @property
    def vector(self) -> tuple[float, ...]: ...  # objective values, minimised


M = TypeVar("M", bound=Member)
G = TypeVar("G")


class Problem(Protocol[M]):
    """A level's optimisation problem: ``objective_names`` (the order of ``vector``) and the
    evaluation of a batch of chromosomes."""

    objective_names: tuple[str, ...]

    def evaluate(self, genes: Sequence[object]) -> list[M]: ...


class Variation(Protocol):
    """Crossover, mutation and repair of one mating: two parents' genes -> two children's."""

    def mate(self, a: object, b: object, rng: np.random.Generator) -> tuple[object, object]: ...


class _Survival(Protocol[M]):
    def select(self, members: list[M], k: int, rng: np.random.Generator) -> list[M]: ...


@dataclass
class Evolution(Generic[M]):
    """Outcome of :func:`evolve`: the last population, the generations run and why it stopped
    (``"generations"``, ``"time budget"`` or the reason ``on_generation`` gave)."""

    population: list[M]
    generations: int
    stop_reason: str


def evolve(
    population: list[M],
    problem: Problem[M],
    variation: Variation,
    survival: _Survival[M],
    rng: np.random.Generator,
    *,
    generations: int,
    time_budget_s: float | None = None,
    before_generation: Callable[[], None] | None = None,
    on_generation: Callable[[int, list[M], list[M]], str | None] | None = None,
    clock: Callable[[], float] = time.perf_counter,
    started: float | None = None,
) -> Evolution[M]:
    """Evolve ``population`` (already evaluated; its size is kept) for at most
    ``generations`` generations or ``time_budget_s`` seconds of ``clock`` since ``started``
    (default: now; the sequence level counts its initial evaluation in). ``before_generation``
    runs first in every generation (a cancel check that raises)."""
    t0 = clock() if started is None else started
    n = len(population)
    pop = population
    stop = "generations"
    g = 0
    for g in range(1, generations + 1):
        if before_generation is not None:
            before_generation()
        if time_budget_s is not None and clock() - t0 >= time_budget_s:
            stop = "time budget"
            g -= 1
            break
        children_genes: list[object] = []
        order = rng.permutation(n)
        for i in range(0, n, 2):
            a = pop[int(order[i])].genes
            b = pop[int(order[(i + 1) % n])].genes
            children_genes.extend(variation.mate(a, b, rng))
        children = problem.evaluate(children_genes[:n])
        pop = survival.select(pop + children, n, rng)
        if on_generation is not None:
            reason = on_generation(g, pop, children)
            if reason is not None:
                stop = reason
                break
    return Evolution(pop, g, stop)
