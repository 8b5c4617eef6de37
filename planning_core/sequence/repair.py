"""Priority-list repair of offspring (an injected variation operator) **(ours)**.

The child is rewritten as the order a priority-list decoder produces: at each step the
first part, in the child's own gene order, that can be removed now (feasibly and
stably) comes next; the parts that never become removable keep their relative order at
the end. The child's feasible prefix is kept unchanged (each of its parts is the first
remaining removable one at its step), so the repair only fixes the tail after the first
failing step, in the spirit of the genes there. Chromosomes stay full permutations and
are still decoded as their longest feasible, stable prefix; the repair just stops
variation from wasting offspring on orders that fail at their first changed gene. The
initial population is never repaired, so the initialisers are compared on their own.

Feasibility bits (no attached fastener, some free direction) only ever turn on as parts
leave, so they are kept incrementally: removing q re-tests only the parts q blocked or
fastened (precomputed reverse relations); stability is tested on candidates only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planning_core.sequence.feasibility import trace_order
from planning_core.sequence.state import SequenceModel, iter_bits


class PriorityRepair:
    """``repair(child, rng) -> child'``; deterministic (``rng`` unused, Mutation signature)."""

    def __init__(self, model: SequenceModel) -> None:
        self.model = model
        n = model.n
        affected = [0] * n
        for x in range(n):
            rel = model.attach_bits[x]
            for d in range(model.n_directions):
                rel |= model.block_bits[d][x]
            for q in iter_bits(rel):
                affected[q] |= 1 << x
        self.affected = affected

    def _feasible_now(self, x: int, present: int) -> bool:
        m = self.model
        return not m.attach_bits[x] & present and m.any_free(x, present)

    def __call__(
        self, child: npt.NDArray[np.int64], rng: np.random.Generator | None = None
    ) -> npt.NDArray[np.int64]:
        m = self.model
        child = np.asarray(child, dtype=np.int64)
        # the feasible, stable prefix is kept as is: start the priority decoding after it
        L = trace_order(m, child).first_failure()
        if len(child) == L:
            return child.copy()
        present_mask = np.ones(m.n, dtype=bool)
        present_mask[child[:L]] = False
        present = m.all_bits
        for x in child[:L]:
            present &= ~(1 << int(x))
        rest = child[L:]
        # feasibility of every remaining part in the current state, vectorised
        blocked = (m.block[:, rest, :] & present_mask[None, None, :]).any(axis=2).all(axis=0)
        fixed = (m.attach[rest] & present_mask[None, :]).any(axis=1)
        feas = 0
        for x in rest[~blocked & ~fixed]:
            feas |= 1 << int(x)
        remaining = [int(x) for x in rest]
        out: list[int] = [int(x) for x in child[:L]]
        affected = self.affected
        attach = m.attach_bits
        base = m.base
        while remaining:
            pick, held = -1, -1
            for i, x in enumerate(remaining):
                if (feas >> x) & 1:
                    if m.stable_after(x, present & ~(1 << x)):
                        pick = i
                        break
                    h = m.supported_pair(x, present)
                    if h >= 0 and h in remaining:  # a supported removal: x, then the held part
                        pick, held = i, h
                        break
            if pick < 0:
                break
            taken = [remaining.pop(pick)]
            if held >= 0:
                remaining.remove(held)
                taken.append(held)
            for q in taken:
                out.append(q)
                present &= ~(1 << q)
                feas &= ~(1 << q)
            for q in taken:
                todo = affected[q] & present & ~feas
                while todo:
                    low = todo & -todo
                    x = low.bit_length() - 1
                    todo ^= low
                    if x != base and not attach[x] & present and m.any_free(x, present):
                        feas |= low
        return np.asarray(out + remaining, dtype=np.int64)
