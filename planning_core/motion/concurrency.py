"""Whether two planned removals on two arms may run at the same time (parallel S3, ours).

The paper's future work: two arms disassembling at once. The schedule level lets the S3
tasks of two steps overlap only when

1. **the parts do not interact** (decided by the caller from the structure: no contact,
   blocking or fastening relation, not the same sub-assembly, neither step part of a
   supported removal, same stage pose), and
2. **the two motions, placed in time as scheduled, do not collide**: here.

Each task's *sweep* is its arm's moving links, its tool and its part at every configuration
of its trajectory (consecutive waypoints interpolated every ``MotionOptions.recheck_step_rad``,
max-norm); the part stands where it was assembled until the TCP reaches the grasp pose and is
carried from there on. Each configuration gets the *time window* in which the arm can be
there: on an RRT-Connect edge (a rest-to-rest segment of its own) the time the edge's
trapezoidal profile reaches it, widened to its neighbouring samples' times; on other edges
(pieces of a densely sampled straight segment, whose profile spans several edges) the times
of the edge's two waypoints; before the first waypoint from minus infinity (the arm waits at
its start) and after the last to plus infinity (it stays at the drop-off). With
task ``b`` starting ``offset`` seconds after task ``a``, every pair of configurations whose
windows meet is tested: links, tool and part of one against links, tool and part of the
other. With ``offset=None`` every pair is tested (the motions cannot collide whenever they
run).

Geometry: links and tools of both arms grown by ``PARALLEL_CLEARANCE_M`` (2 cm), which covers
the motion between two samples of either trajectory; parts as meshes. Bounding spheres
prune the pairs of samples (those whose windows meet, with an offset), then oriented boxes
containing the bodies, then fcl decides. A check that needs more than ``max_narrow_checks``
narrow-phase checks (pairs past the spheres, whether the boxes or fcl decide them) is
undecided (``None``): the caller keeps the pair serial.

Frames: cell frame (metres, +z up), joint values in radians, times in seconds.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import fcl
import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from planning_core.collision import BOUNDS_EPS_M, LocalBox, fcl_transform
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan, TaskMotion
from planning_core.motion.options import MotionOptions
from planning_core.motion.recheck import GRASP_MATCH_M  # the TCP is at the grasp pose
from planning_core.motion.scene import piece_radius
from planning_core.motion.scene_fast import boxes_apart
from planning_core.motion.timing import invert_profile, path_limits

if TYPE_CHECKING:
    from planning_core.assembly.model import Assembly
    from planning_core.cell.runtime import Cell
    from planning_core.structure.model import StructureAnalysis

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

__all__ = ["Sweep", "SweepCache", "sweep_of", "sweeps_collide"]

PARALLEL_CLEARANCE_M = 0.02
"""Growth of both arms' links and tools when two motions run at once (m): between two samples
(``recheck_step_rad`` apart in every joint) a point of a KR16-sized arm moves up to about two
centimetres, and two arms in motion get no planning slack from each other otherwise."""
_REQUEST = fcl.CollisionRequest()


@dataclass
class BodyBoxes:
    """Oriented boxes containing the B bodies of a sweep, each in its body's own frame
    (metres): ``centre`` (B, 3), ``axes`` (B, 3, 3, columns), half extents ``half`` (B, 3);
    ``known[b]`` False for a body of unknown extent (no box: always handed to fcl)."""

    centre: FloatArray
    axes: FloatArray
    half: FloatArray
    known: npt.NDArray[np.bool_]

    @staticmethod
    def of(boxes: list[LocalBox | None]) -> BodyBoxes:
        return BodyBoxes(
            centre=np.array([np.zeros(3) if b is None else b.centre for b in boxes]).reshape(-1, 3),
            axes=np.array([np.eye(3) if b is None else b.axes for b in boxes]).reshape(-1, 3, 3),
            half=np.array([np.zeros(3) if b is None else b.half for b in boxes]).reshape(-1, 3),
            known=np.array([b is not None for b in boxes], dtype=bool),
        )

    def posed(self, body: int, poses: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(centres (P, 3), axes (P, 3, 3)) of ``body``'s box at ``poses`` (P, 4, 4), cell frame."""
        n = len(poses)
        # R @ local as one (P * 3, 3) product: numpy's batched matmul loops over the 3x3
        # blocks one by one, several times slower
        R = poses[:, :3, :3].reshape(n * 3, 3)
        axes = (R @ self.axes[body]).reshape(n, 3, 3)
        centres = (R @ self.centre[body]).reshape(n, 3) + poses[:, :3, 3]
        return centres, axes


