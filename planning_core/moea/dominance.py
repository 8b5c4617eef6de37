"""Pareto dominance (all objectives minimised)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def non_dominated_mask(F: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Mask of the rows of ``F`` (members x objectives) that no other row dominates; equal
    rows do not dominate each other."""
    F = np.asarray(F, dtype=float)
    if len(F) == 0:
        return np.zeros(0, dtype=bool)
    le = (F[:, None, :] <= F[None, :, :]).all(-1)
    lt = (F[:, None, :] < F[None, :, :]).any(-1)
    dominated: npt.NDArray[np.bool_] = np.asarray((le & lt).any(axis=0))  # [i, j]: i dominates j
    return ~dominated


def non_dominated(F: npt.ArrayLike) -> list[int]:
    """Indices (ascending) of the rows of ``F`` no other row dominates."""
    return [int(i) for i in np.flatnonzero(non_dominated_mask(F))]
