"""NSGA-III over arm assignments for a fixed removal order (paper §IV-C).

Chromosome: ``A[k]`` in ``{0..m-1}``, the 0-based arm doing removal step ``k`` (steps in
removal order, first removed first). Objectives: ``f_parallel``, ``f_change`` and
``f_distance`` from :func:`planning_core.task.objectives.evaluate` (the one definition
shared with the sequence level), all minimised.

The search runs on the engine of :mod:`planning_core.moea` (the task level is a problem,
:class:`TaskProblem`, plus its operators). Constraint handling (Deb's constraint
domination): the violation of an assignment is
:func:`~planning_core.task.objectives.unreachable_steps`. Steps that *no* arm can reach
are unavoidable violations; only the excess over that floor discriminates. Survival
(:class:`~planning_core.moea.CleanFirstSurvival`) keeps the least-violating individuals
first and applies NSGA-III niching (Das-Dennis reference points) among the non-violating ones.
Operators only ever produce reachable genes from reachable parents (uniform / one- /
two-point crossover, mutation that draws among the reachable arms of a step), and the
population is seeded with the greedy allocation, so a reachable assignment is always
returned when one exists.

Randomness: every random choice is drawn from one ``numpy.random.Generator`` seeded by
``TaskOptions.seed`` (DEAP's hidden global randomness is pinned per call by
:func:`planning_core.moea.select_nsga3`): same input + seed => same result.

The returned front is an archive of every non-dominated, non-violating assignment seen
during the run (one per distinct objective vector), not only the last population.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Tool
from planning_core.errors import InputError, PlanningCancelled
from planning_core.moea import CleanFirstSurvival, NonDominatedArchive, das_dennis, evolve, ideal_distances
from planning_core.task.makespan import estimated_makespan
from planning_core.task.model import Allocation, TaskObjectives
from planning_core.task.objectives import (
    FIRST_FITTING_CODE,
    TOOL_CODES,
    ChangeCosts,
    TaskContext,
    allocation_from_arms,
    evaluate,
    greedy_allocation,
    tool_change_count,
    unreachable_steps,
)
from planning_core.task.options import TaskOptions

log = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]
ProgressFn = Callable[[float, dict[str, Any]], None]
CancelFn = Callable[[], bool]
AllocationEvaluator = Callable[[Sequence[int]], tuple[TaskObjectives, int]]

OBJECTIVE_NAMES: tuple[str, ...] = ("parallel", "change", "distance")


@dataclass
class _Scored:
    """An evaluated assignment."""

    arms: IntArray
    objectives: TaskObjectives
    violations: int  # excess over the unavoidable floor

    @property
    def vector(self) -> tuple[float, float, float]:
        o = self.objectives
        return (o.parallel, o.change, o.distance)

    @property
    def genes(self) -> IntArray:
        return self.arms

    @property
    def key(self) -> bytes:
        return self.arms.tobytes()


class TaskProblem:
    """Arm assignments of one removal order, scored by the task objectives; memoised (many
    children repeat a parent)."""

    objective_names = OBJECTIVE_NAMES

    def __init__(self, ctx: TaskContext) -> None:
        self.ctx = ctx
        self.floor = int(np.count_nonzero(~ctx.reachable.any(axis=1)))
        self.cache: dict[bytes, _Scored] = {}

    def __call__(self, arms: IntArray) -> _Scored:
        key = arms.tobytes()
        hit = self.cache.get(key)
        if hit is None:
            hit = _Scored(
                arms=arms,
                objectives=evaluate(self.ctx, arms),
                violations=unreachable_steps(self.ctx, arms) - self.floor,
            )
            self.cache[key] = hit
        return hit

    def evaluate(self, genes: Sequence[object]) -> list[_Scored]:
        return [self(np.asarray(g, dtype=np.int64)) for g in genes]


class _Operators:
    """Variation operators that keep every gene on a reachable arm when possible."""

    def __init__(self, ctx: TaskContext, options: TaskOptions, rng: np.random.Generator) -> None:
        self.rng = rng
        self.options = options
        self.n = ctx.n
        self.m = ctx.n_arms
        # Steps no arm reaches: let any arm take them (the violation is unavoidable).
        self.reach = ctx.reachable.copy()
        self.reach[~self.reach.any(axis=1)] = True
        self.n_reach = self.reach.sum(axis=1)
        self.mutation_prob = options.mutation_prob if options.mutation_prob is not None else 1.0 / self.n

    def random_reachable(self) -> IntArray:
        """Each step on a uniformly drawn reachable arm."""
        scores = self.rng.random((self.n, self.m)) * self.reach
        return scores.argmax(axis=1).astype(np.int64)

    def project(self, arms: IntArray, fallback: IntArray) -> IntArray:
        """Replace unreachable genes by the fallback's (reachable) ones."""
        ok = self.reach[np.arange(self.n), arms]
        return np.where(ok, arms, fallback).astype(np.int64)

    def crossover(self, a: IntArray, b: IntArray) -> tuple[IntArray, IntArray]:
        if self.n < 2 or self.rng.random() >= self.options.crossover_prob:
            return a.copy(), b.copy()
        if self.options.crossover == "uniform":
            mask = self.rng.random(self.n) < 0.5
        else:
            mask = np.zeros(self.n, dtype=bool)
            if self.options.crossover == "one_point":
                cut = int(self.rng.integers(1, self.n))
                mask[cut:] = True
            else:
                i, j = sorted(int(x) for x in self.rng.choice(np.arange(1, self.n + 1), 2, replace=False))
                mask[i:j] = True
        return np.where(mask, b, a), np.where(mask, a, b)

    def mate(self, a: object, b: object, rng: np.random.Generator) -> tuple[object, object]:
        """Crossover, then mutation of each child (``rng`` is the generator ``self`` draws from)."""
        assert rng is self.rng
        c1, c2 = self.crossover(np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64))
        return self.mutate(c1), self.mutate(c2)

    def mutate(self, arms: IntArray) -> IntArray:
        out = arms.copy()
        rows = np.flatnonzero(self.rng.random(self.n) < self.mutation_prob)
        if rows.size:
            scores = self.rng.random((rows.size, self.m)) * self.reach[rows]
            # Prefer another reachable arm than the current one, where there is one.
            other = self.n_reach[rows] > 1
            scores[np.flatnonzero(other), out[rows[other]]] = -1.0
            out[rows] = scores.argmax(axis=1)
        if self.n > 1 and self.rng.random() < self.options.segment_mutation_prob:
            i, j = sorted(int(x) for x in self.rng.choice(self.n + 1, 2, replace=False))
            arm = int(self.rng.integers(self.m))
            seg = np.arange(i, j)
            seg = seg[self.reach[seg, arm]]
            out[seg] = arm
        return out


