"""Choice of the one member returned out of a front.

Rules (objectives min-max normalised over the front, so no objective dominates the choice
by its scale): ``"ideal"``, the member closest (Euclidean) to the ideal point (per-objective
minimum, the origin after normalisation); ``"weighted"``, the smallest weighted sum of the
normalised objectives. Ties go to the earliest member (callers sort fronts
deterministically). Levels may add their own tie breaks (the task level: fewer tool
changes) on top of :func:`ideal_distances`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

RULE_TEXT = {
    "ideal": "closest to the ideal point after normalisation",
    "weighted": "smallest weighted sum of normalised objectives",
}


def normalise(F: npt.ArrayLike, eps: float = 1e-12) -> npt.NDArray[np.float64]:
    """Each column min-max scaled to [0, 1]; a column spanning ``eps`` or less becomes 0."""
    F = np.asarray(F, dtype=float)
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi - lo > eps, hi - lo, 1.0)
    return np.asarray((F - lo) / span, dtype=float)


def ideal_distances(F: npt.ArrayLike, eps: float = 1e-12) -> npt.NDArray[np.float64]:
    """Euclidean distance of each normalised row to the ideal point (the origin)."""
    return np.asarray(np.linalg.norm(normalise(F, eps), axis=1), dtype=float)


def choose_index(
    objectives: Sequence[Sequence[float]], rule: str = "ideal", weights: Sequence[float] | None = None
) -> int:
    """Index of the chosen member of ``objectives`` (rows = members)."""
    F = np.asarray(objectives, dtype=float)
    if F.ndim != 2 or len(F) == 0:
        raise ValueError("choose_index needs at least one objective vector")
    if rule == "weighted":
        w = np.asarray(weights if weights is not None else np.ones(F.shape[1]), dtype=float)
        score = normalise(F) @ w
    else:
        score = ideal_distances(F)
    return int(np.argmin(score))
