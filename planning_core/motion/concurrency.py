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
the motion between two samples of either trajectory; parts as meshes. Bounding
spheres (a k-d tree per body) prune the pairs before fcl decides. A check that needs more
than ``max_narrow_checks`` fcl calls is undecided (``None``): the caller keeps the pair serial.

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

from planning_core.collision import fcl_transform
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan, TaskMotion
from planning_core.motion.options import MotionOptions
from planning_core.motion.recheck import GRASP_MATCH_M  # the TCP is at the grasp pose
from planning_core.motion.scene import piece_radius
from planning_core.motion.timing import invert_profile, path_limits

if TYPE_CHECKING:
    from planning_core.assembly.model import Assembly
    from planning_core.cell.runtime import Cell
    from planning_core.structure.model import StructureAnalysis

FloatArray = npt.NDArray[np.float64]

__all__ = ["Sweep", "SweepCache", "sweep_of", "sweeps_collide"]

PARALLEL_CLEARANCE_M = 0.02
"""Growth of both arms' links and tools when two motions run at once (m): between two samples
(``recheck_step_rad`` apart in every joint) a point of a KR16-sized arm moves up to about two
centimetres, and two arms in motion get no planning slack from each other otherwise."""
_REQUEST = fcl.CollisionRequest()


@dataclass
class Sweep:
    """Posed bodies of one task over its trajectory: ``poses[b]`` (N, 4, 4) is body ``b``'s
    pose at each of the N configurations, ``geometries[b]`` its fcl geometry, ``centres`` /
    ``radii`` its bounding spheres (cell frame)."""

    step: int
    arm: int
    geometries: list[fcl.CollisionGeometry]
    poses: list[FloatArray]
    centres: FloatArray  # (B, N, 3)
    radii: FloatArray  # (B,)
    t_lo: FloatArray  # (N,) earliest time (s from the task's start) the arm can be at sample i
    t_hi: FloatArray  # (N,) latest time
    duration_s: float = 0.0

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
    for i in collider.moving:
        geoms.append(collider.geometries[i])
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
    )


def sweeps_collide(
    a: Sweep, b: Sweep, offset: float | None = None, max_narrow_checks: int = 50_000
) -> tuple[bool | None, int]:
    """Do ``a`` and ``b`` collide, ``b`` starting ``offset`` s after ``a`` (None: at any
    offset)? (True / False / None: undecided within ``max_narrow_checks`` fcl calls), and
    the fcl calls made."""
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
