"""NSGA-III environmental selection (``deap.tools.selNSGA3``) as a pure function of a seed.

DEAP draws from Python's global ``random`` and numpy's legacy global generator during
niching (tie breaks, ``numpy.random.shuffle``). :func:`select_nsga3` seeds both for the call
and restores their previous states afterwards, so a run depends on its own seed only and
other users of the global generators are not disturbed. DEAP's ``creator`` registers
classes globally: one fitness / individual pair per objective count is created once, under
names no other code uses.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from deap import base, creator, tools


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
    cls = _individual_class(len(vectors[0]))
    inds = []
    for i, v in enumerate(vectors):
        ind = cls([i])
        ind.fitness.values = tuple(v)
        inds.append(ind)
    py_state = random.getstate()
    np_state = np.random.get_state()
    random.seed(py_seed)
    np.random.seed(np_seed)
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            chosen = tools.selNSGA3(inds, k, ref_points, nd=nd)
    finally:
        random.setstate(py_state)
        np.random.set_state(np_state)
    return [int(ind[0]) for ind in chosen]
