"""Das-Dennis reference points for NSGA-III niching (Deb & Jain 2014, via DEAP)."""

from __future__ import annotations

from math import comb

import numpy as np
import numpy.typing as npt
from deap import tools


def das_dennis(n_obj: int, population: int) -> npt.NDArray[np.float64]:
    """Points on the unit simplex of ``n_obj`` objectives with the largest number of
    divisions ``p`` (at least 1) whose point count ``C(p + n_obj - 1, n_obj - 1)`` fits in
    ``population``."""
    p = 1
    while comb(p + 1 + n_obj - 1, n_obj - 1) <= population:
        p += 1
    return np.asarray(tools.uniform_reference_points(nobj=n_obj, p=p), dtype=float)
