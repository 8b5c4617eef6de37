"""Vectorised conservative pre-tests for the arm collision check (issue 12).

The reference check (:meth:`planning_core.motion.scene.TaskScene._check_reference`) poses every
moving object, updates a broad-phase manager and lets fcl call back into Python for every pair
whose *fcl* boxes overlap. fcl's box of a rotated object is the cube around the sphere around
its local box, so a link beside the product overlaps dozens of parts' boxes, and each such pair
costs a Python callback and a narrow-phase call that finds nothing.

The fast path decides the same question with the same narrow-phase calls, on fewer pairs:

* every object gets 13-direction k-DOP bounds (:mod:`planning_core.collision`): the fixed
  world's once, when its index is built (exact hull projections of the parts, grown by
  ``BOUNDS_EPS_M``), the moving links, tool pieces and carried part per configuration, in
  numpy over the whole batch, from an oriented box that contains each of them;
* a pair whose bounds are apart along one of the 13 directions cannot touch, so fcl would
  report no collision for it; every other pair is handed to ``fcl.collide`` exactly as the
  reference's callback does (same objects, same order of arguments, same request).

The verdict of a configuration is the OR over its pairs, so it is the reference's verdict; the
configurations of a batch are still decided in the reference's order, stopping at the first
invalid one, so the number of checks counted (the planner's deterministic budget) is equal too.
``tests/motion/test_motion_scene_fast.py`` compares both paths on many configurations.

The world index groups the fixed objects into small leaves by position (a two-level
hierarchy) so a moving object is tested against the leaves' bounds first, then only against
the members of the leaves it overlaps.

The planner runs these pre-tests compiled (:mod:`planning_core.motion.scene_kernels`, same
formulas in scalar loops; numpy's per-call overhead on chunks of a few dozen configurations
cost more than the arithmetic); the numpy functions here are their reference
(``tests/motion/test_motion_scene_kernels.py``) and decide a chunk where the kernel leaves a
sphere test at its threshold to them.
"""

from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np
import numpy.typing as npt

from planning_core.collision import BOUNDS_EPS_M, KDOP_AXES, LocalBox, unbounded

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int_]
BoolArray = npt.NDArray[np.bool_]

LEAF_SIZE = 4
_I1 = np.array([1, 2, 0])  # (i + 1) % 3
_I2 = np.array([2, 0, 1])  # (i + 2) % 3
BIG_OBJECT_M = 0.25
D = len(KDOP_AXES)


def overlap(lo1: FloatArray, hi1: FloatArray, lo2: FloatArray, hi2: FloatArray) -> BoolArray:
    """Bounds overlapping along all 13 directions (broadcast over the leading axes)."""
    return np.all((lo1 <= hi2) & (lo2 <= hi1), axis=-1)


