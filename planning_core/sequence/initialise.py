"""Dispatcher over the three initialisers (``"ccc"``, ``"cc"``, ``"random"``).

Every chromosome is a full permutation of the non-base parts, first removed first: the
initialiser's own (possibly partial) order, then the parts it left in place in random
order (decoding keeps only the feasible, stable prefix).
"""

from __future__ import annotations

import numpy as np

from planning_core.errors import InputError
from planning_core.sequence.init_cc import cc_chromosome
from planning_core.sequence.init_ccc import CCCInitialiser, ccc_chromosome
from planning_core.sequence.init_random import random_chromosome
from planning_core.sequence.options import INIT_METHODS
from planning_core.sequence.state import SequenceModel
from planning_core.structure.model import StructureAnalysis


def initialise(
    structure: StructureAnalysis | SequenceModel, method: str, count: int, rng: np.random.Generator
) -> list[list[int]]:
    """``count`` initial chromosomes drawn with ``method`` from the seeded ``rng``."""
    if method not in INIT_METHODS:
        raise InputError(
            f"Unknown initialiser {method!r}; use one of {', '.join(INIT_METHODS)}.",
            code="invalid-option",
            field="init",
        )
    if count < 0:
        raise InputError("Chromosome count must be >= 0.", code="invalid-option", field="population")
    model = structure if isinstance(structure, SequenceModel) else SequenceModel.build(structure)
    if method == "ccc":
        ini = CCCInitialiser(model)
        return [ccc_chromosome(model, rng, ini) for _ in range(count)]
    if method == "cc":
        return [cc_chromosome(model, rng) for _ in range(count)]
    return [random_chromosome(model, rng) for _ in range(count)]
