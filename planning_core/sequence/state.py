"""Precomputed relation arrays and bitsets the sequence level evaluates orders with.

:class:`SequenceModel` is built once per :class:`StructureAnalysis` and then shared by
the feasibility check, the objectives, the initialisers and the exact oracle. It holds
the same relations twice: as numpy ``bool`` matrices (for vectorised evaluation of a
whole order at once) and as Python ``int`` bitsets over part indices (bit ``j`` set ==
part ``j``), for the step-by-step peeling of the initialisers and the exact search.

Stability reference **(ours)**: real CAD sometimes contains parts that are already
"floating" (no contact/connection path to the base) or "unsupported" (nothing below them
and not fastened) in the assembled state, e.g. because of a modelling gap. Such parts
would make every order unstable at step 0, so the stability rules only guard the parts
that are tied to the base (``tied0``) / held against gravity (``held0``) in the full
assembly; the exemptions are listed in :attr:`SequenceModel.notes`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import PartKind
from planning_core.errors import InputError
from planning_core.structure.model import StructureAnalysis
from planning_core.task.objectives import TOOL_CODES

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


def bits_of(mask_row: npt.ArrayLike) -> int:
    """Python-int bitset of the True entries of a 1-D boolean array."""
    idx = np.flatnonzero(np.asarray(mask_row, dtype=bool))
    out = 0
    for j in idx:
        out |= 1 << int(j)
    return out


def iter_bits(mask: int) -> list[int]:
    """Indices of the set bits of ``mask``, ascending."""
    out: list[int] = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


@dataclass
class SequenceModel:
    """Everything the sequence level needs from the structural analysis, precomputed.

    Matrices are indexed by part index. ``block[d, i, j]``: moving i along direction d is
    hindered by j (diagonal cleared). ``attach[p, f]``: fastener f fixes p (a regular part, or a
    fastener that does not fix f back: the bolt under its nut)
    (rule 1 of feasibility). ``tie[i, j]``: i and j are linked by contact or connection
    (undirected; the stability "tied to the base" graph). ``holders[q, j]``: j holds q
    against gravity (j supports q along -z, or q and j are fastened together).
    ``dir_order``: direction indices, most preferred first (closest to +z = up first, a
    documented tie-break for the direction reported per step).
    """

    structure: StructureAnalysis
    n: int
    base: int
    movers: IntArray
    is_fastener: BoolArray
    block: BoolArray
    attach: BoolArray
    tie: BoolArray
    holders: BoolArray
    tied0: BoolArray
    held0: BoolArray
    tool_codes: IntArray
    dir_order: list[int]
    targets: list[int]
    # bitsets
    block_bits: list[list[int]]  # [d][part]
    attach_bits: list[int]
    tie_bits: list[int]
    holder_bits: list[int]
    held_by_bits: list[int]  # parts that part j holds: bit q set when holders[q, j]
    constraint_pred_bits: list[int]  # bit a set when (a -> p) is a constraint edge
    ccc_bits: list[int]  # undirected contact + connection + constraint links
    tied0_bits: int
    held0_bits: int
    all_bits: int
    tie_rows: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # nodes with tie edges
    tie_cols: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # neighbours, by row
    tie_starts: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # segment starts
    notes: list[str] = field(default_factory=list)
    # Supported removal (ours, issue 10): parts the other arm may hold while the last part holding
    # them is removed, then carry off as the very next step. Empty: the strict X^S.
    supportable: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    supportable_bits: int = 0

    @property
    def n_directions(self) -> int:
        return int(self.block.shape[0])

    @property
    def n_movers(self) -> int:
        return len(self.movers)

    @staticmethod
    def build(
        structure: StructureAnalysis,
        *,
        stability: bool = True,
        supported: bool = False,
        setups: Sequence[int] | None = None,
    ) -> SequenceModel:
        """Validate ``structure`` and precompute the arrays (O(D n^2), done once).

        ``stability=False`` drops X^S (for cells that can turn the product over or hold
        loose parts): no part is then guarded by the floating/support rules.
        ``supported=True`` (a cell with two arms or more) allows *supported removals*: a
        regular part that would lose its last holder (or float) when a part is removed may
        be held by the other arm meanwhile and must then leave as the very next step
        (:func:`planning_core.sequence.feasibility.trace_order`).
        ``setups`` (per part, :func:`planning_core.task.setups.setup_codes`): what an arm must
        have mounted, a driver's bit / socket told apart; they replace the tool kinds as the
        ``tool_codes`` whose changes ``f_efficiency`` counts (a bit change is a tool change
        for the schedule too).
        """
        n = structure.n
        if n < 1:
            raise InputError("The assembly has no parts.", code="empty-assembly")
        base = int(structure.base)
        if not 0 <= base < n:
            raise InputError(f"Base index {base} is not a part index.", code="invalid-base", field="base")
        D = len(structure.directions)
        blocking = np.asarray(structure.blocking, dtype=bool)
        if blocking.shape != (D, n, n):
            raise InputError(
                f"Blocking matrix has shape {blocking.shape}, expected {(D, n, n)}.",
                code="invalid-structure",
                field="blocking",
            )
        for name in ("contact", "gravity_blocking", "connection"):
            m = np.asarray(getattr(structure, name))
            if m.shape != (n, n):
                raise InputError(
                    f"{name} matrix has shape {m.shape}, expected {(n, n)}.",
                    code="invalid-structure",
                    field=name,
                )
        eye = np.eye(n, dtype=bool)
        block = blocking & ~eye[None, :, :]
        is_f = np.array([k is PartKind.FASTENER for k in structure.kinds], dtype=bool)
        conn = np.asarray(structure.connection, dtype=bool) & ~eye
        conn = conn & is_f[:, None]  # only fastener rows carry connections
        attach = structure.attachment()  # attach[p, f]: fastener f fixes p
        tie = (np.asarray(structure.contact, dtype=bool) | conn | conn.T) & ~eye
        holders = (np.asarray(structure.gravity_blocking, dtype=bool) | conn | conn.T) & ~eye
        if structure.grounded is not None:
            # Parts standing on the stage top are held and tied by the fixture, i.e. the base.
            grounded = np.asarray(structure.grounded, dtype=bool).copy()
            grounded[base] = False
            holders[grounded, base] = True
            tie[grounded, base] = True
            tie[base, grounded] = True

        # tied0: the base's component of the tie graph in the full assembly.
        tied0 = np.zeros(n, dtype=bool)
        tied0[base] = True
        frontier = tied0.copy()
        while frontier.any():
            nxt = tie[frontier].any(axis=0) & ~tied0
            tied0 |= nxt
            frontier = nxt
        held0 = holders.any(axis=1)
        held0[base] = True

        up = np.array([0.0, 0.0, 1.0])
        dirs = np.asarray(structure.directions, dtype=float).reshape(D, 3)
        dir_order = [int(d) for d in np.lexsort((np.arange(D), -(dirs @ up)))]

        if setups is not None and len(setups) != n:
            raise InputError(
                f"setups has {len(setups)} entries for {n} parts", code="invalid-structure", field="setups"
            )
        tool_codes = np.array(
            [TOOL_CODES[t] for t in structure.tools] if setups is None else [int(c) for c in setups],
            dtype=np.int64,
        )
        targets = sorted({int(t) for t in structure.targets if 0 <= int(t) < n and int(t) != base})

        block_bits = [[bits_of(block[d, p]) for p in range(n)] for d in range(D)]
        attach_bits = [bits_of(attach[p]) for p in range(n)]
        tie_bits = [bits_of(tie[p]) for p in range(n)]
        holder_bits = [bits_of(holders[p]) for p in range(n)]
        held_by_bits = [bits_of(holders[:, p]) for p in range(n)]
        pred = [0] * n
        ccc = [tie_bits[p] for p in range(n)]
        for a, b in structure.constraint_edges:
            a, b = int(a), int(b)
            if a == b or not (0 <= a < n and 0 <= b < n):
                continue
            pred[b] |= 1 << a
            ccc[a] |= 1 << b
            ccc[b] |= 1 << a

        notes: list[str] = []
        names = structure.part_names
        if not stability:
            tied0 = np.zeros(n, dtype=bool)
            held0 = np.zeros(n, dtype=bool)
            notes.append("stability (X^S) not checked: orders are judged on feasibility only")
        floating = [names[i] for i in np.flatnonzero(~tied0)]
        if floating and stability:
            notes.append(
                "not tied to the base by contact/connection in the assembled state (exempt from the "
                "floating rule): " + ", ".join(floating)
            )
        loose = [names[i] for i in np.flatnonzero(~held0)]
        if loose and stability:
            notes.append(
                "not held against gravity in the assembled state (exempt from the support rule): "
                + ", ".join(loose)
            )
        movers = np.array([p for p in range(n) if p != base], dtype=np.int64)
        supportable = np.zeros(n, dtype=bool)
        if supported and stability:
            supportable = ~is_f
            supportable[base] = False
        rows, cols = np.nonzero(tie)  # row-major: grouped by row
        tie_rows, starts = np.unique(rows, return_index=True)
        return SequenceModel(
            structure=structure,
            n=n,
            base=base,
            movers=movers,
            is_fastener=is_f,
            block=block,
            attach=attach,
            tie=tie,
            holders=holders,
            tied0=tied0,
            held0=held0,
            tool_codes=tool_codes,
            dir_order=dir_order,
            targets=targets,
            block_bits=block_bits,
            attach_bits=attach_bits,
            tie_bits=tie_bits,
            holder_bits=holder_bits,
            held_by_bits=held_by_bits,
            constraint_pred_bits=pred,
            ccc_bits=ccc,
            tied0_bits=bits_of(tied0),
            held0_bits=bits_of(held0),
            all_bits=(1 << n) - 1,
            tie_rows=tie_rows.astype(np.int64),
            tie_cols=cols.astype(np.int64),
            tie_starts=starts.astype(np.int64),
            notes=notes,
            supportable=supportable,
            supportable_bits=bits_of(supportable),
        )

    # ----- bitset primitives (present = int bitset of the parts still in place) -----

    def free_mask(self, p: int, present: int) -> int:
        """Bit d set when part p can leave along direction d while ``present`` stays."""
        others = present & ~(1 << p)
        out = 0
        for d, rows in enumerate(self.block_bits):
            if not rows[p] & others:
                out |= 1 << d
        return out

    def any_free(self, p: int, present: int) -> bool:
        """Some direction is free for p (early exit)."""
        others = present & ~(1 << p)
        return any(not rows[p] & others for rows in self.block_bits)

    def fastener_free(self, p: int, present: int) -> bool:
        """Rule 1: no fastener fixing p is still present (fasteners themselves are exempt)."""
        return not self.attach_bits[p] & present

    def tied_component(self, present: int) -> int:
        """Parts of ``present`` reachable from the base through contact/connection links."""
        seen = 1 << self.base
        frontier = seen
        tie = self.tie_bits
        while frontier:
            nxt = 0
            f = frontier
            while f:
                low = f & -f
                nxt |= tie[low.bit_length() - 1]
                f ^= low
            nxt &= present & ~seen
            seen |= nxt
            frontier = nxt
        return seen

    def unsupported_after(self, p: int, present_after: int) -> int:
        """Parts held by p that lose their last holder when p leaves (guarded parts only)."""
        out = 0
        cand = self.held_by_bits[p] & present_after & self.held0_bits & ~(1 << self.base)
        for q in iter_bits(cand):
            if not self.holder_bits[q] & present_after:
                out |= 1 << q
        return out

    def floating_after(self, p: int, present_after: int) -> int:
        """Guarded parts left floating when p leaves (``present_after`` excludes p).

        Fast path: when every present tie-neighbour of p reaches the base within two hops
        avoiding p, any path through p can be rerouted, so nothing starts floating (the
        state before was tied, by induction); otherwise a BFS decides.
        """
        base_bit = 1 << self.base
        tie = self.tie_bits
        nbrs = tie[p] & present_after & ~base_bit & self.tied0_bits
        near = (tie[self.base] & present_after) | base_bit  # the base and its direct neighbours
        while nbrs:
            low = nbrs & -nbrs
            q = low.bit_length() - 1
            nbrs ^= low
            # q reaches the base in at most two hops without p
            if not (near >> q) & 1 and not tie[q] & near:
                return self.floating_in(present_after)
        return 0

    def floating_in(self, present_after: int) -> int:
        """Guarded parts of ``present_after`` with no tie path to the base."""
        guarded = present_after & self.tied0_bits & ~(1 << self.base)
        return guarded & ~self.tied_component(present_after)

    def stable_after(self, p: int, present_after: int) -> bool:
        """X^S after removing p, assuming the state before was stable."""
        return not self.unsupported_after(p, present_after) and not self.floating_after(p, present_after)

    def instability_after(self, p: int, present_after: int) -> int:
        """The guarded parts removing p leaves unsupported or floating (0: stable), assuming
        the state before was stable. Only grows as more parts leave (holders and tie paths
        are only ever lost), which the repair operator relies on."""
        return self.unsupported_after(p, present_after) | self.floating_after(p, present_after)

    def supported_pair(self, p: int, present: int, bad: int | None = None) -> int:
        """The part the other arm holds while p leaves (and carries off next), or -1.

        A supported removal: removing p (feasible) leaves exactly one guarded part q without
        a holder (or floating), q may be held (``supportable``), and q can leave right after p
        (no fastener left on it, a free direction, nothing left unstable by its removal).
        ``bad``: :meth:`instability_after` of p, when the caller has it.
        """
        if not self.supportable_bits:
            return -1
        after = present & ~(1 << p)
        if bad is None:
            bad = self.instability_after(p, after)
        if not bad or bad & (bad - 1):
            return -1
        q = bad.bit_length() - 1
        if not (self.supportable_bits >> q) & 1:
            return -1
        if not self.fastener_free(q, after) or not self.free_mask(q, after):
            return -1
        return q if self.stable_after(q, after & ~(1 << q)) else -1

    def removable(self, p: int, present: int) -> tuple[bool, int]:
        """(feasible and stable, free-direction mask) for removing p from ``present``."""
        if p == self.base or not (present >> p) & 1:
            return False, 0
        if not self.fastener_free(p, present):
            return False, 0
        fm = self.free_mask(p, present)
        if not fm:
            return False, 0
        after = present & ~(1 << p)
        return self.stable_after(p, after), fm