class MovingBoxes:
    """The oriented boxes of a fixed list of moving objects (None: unknown extent)."""

    def __init__(self, boxes: Sequence[LocalBox | None]) -> None:
        n = len(boxes)
        self.known = np.array([b is not None for b in boxes], dtype=bool)
        self.centre = np.zeros((n, 3))
        self.axes = np.tile(np.eye(3), (n, 1, 1))
        self.half = np.zeros((n, 3))
        for i, b in enumerate(boxes):
            if b is not None:
                self.centre[i], self.axes[i], self.half[i] = b.centre, b.axes, b.half

    def bounds(self, T: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(lo, hi) of shape (N, M, 13) for poses ``T`` of shape (N, M, 4, 4), and the boxes in
        the cell frame: centres (N, M, 3) and axes (N, M, 3, 3, columns)."""
        n, m = T.shape[0], T.shape[1]
        R, t = T[:, :, :3, :3], T[:, :, :3, 3]
        # box axes in the cell frame (R @ axes) element-wise: numpy's matmul loops over tiny
        # 3x3 blocks one by one, which costs more than the arithmetic
        RA = (R[:, :, :, :, None] * self.axes[None, :, None, :, :]).sum(axis=3)  # (N, M, 3, 3)
        c = (R * self.centre[None, :, None, :]).sum(axis=3) + t  # box centres, cell frame
        # every axis projected on the 13 directions in one matrix product
        proj = RA.transpose(0, 1, 3, 2).reshape(-1, 3) @ KDOP_AXES.T  # (N * M * 3, 13)
        rad = (np.abs(proj).reshape(n, m, 3, D) * self.half[None, :, :, None]).sum(axis=2)
        mid = c.reshape(-1, 3) @ KDOP_AXES.T
        r = rad.reshape(-1, D) + BOUNDS_EPS_M
        lo, hi = (mid - r).reshape(n, m, D), (mid + r).reshape(n, m, D)
        if not self.known.all():
            lo[:, ~self.known] = -np.inf
            hi[:, ~self.known] = np.inf
        return lo, hi, c, RA

    def separated(self, c: FloatArray, RA: FloatArray, k: IntArray, a: IntArray, b: IntArray) -> BoolArray:
        """Whether the boxes of movers ``a[i]`` and ``b[i]`` at configuration ``k[i]`` are
        apart (:func:`boxes_apart`, every bound grown by ``BOUNDS_EPS_M``: conservative);
        False for unknown boxes."""
        if len(k) == 0:
            return np.zeros(0, dtype=bool)
        sep = boxes_apart(
            RA[k, a], RA[k, b], self.half[a] + BOUNDS_EPS_M, self.half[b] + BOUNDS_EPS_M, c[k, b] - c[k, a]
        )
        return sep & self.known[a] & self.known[b]


def boxes_apart(A: FloatArray, B: FloatArray, ea: FloatArray, eb: FloatArray, d: FloatArray) -> BoolArray:
    """The separating-axis test of P pairs of oriented boxes (15 axes): axes ``A``, ``B``
    (P, 3, 3, columns, one frame), half extents ``ea``, ``eb`` (P, 3, already grown by the
    caller's tolerance), centre offsets ``d`` = centre of B - centre of A (P, 3); True where
    some axis separates them. Every |cosine| is grown by 1e-9, so a pair called apart is
    apart also under the rounding of the products."""
    Rm = np.einsum("pki,pkj->pij", A, B)  # A_i . B_j
    Ra = np.abs(Rm) + 1e-9
    t = np.einsum("pki,pk->pi", A, d)  # centre offset in A's frame
    sep = np.any(np.abs(t) > ea + np.einsum("pij,pj->pi", Ra, eb), axis=1)
    tb = np.einsum("pi,pij->pj", t, Rm)
    sep |= np.any(np.abs(tb) > np.einsum("pi,pij->pj", ea, Ra) + eb, axis=1)
    # the nine axes A_i x B_j at once (rows i, columns j)
    lhs = np.abs(t[:, _I2, None] * Rm[:, _I1, :] - t[:, _I1, None] * Rm[:, _I2, :])
    rhs = (
        ea[:, _I1, None] * Ra[:, _I2, :]
        + ea[:, _I2, None] * Ra[:, _I1, :]
        + eb[:, None, _I1] * Ra[:, :, _I2]
        + eb[:, None, _I2] * Ra[:, :, _I1]
    )
    sep |= np.any(lhs > rhs, axis=(1, 2))
    return np.asarray(sep, dtype=bool)


class WorldIndex:
    """Bounds of a fixed world's objects in leaves of at most ``LEAF_SIZE`` neighbours."""

    def __init__(self, bounds: FloatArray) -> None:
        # bounds (W, 2, 13); one sentinel row at index W that overlaps nothing pads the leaves
        w = len(bounds)
        self.size = w
        self.lo = np.vstack([bounds[:, 0], np.full((1, D), np.inf)]) if w else np.full((1, D), np.inf)
        self.hi = np.vstack([bounds[:, 1], np.full((1, D), -np.inf)]) if w else np.full((1, D), -np.inf)
        leaves = _leaves(self.lo[:w], self.hi[:w])
        self.members = np.full((len(leaves), LEAF_SIZE), w, dtype=np.intp)
        for g, ids in enumerate(leaves):
            self.members[g, : len(ids)] = ids
        self.leaf_lo = np.array([self.lo[ids].min(axis=0) for ids in leaves]).reshape(-1, D)
        self.leaf_hi = np.array([self.hi[ids].max(axis=0) for ids in leaves]).reshape(-1, D)

    def query(self, lo: FloatArray, hi: FloatArray) -> tuple[IntArray, IntArray]:
        """Pairs (query row, world object) whose bounds overlap, for queries (Q, 13), in
        query order: the leaves are tested on the three axes only (cheap, most queries are
        far from most leaves), their members on all 13 directions."""
        if self.size == 0 or len(lo) == 0:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        lo3, hi3 = lo[:, None, :3], hi[:, None, :3]
        near = ((lo3 <= self.leaf_hi[None, :, :3]) & (self.leaf_lo[None, :, :3] <= hi3)).all(axis=2)
        qi, gi = np.nonzero(near)
        if len(qi) == 0:
            return qi, gi
        mem = self.members[gi]  # (T, LEAF_SIZE)
        a, b = np.nonzero(overlap(lo[qi, None], hi[qi, None], self.lo[mem], self.hi[mem]))
        return qi[a], mem[a, b]

    def query_swept(self, lo: FloatArray, hi: FloatArray) -> tuple[IntArray, IntArray, IntArray]:
        """Triples (configuration, mover, world object) whose bounds overlap, for the bounds
        (N, M, 13) of M movers at N configurations, in configuration order.

        The configurations of a batch lie on one joint-space segment, so each mover stays in
        a small region: the index is queried once per mover with the union of its bounds
        over the batch, and each configuration is then tested against those few objects."""
        n, m = lo.shape[0], lo.shape[1]
        empty = np.zeros(0, dtype=np.intp)
        if self.size == 0 or n == 0 or m == 0:
            return empty, empty, empty
        mi, wi = self.query(lo.min(axis=0), hi.max(axis=0))
        if len(mi) == 0:
            return empty, empty, empty
        k, c = np.nonzero(overlap(lo[:, mi], hi[:, mi], self.lo[wi][None], self.hi[wi][None]))  # (N, C)
        return k, mi[c], wi[c]


def _leaves(lo: FloatArray, hi: FloatArray) -> list[IntArray]:
    """Object indices in groups of at most ``LEAF_SIZE``, split recursively at the median of
    the box centres along their widest spread (deterministic); unbounded objects together."""
    finite = np.all(np.isfinite(lo) & np.isfinite(hi), axis=1)
    out: list[IntArray] = []
    inf_ids = np.flatnonzero(~finite)
    for s in range(0, len(inf_ids), LEAF_SIZE):
        out.append(inf_ids[s : s + LEAF_SIZE])
    # a large object (the floor, the stage, a rack) in a leaf would make the leaf's bounds
    # large and every query overlap it: such objects get leaves of their own
    extent = np.where(finite[:, None], hi[:, :3] - lo[:, :3], 0.0).max(axis=1)
    big = finite & (extent > BIG_OBJECT_M)
    out.extend(np.array([i]) for i in np.flatnonzero(big))
    finite &= ~big
    centre = np.zeros((len(lo), 3))
    centre[finite] = 0.5 * (lo[finite, :3] + hi[finite, :3])

    def split(ids: IntArray) -> None:
        if len(ids) <= LEAF_SIZE:
            if len(ids):
                out.append(ids)
            return
        c = centre[ids]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = ids[np.argsort(c[:, axis], kind="stable")]
        half = len(order) // 2
        split(order[:half])
        split(order[half:])

    split(np.flatnonzero(finite))
    return out


def object_bounds(objects: Sequence[fcl.CollisionObject]) -> FloatArray:
    """(W, 2, 13) bounds of world objects: a :class:`~planning_core.collision.PosedObject`'s
    own, unbounded for a plain fcl object (always handed to the narrow phase)."""
    if not objects:
        return np.zeros((0, 2, D))
    none = unbounded()
    return np.array([b if (b := getattr(o, "bounds", None)) is not None else none for o in objects])
