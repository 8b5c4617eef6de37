"""Choice of the one plan returned out of the final non-dominated set.

Rules (all on objectives min-max normalised over the front, so no objective dominates
the choice by its scale):

* ``"ideal"`` (default): the member closest (Euclidean) to the ideal point (per-objective
  minimum), i.e. the origin after normalisation;
* ``"weighted"``: the smallest weighted sum of normalised objectives (user weights).

Ties go to the earliest member (the front is sorted deterministically by the caller).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

RULE_TEXT = {
    "ideal": "closest to the ideal point after normalisation",
    "weighted": "smallest weighted sum of normalised objectives",
}


def normalise(F: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi - lo > 1e-12, hi - lo, 1.0)
    return (F - lo) / span


def choose_index(
    objectives: Sequence[Sequence[float]], rule: str = "ideal", weights: Sequence[float] | None = None
) -> int:
    """Index of the chosen member of ``objectives`` (rows = members)."""
    F = np.asarray(objectives, dtype=float)
    if F.ndim != 2 or len(F) == 0:
        raise ValueError("choose_index needs at least one objective vector")
    Z = normalise(F)
    if rule == "weighted":
        w = np.asarray(weights if weights is not None else np.ones(F.shape[1]), dtype=float)
        score = Z @ w
    else:
        score = np.sqrt((Z**2).sum(axis=1))
    return int(np.argmin(score))


def non_dominated(F: npt.NDArray[np.float64]) -> list[int]:
    """Indices of the rows of ``F`` not dominated by any other row (minimisation)."""
    F = np.asarray(F, dtype=float)
    keep = []
    for i in range(len(F)):
        le = (F[i] >= F).all(axis=1)
        lt = (F[i] > F).any(axis=1)
        if not (le & lt).any():
            keep.append(i)
    return keep
