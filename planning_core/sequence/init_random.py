"""Uniform random initialisation: permutations of the non-base parts."""

from __future__ import annotations

import numpy as np

from planning_core.sequence.state import SequenceModel


def random_chromosome(model: SequenceModel, rng: np.random.Generator) -> list[int]:
    """A uniformly random removal order of every non-base part."""
    return [int(model.movers[i]) for i in rng.permutation(model.n_movers)]
