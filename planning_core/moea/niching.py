"""NSGA-III environmental selection (``deap.tools.selNSGA3``) as a pure function of a seed.

DEAP draws from Python's global ``random`` and numpy's legacy global generator during
niching (tie breaks, ``numpy.random.shuffle``). :func:`select_nsga3` seeds both for the call
and restores their previous states afterwards, so a run depends on its own seed only and
other users of the global generators are not disturbed. DEAP's ``creator`` registers
classes globally: one fitness / individual pair per objective count is created once, under
names no other code uses.

With the default logarithmic sort, :func:`select_nsga3` runs DEAP's selection steps
(extreme points, intercepts, niche association, niching) on fronts from
:func:`nondominated_fronts`, a numpy ranking that returns DEAP's ``sortLogNondominated``
fronts member for member and in its order (about 20x faster at 200 members: DEAP's sort is
recursive Python over individual objects and was most of the GA's selection time). The
chosen indices are those of ``deap.tools.selNSGA3``; ``tests/moea/test_moea_niching.py``
compares the two on random populations with ties and duplicates.
"""

from __future__ import annotations

import random
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from deap import base, creator, tools
from deap.tools import emo

FloatArray = npt.NDArray[np.float64]


def _individual_class(n_obj: int) -> Any:
    fitness, individual = f"DisasmMoeaFitness{n_obj}", f"DisasmMoeaIndividual{n_obj}"
    if not hasattr(creator, fitness):
        creator.create(fitness, base.Fitness, weights=(-1.0,) * n_obj)
    if not hasattr(creator, individual):
        creator.create(individual, list, fitness=getattr(creator, fitness))
    return getattr(creator, individual)


def select_nsga3(
    vectors: Sequence[Sequence[float]],
    k: int,
    ref_points: npt.NDArray[np.float64],
    py_seed: int,
    np_seed: int,
    nd: Literal["standard", "log"] = "log",
) -> list[int]:
    """Indices of the ``k`` members NSGA-III keeps out of ``vectors`` (minimised objectives):
    non-dominated sorting (``nd``: DEAP's standard or logarithmic sort) and reference-point
    niching; DEAP's randomness seeded by ``py_seed`` / ``np_seed`` for this call only."""
    if not vectors:
        return []
    if nd == "log":
        return _select_fast(np.asarray(vectors, dtype=float), k, ref_points, py_seed, np_seed)
    return _select_deap(vectors, k, ref_points, py_seed, np_seed, nd)


def _select_deap(
    vectors: Sequence[Sequence[float]],
    k: int,
    ref_points: npt.NDArray[np.float64],
    py_seed: int,
    np_seed: int,
    nd: Literal["standard", "log"],
) -> list[int]:
    """``deap.tools.selNSGA3`` itself on individuals holding their index (the reference)."""
    with _seeded_globals(py_seed, np_seed):
        chosen = tools.selNSGA3(individuals(vectors), k, ref_points, nd=nd)
    return [int(ind[0]) for ind in chosen]


def individuals(vectors: Sequence[Sequence[float]]) -> list[Any]:
    """DEAP individuals holding their index in ``vectors``, with those objectives (minimised)."""
    cls = _individual_class(len(vectors[0]))
    inds = []
    for i, v in enumerate(vectors):
        ind = cls([i])
        ind.fitness.values = tuple(v)
        inds.append(ind)
    return inds


@contextmanager
def _seeded_globals(py_seed: int, np_seed: int) -> Iterator[None]:
    """Python's and numpy's global generators seeded for DEAP's niching, their states restored
    afterwards; floating-point warnings of the normalisation (a zero intercept) silenced."""
    py_state = random.getstate()
    np_state = np.random.get_state()
    random.seed(py_seed)
    np.random.seed(np_seed)
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            yield
    finally:
        random.setstate(py_state)
        np.random.set_state(np_state)


def nondominated_fronts(F: FloatArray, k: int) -> list[list[int]]:
    """Indices of the rows of ``F`` (N, M; minimised) in Pareto fronts, as DEAP's
    ``sortLogNondominated(individuals, k)`` returns them: only the fronts needed to hold ``k``
    members; rows with equal objectives share a front; within a front, by DEAP's weighted
    values (the negated rows) in descending lexicographic order, equal rows in input order."""
    if k == 0 or len(F) == 0:
        return []
    groups: dict[tuple[float, ...], list[int]] = {}
    for i, row in enumerate((-F).tolist()):  # DEAP's wvalues: values times weights of -1
        groups.setdefault(tuple(row), []).append(i)
    keys = sorted(groups, reverse=True)
    U = -np.array(keys, dtype=float)  # the unique rows, minimised, in that order
    # dominated[i, j]: row j dominates row i (no worse everywhere, better somewhere)
    le = (U[None, :, :] <= U[:, None, :]).all(axis=2)
    lt = (U[None, :, :] < U[:, None, :]).any(axis=2)
    dominated = le & lt
    rank = np.full(len(U), -1, dtype=np.int64)
    left = np.ones(len(U), dtype=bool)
    r = 0
    while left.any():
        front = left & ~(dominated & left[None, :]).any(axis=1)
        rank[front] = r
        left &= ~front
        r += 1
    fronts: list[list[int]] = [[] for _ in range(r)]
    for key, rk in zip(keys, rank.tolist(), strict=True):
        fronts[rk].extend(groups[key])
    count = 0
    for i, f in enumerate(fronts):
        count += len(f)
        if count >= k:
            return fronts[: i + 1]
    return fronts


def _select_fast(F: FloatArray, k: int, ref_points: FloatArray, py_seed: int, np_seed: int) -> list[int]:
    """``selNSGA3(nd="log")``'s steps on :func:`nondominated_fronts` (same choices)."""
    fronts = nondominated_fronts(F, k)
    order = [i for f in fronts for i in f]
    fitnesses = F[order]
    best_point = np.min(fitnesses, axis=0)
    worst_point = np.max(fitnesses, axis=0)
    with _seeded_globals(py_seed, np_seed):
        extreme_points = emo.find_extreme_points(fitnesses, best_point)
        # selNSGA3's "front worst" is taken over every member of the fronts, all of ``fitnesses``
        intercepts = emo.find_intercepts(extreme_points, best_point, worst_point, worst_point)
        niches, dist = emo.associate_to_niche(fitnesses, ref_points, best_point, intercepts)
        niche_counts = np.zeros(len(ref_points), dtype=np.int64)
        index, counts = np.unique(niches[: -len(fronts[-1])], return_counts=True)
        niche_counts[index] = counts
        chosen = order[: len(order) - len(fronts[-1])]
        sel = len(chosen)
        chosen += emo.niching(fronts[-1], k - sel, niches[sel:], dist[sel:], niche_counts)
    return [int(i) for i in chosen]