@dataclass
class Sweep:
    """Posed bodies of one task over its trajectory: ``poses[b]`` (N, 4, 4) is body ``b``'s
    pose at each of the N configurations, ``geometries[b]`` its fcl geometry, ``centres`` /
    ``radii`` its bounding spheres (cell frame), ``boxes`` oriented boxes containing it (its
    own frame; None: no box pre-test)."""

    step: int
    arm: int
    geometries: list[fcl.CollisionGeometry]
    poses: list[FloatArray]
    centres: FloatArray  # (B, N, 3)
    radii: FloatArray  # (B,)
    t_lo: FloatArray  # (N,) earliest time (s from the task's start) the arm can be at sample i
    t_hi: FloatArray  # (N,) latest time
    duration_s: float = 0.0
    boxes: BodyBoxes | None = None

    @property
    def n(self) -> int:
        return int(self.centres.shape[1])


def _samples(
    task: TaskMotion, step_rad: float, v_max: FloatArray, a_max: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(configurations (N, J), earliest and latest time at each) along the trajectory.

    An edge that is a rest-to-rest segment of its own (an RRT-Connect edge: its duration is
    that of the trapezoidal profile over it, :mod:`planning_core.motion.timing`) gets the
    profile's time at each sample, widened to the times of the neighbouring samples; any
    other edge (a piece of a longer segment, or the dwell) its whole time span."""
    Q = np.array([w.q for w in task.trajectory], dtype=float)
    times = np.array([w.t_s for w in task.trajectory], dtype=float)
    out, lo, hi = [Q[:1]], [np.array([-np.inf])], [times[:1]]
    for i, (a, b) in enumerate(itertools.pairwise(Q)):
        n = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / step_rad)))
        f = np.linspace(0.0, 1.0, n + 1)
        out.append(a + f[1:, None] * (b - a))
        profile = None
        if n > 1:  # then b != a
            length = float(np.linalg.norm(b - a))
            v, acc = path_limits((b - a)[None], np.array([length]), v_max, a_max)
            profile = invert_profile(f * length, length, v, acc)
        if profile is not None and abs(float(profile[-1]) - (times[i + 1] - times[i])) < 1e-6:
            t = times[i] + profile  # its own rest-to-rest segment
            lo.append(t[:-1])  # the previous sample's time ...
            hi.append(np.append(t[2:], times[i + 1]))  # ... to the next one's
        else:
            lo.append(np.full(n, times[i]))
            hi.append(np.full(n, times[i + 1]))
    t_hi = np.concatenate(hi)
    t_hi[-1] = np.inf
    return np.concatenate(out), np.concatenate(lo), t_hi


def sweep_of(ctx: MotionContext, task: TaskMotion, step_rad: float) -> Sweep:
    """The sweep of a planned task (see the module doc); ``ctx`` sets the clearance."""
    cell = ctx.cell
    arm = cell.arms[task.arm]
    collider = ctx.colliders[task.arm]
    assert task.tool_name is not None and task.grasp_pose is not None
    spec = ctx.tool(task.tool_name, task.part, task.fitting)
    Q, t_lo, t_hi = _samples(task, step_rad, np.asarray(arm.max_velocity), np.asarray(arm.max_acceleration))
    flange, links = collider.chain.batch(Q)  # (N, 4, 4), (N, L, 4, 4)
    geoms: list[fcl.CollisionGeometry] = []
    poses: list[FloatArray] = []
    centres: list[FloatArray] = []
    radii: list[float] = []
    boxes: list[LocalBox | None] = []
    for i in collider.moving:
        geoms.append(collider.geometries[i])
        boxes.append(collider.boxes[i])
        P = links[:, i]
        poses.append(P)
        centres.append(np.einsum("nij,j->ni", P[:, :3, :3], collider.sphere_c[i]) + P[:, :3, 3])
        radii.append(float(collider.sphere_r[i]))
    for k, (g, local) in enumerate(spec.pieces):
        P = flange @ local
        geoms.append(g)
        poses.append(P)
        centres.append(P[:, :3, 3])
        radii.append(spec.radii[k] if k < len(spec.radii) else piece_radius(g))
        boxes.append(spec.boxes[k] if k < len(spec.boxes) else None)
    # the part: in place until the TCP reaches the grasp pose, then carried by the flange
    T = cell.product_transform(task.stage_angle_rad, np.asarray(task.stage_offset_m))
    G = np.asarray(task.grasp_pose, dtype=float)
    tcp = flange @ spec.tcp
    at_grasp = np.flatnonzero(np.linalg.norm(tcp[:, :3, 3] - G[:3, 3], axis=1) < GRASP_MATCH_M)
    i_g = int(at_grasp[0]) if len(at_grasp) else len(Q)
    part_pose = np.repeat(T[None], len(Q), axis=0)
    if i_g < len(Q):
        in_flange = np.linalg.inv(flange[i_g]) @ T
        part_pose[i_g:] = flange[i_g:] @ in_flange
    c_local, r_part = ctx.parts.sphere(task.part)
    geoms.append(ctx.parts.bvh(task.part))
    poses.append(part_pose)
    centres.append(np.einsum("nij,j->ni", part_pose[:, :3, :3], c_local) + part_pose[:, :3, 3])
    radii.append(r_part)
    boxes.append(ctx.parts.box(task.part))
    return Sweep(
        step=task.step,
        arm=task.arm,
        geometries=geoms,
        poses=poses,
        centres=np.stack(centres),
        radii=np.asarray(radii),
        t_lo=t_lo,
        t_hi=t_hi,
        duration_s=float(task.trajectory[-1].t_s),
        boxes=BodyBoxes.of(boxes),
    )


def sweeps_collide(
    a: Sweep, b: Sweep, offset: float | None = None, max_narrow_checks: int = 50_000
) -> tuple[bool | None, int]:
    """Do ``a`` and ``b`` collide, ``b`` starting ``offset`` s after ``a`` (None: at any
    offset)? (True / False / None: undecided within ``max_narrow_checks`` narrow-phase checks),
    and the narrow-phase checks made.

    The narrow-phase checks are the pairs (body of ``a`` at sample s, body of ``b`` at sample u)
    whose bounding spheres meet (and, with an offset, whose time windows meet), ordered by
    body of ``b``, body of ``a``, s, then u; the first that collides decides.
    :func:`_sweeps_collide_reference` hands each of them to fcl; here a pair whose oriented
    boxes are apart is decided without fcl (the bodies lie inside their boxes, grown by
    ``BOUNDS_EPS_M``, so fcl would report no contact), and fcl objects are built once per
    body and sample. The pairs are the same, in the same order, and each is counted whether
    fcl or the boxes decided it, so the verdict, the count and the budget are the
    reference's (``tests/motion/test_motion_concurrency_fast.py``)."""
    ia, ib = _kept_samples(a, b, offset)
    if len(ia) == 0 or len(ib) == 0:
        return False, 0
    pairs = None if offset is None else _time_pairs(a, b, float(offset), ia, ib)
    timed = None if pairs is None else _TimedPairs(a, b, pairs)
    narrow = _NarrowPhase(a, b)
    calls = 0
    for j in range(len(b.radii)):
        trees = _TreeOf(b, j, ib)
        for i in range(len(a.radii)):
            if timed is None:  # any offset, or too many pairs meet in time: the k-d tree's pairs
                sa, sb = _sphere_pairs_tree(a, b, i, j, ia, ib, trees.tree(), offset)
            else:
                sa, sb = timed.sphere_pairs(i, j, trees)
            if len(sa) == 0:
                continue
            left = max_narrow_checks - calls  # checks still allowed (>= 0 unless the budget is)
            hit = narrow.first_hit(i, j, sa[: max(left, 0)], sb[: max(left, 0)])
            if hit is not None:
                return True, calls + hit + 1
            if len(sa) > left:  # the reference stops at the first pair beyond the budget
                return None, calls + max(left, 0)
            calls += len(sa)
    return False, calls


MAX_TIME_PAIRS = 2_000_000
"""Above this many pairs of samples whose time windows meet, a check takes its candidate pairs
from the k-d tree instead (the same pairs; it bounds the memory of the vectorised path)."""


def _kept_samples(a: Sweep, b: Sweep, offset: float | None) -> tuple[IntArray, IntArray]:
    """Samples of ``a`` and of ``b`` whose windows meet the other task's [start, end]."""
    if offset is None:
        return np.arange(a.n), np.arange(b.n)
    keep_a = (a.t_hi >= offset) & (a.t_lo <= offset + b.duration_s)
    keep_b = (b.t_hi + offset >= 0.0) & (b.t_lo + offset <= a.duration_s)
    return np.flatnonzero(keep_a), np.flatnonzero(keep_b)


def _time_pairs(
    a: Sweep, b: Sweep, offset: float, ia: IntArray, ib: IntArray
) -> tuple[IntArray, IntArray, IntArray] | None:
    """Every pair of kept samples (s of ``a``, u of ``b``) whose time windows meet, ordered by
    s then u: (s, u, position of u in ``ib``); None when more than ``MAX_TIME_PAIRS`` might.

    The windows grow along a trajectory but nothing guarantees them sorted to the last bit
    (an edge's ends are waypoint times, its inside profile times), so each s gets the range
    of u from where the running maximum of b's latest times reaches its earliest time to
    where the running minimum (from the end) of b's earliest times passes its latest time:
    a superset, which the reference's own comparison then filters."""
    hb = np.maximum.accumulate(b.t_hi[ib] + offset)  # non-decreasing
    lb = np.minimum.accumulate((b.t_lo[ib] + offset)[::-1])[::-1]  # non-decreasing
    first = np.searchsorted(hb, a.t_lo[ia], side="left")
    last = np.searchsorted(lb, a.t_hi[ia], side="right")
    counts = np.maximum(last - first, 0)
    if int(counts.sum()) > MAX_TIME_PAIRS:
        return None
    rows = np.repeat(np.arange(len(ia)), counts)
    pu = first[rows] + (np.arange(len(rows)) - (np.cumsum(counts) - counts)[rows])
    sa, sb = ia[rows], ib[pu]
    meet = (a.t_lo[sa] <= b.t_hi[sb] + offset) & (b.t_lo[sb] + offset <= a.t_hi[sa])
    return sa[meet], sb[meet], pu[meet]


class _TreeOf:
    """The reference's k-d tree of body ``j``'s sphere centres at b's kept samples, built
    on first use (the same data, so the same tree and the same answers)."""

    def __init__(self, b: Sweep, j: int, ib: IntArray) -> None:
        self.points = b.centres[j, ib]
        self._tree: cKDTree | None = None

    def tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.points)
        return self._tree


