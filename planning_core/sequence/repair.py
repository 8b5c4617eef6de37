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
Candidates are scanned as a bitset over the tail's gene ranks (the lowest set bit is the
first feasible gene), and instability only grows as parts leave (holders and tie paths are
only lost), so a part whose removal was seen to leave two parts unstable is skipped while
both are still there (with one, a supported removal may still be possible). The output is
that of the plain decoder (``tests/sequence/test_sequence_repair.py`` compares them); on the
133-part television a repair takes 1.1 ms instead of 1.95 ms.

The same algorithm is compiled in :func:`planning_core.sequence.kernels.repair` (uint64 word
bitsets, 26 µs a repair at 133 parts); :meth:`PriorityRepair.reference` keeps this Python
version, which the kernel is tested against (``tests/sequence/test_sequence_kernels.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.sequence.fast import use_kernels
from planning_core.sequence.feasibility import trace_order
from planning_core.sequence.state import SequenceModel, iter_bits

if TYPE_CHECKING:
    from planning_core.sequence.kernels import Packed


def _valid(arr: npt.NDArray[np.int64], n: int) -> bool:
    """Distinct part indices: the kernel checks neither (an invalid child takes the reference
    path, as before)."""
    return not arr.size or (arr.min() >= 0 and arr.max() < n and np.bincount(arr, minlength=n).max() <= 1)


class PriorityRepair:
    """``repair(child, rng) -> child'``; deterministic (``rng`` unused, Mutation signature)."""

    def __init__(self, model: SequenceModel, *, compiled: bool | None = None) -> None:
        self.model = model
        # the compiled repair (kernels.repair) unless switched off (sequence/fast.py);
        # :meth:`reference` is the Python original it is tested against
        self._packed: Packed | None = None
        if use_kernels(model, compiled):
            from planning_core.sequence.kernels import pack

            self._packed = pack(model)
        n = model.n
        affected = [0] * n
        for x in range(n):
            rel = model.attach_bits[x]
            for d in range(model.n_directions):
                rel |= model.block_bits[d][x]
            for q in iter_bits(rel):
                affected[q] |= 1 << x
        self.affected = affected
        # per part, its blocker set along each direction: the free-direction test of the
        # update loop without indexing every direction's list (it runs ~10^5 times a repair)
        self.blockers = [tuple(rows[x] for rows in model.block_bits) for x in range(n)]

    def __call__(
        self, child: npt.NDArray[np.int64], rng: np.random.Generator | None = None
    ) -> npt.NDArray[np.int64]:
        arr = np.ascontiguousarray(child, dtype=np.int64)
        if self._packed is not None and _valid(arr, self.model.n):
            from planning_core.sequence.kernels import repair

            return repair(self._packed.bits, self._packed.meta, arr)
        return self.reference(child, rng)

    def reference(
        self, child: npt.NDArray[np.int64], rng: np.random.Generator | None = None
    ) -> npt.NDArray[np.int64]:
        """The repair in Python over int bitsets (the compiled path's reference)."""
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
        rest = [int(x) for x in child[L:]]
        # Candidates are scanned in the child's gene order: bit r of ``todo_ranks`` stands for
        # rest[r] (still to place and feasible now), so the lowest set bit is the first
        # feasible gene and infeasible genes cost nothing per step.
        rank = {x: r for r, x in enumerate(rest)}
        rest_arr = child[L:]
        # feasibility of every remaining part in the current state, vectorised
        blocked = (m.block[:, rest_arr, :] & present_mask[None, None, :]).any(axis=2).all(axis=0)
        fixed = (m.attach[rest_arr] & present_mask[None, :]).any(axis=1)
        feas = 0
        # parts of the rest that are not feasible yet (by part index): the only ones a removal
        # can turn feasible
        pending = 0
        startable = np.asarray(~blocked & ~fixed, dtype=bool)
        for r, ok in enumerate(startable.tolist()):
            if ok:
                feas |= 1 << r
            elif rest[r] != m.base:
                pending |= 1 << rest[r]
        placed = 0  # ranks taken
        out: list[int] = [int(x) for x in child[:L]]
        affected = self.affected
        blockers = self.blockers
        attach = m.attach_bits
        supportable = bool(m.supportable_bits)
        unstable: dict[int, int] = {}  # part -> the parts its removal was last seen to leave unstable
        while True:
            pick, held = -1, -1
            cand = feas
            while cand:
                low = cand & -cand
                cand ^= low
                x = rest[low.bit_length() - 1]
                # x was found unstable before: its culprits still present keep it unstable
                # (instability only grows); with two of them no supported removal is possible
                known = unstable.get(x, 0) & present
                if known and (not supportable or known & (known - 1)):
                    continue
                after = present & ~(1 << x)
                bad = m.unsupported_after(x, after)
                if not bad or supportable:
                    bad |= m.floating_after(x, after)
                if not bad:
                    pick = x
                    break
                unstable[x] = bad
                h = m.supported_pair(x, present, bad)
                if h >= 0 and h in rank and not (placed >> rank[h]) & 1:
                    pick, held = x, h  # a supported removal: x, then the held part
                    break
            if pick < 0:
                break
            taken = [pick] if held < 0 else [pick, held]
            for q in taken:
                out.append(q)
                present &= ~(1 << q)
                placed |= 1 << rank[q]
                feas &= ~(1 << rank[q])
                pending &= ~(1 << q)
            for q in taken:
                todo = affected[q] & pending
                while todo:
                    low = todo & -todo
                    x = low.bit_length() - 1
                    todo ^= low
                    if attach[x] & present:
                        continue
                    others = present & ~low
                    for blocking in blockers[x]:
                        if not blocking & others:  # a free direction
                            feas |= 1 << rank[x]
                            pending ^= low
                            break
        return np.asarray(out + [x for r, x in enumerate(rest) if not (placed >> r) & 1], dtype=np.int64)
