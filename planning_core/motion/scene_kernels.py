"""Compiled (numba) pre-test of the fast arm collision check: which pairs go to fcl.

:meth:`planning_core.motion.scene.TaskScene._chunk_valid` decides a chunk of configurations
with fcl's narrow phase on the pairs that survive the conservative pre-tests of
:mod:`planning_core.motion.scene_fast`: the movers' 13-direction k-DOP bounds, the world index,
the reference's bounding-sphere tests of the mover-mover pairs, then those pairs' bounds and
oriented boxes. In numpy that pipeline is some 60 array operations per chunk on arrays of a few
dozen configurations, so it cost far more than the narrow phase it saves (the arithmetic is
small, numpy's per-call overhead is not). :func:`chunk_pairs` does the whole pipeline in one
compiled call and returns the pair list per configuration; the numpy functions stay the
reference (``tests/motion/test_motion_scene_kernels.py`` compares the two).

What must be equal and what may round differently:

* the poses handed to fcl are not computed here: they come from numpy (the batched FK, the tool
  and carried-part products) exactly as before, the kernel only reads them;
* the k-DOP bounds and the separating-axis test are *conservative*: every bound is grown by
  ``BOUNDS_EPS_M`` and every |cosine| by ``SAT_COS_EPS``, far above the rounding of any order of
  the sums, so a pair dropped here (or by numpy) is one fcl reports apart. Rounding in the
  kernel may keep or drop a few different pairs at the margin than numpy, never a touching one;
* the bounding-sphere tests are not conservative, they are the reference's decisions (a pair
  whose spheres are apart is not checked at all): the kernel computes the same distances
  (possibly a few ulps off numpy's einsum / norm) and, when one lies within ``SPHERE_TOL_M``
  of its threshold, where the rounding could decide, it reports the chunk *ambiguous* and the
  caller runs the numpy pre-test on it instead. So every sphere decision is numpy's.

Pair order within a configuration is the numpy pre-test's (world, carried part's world, self,
tool-link, carried-link); it does not change a verdict (the OR over the pairs) but keeps the
narrow-phase calls comparable (here they are the very same pairs on every configuration the
tests try).

One entry point and a few scalar helpers, all arrays C-contiguous float64 / intp / bool, so each
function has one signature (:mod:`planning_core.jit`: cached, no fastmath). A fresh install
compiles them once on the first motion check, about 7 s of CPU here (``NUMBA_CACHE_DIR`` empty);
later processes load them in about 0.4 s.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planning_core.jit import jit

F64 = npt.NDArray[np.float64]
INTP = npt.NDArray[np.intp]
B1 = npt.NDArray[np.bool_]

SAT_COS_EPS = 1e-9
"""Growth of every |cosine| in the separating-axis test (as :func:`scene_fast.boxes_apart`)."""

SPHERE_TOL_M = 1e-9
"""A sphere distance this close to its threshold is left to numpy (the kernel's sums may round
a few ulps, ~1e-15 m at cell scale, differently from numpy's einsum and norm)."""


@jit
def _dist(x: float, y: float, z: float) -> float:
    """Length of (x, y, z), summed as numpy's norm of a 3-vector does (the band around the
    sphere thresholds covers any other order)."""
    return math.sqrt(x * x + y * y + z * z)


@jit
def _union_meets(ulo: F64, uhi: F64, w_lo: F64, w_hi: F64, w: int) -> bool:
    """Bounds (13,) ``ulo`` / ``uhi`` and world object ``w``'s overlapping along every
    direction (:func:`scene_fast.overlap`)."""
    for d in range(ulo.shape[0]):  # noqa: SIM110  (no generators in nopython code)
        if ulo[d] > w_hi[w, d] or w_lo[w, d] > uhi[d]:
            return False
    return True


@jit
def _mover_meets(lo: F64, hi: F64, k: int, m: int, w_lo: F64, w_hi: F64, w: int) -> bool:
    """:func:`_union_meets` of mover ``m`` at configuration ``k`` and world object ``w``, by
    index (a view per test would cost a reference count in the inner loop)."""
    for d in range(lo.shape[2]):  # noqa: SIM110  (no generators in nopython code)
        if lo[k, m, d] > w_hi[w, d] or w_lo[w, d] > hi[k, m, d]:
            return False
    return True


@jit
def _movers_meet(lo: F64, hi: F64, k: int, a: int, b: int) -> bool:
    """The bounds of movers ``a`` and ``b`` at configuration ``k`` overlapping."""
    for d in range(lo.shape[2]):  # noqa: SIM110  (no generators in nopython code)
        if lo[k, a, d] > hi[k, b, d] or lo[k, b, d] > hi[k, a, d]:
            return False
    return True


@jit
def _boxes_apart(
    bR: F64, bc: F64, box_h: F64, k: int, a: int, b: int, eps: float, cos_eps: float, Rm: F64, Ra: F64, t: F64
) -> bool:
    """The separating-axis test of the boxes of movers ``a`` and ``b`` at configuration ``k``,
    the 15 axes of :func:`scene_fast.boxes_apart`, same formulas in scalar loops: axes the
    columns of ``bR[k, a]`` / ``bR[k, b]``, half extents ``box_h`` grown by ``eps``, every
    |cosine| by ``cos_eps`` (apart also under the products' rounding). ``Rm``, ``Ra`` (3, 3)
    and ``t`` (3,) are scratch space (no allocation per pair)."""
    for i in range(3):
        for j in range(3):
            Rm[i, j] = (
                bR[k, a, 0, i] * bR[k, b, 0, j]
                + bR[k, a, 1, i] * bR[k, b, 1, j]
                + bR[k, a, 2, i] * bR[k, b, 2, j]
            )
            Ra[i, j] = abs(Rm[i, j]) + cos_eps
        # the centre offset (B - A) in A's frame
        t[i] = (
            bR[k, a, 0, i] * (bc[k, b, 0] - bc[k, a, 0])
            + bR[k, a, 1, i] * (bc[k, b, 1] - bc[k, a, 1])
            + bR[k, a, 2, i] * (bc[k, b, 2] - bc[k, a, 2])
        )
    ea0, ea1, ea2 = box_h[a, 0] + eps, box_h[a, 1] + eps, box_h[a, 2] + eps
    eb0, eb1, eb2 = box_h[b, 0] + eps, box_h[b, 1] + eps, box_h[b, 2] + eps
    # A's face normals
    if abs(t[0]) > ea0 + Ra[0, 0] * eb0 + Ra[0, 1] * eb1 + Ra[0, 2] * eb2:
        return True
    if abs(t[1]) > ea1 + Ra[1, 0] * eb0 + Ra[1, 1] * eb1 + Ra[1, 2] * eb2:
        return True
    if abs(t[2]) > ea2 + Ra[2, 0] * eb0 + Ra[2, 1] * eb1 + Ra[2, 2] * eb2:
        return True
    # B's face normals (the offset in B's frame through Rm, as numpy does)
    for j in range(3):
        ebj = eb0 if j == 0 else (eb1 if j == 1 else eb2)
        tb = t[0] * Rm[0, j] + t[1] * Rm[1, j] + t[2] * Rm[2, j]
        if abs(tb) > ea0 * Ra[0, j] + ea1 * Ra[1, j] + ea2 * Ra[2, j] + ebj:
            return True
    # the nine edge-edge axes A_i x B_j
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        ea_1 = box_h[a, i1] + eps
        ea_2 = box_h[a, i2] + eps
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            lhs = abs(t[i2] * Rm[i1, j] - t[i1] * Rm[i2, j])
            rhs = (
                ea_1 * Ra[i2, j]
                + ea_2 * Ra[i1, j]
                + (box_h[b, j1] + eps) * Ra[i, j2]
                + (box_h[b, j2] + eps) * Ra[i, j1]
            )
            if lhs > rhs:
                return True
    return False


@jit
def _swept_candidates(
    lo: F64,
    hi: F64,
    movers: INTP,
    w_lo: F64,
    w_hi: F64,
    leaf_lo: F64,
    leaf_hi: F64,
    members: INTP,
    w_size: int,
) -> tuple[INTP, INTP]:
    """(position in ``movers``, world object) whose bounds overlap the mover's bounds united
    over the chunk, in the order of :meth:`scene_fast.WorldIndex.query`: the configurations
    of a chunk lie on one joint-space segment, so each mover's union is small and the index
    is walked once per mover, not once per configuration (leaves on the three axes, their
    members on all 13 directions)."""
    n, D = lo.shape[0], lo.shape[2]
    nm = movers.shape[0]
    cm = np.empty(nm * w_size, dtype=np.intp)
    cw = np.empty(nm * w_size, dtype=np.intp)
    c = 0
    if w_size == 0 or n == 0:
        return cm[:0], cw[:0]
    ulo = np.empty(D)
    uhi = np.empty(D)
    for r in range(nm):
        m = movers[r]
        for d in range(D):
            a, b = lo[0, m, d], hi[0, m, d]
            for k in range(1, n):
                a = min(a, lo[k, m, d])
                b = max(b, hi[k, m, d])
            ulo[d], uhi[d] = a, b
        for g in range(leaf_lo.shape[0]):
            if (
                ulo[0] > leaf_hi[g, 0]
                or leaf_lo[g, 0] > uhi[0]
                or ulo[1] > leaf_hi[g, 1]
                or leaf_lo[g, 1] > uhi[1]
                or ulo[2] > leaf_hi[g, 2]
                or leaf_lo[g, 2] > uhi[2]
            ):
                continue
            for s in range(members.shape[1]):
                w = members[g, s]
                if w < w_size and _union_meets(ulo, uhi, w_lo, w_hi, w):  # w_size: padding
                    cm[c] = r
                    cw[c] = w
                    c += 1
    return cm[:c], cw[:c]


@jit
def mover_bounds(
    T: F64, box_c: F64, box_ax: F64, box_h: F64, known: B1, kdop: F64, eps: float
) -> tuple[F64, F64, F64, F64]:
    """:meth:`scene_fast.MovingBoxes.bounds` of movers posed by ``T`` (N, M, 4, 4): the k-DOP
    bounds ``lo``, ``hi`` (N, M, 13) of their boxes (centres ``box_c``, axes ``box_ax`` as
    columns, half extents ``box_h``, local frames) grown by ``eps``, unbounded where not
    ``known``; and the boxes in the cell frame, centres (N, M, 3) and axes (N, M, 3, 3)."""
    n, M, D = T.shape[0], T.shape[1], kdop.shape[0]
    lo = np.empty((n, M, D))
    hi = np.empty((n, M, D))
    bc = np.empty((n, M, 3))
    bR = np.empty((n, M, 3, 3))
    for k in range(n):
        for m in range(M):
            for r in range(3):
                bc[k, m, r] = (
                    T[k, m, r, 0] * box_c[m, 0]
                    + T[k, m, r, 1] * box_c[m, 1]
                    + T[k, m, r, 2] * box_c[m, 2]
                    + T[k, m, r, 3]
                )
                for col in range(3):
                    bR[k, m, r, col] = (
                        T[k, m, r, 0] * box_ax[m, 0, col]
                        + T[k, m, r, 1] * box_ax[m, 1, col]
                        + T[k, m, r, 2] * box_ax[m, 2, col]
                    )
            if not known[m]:  # unknown extent: overlaps everything, always narrow phase
                for d in range(D):
                    lo[k, m, d] = -np.inf
                    hi[k, m, d] = np.inf
                continue
            for d in range(D):
                # the box's extent along direction d: |axis_i . u| * half_i summed over i
                u0, u1, u2 = kdop[d, 0], kdop[d, 1], kdop[d, 2]
                mid = bc[k, m, 0] * u0 + bc[k, m, 1] * u1 + bc[k, m, 2] * u2
                rad = eps
                for i in range(3):
                    rad += box_h[m, i] * abs(bR[k, m, 0, i] * u0 + bR[k, m, 1, i] * u1 + bR[k, m, 2, i] * u2)
                lo[k, m, d] = mid - rad
                hi[k, m, d] = mid + rad
    return lo, hi, bc, bR


@jit
def chunk_pairs(
    T: F64,
    box_c: F64,
    box_ax: F64,
    box_h: F64,
    known: B1,
    kdop: F64,
    eps: float,
    robot: INTP,
    w_lo: F64,
    w_hi: F64,
    w_leaf_lo: F64,
    w_leaf_hi: F64,
    w_members: INTP,
    w_size: int,
    carried: int,
    c_lo: F64,
    c_hi: F64,
    c_leaf_lo: F64,
    c_leaf_hi: F64,
    c_members: INTP,
    c_size: int,
    pi: INTP,
    pj: INTP,
    pr: F64,
    sphere_c: F64,
    sphere_r: F64,
    links: INTP,
    tool_r: F64,
    n_links: int,
    car_c: F64,
    car_r: float,
    sphere_tol: float,
) -> tuple[INTP, INTP, INTP, INTP, INTP, bool]:
    """The candidate pairs of a chunk, per configuration.

    ``T`` (N, M, 4, 4): the movers' poses (links, tool pieces, then the carried part when
    ``carried`` >= 0, its mover index); ``box_*`` / ``known``: their oriented boxes
    (:class:`scene_fast.MovingBoxes`); ``robot``: the movers checked against the world
    (``w_*``: :class:`scene_fast.WorldIndex` arrays, ``w_size`` objects), ``c_*`` the carried
    part's world; ``pi``, ``pj``, ``pr``: self-collision link pairs and their sphere radii
    sums; ``sphere_c`` / ``sphere_r`` the links' spheres (link frame); ``links`` the links the
    tool pieces (radii ``tool_r``, centred on their poses, movers ``n_links + k``) and the
    carried part (sphere ``car_c``, assembly frame, ``car_r``) are checked against.

    Returns ``(starts, first, second, pose_starts, pose_ids, ambiguous)``: the pairs of
    configuration j are ``first[starts[j]:starts[j + 1]]`` / ``second[...]`` as indices of a
    table of the M movers, then the world's objects (offset M), then the carried part's
    world's (offset M + w_size), in the reference's argument order; ``pose_ids[pose_starts[j]:
    pose_starts[j + 1]]`` are the movers those pairs use (to be posed). ``ambiguous``: some
    sphere distance lay within ``sphere_tol`` (``SPHERE_TOL_M``) of its threshold; the
    caller must not use the pairs (it runs the numpy pre-test instead)."""
    n, M = T.shape[0], T.shape[1]
    L, K = sphere_c.shape[0], tool_r.shape[0]
    lo, hi, bc, bR = mover_bounds(T, box_c, box_ax, box_h, known, kdop, eps)
    wm, ww = _swept_candidates(lo, hi, robot, w_lo, w_hi, w_leaf_lo, w_leaf_hi, w_members, w_size)
    car_mv = np.full(1, max(carried, 0), dtype=np.intp)
    if carried >= 0:
        _, cw = _swept_candidates(lo, hi, car_mv, c_lo, c_hi, c_leaf_lo, c_leaf_hi, c_members, c_size)
    else:
        cw = np.empty(0, dtype=np.intp)
    n_tl = links.shape[0]
    cap = n * (wm.shape[0] + cw.shape[0] + pi.shape[0] + n_tl * K + n_tl)
    first = np.empty(cap, dtype=np.intp)
    second = np.empty(cap, dtype=np.intp)
    starts = np.empty(n + 1, dtype=np.intp)
    pose_ids = np.empty(n * M, dtype=np.intp)
    pose_starts = np.empty(n + 1, dtype=np.intp)
    stamp = np.full(M, -1, dtype=np.intp)  # stamp[m] == k: mover m already listed for k
    cen = np.empty((L, 3))
    dd = np.empty(3)
    Rm = np.empty((3, 3))  # scratch of the separating-axis test
    Ra = np.empty((3, 3))
    tt = np.empty(3)
    c_off = M + w_size
    p = 0
    q = 0
    for k in range(n):
        starts[k] = p
        pose_starts[k] = q
        # the links' sphere centres, as the reference: R @ c + t
        for li in range(L):
            for r in range(3):
                cen[li, r] = (
                    T[k, li, r, 0] * sphere_c[li, 0]
                    + T[k, li, r, 1] * sphere_c[li, 1]
                    + T[k, li, r, 2] * sphere_c[li, 2]
                ) + T[k, li, r, 3]
        p0 = p
        # robot movers against the world (mover first, as the robot manager's callback)
        for c in range(wm.shape[0]):
            m, w = robot[wm[c]], ww[c]
            if _mover_meets(lo, hi, k, m, w_lo, w_hi, w):
                first[p] = m
                second[p] = M + w
                p += 1
        # the carried part against its world (the world's object first)
        for c in range(cw.shape[0]):
            w = cw[c]
            if _mover_meets(lo, hi, k, carried, c_lo, c_hi, w):
                first[p] = c_off + w
                second[p] = carried
                p += 1
        pm = p  # mover-mover pairs from here: the sphere test, then bounds and boxes
        for s in range(pi.shape[0]):
            a, b = pi[s], pj[s]
            dist = _dist(cen[a, 0] - cen[b, 0], cen[a, 1] - cen[b, 1], cen[a, 2] - cen[b, 2])
            if abs(dist - pr[s]) <= sphere_tol:
                return starts, first, second, pose_starts, pose_ids, True
            if dist <= pr[s]:
                first[p] = a
                second[p] = b
                p += 1
        for li in range(n_tl):
            lk = links[li]
            for ti in range(K):
                tm = n_links + ti
                dist = _dist(
                    cen[lk, 0] - T[k, tm, 0, 3], cen[lk, 1] - T[k, tm, 1, 3], cen[lk, 2] - T[k, tm, 2, 3]
                )
                rr = sphere_r[lk] + tool_r[ti]
                if abs(dist - rr) <= sphere_tol:
                    return starts, first, second, pose_starts, pose_ids, True
                if dist <= rr:
                    first[p] = tm
                    second[p] = lk
                    p += 1
        if carried >= 0 and n_tl > 0:
            for r in range(3):
                dd[r] = (
                    T[k, carried, r, 0] * car_c[0]
                    + T[k, carried, r, 1] * car_c[1]
                    + T[k, carried, r, 2] * car_c[2]
                ) + T[k, carried, r, 3]
            for li in range(n_tl):
                lk = links[li]
                dist = _dist(cen[lk, 0] - dd[0], cen[lk, 1] - dd[1], cen[lk, 2] - dd[2])
                rr = sphere_r[lk] + car_r
                if abs(dist - rr) <= sphere_tol:
                    return starts, first, second, pose_starts, pose_ids, True
                if dist <= rr:
                    first[p] = carried
                    second[p] = lk
                    p += 1
        # the mover-mover pairs left: bounds apart or boxes apart (both grown) -> dropped
        keep = pm
        for s in range(pm, p):
            a, b = first[s], second[s]
            if not _movers_meet(lo, hi, k, a, b):
                continue
            if known[a] and known[b] and _boxes_apart(bR, bc, box_h, k, a, b, eps, SAT_COS_EPS, Rm, Ra, tt):
                continue
            first[keep] = a
            second[keep] = b
            keep += 1
        p = keep
        # the movers the narrow phase of this configuration needs posed
        for s in range(p0, p):
            for x in (first[s], second[s]):
                if x < M and stamp[x] != k:
                    stamp[x] = k
                    pose_ids[q] = x
                    q += 1
    starts[n] = p
    pose_starts[n] = q
    return starts, first[:p], second[:p], pose_starts, pose_ids[:q], False