def choose(ctx: TaskContext, front: Sequence[tuple[IntArray, TaskObjectives]], rule: str) -> int:
    """Index of the front member to return.

    ``min_total`` (default): the smallest sum of the three normalised objectives (the
    sequence level's ``f_allocation`` uses the same sum), ties -> fewer tool changes ->
    closer to the ideal point. ``min_makespan``: the shortest estimated schedule with
    every tool change on the chain (:func:`planning_core.task.makespan.estimated_makespan`
    with ``overlap=False``, rounded to 1 ms), ties -> the estimate with changes overlapping
    the other arm's work -> fewer tool changes -> smaller sum -> closer to the ideal
    point. Measured (the bound, not the overlapping estimate, because changes hide less
    than nominal times say): the condenser with the paper cell, seed 1, 605.6 s and 28
    tool changes by ``min_total``, 531.4 s and 12 by ``min_makespan``; with the default
    cell, seed 0, 784.2 s, 32 and 73/73 planned by ``min_total``, 828.5 s, 21 and 71/73 by
    ``min_makespan`` (one tool per arm loses the parallel disassembly the alternation
    gives, and the arm with every driver meets heads it reaches badly). ``ideal``: the
    smallest Euclidean distance to the ideal point after normalising each objective to
    [0, 1] over the front, ties -> fewer tool changes -> smaller sum. ``fewest_changes``:
    the fewest tool changes (tool wear), ties -> smaller sum -> closer to the ideal point.
    Remaining ties go to the lexicographically smallest arms.
    """
    vec = np.array([[o.parallel, o.change, o.distance] for _, o in front], dtype=float)
    ideal_dist = np.round(ideal_distances(vec, eps=0.0), 12)
    total = np.round(vec.sum(axis=1), 12)
    changes = [tool_change_count(ctx, a) for a, _ in front]
    bound: list[float] = []
    overlapped: list[float] = []
    if rule == "min_makespan":
        bound = [round(estimated_makespan(ctx, a, overlap=False), 3) for a, _ in front]
        overlapped = [round(estimated_makespan(ctx, a), 3) for a, _ in front]

    def key(i: int) -> tuple[Any, ...]:
        arms = tuple(int(x) for x in front[i][0])
        if rule == "min_makespan":
            return (bound[i], overlapped[i], changes[i], total[i], ideal_dist[i], arms)
        if rule == "ideal":
            return (ideal_dist[i], changes[i], total[i], arms)
        if rule == "fewest_changes":
            return (changes[i], total[i], ideal_dist[i], arms)
        return (total[i], changes[i], ideal_dist[i], arms)

    return min(range(len(front)), key=key)


