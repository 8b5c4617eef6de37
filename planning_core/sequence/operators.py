"""Permutation operators on numpy arrays, every random choice from a numpy Generator.

DEAP's ``cxOrdered``/``cxPartialyMatched``/``mutShuffleIndexes`` draw from Python's
global ``random``; these replacements take the explicit ``rng`` so a run is
reproducible from its seed alone. Chromosomes are 1-D ``int64`` arrays of distinct
part indices (any labels, not necessarily 0..m-1); each operator returns new arrays.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from planning_core.sequence.fast import kernels_enabled

Perm = npt.NDArray[np.int64]
Crossover = Callable[[Perm, Perm, np.random.Generator], tuple[Perm, Perm]]
Mutation = Callable[[Perm, np.random.Generator], Perm]


def _cuts(m: int, rng: np.random.Generator) -> tuple[int, int]:
    a, b = sorted(int(x) for x in rng.choice(m + 1, size=2, replace=False))
    return a, b


def _ox_child(keep: Perm, donor: Perm, a: int, b: int) -> Perm:
    """Order crossover child: ``keep[a:b]`` in place, the rest in ``donor``'s order from b
    (compiled: :func:`planning_core.sequence.kernels.ox_child`, the same child; numpy
    ``isin``/``roll`` cost ~100 µs a child at 133 genes)."""
    if kernels_enabled() and keep.dtype == np.int64 and donor.dtype == np.int64:
        from planning_core.sequence.kernels import ox_child

        return ox_child(np.ascontiguousarray(keep), np.ascontiguousarray(donor), a, b)  # type: ignore[no-any-return]
    return ox_child_reference(keep, donor, a, b)


def ox_child_reference(keep: Perm, donor: Perm, a: int, b: int) -> Perm:
    """The numpy order crossover child (the compiled one's reference)."""
    m = len(keep)
    seg = keep[a:b]
    rolled = np.roll(donor, -b)
    fill = rolled[~np.isin(rolled, seg)]
    child = np.empty(m, dtype=np.int64)
    child[a:b] = seg
    slots = np.roll(np.arange(m), -b)
    slots = slots[(slots < a) | (slots >= b)]
    child[slots] = fill
    return child


def order_crossover(p1: Perm, p2: Perm, rng: np.random.Generator) -> tuple[Perm, Perm]:
    """OX (Davis): keeps a slice of one parent, the relative order of the other."""
    m = len(p1)
    if m < 2:
        return p1.copy(), p2.copy()
    a, b = _cuts(m, rng)
    return _ox_child(p1, p2, a, b), _ox_child(p2, p1, a, b)


def _pmx_child(keep: Perm, donor: Perm, a: int, b: int) -> Perm:
    child = donor.copy()
    child[a:b] = keep[a:b]
    pos_in_keep = {int(v): i for i, v in enumerate(keep)}
    seg = set(int(v) for v in keep[a:b])
    for i in list(range(a)) + list(range(b, len(donor))):
        v = int(donor[i])
        while v in seg:
            v = int(donor[pos_in_keep[v]])
        child[i] = v
    return child


def pmx_crossover(p1: Perm, p2: Perm, rng: np.random.Generator) -> tuple[Perm, Perm]:
    """Partially mapped crossover (Goldberg & Lingle)."""
    m = len(p1)
    if m < 2:
        return p1.copy(), p2.copy()
    a, b = _cuts(m, rng)
    return _pmx_child(p1, p2, a, b), _pmx_child(p2, p1, a, b)


def swap_mutation(p: Perm, rng: np.random.Generator) -> Perm:
    """Exchange two genes."""
    c = p.copy()
    if len(c) >= 2:
        i, j = rng.choice(len(c), size=2, replace=False)
        c[i], c[j] = c[j], c[i]
    return c


def insertion_mutation(p: Perm, rng: np.random.Generator) -> Perm:
    """Move one gene to another position."""
    if len(p) < 2:
        return p.copy()
    i, j = (int(x) for x in rng.choice(len(p), size=2, replace=False))
    v = p[i]
    rest = np.delete(p, i)
    return np.insert(rest, j, v).astype(np.int64)


def adjacent_swap_mutation(p: Perm, rng: np.random.Generator) -> Perm:
    """Exchange two neighbouring genes: a small step that fine-tunes an order locally
    (tool/arm alternation, travel) where a random swap usually breaks feasibility."""
    c = p.copy()
    if len(c) >= 2:
        i = int(rng.integers(len(c) - 1))
        c[i], c[i + 1] = c[i + 1], c[i]
    return c


def inversion_mutation(p: Perm, rng: np.random.Generator) -> Perm:
    """Reverse a slice."""
    c = p.copy()
    if len(c) >= 2:
        a, b = _cuts(len(c), rng)
        c[a:b] = c[a:b][::-1]
    return c


CROSSOVERS: dict[str, Crossover] = {"ox": order_crossover, "pmx": pmx_crossover}
