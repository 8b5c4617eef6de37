"""NSGA-III over removal orders with constraint domination (DEAP selection).

Loop: evaluate -> vary (random mating pairs, crossover, mutations; all drawn from the
explicit numpy Generator) -> environmental selection over parents + offspring.

Environmental selection = constraint domination **(ours, Deb's rule made concrete)**:
individuals are grouped by ``violations`` (see
:mod:`planning_core.sequence.objectives`); whole groups are taken in ascending order
while they fit, and the group that overflows is cut by DEAP's ``tools.selNSGA3``
(non-dominated sorting + Das-Dennis reference-point niching,
``tools.uniform_reference_points``). ``selNSGA3`` draws from Python's global ``random``
and numpy's legacy global RNG during niching: right before each call both are seeded
from the run's numpy Generator and their previous states restored afterwards, so a run
depends on the seed only and does not disturb other users of those generators.

Hypervolume per generation: exact (``moocore.hypervolume``, the library DEAP itself
uses) of the *available* individuals' objective vectors — already normalised to [0, 1]
by definition, so no per-generation rescaling that would make generations
incomparable — against the reference point (1.1, 1.1, 1.1, 1.1).
"""

from __future__ import annotations

import logging
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from math import comb

import moocore
import numpy as np
import numpy.typing as npt
from deap import base, creator, tools

from planning_core.errors import PlanningCancelled
from planning_core.sequence.objectives import Decoded, OrderEvaluator
from planning_core.sequence.operators import Crossover, Mutation
from planning_core.sequence.options import Cancel, Progress
from planning_core.sequence.result import GenerationStats

log = logging.getLogger(__name__)

N_OBJ = 4
HV_REFERENCE = (1.1, 1.1, 1.1, 1.1)

# DEAP's creator is global state: create the classes once, whoever imports first.
if not hasattr(creator, "DisasmSeqFitness"):
    creator.create("DisasmSeqFitness", base.Fitness, weights=(-1.0,) * N_OBJ)
if not hasattr(creator, "DisasmSeqIndividual"):
    creator.create("DisasmSeqIndividual", list, fitness=creator.DisasmSeqFitness)


@dataclass
class Member:
    """One individual: its chromosome and decoded plan (the DEAP wrapper is built on demand)."""

    genes: npt.NDArray[np.int64]
    decoded: Decoded


@dataclass
class GAOperators:
    """The variation operators, injected (pymoo style)."""

    crossover: Crossover
    mutations: list[tuple[Mutation, float]]  # (operator, per-child probability)
    crossover_rate: float = 0.9
    repair: Mutation | None = None  # applied to every child after mutation


class EliteArchive:
    """External archive of the best plans seen **(ours)**: the non-dominated members of
    the least-violating group over all generations (NSGA-III's population may drop a
    per-objective extreme of a 4-objective front between generations; the archive keeps
    it). Bounded by ``capacity``: when full, the members nearest to another member in
    objective space (most crowded) are dropped first."""

    def __init__(self, capacity: int = 200) -> None:
        self.capacity = capacity
        self.violations: int | None = None
        self.members: dict[tuple[int, ...], Member] = {}

    def update(self, pop: list[Member]) -> None:
        from planning_core.sequence.choose import non_dominated

        vmin = min(m.decoded.violations for m in pop)
        if self.violations is None or vmin < self.violations:
            self.violations = vmin
            self.members = {}
        elif vmin > self.violations:
            return
        for m in pop:
            if m.decoded.violations == self.violations:
                self.members.setdefault(m.decoded.prefix, m)
        items = list(self.members.values())
        F = np.array([m.decoded.objectives for m in items], dtype=float)
        keep = [items[i] for i in non_dominated(F)]
        while len(keep) > self.capacity:
            G = np.array([m.decoded.objectives for m in keep], dtype=float)
            d = np.sqrt(((G[:, None, :] - G[None, :, :]) ** 2).sum(-1))
            np.fill_diagonal(d, np.inf)
            # never drop a per-objective extreme
            protected = set(int(i) for i in G.argmin(axis=0))
            order = np.argsort(d.min(axis=1), kind="stable")
            drop = next(int(i) for i in order if int(i) not in protected)
            keep.pop(drop)
        self.members = {m.decoded.prefix: m for m in keep}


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
    """Das-Dennis points on the 4-simplex, the largest division count fitting the population."""
    p = 1
    while comb(p + 1 + N_OBJ - 1, N_OBJ - 1) <= population:
        p += 1
    return np.asarray(tools.uniform_reference_points(nobj=N_OBJ, p=p), dtype=float)