def _sphere_pairs_tree(
    a: Sweep, b: Sweep, i: int, j: int, ia: IntArray, ib: IntArray, tree: cKDTree, offset: float | None
) -> tuple[IntArray, IntArray]:
    """The reference's pairs of samples of body ``i`` of a and body ``j`` of b: the k-d tree's
    sphere pairs (ordered by s, then u: a multi-point query returns sorted indices), those
    whose time windows meet when there is an offset."""
    near = tree.query_ball_point(a.centres[i, ia], r=float(a.radii[i] + b.radii[j]))
    sizes = np.fromiter(map(len, near), dtype=np.intp, count=len(near))
    if not sizes.any():
        return ia[:0], ib[:0]
    sa = np.repeat(ia, sizes)
    sb = ib[np.fromiter(itertools.chain.from_iterable(near), dtype=np.intp, count=int(sizes.sum()))]
    if offset is not None:  # both can be there at the same moment
        meet = (a.t_lo[sa] <= b.t_hi[sb] + offset) & (b.t_lo[sb] + offset <= a.t_hi[sa])
        sa, sb = sa[meet], sb[meet]
    return sa, sb


class _TimedPairs:
    """The pairs of kept samples whose time windows meet (:func:`_time_pairs`), and each
    body's sphere centres at them, gathered once per check rather than once per body pair."""

    def __init__(self, a: Sweep, b: Sweep, pairs: tuple[IntArray, IntArray, IntArray]) -> None:
        self.a, self.b = a, b
        self.sa, self.sb, self.pu = pairs
        self._centres: tuple[dict[int, tuple[FloatArray, float]], ...] = ({}, {})

    def _gathered(self, side: int, body: int) -> tuple[FloatArray, float]:
        """(centres (M, 3), largest |coordinate|) of one body at its side's samples."""
        hit = self._centres[side].get(body)
        if hit is None:
            sweep, samples = (self.b, self.sb) if side else (self.a, self.sa)
            c = sweep.centres[body, samples]
            hit = self._centres[side][body] = (c, float(np.abs(c).max(initial=0.0)))
        return hit

    def sphere_pairs(self, i: int, j: int, trees: _TreeOf) -> tuple[IntArray, IntArray]:
        """:func:`_sphere_pairs_tree`'s pairs for body ``i`` of a and ``j`` of b (``trees``:
        body ``j``'s), from the pairs whose time windows meet.

        The k-d tree takes a pair when the squared centre distance, as it computes it, is at
        most the squared radius sum; its rounding (and that of its bulk inclusion and pruning
        of nodes) is many orders below ``tol``, so a pair farther than ``tol`` from that
        boundary is decided here, and the rare pair within it by asking the tree about that
        sample."""
        a, b, sa, sb = self.a, self.b, self.sa, self.sb
        r = float(a.radii[i] + b.radii[j])
        if len(sa) == 0 or not np.isfinite(r):  # r infinite (a mesh unknown): the tree takes all
            return sa, sb
        (ca, big_a), (cb, big_b) = self._gathered(0, i), self._gathered(1, j)
        diff = ca - cb
        d2 = np.einsum("pk,pk->p", diff, diff)
        r2 = r * r
        # every term the tree sums (squared coordinate differences, of a point and of its
        # nodes' bounds) is below 12 big^2 for coordinates up to big (m), so its rounding is
        # ~1e-14 of that
        big = max(big_a, big_b)
        tol = 1e-9 * (1.0 + r2 + 12.0 * big * big)
        near = d2 <= r2
        for k in np.flatnonzero(~(np.abs(d2 - r2) > tol)).tolist():  # NaN too: the tree says
            found = trees.tree().query_ball_point(a.centres[i, sa[k]][None], r=r)[0]
            near[k] = int(self.pu[k]) in found
        return sa[near], sb[near]


