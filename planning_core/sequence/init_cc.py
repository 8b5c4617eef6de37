"""CC-graph baseline initialisation (the earlier work the paper compares against).

**(ours, PLANNING.md §Initialisation)**: the same peeling as Algorithm 1, but on the
contact + connection links only: no constraint links, no distance layers, no collision
test. A part is *removable by contact* when no fastener fixing it is still present and
its removal keeps every remaining guarded part tied to the base through contact/
connection links; one is drawn uniformly among those. Because blocking and gravity
are ignored, some of these chromosomes are infeasible or unstable (paper: 22 % / 46 %
available).
"""

from __future__ import annotations

import numpy as np

from planning_core.sequence.state import SequenceModel, iter_bits


def cc_order(model: SequenceModel, rng: np.random.Generator) -> list[int]:
    """One CC-baseline removal order (first removed first), possibly partial."""
    present = model.all_bits
    out: list[int] = []
    base_bit = 1 << model.base
    while present & ~base_bit:
        pool = iter_bits(present & ~base_bit)
        g = None
        while pool:
            i = int(rng.integers(len(pool)))
            p = pool.pop(i)
            if not model.fastener_free(p, present):
                continue
            if model.floating_in(present & ~(1 << p)):
                continue
            g = p
            break
        if g is None:
            break
        out.append(g)
        present &= ~(1 << g)
    return out


def cc_chromosome(model: SequenceModel, rng: np.random.Generator) -> list[int]:
    """A full chromosome: the CC order, then the parts it left (shuffled)."""
    head = cc_order(model, rng)
    taken = set(head)
    rest = [int(p) for p in model.movers if int(p) not in taken]
    tail = [rest[i] for i in rng.permutation(len(rest))] if rest else []
    return head + tail