def hypervolume(points: npt.NDArray[np.float64]) -> float:
    if len(points) == 0:
        return 0.0
    return float(moocore.hypervolume(np.asarray(points, dtype=float), ref=np.asarray(HV_REFERENCE)))


def _nsga3_cut(
    group: list[Member], k: int, ref: npt.NDArray[np.float64], rng: np.random.Generator
) -> list[Member]:
    inds = []
    for i, mem in enumerate(group):
        ind = creator.DisasmSeqIndividual([i])
        ind.fitness.values = mem.decoded.objectives
        inds.append(ind)
    # selNSGA3's niching draws from Python's `random` and from numpy's legacy global
    # RNG: seed both from our Generator for this call only, then restore them.
    state = random.getstate()
    np_state = np.random.get_state()
    random.seed(int(rng.integers(0, 2**63 - 1)))
    np.random.seed(int(rng.integers(0, 2**32 - 1)))
    try:
        chosen = tools.selNSGA3(inds, k, ref, nd="log")
    finally:
        random.setstate(state)
        np.random.set_state(np_state)
    return [group[ind[0]] for ind in chosen]


def environmental_selection(
    members: list[Member], k: int, ref: npt.NDArray[np.float64], rng: np.random.Generator
) -> list[Member]:
    """Constraint-domination fill by violation groups, NSGA-III cut of the last group.

    Duplicates (a decoded plan already represented) rank after every distinct plan, as
    pymoo's duplicate elimination does: it keeps the population diverse instead of
    filling it with copies of a few plans."""
    groups: dict[tuple[int, int], list[Member]] = {}
    seen: set[tuple[int, ...]] = set()
    for mem in members:
        dup = mem.decoded.prefix in seen
        seen.add(mem.decoded.prefix)
        groups.setdefault((int(dup), mem.decoded.violations), []).append(mem)
    out: list[Member] = []
    for v in sorted(groups):
        g = groups[v]
        if len(out) + len(g) <= k:
            out.extend(g)
            if len(out) == k:
                break
            continue
        out.extend(_nsga3_cut(g, k - len(out), ref, rng))
        break
    return out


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
    N = len(initial)
    ref = reference_points(N)
    last_cancel_check = t0

    def check_cancel(force: bool = False) -> None:
        nonlocal last_cancel_check
        now = clock()
        if cancel is not None and (force or now - last_cancel_check > 0.25):
            last_cancel_check = now
            if cancel():
                raise PlanningCancelled("sequence planning cancelled")

    def evaluate(genes: list[npt.NDArray[np.int64]]) -> list[Member]:
        out = []
        for gch in genes:
            out.append(Member(gch, evaluator(gch)))
            check_cancel()
        return out

    pop = evaluate(initial)
    archive = EliteArchive()
    archive.update(pop)
    history = [generation_stats(pop, 0, clock() - t0)]
    best_hv = history[0].hypervolume
    since_gain = 0
    stop = "generations"
    g = 0
    if progress is not None:
        progress(0.0, _progress_payload(history[-1]))
    for g in range(1, generations + 1):
        check_cancel(force=True)
        elapsed = clock() - t0
        if time_budget_s is not None and elapsed >= time_budget_s:
            stop = "time budget"
            g -= 1
            break
        offspring_genes: list[npt.NDArray[np.int64]] = []
        order = rng.permutation(N)
        for i in range(0, N, 2):
            a = pop[int(order[i])].genes
            b = pop[int(order[(i + 1) % N])].genes
            if rng.random() < operators.crossover_rate:
                c1, c2 = operators.crossover(a, b, rng)
            else:
                c1, c2 = a.copy(), b.copy()
            for c in (c1, c2):
                for op, rate in operators.mutations:
                    if rng.random() < rate:
                        c = op(c, rng)
                if operators.repair is not None:
                    c = operators.repair(c, rng)
                offspring_genes.append(c)
        offspring = evaluate(offspring_genes[:N])
        pop = environmental_selection(pop + offspring, N, ref, rng)
        archive.update(pop)
        stats = generation_stats(pop, g, clock() - t0)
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
            stop = f"no hypervolume gain for {stagnation_generations} generations"
            break
    log.debug("sequence GA stopped after %d generations (%s)", g, stop)
    return GAOutcome(
        population=pop,
        history=history,
        generations=g,
        stop_reason=stop,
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