class _NarrowPhase:
    """fcl objects of two sweeps' bodies, one per (body, sample) used, and the box pre-test."""

    def __init__(self, a: Sweep, b: Sweep) -> None:
        self.a, self.b = a, b
        self._objects: tuple[dict[tuple[int, int], fcl.CollisionObject], ...] = ({}, {})

    def _object(self, side: int, body: int, sample: int) -> fcl.CollisionObject:
        cache = self._objects[side]
        obj = cache.get((body, sample))
        if obj is None:
            sweep = self.b if side else self.a
            obj = cache[(body, sample)] = fcl.CollisionObject(
                sweep.geometries[body], fcl_transform(sweep.poses[body][sample])
            )
        return obj

    def first_hit(self, i: int, j: int, sa: IntArray, sb: IntArray) -> int | None:
        """The position of the first pair (body ``i`` of a at ``sa[k]``, body ``j`` of b at
        ``sb[k]``) that fcl reports colliding, None when none does."""
        candidates = np.arange(len(sa))
        ba, bb = self.a.boxes, self.b.boxes
        if ba is not None and bb is not None and ba.known[i] and bb.known[j] and len(sa):
            ca, A = ba.posed(i, self.a.poses[i][sa])
            cb, B = bb.posed(j, self.b.poses[j][sb])
            ea = np.broadcast_to(ba.half[i] + BOUNDS_EPS_M, (len(sa), 3))
            eb = np.broadcast_to(bb.half[j] + BOUNDS_EPS_M, (len(sa), 3))
            candidates = np.flatnonzero(~boxes_apart(A, B, ea, eb, cb - ca))
        for k in candidates.tolist():
            oa = self._object(0, i, int(sa[k]))
            ob = self._object(1, j, int(sb[k]))
            if fcl.collide(oa, ob, _REQUEST, fcl.CollisionResult()) > 0:
                return int(k)
        return None


