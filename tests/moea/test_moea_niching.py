"""The numpy non-dominated sort and the NSGA-III selection built on it against DEAP's own
``sortLogNondominated`` / ``selNSGA3`` (:mod:`planning_core.moea.niching`): same fronts in the
same order, same chosen members, on random populations with ties and duplicate rows."""

from __future__ import annotations

import numpy as np
import pytest
from deap import tools

from planning_core.moea import das_dennis, select_nsga3
from planning_core.moea.niching import _select_deap, individuals, nondominated_fronts


def _population(rng: np.random.Generator, n: int, m: int) -> np.ndarray:
    """Objectives on a coarse grid (ties per objective, whole duplicate rows), some fine."""
    F = rng.integers(0, 6, size=(n, m)).astype(float) / 5.0
    fine = rng.random(n) < 0.3
    F[fine] = rng.random((int(fine.sum()), m))
    dup = rng.integers(0, n, size=n // 5)
    F[rng.integers(0, n, size=len(dup))] = F[dup]
    return F


def _deap_fronts(F: np.ndarray, k: int) -> list[list[int]]:
    return [[int(ind[0]) for ind in f] for f in tools.sortLogNondominated(individuals(F.tolist()), k)]


@pytest.mark.parametrize("m", [2, 3, 4])
def test_fronts_are_deaps_member_for_member(m: int) -> None:
    rng = np.random.default_rng(m)
    for _ in range(60):
        n = int(rng.integers(1, 120))
        F = _population(rng, n, m)
        for k in (1, n // 3, n // 2, n):
            assert nondominated_fronts(F, k) == _deap_fronts(F, k)


@pytest.mark.parametrize("m", [2, 3, 4])
def test_selection_chooses_what_deap_chooses(m: int) -> None:
    rng = np.random.default_rng(10 + m)
    ref = das_dennis(m, 6 if m < 4 else 4)
    for trial in range(80):
        n = int(rng.integers(2, 200))
        F = _population(rng, n, m)
        k = int(rng.integers(1, n + 1))
        got = select_nsga3(F.tolist(), k, ref, trial, 1000 + trial)
        assert got == _select_deap(F.tolist(), k, ref, trial, 1000 + trial, "log")
        assert len(got) == len(set(got)) == k


def test_a_dominated_row_is_never_in_the_first_front() -> None:
    F = np.array([[0.0, 1.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    fronts = nondominated_fronts(F, len(F))
    assert sorted(fronts[0]) == [0, 1, 3, 4]
    assert fronts[1] == [2]
    assert nondominated_fronts(F, 2) == [fronts[0]]  # the first front already holds 2