@dataclass
class _RunResult:
    front: list[_Scored]
    generations: int
    evaluations: int
    stop_reason: str


def _initial_population(ops: _Operators, greedy: IntArray, mu: int, tools: IntArray) -> list[IntArray]:
    """Greedy seed, single-arm, alternating and tool-split patterns (projected), then random.

    A tool split gives every driver step to one arm and every hand-tool step to the next
    one: the assignment with the fewest changes when the stage lets each arm reach every
    part (the paper's "stage oriented toward the assigned arm"), which the operators reach
    from alternating or greedy parents only through many lucky mutations."""
    n, m = ops.n, ops.m
    seeds = [greedy]
    for a in range(m):
        seeds.append(ops.project(np.full(n, a, dtype=np.int64), greedy))
    for shift in range(m):
        seeds.append(ops.project((np.arange(n, dtype=np.int64) + shift) % m, greedy))
    if m > 1:
        driver = np.asarray(tools, dtype=np.int64) >= TOOL_CODES[Tool.DRIVER]
        for a in range(m):
            seeds.append(ops.project(np.where(driver, a, (a + 1) % m).astype(np.int64), greedy))
    pop = seeds[:mu]
    while len(pop) < mu:
        pop.append(ops.random_reachable())
    return pop


def _run(
    ctx: TaskContext,
    options: TaskOptions,
    progress: ProgressFn | None,
    cancel: CancelFn | None,
) -> _RunResult:
    rng = np.random.default_rng(options.seed)
    problem = TaskProblem(ctx)
    ops = _Operators(ctx, options, rng)
    mu = options.population + (options.population % 2)
    greedy = greedy_allocation(ctx)
    pop = problem.evaluate(_initial_population(ops, greedy, mu, ctx.tools))
    archive: NonDominatedArchive[_Scored] = NonDominatedArchive()
    archive.update(pop)

    def before_generation() -> None:
        if cancel is not None and cancel():
            raise PlanningCancelled("task-level search cancelled")

    def on_generation(gen: int, _pop: list[_Scored], children: list[_Scored]) -> str | None:
        archive.update(children)
        if progress is not None:
            best = min(s.objectives.total for s in archive.members) if archive.members else float("nan")
            progress(
                gen / max(options.generations, 1),
                {
                    "generation": gen,
                    "front_size": len(archive.members),
                    "best_total": best,
                    "evaluations": len(problem.cache),
                },
            )
        return None

    run = evolve(
        pop,
        problem,
        ops,
        CleanFirstSurvival(das_dennis(len(OBJECTIVE_NAMES), mu)),
        rng,
        generations=options.generations,
        time_budget_s=options.time_budget_s,
        before_generation=before_generation,
        on_generation=on_generation,
        clock=time.monotonic,
    )
    stop_reason = "generation cap" if run.stop_reason == "generations" else run.stop_reason
    front = archive.members or sorted(run.population, key=lambda s: (s.violations, s.objectives.total))[:1]
    return _RunResult(
        front=front, generations=run.generations, evaluations=len(problem.cache), stop_reason=stop_reason
    )


def _check_tools(ctx: TaskContext, tools_by_step: Sequence[Tool]) -> None:
    if len(tools_by_step) != ctx.n:
        raise InputError(
            f"{len(tools_by_step)} tools given for {ctx.n} removal steps.",
            code="tool-count-mismatch",
            field="tools_by_step",
        )
    for k, t in enumerate(tools_by_step):
        code = int(ctx.tools[k])
        # a setup code >= 3 is a driver with a predicted fitting (planning_core.task.setups)
        if TOOL_CODES[t] != code and not (t is Tool.DRIVER and code >= FIRST_FITTING_CODE):
            raise InputError(
                f"Step {k}: tool {t.value!r} differs from the task context's tool.",
                code="tool-mismatch",
                field="tools_by_step",
            )