def _sweeps_collide_reference(
    a: Sweep, b: Sweep, offset: float | None = None, max_narrow_checks: int = 50_000
) -> tuple[bool | None, int]:
    """:func:`sweeps_collide` as first written (kept as the reference of its differential
    test): a k-d tree query per body pair, then one fcl call per pair of samples, each with
    two fcl objects built for it."""
    if offset is None:
        keep_a = np.ones(a.n, dtype=bool)
        keep_b = np.ones(b.n, dtype=bool)
    else:  # only configurations whose windows meet the other task's [start, end]
        keep_a = (a.t_hi >= offset) & (a.t_lo <= offset + b.duration_s)
        keep_b = (b.t_hi + offset >= 0.0) & (b.t_lo + offset <= a.duration_s)
    ia, ib = np.flatnonzero(keep_a), np.flatnonzero(keep_b)
    if len(ia) == 0 or len(ib) == 0:
        return False, 0
    calls = 0
    for j in range(len(b.radii)):
        tree = cKDTree(b.centres[j, ib])
        for i in range(len(a.radii)):
            near = tree.query_ball_point(a.centres[i, ia], r=float(a.radii[i] + b.radii[j]))
            sizes = np.fromiter((len(x) for x in near), dtype=np.int64, count=len(near))
            if not sizes.any():
                continue
            sa = np.repeat(ia, sizes)
            sb = ib[np.concatenate([np.asarray(x, dtype=np.int64) for x in near if x])]
            if offset is not None:  # both can be there at the same moment
                meet = (a.t_lo[sa] <= b.t_hi[sb] + offset) & (b.t_lo[sb] + offset <= a.t_hi[sa])
                sa, sb = sa[meet], sb[meet]
            for s, u in zip(sa.tolist(), sb.tolist(), strict=True):
                if calls >= max_narrow_checks:
                    return None, calls
                calls += 1
                oa = fcl.CollisionObject(a.geometries[i], fcl_transform(a.poses[i][s]))
                ob = fcl.CollisionObject(b.geometries[j], fcl_transform(b.poses[j][u]))
                if fcl.collide(oa, ob, _REQUEST, fcl.CollisionResult()) > 0:
                    return True, calls
    return False, calls


class SweepCache:
    """Sweeps of one motion plan's tasks, built on first use (one context per plan)."""

    def __init__(
        self,
        assembly: Assembly,
        structure: StructureAnalysis,
        plan: MotionPlan,
        cell: Cell,
        options: MotionOptions | None = None,
        margin_m: float = PARALLEL_CLEARANCE_M,
    ) -> None:
        self.options = options or MotionOptions()
        self.plan = plan
        self._build = (assembly, structure, cell, margin_m)
        self._ctx: MotionContext | None = None  # built on the first sweep: most plans need none
        self._sweeps: dict[int, Sweep] = {}

    def __getitem__(self, step: int) -> Sweep:
        if step not in self._sweeps:
            if self._ctx is None:
                assembly, structure, cell, margin = self._build
                self._ctx = MotionContext.build(assembly, structure, cell, self.options, margin=margin)
            self._sweeps[step] = sweep_of(self._ctx, self.plan.tasks[step], self.options.recheck_step_rad)
        return self._sweeps[step]
