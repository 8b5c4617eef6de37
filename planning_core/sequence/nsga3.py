"""NSGA-III over removal orders: the sequence level as a problem of the engine
(:mod:`planning_core.moea`).

Loop (:func:`planning_core.moea.evolve`): evaluate -> vary (random mating pairs, crossover,
mutations, repair; all drawn from the explicit numpy Generator) -> environmental selection
over parents + offspring.

Environmental selection = constraint domination **(ours, Deb's rule made concrete)**
(:class:`~planning_core.moea.GroupedSurvival`): individuals are grouped by ``violations``
(see :mod:`planning_core.sequence.objectives`); whole groups are taken in ascending order
while they fit, and the group that overflows is cut by DEAP's NSGA-III selection
(non-dominated sorting + Das-Dennis reference-point niching, its global randomness seeded
from the run's Generator: :func:`planning_core.moea.select_nsga3`).

Hypervolume per generation: exact (``moocore.hypervolume``, the library DEAP itself
uses) of the *available* individuals' objective vectors — already normalised to [0, 1]
by definition, so no per-generation rescaling that would make generations
incomparable — against the reference point (1.1, 1.1, 1.1, 1.1).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import moocore
import numpy as np
import numpy.typing as npt

from planning_core.errors import PlanningCancelled
from planning_core.moea import EliteArchive, GroupedSurvival, das_dennis, evolve
from planning_core.sequence.objectives import Decoded, OrderEvaluator
from planning_core.sequence.operators import Crossover, Mutation
from planning_core.sequence.options import OBJECTIVE_NAMES, Cancel, Progress
from planning_core.sequence.result import GenerationStats

log = logging.getLogger(__name__)

N_OBJ = len(OBJECTIVE_NAMES)
HV_REFERENCE = (1.1,) * N_OBJ


@dataclass
class Member:
    """One individual: its chromosome and decoded plan."""

    genes: npt.NDArray[np.int64]
    decoded: Decoded

    @property
    def key(self) -> tuple[int, ...]:
        return self.decoded.prefix

    @property
    def violations(self) -> int:
        return self.decoded.violations

    @property
    def vector(self) -> tuple[float, ...]:
        return tuple(self.decoded.objectives)


@dataclass
class GAOperators:
    """The variation operators, injected (pymoo style)."""

    crossover: Crossover
    mutations: list[tuple[Mutation, float]]  # (operator, per-child probability)
    crossover_rate: float = 0.9
    repair: Mutation | None = None  # applied to every child after mutation

    def mate(self, a: object, b: object, rng: np.random.Generator) -> tuple[object, object]:
        """Crossover (with probability ``crossover_rate``), then each child's mutations and repair."""
        pa, pb = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
        if rng.random() < self.crossover_rate:
            c1, c2 = self.crossover(pa, pb, rng)
        else:
            c1, c2 = pa.copy(), pb.copy()
        out = []
        for c in (c1, c2):
            for op, rate in self.mutations:
                if rng.random() < rate:
                    c = op(c, rng)
            if self.repair is not None:
                c = self.repair(c, rng)
            out.append(c)
        return out[0], out[1]


class SequenceProblem:
    """Removal orders (chromosomes: permutations of part indices) decoded and scored by an
    :class:`~planning_core.sequence.objectives.OrderEvaluator`."""

    objective_names = OBJECTIVE_NAMES

    def __init__(self, evaluator: OrderEvaluator, check_cancel: Callable[[], None]) -> None:
        self.evaluator = evaluator
        self.check_cancel = check_cancel

    def evaluate(self, genes: Sequence[object]) -> list[Member]:
        # one call per population (compiled, sequence/fast.py); a population then takes
        # milliseconds, so cancellation is checked after it rather than per individual
        chroms = [np.asarray(g, dtype=np.int64) for g in genes]
        out = [Member(g, d) for g, d in zip(chroms, self.evaluator.evaluate_many(chroms), strict=True)]
        self.check_cancel()
        return out


@dataclass
class GAOutcome:
    population: list[Member]
    history: list[GenerationStats]
    generations: int
    stop_reason: str
    evaluations: int
    archive: list[Member] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def reference_points(population: int) -> npt.NDArray[np.float64]:
    """Das-Dennis points on the objectives' simplex, the most that fit the population."""
    return das_dennis(N_OBJ, population)