def optimise_allocation(
    ctx: TaskContext,
    options: TaskOptions,
    tools_by_step: Sequence[Tool],
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> Allocation:
    """Arm assignment for one removal order by NSGA-III.

    ``ctx`` holds the order's tools, centroids (metres) and reachability per step;
    ``tools_by_step[k]`` is the tool of step ``k`` (stored in the result). Returns the
    chosen allocation (rule: ``options.choice``, see :func:`choose`) with the whole
    non-dominated front. Steps no arm can reach are assigned arm 0 and listed in
    ``notes``. ``progress(fraction, {"generation", "front_size", "best_total",
    "evaluations"})`` is called once per generation; ``cancel`` is polled as often and
    raises :class:`~planning_core.errors.PlanningCancelled`.
    """
    _check_tools(ctx, tools_by_step)
    if ctx.n == 0:
        return Allocation(
            arms=[], tools=[], objectives=TaskObjectives(0.0, 0.0, 0.0), tool_changes=0, method="nsga3"
        )
    started = time.monotonic()
    run = _run(ctx, options, progress, cancel)
    front = sorted(run.front, key=lambda s: (s.vector, tuple(int(x) for x in s.arms)))
    pairs = [(s.arms, s.objectives) for s in front]
    best = front[choose(ctx, pairs, options.choice)]
    alloc = allocation_from_arms(ctx, best.arms, tools_by_step, method="nsga3")
    alloc.front = [([int(x) for x in a], o) for a, o in pairs]
    unreachable = np.flatnonzero(~ctx.reachable.any(axis=1))
    if unreachable.size:
        alloc.notes.append(
            "no arm can reach steps " + ", ".join(str(int(k)) for k in unreachable) + " (assigned anyway)"
        )
    # Notes are part of the (reproducible) plan: no wall-clock figures in them.
    alloc.notes.append(
        f"NSGA-III: {run.generations} generations ({run.stop_reason}), {run.evaluations} distinct "
        f"assignments evaluated, front of {len(front)}, choice rule {options.choice!r}"
    )
    log.debug("task GA done in %.2f s: %s", time.monotonic() - started, alloc.notes[-1])
    return alloc


# Small, fast settings for the allocation evaluated inside every sequence-GA fitness call.
# The sequence level's f_allocation is the sum of the three objectives, so the inner run
# returns the member with the smallest sum.
INNER_GA_OPTIONS = TaskOptions(population=16, generations=12, seed=0, choice="min_total")


def make_allocation_evaluator(
    part_tools: Sequence[Tool],
    centroids: npt.NDArray[np.float64],
    reachable: npt.NDArray[np.bool_] | None,
    n_arms: int,
    initial_tools: Sequence[Tool | None] | None,
    method: Literal["greedy", "ga"] = "greedy",
    options: TaskOptions | None = None,
    setups: Sequence[int] | None = None,
    angle_masks: npt.NDArray[np.int64] | None = None,
    costs: ChangeCosts | None = None,
) -> AllocationEvaluator:
    """The sequence level's ``f_allocation`` hook: ``(order) -> (TaskObjectives, violations)``.

    ``part_tools``/``centroids`` (metres)/``reachable`` (n_parts x n_arms) are indexed by
    part; ``order`` is a removal order (first removed first, possibly a prefix).
    ``method="greedy"`` uses :func:`~planning_core.task.objectives.greedy_allocation`
    (O(n m)); ``"ga"`` runs a short NSGA-III (``options``, default ``INNER_GA_OPTIONS``)
    and scores the allocation its choice rule returns; ``setups``, ``angle_masks`` (per
    part) and ``costs`` as in :meth:`TaskContext.build`. ``violations`` counts steps on an
    arm that cannot reach them. ``f_max`` is taken over all parts, as in
    :meth:`TaskContext.build`.
    """
    if method not in ("greedy", "ga"):
        raise InputError(f"Unknown allocation method {method!r}.", field="method")
    n_parts = len(part_tools)
    full = TaskContext.build(
        range(n_parts), part_tools, centroids, reachable, n_arms, initial_tools, setups, angle_masks, costs
    )
    if method == "greedy":
        # compiled (same results as greedy_scored, the reference); imported here so that
        # importing the task level does not load numba
        from planning_core.task.greedy_fast import GreedyAllocation

        return GreedyAllocation(full)
    ga_options = options or INNER_GA_OPTIONS

    def evaluator(order: Sequence[int]) -> tuple[TaskObjectives, int]:
        idx = np.asarray(order, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= n_parts):
            raise InputError("Removal order names a part that does not exist.", code="unknown-part")
        ctx = full.steps(idx)
        if ctx.n == 0:
            return TaskObjectives(0.0, 0.0, 0.0), 0
        run = _run(ctx, ga_options, None, None)
        pairs = [(s.arms, s.objectives) for s in run.front]
        arms = pairs[choose(ctx, pairs, ga_options.choice)][0]
        return evaluate(ctx, arms), unreachable_steps(ctx, arms)

    return evaluator
