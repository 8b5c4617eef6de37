"""Compiled (numba) evaluation of removal orders: decode, objectives, maximality, repair.

The pure-Python/numpy code stays the reference (:func:`~planning_core.sequence.feasibility.
trace_order`, :meth:`OrderEvaluator.score_prefix`, :meth:`OrderEvaluator.is_maximal`,
:meth:`PriorityRepair.reference`); ``tests/sequence/test_sequence_kernels.py`` checks that
these kernels give the same results, field by field, on random and GA-produced chromosomes.

Bitsets: the Python ``int`` bitsets of :class:`SequenceModel` become rows of ``uint64``
words (bit ``j & 63`` of word ``j >> 6`` = part ``j``), all in one 2-D array ``B`` so a
kernel call unboxes few arguments (:func:`pack`, row layout in :class:`Rows`).

Decoding is sequential here, where the reference judges the whole order at once: the
steps are peeled one by one and the scan stops at the first failure. The two agree
because the reference's per-part failure steps (a part is unsupported from the step its
last holder leaves, floating from its bottleneck step) are exactly the steps at which
the peeled state first shows the failure, and every state before the first failure is
stable (a supported step leaves one part unstable, and it leaves next).

Floating point: every sum and division is done in the reference's order (numpy's pairwise
summation for ``mean`` and ``sum`` is reproduced in :func:`_pairwise`), so the objectives
are bit-identical, not just close.

All kernels are ``nopython`` with ``cache=True`` (:mod:`planning_core.jit`): the first
process without a cache compiles them (about 18 s CPU here, with the greedy allocation's; see
``bench/RESULTS.md``) and stores the machine code next to this file in ``__pycache__``; later
processes load it in well under a second. Where no cache location is writable,
:func:`planning_core.jit.jit` compiles in memory instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planning_core.jit import jit, trailing_zeros
from planning_core.sequence.state import SequenceModel

U64 = npt.NDArray[np.uint64]
I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]

ONE = np.uint64(1)
ZERO = np.uint64(0)
# meta[]: the scalars of a packed model
M_N, M_W, M_D, M_BASE, M_SUPPORTABLE, M_MOVERS = 0, 1, 2, 3, 4, 5


@dataclass(frozen=True)
class Rows:
    """Row offsets of the relations in the packed bitset array ``B`` (n parts, D directions):
    ``block`` d, p at ``d * n + p``, then one block of n rows per relation, then the
    single-row sets."""

    n: int
    D: int

    @property
    def attach(self) -> int:
        return self.D * self.n

    @property
    def tie(self) -> int:
        return (self.D + 1) * self.n

    @property
    def holder(self) -> int:
        return (self.D + 2) * self.n

    @property
    def held_by(self) -> int:
        return (self.D + 3) * self.n

    @property
    def affected(self) -> int:
        return (self.D + 4) * self.n

    @property
    def tied0(self) -> int:
        return (self.D + 5) * self.n

    @property
    def total(self) -> int:
        return self.tied0 + 4  # tied0, held0, supportable, all


@dataclass(frozen=True)
class Packed:
    """A :class:`SequenceModel` as kernel arguments."""

    bits: U64
    meta: I64
    dir_order: I64
    tool_codes: I64


def words_of(mask: int, W: int) -> U64:
    """A Python-int bitset as ``W`` uint64 words."""
    out = np.zeros(W, dtype=np.uint64)
    for w in range(W):
        out[w] = (mask >> (64 * w)) & 0xFFFF_FFFF_FFFF_FFFF
    return out


def _rows_of(matrix: npt.NDArray[np.bool_], W: int) -> U64:
    """Bool matrix (r, n) -> (r, W) uint64 words, bit j of row i = matrix[i, j]."""
    r, n = matrix.shape
    padded = np.zeros((r, W * 64), dtype=bool)
    padded[:, :n] = matrix
    packed = np.packbits(padded.reshape(r, W, 64), axis=2, bitorder="little")  # (r, W, 8) bytes
    return np.ascontiguousarray(packed).view("<u8").reshape(r, W).astype(np.uint64)


def pack(model: SequenceModel) -> Packed:
    """The kernel form of ``model`` (built once per model, kept on it)."""
    cached = model.__dict__.get("_packed")
    if isinstance(cached, Packed):
        return cached
    n, D = model.n, model.n_directions
    W = (n + 63) // 64
    rows = Rows(n, D)
    B = np.zeros((rows.total, W), dtype=np.uint64)
    B[: D * n] = _rows_of(model.block.reshape(D * n, n), W)
    B[rows.attach : rows.attach + n] = _rows_of(model.attach, W)
    B[rows.tie : rows.tie + n] = _rows_of(model.tie, W)
    B[rows.holder : rows.holder + n] = _rows_of(model.holders, W)
    B[rows.held_by : rows.held_by + n] = _rows_of(model.holders.T, W)
    # affected[q]: parts whose fastener or blocker sets contain q (the repair re-tests them)
    rel = model.attach | model.block.any(axis=0)
    B[rows.affected : rows.affected + n] = _rows_of(rel.T, W)
    B[rows.tied0] = words_of(model.tied0_bits, W)
    B[rows.tied0 + 1] = words_of(model.held0_bits, W)
    B[rows.tied0 + 2] = words_of(model.supportable_bits, W)
    B[rows.tied0 + 3] = words_of(model.all_bits, W)
    meta = np.array([n, W, D, model.base, int(bool(model.supportable_bits)), model.n_movers], dtype=np.int64)
    out = Packed(
        B, meta, np.asarray(model.dir_order, dtype=np.int64), np.asarray(model.tool_codes, dtype=np.int64)
    )
    model.__dict__["_packed"] = out
    return out


# ----- word-array primitives -----
# Bitsets are rows of 2-D uint64 arrays addressed as (array, row): ``B`` (the model) and ``X``
# (the kernel's scratch rows, X_* below). Taking a row as a 1-D view would cost a reference
# count update per access, which dominated the run time; indexing A[r, w] does not.

X_PRESENT, X_AFTER, X_BAD, X_FLO, X_NEAR, X_SEEN, X_FRONT, X_NXT = 0, 1, 2, 3, 4, 5, 6, 7
X_AFTER2, X_TMP2, X_PENDING, X_KNOWN = 8, 9, 10, 11
N_SCRATCH = 12


@jit
def _has(A: U64, r: int, j: int) -> bool:
    return ((A[r, j >> 6] >> np.uint64(j & 63)) & ONE) != ZERO


@jit
def _clear(A: U64, r: int, j: int) -> None:
    A[r, j >> 6] &= ~(ONE << np.uint64(j & 63))


@jit
def _set(A: U64, r: int, j: int) -> None:
    A[r, j >> 6] |= ONE << np.uint64(j & 63)


@jit
def _meets(A: U64, ra: int, C: U64, rc: int) -> bool:
    """A[ra] & C[rc] is not empty."""
    for w in range(A.shape[1]):  # noqa: SIM110  (no generators in nopython code)
        if A[ra, w] & C[rc, w]:
            return True
    return False


@jit
def _copy(X: U64, dst: int, A: U64, src: int) -> None:
    for w in range(X.shape[1]):
        X[dst, w] = A[src, w]


@jit
def _popcount2(X: U64, r: int) -> int:
    """min(popcount(X[r]), 2)."""
    c = 0
    for w in range(X.shape[1]):
        x = X[r, w]
        while x:
            c += 1
            if c >= 2:
                return 2
            x &= x - ONE
    return c


@jit
def _highest(X: U64, r: int) -> int:
    """Index of the highest set bit of X[r] (-1: empty)."""
    for w in range(X.shape[1] - 1, -1, -1):
        x = X[r, w]
        if x:
            j = 0
            while x >> ONE:
                x >>= ONE
                j += 1
            return w * 64 + j
    return -1


@jit
def _any(X: U64, r: int) -> bool:
    for w in range(X.shape[1]):  # noqa: SIM110
        if X[r, w]:
            return True
    return False


# ----- the SequenceModel primitives (same names and semantics as state.py) -----


@jit
def _fastener_free(B: U64, meta: I64, p: int, X: U64, r: int) -> bool:
    return not _meets(B, meta[M_D] * meta[M_N] + p, X, r)


@jit
def _free_mask(B: U64, meta: I64, p: int, X: U64, r: int) -> int:
    """Bit d set when p can leave along d from the parts X[r] (the blocker rows have no
    diagonal, so X[r] may still contain p)."""
    n, D = meta[M_N], meta[M_D]
    out = 0
    for d in range(D):
        if not _meets(B, d * n + p, X, r):
            out |= 1 << d
    return out


@jit
def _unsupported_after(B: U64, meta: I64, p: int, X: U64, ra: int, ro: int) -> None:
    """X[ro] = the guarded parts held by p that lose their last holder in X[ra]."""
    n, D, base = meta[M_N], meta[M_D], meta[M_BASE]
    held_by = (D + 3) * n + p
    held0 = (D + 5) * n + 1
    hold0 = (D + 2) * n
    for w in range(X.shape[1]):
        X[ro, w] = ZERO
        cand = B[held_by, w] & X[ra, w] & B[held0, w]
        if w == base >> 6:
            cand &= ~(ONE << np.uint64(base & 63))
        while cand:
            tz = trailing_zeros(cand)
            if not _meets(B, hold0 + w * 64 + tz, X, ra):
                X[ro, w] |= ONE << np.uint64(tz)
            cand &= cand - ONE


@jit
def _floating_in(B: U64, meta: I64, X: U64, ra: int, ro: int) -> None:
    """X[ro] = the guarded parts of X[ra] with no tie path to the base (BFS from the base)."""
    n, D, base = meta[M_N], meta[M_D], meta[M_BASE]
    W = X.shape[1]
    tie0 = (D + 1) * n
    tied0 = (D + 5) * n
    for w in range(W):
        X[X_SEEN, w] = ZERO
        X[X_FRONT, w] = ZERO
    _set(X, X_SEEN, base)
    _set(X, X_FRONT, base)
    while _any(X, X_FRONT):
        for w in range(W):
            X[X_NXT, w] = ZERO
        for w in range(W):
            f = X[X_FRONT, w]
            while f:
                j = w * 64 + trailing_zeros(f)
                for v in range(W):
                    X[X_NXT, v] |= B[tie0 + j, v]
                f &= f - ONE
        for w in range(W):
            x = X[X_NXT, w] & X[ra, w] & ~X[X_SEEN, w]
            X[X_SEEN, w] |= x
            X[X_FRONT, w] = x
    for w in range(W):
        X[ro, w] = X[ra, w] & B[tied0, w] & ~X[X_SEEN, w]
    _clear(X, ro, base)


@jit
def _floating_after(B: U64, meta: I64, p: int, X: U64, ra: int, ro: int) -> None:
    """state.floating_after into X[ro]: the two-hop fast path, else the BFS."""
    n, D, base = meta[M_N], meta[M_D], meta[M_BASE]
    tie0 = (D + 1) * n
    tied0 = (D + 5) * n
    for w in range(X.shape[1]):
        X[X_NEAR, w] = B[tie0 + base, w] & X[ra, w]
        X[ro, w] = ZERO
    _set(X, X_NEAR, base)
    for w in range(X.shape[1]):
        nb = B[tie0 + p, w] & X[ra, w] & B[tied0, w]
        if w == base >> 6:
            nb &= ~(ONE << np.uint64(base & 63))
        while nb:
            q = w * 64 + trailing_zeros(nb)
            nb &= nb - ONE
            if not _has(X, X_NEAR, q) and not _meets(B, tie0 + q, X, X_NEAR):
                _floating_in(B, meta, X, ra, ro)
                return


@jit
def _instability_after(B: U64, meta: I64, p: int, X: U64, ra: int, ro: int) -> None:
    """X[ro] = unsupported | floating after removing p (the parts left: X[ra])."""
    _unsupported_after(B, meta, p, X, ra, ro)
    _floating_after(B, meta, p, X, ra, X_FLO)
    for w in range(X.shape[1]):
        X[ro, w] |= X[X_FLO, w]


@jit
def _stable_after(B: U64, meta: I64, p: int, X: U64, ra: int) -> bool:
    _unsupported_after(B, meta, p, X, ra, X_TMP2)
    if _any(X, X_TMP2):
        return False
    _floating_after(B, meta, p, X, ra, X_TMP2)
    return not _any(X, X_TMP2)


@jit
def _supported_pair(B: U64, meta: I64, p: int, X: U64, rp: int, rb: int) -> int:
    """state.supported_pair of p from the parts X[rp], X[rb] = the instability of removing p."""
    n, D = meta[M_N], meta[M_D]
    if not meta[M_SUPPORTABLE]:
        return -1
    if _popcount2(X, rb) != 1:
        return -1
    q = _highest(X, rb)
    if not _has(B, (D + 5) * n + 2, q):
        return -1
    _copy(X, X_AFTER2, X, rp)
    _clear(X, X_AFTER2, p)
    if not _fastener_free(B, meta, q, X, X_AFTER2) or not _free_mask(B, meta, q, X, X_AFTER2):
        return -1
    _clear(X, X_AFTER2, q)
    return q if _stable_after(B, meta, q, X, X_AFTER2) else -1


# ----- decoding -----


@jit
def _decode(B: U64, meta: I64, perm: I64, masks: I64, holds: I64, X: U64) -> int:
    """First failure of ``perm`` (``OrderTrace.first_failure``); fills the free-direction
    masks and held parts of the steps before it."""
    n, D = meta[M_N], meta[M_D]
    W = X.shape[1]
    m = perm.shape[0]
    allw = (D + 5) * n + 3
    supp = (D + 5) * n + 2
    _copy(X, X_PRESENT, B, allw)
    prev_carried = False
    L = m
    for k in range(m):
        p = perm[k]
        holds[k] = -1
        for w in range(W):
            X[X_AFTER, w] = X[X_PRESENT, w]
        _clear(X, X_AFTER, p)
        if _meets(B, D * n + p, X, X_AFTER):
            L = k
            break
        fm = _free_mask(B, meta, p, X, X_AFTER)
        masks[k] = fm
        if fm == 0:
            L = k
            break
        _instability_after(B, meta, p, X, X_AFTER, X_BAD)
        c = _popcount2(X, X_BAD)
        if c:
            # a supported removal: one part left unstable, it can be held and leaves next,
            # and this step is not itself the carry-off of a held part
            q = _highest(X, X_BAD)
            carry = c == 1 and meta[M_SUPPORTABLE] and not prev_carried and k + 1 < m and perm[k + 1] == q
            if carry and _has(B, supp, q):
                holds[k] = q
                prev_carried = True
                _copy(X, X_PRESENT, X, X_AFTER)
                continue
            L = k
            break
        prev_carried = False
        _copy(X, X_PRESENT, X, X_AFTER)
    if L > 0 and holds[L - 1] >= 0:
        L -= 1
    return L


@jit
def _targets_cut(perm: I64, L: int, holds: I64, targets: I64, pos: I64) -> int:
    """Selective mode: the prefix ends after the last target when all are in it."""
    m = perm.shape[0]
    for i in range(pos.shape[0]):
        pos[i] = m
    for k in range(m):
        pos[perm[k]] = k
    last = -1
    for t in targets:
        if pos[t] >= L:
            return L
        last = max(last, pos[t])
    if targets.shape[0] == 0:
        return L
    L2 = last + 1
    if holds[L2 - 1] >= 0:  # the held part leaves with it
        L2 += 1
    return L2


# ----- objectives -----


@jit
def _block_sum(a: F64, lo: int, n: int) -> float:
    """numpy's pairwise-sum leaf (n <= 128): 8 partial sums, combined as a tree, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    top = n - n % 8
    while i < top:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@jit