def hypervolume(points: npt.NDArray[np.float64]) -> float:
    if len(points) == 0:
        return 0.0
    return float(moocore.hypervolume(np.asarray(points, dtype=float), ref=np.asarray(HV_REFERENCE)))


def environmental_selection(
    members: list[Member], k: int, ref: npt.NDArray[np.float64], rng: np.random.Generator
) -> list[Member]:
    """Constraint-domination fill by violation groups, NSGA-III cut of the last group
    (:class:`~planning_core.moea.GroupedSurvival`; duplicates rank after every distinct plan)."""
    return GroupedSurvival(ref).select(members, k, rng)


def generation_stats(pop: list[Member], generation: int, elapsed: float) -> GenerationStats:
    """Best/mean per objective over the available members (else the least-violating group)."""
    avail = [m for m in pop if m.decoded.available]
    share = len(avail) / max(len(pop), 1)
    if not avail:
        vmin = min(m.decoded.violations for m in pop)
        basis = [m for m in pop if m.decoded.violations == vmin]
    else:
        basis = avail
    F = np.array([m.decoded.objectives for m in basis], dtype=float)
    hv = hypervolume(np.array([m.decoded.objectives for m in avail], dtype=float)) if avail else 0.0
    return GenerationStats(
        generation=generation,
        elapsed_s=elapsed,
        best=tuple(float(x) for x in F.min(axis=0)),
        mean=tuple(float(x) for x in F.mean(axis=0)),
        hypervolume=hv,
        share_feasible=share,
    )


def run_nsga3(
    initial: list[npt.NDArray[np.int64]],
    evaluator: OrderEvaluator,
    operators: GAOperators,
    rng: np.random.Generator,
    *,
    generations: int,
    time_budget_s: float | None = None,
    stagnation_generations: int | None = None,
    hv_tolerance: float = 1e-9,
    progress: Progress | None = None,
    cancel: Cancel | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> GAOutcome:
    """Run the GA from ``initial`` chromosomes; population size = ``len(initial)``."""
    t0 = clock()
    last_cancel_check = t0

    def check_cancel(force: bool = False) -> None:
        nonlocal last_cancel_check
        now = clock()
        if cancel is not None and (force or now - last_cancel_check > 0.25):
            last_cancel_check = now
            if cancel():
                raise PlanningCancelled("sequence planning cancelled")

    problem = SequenceProblem(evaluator, check_cancel)
    pop = problem.evaluate(initial)
    archive: EliteArchive[Member] = EliteArchive()
    archive.update(pop)
    history = [generation_stats(pop, 0, clock() - t0)]
    best_hv = history[0].hypervolume
    since_gain = 0
    if progress is not None:
        progress(0.0, _progress_payload(history[-1]))

    def on_generation(g: int, population: list[Member], _children: list[Member]) -> str | None:
        nonlocal best_hv, since_gain
        archive.update(population)
        stats = generation_stats(population, g, clock() - t0)
        history.append(stats)
        if progress is not None:
            frac = g / generations if generations else 1.0
            if time_budget_s is not None:
                frac = max(frac, min(1.0, stats.elapsed_s / time_budget_s))
            progress(min(1.0, frac), _progress_payload(stats))
        if stats.hypervolume > best_hv + hv_tolerance:
            best_hv = stats.hypervolume
            since_gain = 0
        else:
            since_gain += 1
        if stagnation_generations is not None and since_gain >= stagnation_generations:
            return f"no hypervolume gain for {stagnation_generations} generations"
        return None

    run = evolve(
        pop,
        problem,
        operators,
        GroupedSurvival(reference_points(len(initial))),
        rng,
        generations=generations,
        time_budget_s=time_budget_s,
        before_generation=lambda: check_cancel(force=True),
        on_generation=on_generation,
        clock=clock,
        started=t0,
    )
    log.debug("sequence GA stopped after %d generations (%s)", run.generations, run.stop_reason)
    return GAOutcome(
        population=run.population,
        history=history,
        generations=run.generations,
        stop_reason=run.stop_reason,
        evaluations=evaluator.evaluations,
        archive=list(archive.members.values()),
    )


def _progress_payload(stats: GenerationStats) -> dict[str, object]:
    return {
        "generation": stats.generation,
        "elapsed_s": stats.elapsed_s,
        "best": list(stats.best),
        "mean": list(stats.mean),
        "hypervolume": stats.hypervolume,
        "share_feasible": stats.share_feasible,
    }