def _pairwise(a: F64, lo: int, n: int) -> float:
    """numpy's pairwise summation of a[lo:lo+n] (``np.add.reduce`` on a contiguous float64
    array), bit-identical: leaves of up to 128 items, above that the halves (the first one a
    multiple of 8 long) summed separately. Iterative: numba's cache cannot hold recursive
    functions (loading one crashes)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    s_lo = np.empty(64, dtype=np.int64)
    s_n = np.empty(64, dtype=np.int64)
    s_ph = np.empty(64, dtype=np.int64)
    vals = np.empty(64, dtype=np.float64)
    sp, vp = 1, 0
    s_lo[0], s_n[0], s_ph[0] = lo, n, 0
    while sp:
        t = sp - 1
        lo_t, n_t = s_lo[t], s_n[t]
        if n_t <= 128:
            sp -= 1
            vals[vp] = _block_sum(a, lo_t, n_t)
            vp += 1
            continue
        n2 = n_t // 2
        n2 -= n2 % 8
        if s_ph[t] == 0:
            s_ph[t] = 1
            s_lo[sp], s_n[sp], s_ph[sp] = lo_t, n2, 0
            sp += 1
        elif s_ph[t] == 1:
            s_ph[t] = 2
            s_lo[sp], s_n[sp], s_ph[sp] = lo_t + n2, n_t - n2, 0
            sp += 1
        else:
            sp -= 1
            vals[vp - 2] = vals[vp - 2] + vals[vp - 1]
            vp -= 1
    return vals[0]


@jit
def _close(masks_cur: int, seg_start: int, end: int, dir_order: I64, out: I64) -> None:
    """Give the segment [seg_start, end) its most preferred common direction."""
    if end <= seg_start:
        return
    d = -1
    for dd in dir_order:
        if (masks_cur >> dd) & 1:
            d = dd
            break
    for i in range(seg_start, end):
        out[i] = d


@jit
def _choose_directions(masks: I64, L: int, dir_order: I64, out: I64) -> int:
    """feasibility.choose_directions over masks[:L] into out[:L]; returns the changes."""
    changes = 0
    seg_start = 0
    cur = 0
    for k in range(L):
        fm = masks[k]
        if fm == 0:
            _close(cur, seg_start, k, dir_order, out)
            out[k] = -1
            seg_start, cur = k + 1, 0
            continue
        if cur != 0 and (cur & fm) != 0:
            cur &= fm
            continue
        if k > seg_start:
            _close(cur, seg_start, k, dir_order, out)
            changes += 1
        seg_start, cur = k, fm
    _close(cur, seg_start, L, dir_order, out)
    return changes


@jit
def _is_maximal(B: U64, meta: I64, perm: I64, L: int, X: U64) -> bool:
    """OrderEvaluator.is_maximal of perm[:L]."""
    n, D, base = meta[M_N], meta[M_D], meta[M_BASE]
    _copy(X, X_PRESENT, B, (D + 5) * n + 3)
    for k in range(L):
        _clear(X, X_PRESENT, perm[k])
    for q in range(n):
        if q == base or not _has(X, X_PRESENT, q):
            continue
        if not _fastener_free(B, meta, q, X, X_PRESENT) or not _free_mask(B, meta, q, X, X_PRESENT):
            continue
        _copy(X, X_AFTER, X, X_PRESENT)
        _clear(X, X_AFTER, q)
        if _stable_after(B, meta, q, X, X_AFTER):
            return False
        if meta[M_SUPPORTABLE]:
            _instability_after(B, meta, q, X, X_AFTER, X_BAD)
            if _supported_pair(B, meta, q, X, X_PRESENT, X_BAD) >= 0:
                return False
    return True


@jit
def _weighted(scores: F64, weight: F64, n_t: int) -> float:
    """(scores * weight).sum() as numpy computes it."""
    prod = np.empty(n_t, dtype=np.float64)
    for t in range(n_t):
        prod[t] = scores[t] * weight[t]
    return _pairwise(prod, 0, n_t)


@jit
def decode_batch(
    B: U64,
    meta: I64,
    dir_order: I64,
    tool_codes: I64,
    perms: I64,
    targets: I64,
    target_weight: F64,
    targets_only: bool,
    lengths: I64,
    dirs: I64,
    holds: I64,
    objectives: F64,
    violations: I64,
    available: npt.NDArray[np.bool_],
) -> None:
    """Decode and score every row of ``perms`` (P, m) except ``f_allocation``.

    Out: ``lengths[i]`` the decoded prefix length, ``dirs[i, :L]`` / ``holds[i, :L]`` its
    directions and held parts, ``objectives[i, :3]``, ``violations[i]`` without the
    allocation's, ``available[i]``.
    """
    n, W, D = meta[M_N], meta[M_W], meta[M_D]
    P, m = perms.shape
    work = np.zeros((N_SCRATCH, W), dtype=np.uint64)
    masks = np.zeros(max(m, 1), dtype=np.int64)
    pos = np.zeros(n, dtype=np.int64)
    deg = np.zeros(max(m, 1), dtype=np.float64)
    dif = np.zeros(max(m, 1), dtype=np.float64)
    n_t = targets.shape[0]
    scores = np.zeros(max(n_t, 1), dtype=np.float64)
    wsum = _pairwise(target_weight, 0, n_t)
    movers = meta[M_MOVERS]
    for i in range(P):
        perm = perms[i]
        L = _decode(B, meta, perm, masks, holds[i], work)
        if targets_only:
            L = _targets_cut(perm, L, holds[i], targets, pos)
        lengths[i] = L
        # f_difficulty: degree of constraint per step, mean + mean absolute change
        if L == 0:
            f_diff = 1.0
            f_eff = 1.0
        else:
            for k in range(L):
                blocked = D
                x = masks[k]
                while x:
                    blocked -= 1
                    x &= x - 1
                deg[k] = blocked / max(D, 1)
            change = 0.0
            if L > 1:
                for k in range(L - 1):
                    dif[k] = abs(deg[k + 1] - deg[k])
                change = _pairwise(dif, 0, L - 1) / (L - 1)
            f_diff = 0.5 * (_pairwise(deg, 0, L) / L + change)
            dchanges = _choose_directions(masks, L, dir_order, dirs[i])
            # f_efficiency: direction + tool changes + supported steps over 2 (L - 1)
            if L == 1:
                f_eff = 0.0
            else:
                tc = 0
                sup = 0
                for k in range(L):
                    if k and tool_codes[perm[k]] != tool_codes[perm[k - 1]]:
                        tc += 1
                    if holds[i, k] >= 0:
                        sup += 1
                f_eff = min(1.0, (dchanges + tc + sup) / (2.0 * (L - 1)))
        # f_priority: weighted mean position of the targets (1 when left in place)
        f_pri = 0.0
        if n_t:
            denom = max(movers - 1, 1)
            for k in range(n):
                pos[k] = -1
            for k in range(L):
                pos[perm[k]] = k
            for t in range(n_t):
                scores[t] = pos[targets[t]] / denom if pos[targets[t]] >= 0 else 1.0
            if wsum > 0:
                f_pri = _weighted(scores, target_weight, n_t) / wsum
            else:
                f_pri = _pairwise(scores, 0, n_t) / n_t
        objectives[i, 0] = f_diff
        objectives[i, 1] = f_eff
        objectives[i, 2] = f_pri
        # violations (without the allocation's) and availability
        if targets_only:
            missing = 0
            for t in range(n_t):
                found = False
                for k in range(L):
                    if perm[k] == targets[t]:
                        found = True
                        break
                if not found:
                    missing += 1
            violations[i] = missing
            available[i] = missing == 0 or _is_maximal(B, meta, perm, L, work)
        else:
            violations[i] = movers - L
            available[i] = movers == L or _is_maximal(B, meta, perm, L, work)


@jit
def first_failure(B: U64, meta: I64, perm: I64) -> int:
    """``trace_order(model, perm).first_failure()``."""
    W = meta[M_W]
    m = perm.shape[0]
    work = np.zeros((N_SCRATCH, W), dtype=np.uint64)
    masks = np.zeros(max(m, 1), dtype=np.int64)
    holds = np.zeros(max(m, 1), dtype=np.int64)
    return _decode(B, meta, perm, masks, holds, work)


# ----- the priority-list repair -----


@jit
def repair(B: U64, meta: I64, child: I64) -> I64:
    """PriorityRepair: the child's feasible prefix kept, the tail rewritten as the
    priority-list decoding in its own gene order (see repair.py for the rules)."""
    n, W, D, base = meta[M_N], meta[M_W], meta[M_D], meta[M_BASE]
    supportable = meta[M_SUPPORTABLE] != 0
    m = child.shape[0]
    X = np.zeros((N_SCRATCH, W), dtype=np.uint64)
    masks = np.zeros(max(m, 1), dtype=np.int64)
    holds = np.zeros(max(m, 1), dtype=np.int64)
    L = _decode(B, meta, child, masks, holds, X)
    out = child.copy()
    if m <= L:  # feasible throughout: nothing to repair
        return out
    _copy(X, X_PRESENT, B, (D + 5) * n + 3)
    for k in range(L):
        _clear(X, X_PRESENT, child[k])
    for w in range(W):
        X[X_PENDING, w] = ZERO
    R = m - L
    rest = child[L:]
    rank = np.full(n, -1, dtype=np.int64)
    for r in range(R):
        rank[rest[r]] = r
    # feas[r]: rest[r] is still to place and feasible now; pending: the parts of the rest
    # not feasible yet (the only ones a removal can turn feasible)
    feas = np.zeros(R, dtype=np.bool_)
    placed = np.zeros(R, dtype=np.bool_)
    for r in range(R):
        x = rest[r]
        if _fastener_free(B, meta, x, X, X_PRESENT) and _free_mask(B, meta, x, X, X_PRESENT):
            feas[r] = True
        elif x != base:
            _set(X, X_PENDING, x)
    # part -> the parts its removal was last seen to leave unstable
    unstable = np.zeros((n, W), dtype=np.uint64)
    n_out = L
    taken = np.zeros(2, dtype=np.int64)
    aff0 = (D + 4) * n
    while True:
        pick, held = -1, -1
        for r in range(R):
            if not feas[r]:
                continue
            x = rest[r]
            # x was found unstable before: its culprits still present keep it unstable
            # (instability only grows); with two of them no supported removal is possible
            for w in range(W):
                X[X_KNOWN, w] = unstable[x, w] & X[X_PRESENT, w]
            kc = _popcount2(X, X_KNOWN)
            if kc and (not supportable or kc >= 2):
                continue
            _copy(X, X_AFTER, X, X_PRESENT)
            _clear(X, X_AFTER, x)
            _unsupported_after(B, meta, x, X, X_AFTER, X_BAD)
            if not _any(X, X_BAD) or supportable:
                _floating_after(B, meta, x, X, X_AFTER, X_FLO)
                for w in range(W):
                    X[X_BAD, w] |= X[X_FLO, w]
            if not _any(X, X_BAD):
                pick = x
                break
            for w in range(W):
                unstable[x, w] = X[X_BAD, w]
            h = _supported_pair(B, meta, x, X, X_PRESENT, X_BAD)
            if h >= 0 and rank[h] >= 0 and not placed[rank[h]]:
                pick, held = x, h  # a supported removal: x, then the held part
                break
        if pick < 0:
            break
        nt = 1
        taken[0] = pick
        if held >= 0:
            taken[1] = held
            nt = 2
        for t in range(nt):
            q = taken[t]
            out[n_out] = q
            n_out += 1
            _clear(X, X_PRESENT, q)
            placed[rank[q]] = True
            feas[rank[q]] = False
            _clear(X, X_PENDING, q)
        # feasibility only turns on as parts leave: re-test the pending parts q blocked or fixed
        for t in range(nt):
            q = taken[t]
            for w in range(W):
                todo = B[aff0 + q, w] & X[X_PENDING, w]
                while todo:
                    x = w * 64 + trailing_zeros(todo)
                    todo &= todo - ONE
                    if not _fastener_free(B, meta, x, X, X_PRESENT):
                        continue
                    if _free_mask(B, meta, x, X, X_PRESENT):
                        feas[rank[x]] = True
                        _clear(X, X_PENDING, x)
    for r in range(R):
        if not placed[r]:
            out[n_out] = rest[r]
            n_out += 1
    return out


# ----- variation -----


@jit
def ox_child(keep: I64, donor: I64, a: int, b: int) -> I64:
    """operators._ox_child: ``keep[a:b]`` in place, the other genes in ``donor``'s order
    starting after b, into the slots after b (wrapping round)."""
    m = keep.shape[0]
    child = np.empty(m, dtype=np.int64)
    if m == 0:
        return child
    lo, hi = keep.min(), keep.max()
    inseg = np.zeros(hi - lo + 1, dtype=np.bool_)
    for i in range(a, b):
        inseg[keep[i] - lo] = True
        child[i] = keep[i]
    t = 0
    for i in range(m):
        v = donor[(i + b) % m]
        if lo <= v <= hi and inseg[v - lo]:
            continue
        s = (t + b) % m
        t += 1
        while a <= s < b:
            s = (t + b) % m
            t += 1
        child[s] = v
    return child
