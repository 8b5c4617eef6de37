"""Collision scene of one removal step (python-fcl), cell frame.

What can be hit, and by what:

* **fixed** for the whole step (:class:`SceneWorlds`, one ``DynamicAABBTreeCollisionManager``
  each, rebuilt per step): the cell's static objects (stage body, tool stations, camera
  posts, floor), the *remaining* parts of the product (not yet removed, the moving part
  excluded) placed by ``Cell.product_transform(angle, offset)``, and the other arms frozen
  at their current configuration (nominal link hulls);
* **moving**: the links of the planning arm and its tool (every piece from
  ``Cell.tool_geometries``: the body and, for a driver, the slim bit / socket in front of it,
  sized per fastener head by ``MotionContext.tool``; a nut's socket is a deep tube whose bore
  takes the protruding bolt end), in a second manager queried against the fixed one once per
  state, and, after the grasp, the carried part rigidly attached to the flange. The tool
  never checks against the part it works on (that part is not in the fixed world): the bit
  touching its own fastener head is the engagement, not a collision; it checks against every
  other part.

Planning clearance: the moving links are 26-DOPs around the link meshes and the tool body's
radius is grown, both by ``MotionOptions.clearance_m`` (a tool tip by at most
``TIP_MARGIN_M``: it works next to what the fastener holds; states are checked at
discrete joint steps); :func:`planning_core.motion.recheck_plan` re-checks with the nominal
geometry at a finer step.

Allowed contacts (documented exceptions, everything else is a collision):

* the arm's ``base_links`` (they never move) are not checked: their contact with the static
  cell is constant, and the other arms check against them;
* the tool and the carried part are not checked against the arm's ``flange_links`` (the links
  they are mounted on) nor against a link the tool already touches at the home configuration
  (the wrist housing right behind the flange); link pairs outside
  ``ArmModel.self_collision_pairs`` are not checked for self-collision (chain neighbours,
  hulls that always overlap);
* during the straight extraction along the removal direction d, the carried part is not
  checked against the parts it touches in the assembly that do not block it along d
  (``contact`` and not ``blocking[d]``): it starts *in contact* with them and may slide
  along them (a surface BVH reports touching at zero distance as a collision), and the
  structure level has already verified that translating it along d does not penetrate them.
  Within the first ``MotionOptions.contact_ignore_m`` of the extraction its contact with the
  static objects (a part resting on the stage top) is ignored as well. The extraction goes
  on until the part touches nothing (``MotionContext.clearance_distance``); after it (on the
  way to the drop-off) every contact counts.

Meshes are BVH surfaces: a body fully inside another is not reported (python-fcl), which is
why the carried part is checked against its neighbours from the first millimetres on.

Two ways to decide a batch, with the same answers: ``TaskScene._check_reference`` (fcl's
broad phase, one Python callback per overlapping pair) and ``TaskScene._check_fast``
(conservative pre-tests that only drop pairs fcl would find apart, then the same narrow-phase
calls; see :mod:`planning_core.motion.scene_fast`, compiled in
:mod:`planning_core.motion.scene_kernels`). The fast one decides every batch, single
configurations included.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import fcl
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.collision import (
    BOUNDS_EPS_M,
    KDOP_AXES,
    LocalBox,
    PosedObject,
    box_of_geometry,
    box_of_points,
    fcl_transform,
    posed_object,
)
from planning_core.motion import scene_kernels
from planning_core.motion.scene_fast import MovingBoxes, WorldIndex, object_bounds, overlap

if TYPE_CHECKING:
    from planning_core.assembly.model import Assembly
    from planning_core.cell.library import Fitting
    from planning_core.cell.runtime import ArmModel, Cell

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


def mesh_bvh(mesh: trimesh.Trimesh) -> fcl.BVHModel:
    """fcl BVH of a triangle mesh, in the mesh's own frame."""
    m = fcl.BVHModel()
    v = np.asarray(mesh.vertices, dtype=float)
    f = np.asarray(mesh.faces, dtype=np.int32)
    m.beginModel(len(v), len(f))
    m.addSubModel(v, f)
    m.endModel()
    return m


BOUNDS_CACHE = 32
"""Product poses whose part bounds :class:`PartGeometries` keeps (angles x offsets of a run)."""


def hull_points(points: FloatArray) -> FloatArray:
    """The vertices of the convex hull of ``points`` (all of them when qhull cannot build a
    3-D hull, e.g. for a flat part): the same extreme projections, fewer points."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(points[ConvexHull(points).vertices], dtype=float)
    except (QhullError, ValueError):
        return np.asarray(points, dtype=float)


class PartGeometries:
    """BVHs of the parts of an assembly (assembly frame), built lazily and cached, and the
    parts' conservative bounds for the fast collision path (:mod:`.scene_fast`)."""

    def __init__(self, assembly: Assembly) -> None:
        self.assembly = assembly
        self._bvh: dict[int, fcl.BVHModel] = {}
        self._hulls: list[FloatArray] | None = None
        self._boxes: dict[int, LocalBox] = {}
        self._bounds: dict[bytes, FloatArray] = {}

    def bvh(self, part: int) -> fcl.BVHModel:
        if part not in self._bvh:
            self._bvh[part] = mesh_bvh(self.assembly.parts[part].mesh)
        return self._bvh[part]

    @property
    def hulls(self) -> list[FloatArray]:
        """Convex-hull vertices of every part (assembly frame)."""
        if self._hulls is None:
            self._hulls = [hull_points(np.asarray(p.mesh.vertices, dtype=float)) for p in self.assembly.parts]
        return self._hulls

    def box(self, part: int) -> LocalBox:
        """An oriented box containing the part (assembly frame)."""
        if part not in self._boxes:
            self._boxes[part] = box_of_points(self.hulls[part])
        return self._boxes[part]

    def bounds_at(self, T: FloatArray) -> FloatArray:
        """(parts, 2, 13) k-DOP bounds of every part placed by the product transform ``T``
        (cell frame), one matrix product for all parts; cached per pose."""
        key = np.asarray(T, dtype=float).tobytes()
        hit = self._bounds.get(key)
        if hit is not None:
            return hit
        hulls = self.hulls
        pts = np.vstack(hulls)
        starts = np.cumsum([0] + [len(h) for h in hulls[:-1]])
        proj = pts @ (T[:3, :3].T @ KDOP_AXES.T) + T[:3, 3] @ KDOP_AXES.T
        out = np.stack(
            [
                np.minimum.reduceat(proj, starts, axis=0) - BOUNDS_EPS_M,
                np.maximum.reduceat(proj, starts, axis=0) + BOUNDS_EPS_M,
            ],
            axis=1,
        )
        if len(self._bounds) >= BOUNDS_CACHE:
            self._bounds.pop(next(iter(self._bounds)))
        self._bounds[key] = out
        return out

    def sphere(self, part: int) -> tuple[FloatArray, float]:
        """A bounding sphere of the part (centre in the assembly frame, radius + 1 mm)."""
        centre, radius = _bounding_sphere(np.asarray(self.assembly.parts[part].mesh.vertices, dtype=float))
        return centre, radius + 1e-3


_REQUEST = fcl.CollisionRequest()
_RESULT = fcl.CollisionResult()  # the fast path's: only the returned count is read


def _collide(o1: fcl.CollisionObject, o2: fcl.CollisionObject) -> bool:
    """``fcl.collide`` with the reference's request; resets the shared result on a hit (it
    would otherwise accumulate contacts)."""
    if fcl.collide(o1, o2, _REQUEST, _RESULT) > 0:
        _RESULT.contacts.clear()
        _RESULT.cost_sources.clear()
        _RESULT.is_collision = False
        return True
    return False


class _HitData:
    """Minimal callback payload (``fcl.CollisionData`` is a slow pure-Python class)."""

    __slots__ = ("hit",)

    def __init__(self) -> None:
        self.hit = False


def _first_hit(o1: fcl.CollisionObject, o2: fcl.CollisionObject, data: _HitData) -> bool:
    """Manager callback that stops at the first colliding pair (we only need yes / no)."""
    if fcl.collide(o1, o2, _REQUEST, fcl.CollisionResult()) > 0:
        data.hit = True
        return True
    return False


def set_pose(obj: fcl.CollisionObject, T: FloatArray) -> None:
    obj.setRotation(np.ascontiguousarray(T[:3, :3]))
    obj.setTranslation(np.ascontiguousarray(T[:3, 3]))


class CollisionWorld:
    """Fixed objects in a broad-phase manager; answers 'does this object hit anything?'."""

    def __init__(self, objects: list[fcl.CollisionObject], labels: list[str] | None = None) -> None:
        self.objects = objects
        # names of the objects (diagnostics only: failure reasons say what was hit)
        self.labels = labels if labels is not None and len(labels) == len(objects) else None
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        if objects:
            self.manager.registerObjects(objects)
        self.manager.setup()
        self._index: WorldIndex | None = None

    @property
    def index(self) -> WorldIndex:
        """The objects' bounds for the fast path (built on first use; the world is fixed)."""
        if self._index is None:
            self._index = WorldIndex(object_bounds(self.objects))
        return self._index

    def collides(self, obj: fcl.CollisionObject) -> bool:
        if not self.objects:
            return False
        data = _HitData()
        self.manager.collide(obj, data, _first_hit)
        return data.hit

    def hits(self, obj: fcl.CollisionObject) -> list[str]:
        """Labels of every object ``obj`` collides with (narrow phase on all; diagnostics)."""
        if self.labels is None:
            return ["?"] if self.collides(obj) else []
        req = fcl.CollisionRequest()
        return [
            name
            for name, o in zip(self.labels, self.objects, strict=True)
            if fcl.collide(obj, o, req, fcl.CollisionResult()) > 0
        ]


def product_objects(
    parts: PartGeometries, indices: list[int] | npt.NDArray[np.int_], product_T: FloatArray
) -> list[fcl.CollisionObject]:
    """Collision objects of the given parts placed by the product transform (cell frame),
    with their bounds (:class:`~planning_core.collision.PosedObject`)."""
    tf = fcl_transform(product_T)
    bounds = parts.bounds_at(product_T)
    out: list[fcl.CollisionObject] = []
    for i in indices:
        o = PosedObject(parts.bvh(int(i)), tf)
        o.bounds = bounds[int(i)]
        out.append(o)
    return out


TIP_MARGIN_M = 0.0005

TIP_STANDOFF_M = 1e-4
"""The tool pieces that end at the TCP (bit, socket, bit point) stop this far short of it.
The TCP lies on the fastener head's outer face, so a tip ending exactly there is in
*touching* contact with whatever is flush with that face (a nut seated in a pocket of the
frame): a surface BVH reports touching as a collision or not depending on the last bit of
the pose, and the planner (poses from one FK) and :func:`planning_core.motion.recheck_plan`
(another) disagreed. 0.1 mm turns the touch into a clearance both see; it is far below the
1 mm to which IK poses are verified and the engagement depth of any bit."""


def _stop_short_of_tcp(
    geom: fcl.CollisionGeometry, pose: FloatArray, tcp: FloatArray
) -> tuple[fcl.CollisionGeometry, FloatArray]:
    """A cylinder along the TCP axis whose end lies on the TCP, shortened by
    ``TIP_STANDOFF_M`` at that end (other pieces unchanged)."""
    if not isinstance(geom, fcl.Cylinder) or geom.lz <= 2 * TIP_STANDOFF_M:
        return geom, pose
    axis = pose[:3, 2]
    end = pose[:3, 3] + axis * (geom.lz / 2)  # the end toward +z of the piece
    if float(np.linalg.norm(end - tcp[:3, 3])) > 1e-6:
        end, axis = pose[:3, 3] - axis * (geom.lz / 2), -axis
        if float(np.linalg.norm(end - tcp[:3, 3])) > 1e-6:
            return geom, pose
    out = np.array(pose, dtype=float, copy=True)
    out[:3, 3] -= axis * (TIP_STANDOFF_M / 2)
    return fcl.Cylinder(geom.radius, geom.lz - TIP_STANDOFF_M), out


def piece_radius(g: fcl.CollisionGeometry) -> float:
    """Radius (m) of a sphere about the geometry's origin that contains it (+1 mm)."""
    if isinstance(g, fcl.Cylinder):
        return float(np.hypot(g.radius, g.lz / 2)) + 1e-3
    return float("inf")


"""Planning clearance of a tool tip (bit / socket); the dense re-check uses none."""


@dataclass
class ToolSpec:
    """A mounted tool: flange -> TCP, and its collision cylinders posed in the flange frame.

    ``geometry`` / ``geometry_pose`` are the body; ``extra`` holds further pieces (the slim
    bit / socket in front of a driver's body, see ``Cell.tool_geometries``).
    """

    name: str
    tcp: FloatArray
    geometry: fcl.CollisionGeometry
    geometry_pose: FloatArray
    extra: tuple[tuple[fcl.CollisionGeometry, FloatArray], ...] = ()
    radii: tuple[float, ...] = ()  # bounding-sphere radius of each piece about its pose
    labels: tuple[str, ...] = ()  # what each piece is (failure reasons name it)
    boxes: tuple[LocalBox | None, ...] = ()  # a box containing each piece (fast path)

    @staticmethod
    def of(
        cell: Cell,
        name: str,
        margin: float = 0.0,
        tip_radius_m: float | None = None,
        tip_bore_m: float | None = None,
        fitting: Fitting | None = None,
    ) -> ToolSpec:
        """The tool of the cell; ``margin`` grows the cylinders' radii (not their length: the
        tip must reach the part; the pieces ending at the TCP stop ``TIP_STANDOFF_M`` short of
        it); ``tip_radius_m`` picks a smaller bit / socket (see
        ``Cell.tool_geometries``); ``tip_bore_m`` makes the tip a deep socket, a tube with that
        inner radius (a bolt end or threaded rod protruding from a nut goes into the bore; the
        tube is a closed surface mesh, so what stays inside the bore touches nothing).
        ``fitting`` (a driver's library bit / socket + extension, :mod:`planning_core.cell.library`)
        replaces the tip and the TCP by those of the fitted driver (``tip_radius_m`` unused)."""
        if fitting is not None:
            from planning_core.cell.library import fitting_geometries, fitting_tcp

            cfg = cell.config.tool(name)
            pieces = fitting_geometries(cfg, fitting)
            tcp = fitting_tcp(cfg, fitting)
        else:
            pieces = cell.tool_geometries(name, tip_radius_m)
            tcp = np.asarray(cell.tool_tcp(name))
        grown: list[tuple[fcl.CollisionGeometry, FloatArray]] = []
        radii: list[float] = []
        boxes: list[LocalBox | None] = []
        pieces = [pieces[0], *(_stop_short_of_tcp(g, np.asarray(P), tcp) for g, P in pieces[1:])]
        for k, (geom, pose) in enumerate(pieces):
            # the tip works in contact with the head it engages, next to what the fastener
            # holds: it gets at most TIP_MARGIN_M of planning clearance, the body the full one
            m = margin if k == 0 else min(margin, TIP_MARGIN_M)
            if not isinstance(geom, fcl.Cylinder):
                pass
            elif k == 1 and tip_bore_m is not None and 0 < tip_bore_m < geom.radius:
                r_out = geom.radius + m
                tube = trimesh.creation.annulus(tip_bore_m, r_out, geom.lz, sections=24)
                radii.append(float(np.hypot(r_out, geom.lz / 2)) + 1e-3)
                grown.append((mesh_bvh(tube), np.asarray(pose)))
                boxes.append(box_of_points(np.asarray(tube.vertices, dtype=float)))
                continue
            elif m > 0:
                geom = fcl.Cylinder(geom.radius + m, geom.lz)
            radii.append(piece_radius(geom))
            grown.append((geom, np.asarray(pose)))
            boxes.append(box_of_geometry(geom))
        if fitting is not None:
            from planning_core.cell.config import BitConfig

            labels = ["body", fitting.kind]
            if fitting.bar is not None and fitting.bar.length_m > 0:
                labels.append("extension")
            if isinstance(fitting.piece, BitConfig) and fitting.piece.point_length_m > 0:
                labels.append("bit point")
            if cell.config.tool(name).geometry.angle_head is not None:
                labels.append("angle head")
        else:
            labels = ["body", "tip"]
        return ToolSpec(
            name=name,
            tcp=tcp,
            geometry=grown[0][0],
            geometry_pose=grown[0][1],
            extra=tuple(grown[1:]),
            radii=tuple(radii),
            labels=tuple(labels[: len(grown)]),
            boxes=tuple(boxes),
        )

    @property
    def pieces(self) -> list[tuple[fcl.CollisionGeometry, FloatArray]]:
        """Every collision piece (body first) with its pose in the flange frame."""
        return [(self.geometry, self.geometry_pose), *self.extra]

    @cached_property
    def tcp_inverse(self) -> FloatArray:
        """TCP -> flange (computed once: every grasp candidate's collision test needs it)."""
        return np.asarray(np.linalg.inv(self.tcp), dtype=np.float64)

    def flange_from_tcp(self, tcp_pose: FloatArray) -> FloatArray:
        return tcp_pose @ self.tcp_inverse

    def object_at_tcp(self, tcp_pose: FloatArray) -> fcl.CollisionObject:
        """The body only (kept for callers that need one object); see :meth:`objects_at_tcp`."""
        return self.objects_at_tcp(tcp_pose)[0]

    def objects_at_tcp(self, tcp_pose: FloatArray) -> list[fcl.CollisionObject]:
        """Every piece of the tool placed with its TCP at ``tcp_pose`` (cell frame)."""
        F = self.flange_from_tcp(tcp_pose)
        return [fcl.CollisionObject(g, fcl_transform(F @ P)) for g, P in self.pieces]

    def collides_at_tcp(self, tcp_pose: FloatArray, worlds: list[CollisionWorld]) -> bool:
        """Does any piece of the tool at ``tcp_pose`` hit anything in ``worlds``?"""
        return any(w.collides(o) for o in self.objects_at_tcp(tcp_pose) for w in worlds)


def _kdop_directions() -> FloatArray:
    """The 26 directions of the 3x3x3 cube (faces, edges, corners), unit length."""
    d = np.array(
        [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)]
    )
    return d / np.linalg.norm(d, axis=1, keepdims=True)


KDOP_DIRECTIONS = _kdop_directions()


def inflated_convex(mesh: trimesh.Trimesh, margin: float) -> fcl.Convex:
    """A 26-DOP around ``mesh`` grown by ``margin``: conservative and cheap to collide.

    The polytope is the intersection of the half-spaces ``d . x <= max_v(d . v) + margin``
    over the 26 cube directions; it contains the mesh's convex hull (and every point within
    ``margin`` of it along those directions) with at most 26 faces, so GJK on it is several
    times faster than on a URDF link hull of a few hundred vertices.
    """
    from scipy.spatial import ConvexHull

    pts = kdop_vertices(mesh, margin)
    hull = ConvexHull(pts)
    tri = hull.simplices.copy()
    # orient every facet outward (qhull's simplices are unordered; its equations point out)
    normal = np.cross(pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]])
    flip = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0
    tri[flip] = tri[flip][:, ::-1]
    faces = np.hstack([np.full((len(tri), 1), 3), tri]).ravel()
    return fcl.Convex(np.ascontiguousarray(pts, dtype=float), len(tri), faces)


def kdop_vertices(mesh: trimesh.Trimesh, margin: float) -> FloatArray:
    """The vertices of the 26-DOP of :func:`inflated_convex` (it is their convex hull)."""
    from scipy.spatial import HalfspaceIntersection

    v = np.asarray(mesh.vertices, dtype=float)
    offsets = (v @ KDOP_DIRECTIONS.T).max(axis=0) + margin
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))  # strictly inside the polytope
    halfspaces = np.hstack([KDOP_DIRECTIONS, -offsets[:, None]])
    return np.asarray(HalfspaceIntersection(halfspaces, centre).intersections, dtype=float)


def _link_points(arm: ArmModel, margin: float) -> list[FloatArray | None]:
    """Points whose hull contains each link geometry of :func:`_link_geometries` (None when
    the link meshes are unknown): the 26-DOP's vertices, or the nominal hull's."""
    meshes = getattr(getattr(arm, "robot", None), "collision_meshes", None)
    if meshes is None or len(meshes) != len(arm.collision_geometries):
        return [None] * len(arm.collision_geometries)
    if margin <= 0:
        return [np.asarray(m.vertices, dtype=float) for m in meshes]
    return [kdop_vertices(m, margin) for m in meshes]


def _link_geometries(arm: ArmModel, margin: float) -> list[fcl.CollisionGeometry]:
    """The arm's link geometries, grown by ``margin`` when the link meshes are available."""
    meshes = getattr(getattr(arm, "robot", None), "collision_meshes", None)
    if margin <= 0 or meshes is None or len(meshes) != len(arm.collision_geometries):
        return list(arm.collision_geometries)
    return [inflated_convex(m, margin) for m in meshes]


def _bounding_sphere(points: FloatArray) -> tuple[FloatArray, float]:
    """A (not minimal) bounding sphere: box centre, largest distance to it."""
    c = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return c, float(np.linalg.norm(points - c, axis=1).max())


def _link_spheres(arm: ArmModel, margin: float) -> tuple[FloatArray, FloatArray]:
    """Bounding spheres (link frame centres, radii) of the collision links, for a cheap
    pre-test of link pairs; infinite radii (always test) when the meshes are unknown."""
    meshes = getattr(getattr(arm, "robot", None), "collision_meshes", None)
    n = len(arm.collision_geometries)
    if meshes is None or len(meshes) != n:
        return np.zeros((n, 3)), np.full(n, np.inf)
    spheres = [_bounding_sphere(np.asarray(m.vertices, dtype=float)) for m in meshes]
    return np.array([c for c, _ in spheres]), np.array([r + margin + 1e-3 for _, r in spheres])


class FastChain:
    """Forward kinematics of an arm in the cell frame, tuned for the validity checker.

    ``poses(q)`` evaluates one configuration with scalar trigonometry (the batched numpy FK
    is ~10x slower for a single ``q``); ``batch(Q)`` evaluates many at once through the
    arm's vectorised chain. Both return the flange pose(s) and the collision-link poses,
    identical (to rounding) to ``ArmModel.fk`` / ``link_poses``; arm models without a chain
    description fall back to those methods.
    """

    def __init__(self, arm: ArmModel) -> None:
        self.arm = arm
        robot = getattr(arm, "robot", None)
        self.robot = robot
        self.steps = list(getattr(robot, "steps", []) or [])
        self.link_index = list(getattr(robot, "collision_frame_index", []) or [])
        self.base = np.asarray(arm.base_transform, dtype=float)
        self.ok = bool(self.steps) and len(self.link_index) == len(arm.collision_geometries)

    def poses(self, q: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
        """(flange pose, collision-link poses) at ``q``, cell frame."""
        if not self.ok:
            return self.arm.fk(q), self.arm.link_poses(q)
        frames = [self.base]
        T = self.base
        for st in self.steps:
            T = T @ st.origin
            if st.q_index >= 0:
                v = float(q[st.q_index])
                M = np.eye(4)
                if st.kind == "prismatic":
                    M[:3, 3] = v * st.axis
                else:
                    x, y, z = st.axis
                    c, s_ = np.cos(v), np.sin(v)
                    C = 1.0 - c
                    M[:3, :3] = (
                        (c + x * x * C, x * y * C - z * s_, x * z * C + y * s_),
                        (y * x * C + z * s_, c + y * y * C, y * z * C - x * s_),
                        (z * x * C - y * s_, z * y * C + x * s_, c + z * z * C),
                    )
                T = T @ M
            frames.append(T)
        return frames[-1], [frames[i] for i in self.link_index]

    def batch(self, Q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Flange poses (N, 4, 4) and link poses (N, L, 4, 4) for configurations (N, J)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if not self.ok or self.robot is None:
            return np.asarray(self.arm.fk(Q)), np.asarray(self.arm.link_poses_batch(Q))
        F = self.base @ self.robot.frames(Q)
        return F[:, -1], F[:, self.link_index]

    @property
    def rows_independent(self) -> bool:
        """Whether :meth:`batch_rows` may compute a batch's rows apart (the chain's own FK;
        an arm model's fallback is not known to)."""
        return self.ok and self.robot is not None

    def batch_rows(self, Q: FloatArray, s: int, e: int) -> tuple[FloatArray, FloatArray]:
        """Rows ``s:e`` of ``batch(Q)``, computed from those rows alone, bit for bit: the
        batched FK of a configuration is one small matrix product per step, whatever else
        is in the batch, but a batch of *one* takes the scalar FK of ``chain_frames``, which
        rounds differently, so a lone row of a longer batch is computed with a neighbour
        (``tests/motion/test_motion_scene_kernels.py`` compares them)."""
        if e - s == 1 and len(Q) > 1:
            lo = s - 1 if s > 0 else s
            flange, poses = self.batch(Q[lo : lo + 2])
            i = s - lo
            return flange[i : i + 1], poses[i : i + 1]
        return self.batch(Q[s:e])


class ArmCollider:
    """Collision objects of one arm's moving links, posed from joint values.

    With ``margin > 0`` the link geometries are 26-DOPs grown by that much (planning
    clearance: states are checked at discrete joint steps, so a zero-clearance plan could
    graze an obstacle between two checks); frozen copies for the other arms' worlds use the
    nominal geometry. Links that never move (``ArmModel.base_links``) are not checked here:
    their contact with the static cell is constant, and the other arms check against them.
    """

    def __init__(self, arm: ArmModel, margin: float = 0.0) -> None:
        self.arm = arm
        self.geometries = _link_geometries(arm, margin)
        self.chain = FastChain(arm)
        self.sphere_c, self.sphere_r = _link_spheres(arm, margin)
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g in self.geometries]
        base = set(getattr(arm, "base_links", [])) or {0}
        self.moving = [i for i in range(len(self.objects)) if i not in base]
        flange = set(getattr(arm, "flange_links", [])) or {len(self.objects) - 1}
        # the tool / carried part are checked against the links not carrying them
        self.tool_check_links = [i for i in range(len(self.objects)) if i not in flange]
        self.self_pairs: list[tuple[int, int]] = list(getattr(arm, "self_collision_pairs", []))
        # boxes containing the (grown) links, and the nominal links' points for frozen copies
        self.boxes: list[LocalBox | None] = [
            None if p is None else box_of_points(p) for p in _link_points(arm, margin)
        ]
        self._nominal_points = _link_points(arm, 0.0)

    def pose_links(self, link_poses: FloatArray | list[FloatArray]) -> None:
        for o, T in zip(self.objects, link_poses, strict=True):
            set_pose(o, T)

    def frozen_objects(self, q: FloatArray) -> list[fcl.CollisionObject]:
        """Independent copies of all link objects at ``q`` (nominal geometry, another arm's world)."""
        poses = self.arm.link_poses(np.asarray(q, dtype=float))
        return [
            posed_object(g, T, pts) if pts is not None else fcl.CollisionObject(g, fcl_transform(T))
            for g, T, pts in zip(self.arm.collision_geometries, poses, self._nominal_points, strict=True)
        ]


@dataclass
class Carried:
    """The part held by the tool: its BVH and its fixed pose in the flange frame."""

    part: int
    geometry: fcl.BVHModel
    in_flange: FloatArray  # 4x4: flange frame -> assembly frame of the product at the grasp
    sphere: tuple[FloatArray, float] = (np.zeros(3), float("inf"))  # bounding sphere, assembly frame
    box: LocalBox | None = None  # a box containing the part, assembly frame (fast path)


@dataclass
class SceneWorlds:
    """The fixed worlds of one step.

    ``world``: static cell + remaining parts + other arms (for links, tool, carried part);
    ``sliding``: the same without the carried part's sliding neighbours (extraction);
    ``sliding_no_static``: ``sliding`` without the static cell (first millimetres).
    """

    world: CollisionWorld
    sliding: CollisionWorld | None = None
    sliding_no_static: CollisionWorld | None = None

    def for_carried(self, ignore_neighbours: bool, ignore_static: bool) -> CollisionWorld:
        """The world the carried part is checked against (``world`` where the step has no
        sliding worlds)."""
        if not ignore_neighbours:
            return self.world
        return (self.sliding_no_static if ignore_static else self.sliding) or self.world


def _van_der_corput(n: int) -> npt.NDArray[np.int_]:
    """A permutation of range(n) that visits the middle first, then quarters... (bisection);
    cached per length (every segment check asks for one, in pure Python it costs ~0.3 ms)."""
    hit = _VDC_CACHE.get(n)
    if hit is None:
        hit = _van_der_corput_uncached(n)
        if n <= VDC_CACHE_MAX:  # bounded: at most ~16 MB over every length
            hit.setflags(write=False)
            _VDC_CACHE[n] = hit
    return hit


VDC_CACHE_MAX = 2048

_VDC_CACHE: dict[int, npt.NDArray[np.int_]] = {}


def _van_der_corput_uncached(n: int) -> npt.NDArray[np.int_]:
    if n <= 2:
        return np.arange(n)
    keys = []
    for i in range(n):
        x, f, k = 0.0, 0.5, i + 1
        while k:
            x += f * (k & 1)
            k >>= 1
            f *= 0.5
        keys.append(x)
    return np.argsort(keys, kind="stable")


FAST_CHECK = True
"""Scenes decide validity with :meth:`TaskScene._check_fast` (False: the reference path)."""
KERNEL_PRETEST = True
"""The fast path's pre-test is the compiled one (:mod:`.scene_kernels`; False: the numpy one)."""
FAST_FIRST_CHUNK = 8
FAST_MIN_BATCH = 1
"""Batches shorter than this take the reference path: with the numpy pre-test a single
configuration was cheaper that way (2); the compiled one is ~5x cheaper than the reference
for one configuration too (``bench/motion_check.py``)."""
FAST_CHUNK_GROWTH = 4


_Pairs = tuple[list[int], list[int], list[int], list[int], list[int]]
"""A chunk's candidate pairs: (starts, first, second, pose_starts, pose_ids), see
:func:`scene_kernels.chunk_pairs`."""


def _boxes_args(boxes: MovingBoxes) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """A :class:`MovingBoxes` as kernel arguments (centres, axes, half extents, known)."""
    return (
        np.ascontiguousarray(boxes.centre, dtype=np.float64),
        np.ascontiguousarray(boxes.axes, dtype=np.float64),
        np.ascontiguousarray(boxes.half, dtype=np.float64),
        np.ascontiguousarray(boxes.known, dtype=np.bool_),
    )


_IndexArgs = tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray, int]


def _index_args(index: WorldIndex) -> _IndexArgs:
    """A :class:`WorldIndex` as kernel arguments (lo, hi, leaf lo, leaf hi, members, size),
    made once per index (the world is fixed)."""
    cached: _IndexArgs | None = getattr(index, "_kernel_args", None)
    if cached is None:
        cached = (
            np.ascontiguousarray(index.lo, dtype=np.float64),
            np.ascontiguousarray(index.hi, dtype=np.float64),
            np.ascontiguousarray(index.leaf_lo, dtype=np.float64).reshape(-1, len(KDOP_AXES)),
            np.ascontiguousarray(index.leaf_hi, dtype=np.float64).reshape(-1, len(KDOP_AXES)),
            np.ascontiguousarray(index.members, dtype=np.intp).reshape(-1, index.members.shape[-1]),
            int(index.size),
        )
        index._kernel_args = cached  # type: ignore[attr-defined]
    return cached


_NO_INDEX = _index_args(WorldIndex(np.zeros((0, 2, len(KDOP_AXES)))))


@dataclass(frozen=True)
class _KernelArgs:
    """A scene's fixed arguments of :func:`scene_kernels.chunk_pairs`."""

    boxes: tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]  # with the carried part
    boxes_free: tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]
    carried: int  # the carried part's mover index (when carrying)
    robot: IntArray
    spheres: tuple[
        IntArray, IntArray, FloatArray, FloatArray, FloatArray, IntArray, FloatArray, int, FloatArray, float
    ]


class TaskScene:
    """Validity of arm configurations during one step.

    ``valid(q, carrying, ignore_neighbours, ignore_static)``: the arm at ``q`` with its tool
    (and, when ``carrying``, the grasped part) hits nothing; ``ignore_neighbours`` checks the
    carried part against ``worlds.sliding`` (extraction), ``ignore_static`` against
    ``worlds.sliding_no_static`` (first millimetres). ``valid_many`` checks a batch
    (batched FK, bisection order) and ``segment_valid`` a straight joint-space segment.
    """

    def __init__(
        self,
        collider: ArmCollider,
        worlds: SceneWorlds,
        tool: ToolSpec,
        carried: Carried | None = None,
        counter: list[int] | None = None,
    ) -> None:
        self.collider = collider
        self.worlds = worlds
        self.tool = tool
        self.carried = carried
        self.tool_objs = [fcl.CollisionObject(g, fcl.Transform()) for g, _ in tool.pieces]
        self._tool_poses = np.asarray([P for _, P in tool.pieces])  # (K, 4, 4) in the flange frame
        self.carried_obj = (
            fcl.CollisionObject(carried.geometry, fcl.Transform()) if carried is not None else None
        )
        self.checks = 0
        self.counter = counter if counter is not None else [0]  # shared across a run's scenes
        arm = collider.arm
        self.lower = np.asarray(arm.lower, dtype=float) - 1e-9
        self.upper = np.asarray(arm.upper, dtype=float) + 1e-9
        # one broad-phase manager for the moving links + tool: a single manager-vs-manager
        # query per state instead of one query per object
        self.robot_manager = fcl.DynamicAABBTreeCollisionManager()
        self.robot_manager.registerObjects([collider.objects[i] for i in collider.moving] + self.tool_objs)
        self.robot_manager.setup()
        # links the tool touches at home are its mounting neighbours, not obstacles
        flange, poses = collider.chain.poses(arm.home_q)
        collider.pose_links(poses)
        for o, P in zip(self.tool_objs, self._tool_poses, strict=True):
            set_pose(o, flange @ P)
        self.tool_links = np.asarray(
            [
                i
                for i in collider.tool_check_links
                if all(
                    fcl.collide(o, collider.objects[i], _REQUEST, fcl.CollisionResult()) == 0
                    for o in self.tool_objs
                )
            ],
            dtype=int,
        )
        pairs = np.asarray(collider.self_pairs, dtype=int).reshape(-1, 2)
        self._pi, self._pj = pairs[:, 0], pairs[:, 1]
        self._pr = collider.sphere_r[self._pi] + collider.sphere_r[self._pj]
        # one bounding sphere per tool piece (each piece is centred on its pose)
        self._tool_r = np.asarray(
            tool.radii if len(tool.radii) == len(tool.pieces) else [piece_radius(g) for g, _ in tool.pieces]
        )
        self._carried_sphere = carried.sphere if carried is not None else (np.zeros(3), float("inf"))
        # the fast path's movers: every link, the tool pieces, the carried part (in this order)
        self.fast = FAST_CHECK
        self.fast_always = False  # the fast path also for short batches (tests)
        n_links, n_tool = len(collider.objects), len(self.tool_objs)
        tool_boxes: Sequence[LocalBox | None] = (
            tool.boxes if len(tool.boxes) == len(tool.pieces) else [None] * len(tool.pieces)
        )
        self._movers: list[fcl.CollisionObject] = [*collider.objects, *self.tool_objs]
        boxes = [*collider.boxes, *tool_boxes]
        if self.carried_obj is not None:
            self._movers.append(self.carried_obj)
            boxes.append(carried.box if carried is not None else None)
        self._boxes = MovingBoxes(boxes)  # with the carried part (when carrying)
        self._boxes_free = MovingBoxes(boxes[: n_links + n_tool])
        self._n_links, self._n_tool = n_links, n_tool
        # movers checked against the world (the reference's robot manager)
        self._robot_movers = np.asarray([*collider.moving, *range(n_links, n_links + n_tool)], dtype=np.intp)
        self._tables: dict[int, tuple[CollisionWorld | None, list[fcl.CollisionObject]]] = {}
        c_loc, r_c = self._carried_sphere
        self._kernel_args = _KernelArgs(
            boxes=_boxes_args(self._boxes),
            boxes_free=_boxes_args(self._boxes_free),
            carried=len(self._movers) - 1,
            robot=self._robot_movers,
            spheres=(
                np.ascontiguousarray(self._pi, dtype=np.intp),
                np.ascontiguousarray(self._pj, dtype=np.intp),
                np.ascontiguousarray(self._pr, dtype=np.float64),
                np.ascontiguousarray(collider.sphere_c, dtype=np.float64).reshape(-1, 3),
                np.ascontiguousarray(collider.sphere_r, dtype=np.float64),
                np.ascontiguousarray(self.tool_links, dtype=np.intp),
                np.ascontiguousarray(self._tool_r, dtype=np.float64),
                n_links,
                np.ascontiguousarray(c_loc, dtype=np.float64),
                float(r_c),
            ),
        )

    # ------------------------------------------------------------------------------------
    def valid(
        self,
        q: FloatArray,
        carrying: bool = False,
        ignore_neighbours: bool = False,
        ignore_static: bool = False,
    ) -> bool:
        q = np.asarray(q, dtype=float)
        if np.any(q < self.lower) or np.any(q > self.upper):
            self.checks += 1
            self.counter[0] += 1
            return False
        flange, poses = self.collider.chain.poses(q)
        return self._check(flange[None], np.asarray(poses)[None], carrying, ignore_neighbours, ignore_static)

    def valid_many(
        self,
        Q: FloatArray,
        carrying: bool = False,
        ignore_neighbours: bool = False,
        ignore_static: bool = False,
    ) -> bool:
        """All configurations (N, J) valid? Checked in bisection order (fails fast)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if len(Q) == 0:
            return True
        if np.any(self.lower > Q) or np.any(self.upper < Q):
            self.checks += 1
            self.counter[0] += 1
            return False
        Q = Q[_van_der_corput(len(Q))]
        chain = self.collider.chain
        if self._use_fast(len(Q)) and chain.rows_independent:
            # the FK chunk by chunk: a batch that fails early needs only its first poses
            return self._check_fast_rows(
                len(Q), lambda s, e: chain.batch_rows(Q, s, e), carrying, ignore_neighbours, ignore_static
            )
        flange, poses = chain.batch(Q)
        return self._check(flange, poses, carrying, ignore_neighbours, ignore_static)

    def segment_valid(self, a: FloatArray, b: FloatArray, step: float, carrying: bool = False) -> bool:
        """Every configuration on a -> b at ``step`` rad (max-norm), ``a`` excluded, ``b`` included."""
        n = max(2, int(np.ceil(float(np.max(np.abs(b - a))) / step)))
        s = np.linspace(0.0, 1.0, n + 1)[1:, None]
        return self.valid_many(a + s * (b - a), carrying=carrying)

    # ------------------------------------------------------------------------------------
    def _check(
        self,
        flange: FloatArray,
        poses: FloatArray,
        carrying: bool,
        ignore_neighbours: bool,
        ignore_static: bool,
    ) -> bool:
        """All configurations valid? (flange (N, 4, 4), link poses (N, L, 4, 4), in the order
        they are decided; counts one check per configuration decided)."""
        if self._use_fast(len(flange)):
            return self._check_fast(flange, poses, carrying, ignore_neighbours, ignore_static)
        return self._check_reference(flange, poses, carrying, ignore_neighbours, ignore_static)

    def _use_fast(self, n: int) -> bool:
        """Whether a batch of ``n`` configurations takes the fast path (same verdicts): a
        batch shorter than ``FAST_MIN_BATCH`` is cheaper the plain way."""
        return self.fast and (n >= FAST_MIN_BATCH or self.fast_always)

    def _check_fast(
        self,
        flange: FloatArray,
        poses: FloatArray,
        carrying: bool,
        ignore_neighbours: bool,
        ignore_static: bool,
    ) -> bool:
        """:meth:`_check_reference`'s verdict and check count, with the narrow phase only on
        the pairs whose bounds overlap (:mod:`planning_core.motion.scene_fast`,
        :mod:`planning_core.motion.scene_kernels`). The batch is pre-tested in growing chunks:
        an invalid batch is usually decided within its first few configurations (bisection
        order), and the rest need no bounds (nor, from ``valid_many``, FK) then."""
        return self._check_fast_rows(
            len(flange), lambda s, e: (flange[s:e], poses[s:e]), carrying, ignore_neighbours, ignore_static
        )

    def _check_fast_rows(
        self,
        n: int,
        rows: Callable[[int, int], tuple[FloatArray, FloatArray]],
        carrying: bool,
        ignore_neighbours: bool,
        ignore_static: bool,
    ) -> bool:
        """:meth:`_check_fast` of ``n`` configurations whose (flange, link poses) ``rows(s, e)``
        gives chunk by chunk."""
        w = self.worlds
        carry = carrying and self.carried_obj is not None and self.carried is not None
        carried_world = w.for_carried(ignore_neighbours, ignore_static) if carry else None
        s, size = 0, FAST_FIRST_CHUNK
        while s < n:
            e = min(n, s + size)
            flange, poses = rows(s, e)
            if not self._chunk_valid(flange, poses, carried_world):
                return False
            s, size = e, size * FAST_CHUNK_GROWTH
        return True

    def _chunk_valid(
        self, flange: FloatArray, poses: FloatArray, carried_world: CollisionWorld | None
    ) -> bool:
        """One chunk of :meth:`_check_fast` (``carried_world``: None when not carrying): the
        movers posed in numpy (these poses go to fcl), the candidate pairs from the compiled
        pre-test (:mod:`.scene_kernels`; the numpy one of :mod:`.scene_fast` where the kernel
        leaves a sphere test to it, or with ``KERNEL_PRETEST`` off), then fcl on those pairs."""
        movers_T, tool_T, carried_T = self._mover_poses(flange, poses, carried_world)
        pairs = self._kernel_pairs(movers_T, carried_world) if KERNEL_PRETEST else None
        if pairs is None:
            pairs = self._numpy_pairs(movers_T, poses, tool_T, carried_T, carried_world)
        table = self._table(carried_world)
        starts, a_all, b_all, pose_starts, pose_ids = pairs
        for j in range(len(flange)):
            self.checks += 1
            self.counter[0] += 1
            s, e = starts[j], starts[j + 1]
            if s == e:
                continue
            Tj = movers_T[j]
            for m in pose_ids[pose_starts[j] : pose_starts[j + 1]]:
                set_pose(table[m], Tj[m])
            for i in range(s, e):
                if _collide(table[a_all[i]], table[b_all[i]]):
                    return False
        return True

    def _mover_poses(
        self, flange: FloatArray, poses: FloatArray, carried_world: CollisionWorld | None
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """The movers' poses (N, M, 4, 4): links, tool pieces, the carried part when carrying
        (``carried_world`` not None), in numpy as the reference computes them (fcl gets these);
        and the tool's (N, K, 4, 4) and carried part's (N, 4, 4) alone."""
        tool_T = np.einsum("nij,kjl->nkil", flange, self._tool_poses)  # (N, K, 4, 4)
        parts = [poses, tool_T]
        carried_T = None
        if carried_world is not None:
            assert self.carried is not None
            carried_T = flange @ self.carried.in_flange
            parts.append(carried_T[:, None])
        return np.concatenate(parts, axis=1), tool_T, carried_T

    def _table(self, carried_world: CollisionWorld | None) -> list[fcl.CollisionObject]:
        """The objects the pair indices refer to: the movers (with the carried part when
        carrying), the world's objects, the carried part's world's (cached per world)."""
        key = id(carried_world)
        hit = self._tables.get(key)
        if hit is not None and hit[0] is carried_world:
            return hit[1]
        m_all = len(self._movers) if carried_world is not None else self._n_links + self._n_tool
        table = list(self._movers[:m_all]) + self.worlds.world.objects
        if carried_world is not None:
            table += carried_world.objects
        self._tables[key] = (carried_world, table)
        return table

    def _kernel_pairs(self, movers_T: FloatArray, carried_world: CollisionWorld | None) -> _Pairs | None:
        """:func:`scene_kernels.chunk_pairs` on the chunk; None where it leaves the chunk to
        numpy (a sphere distance at its threshold, within rounding)."""
        k = self._kernel_args
        w = _index_args(self.worlds.world.index)
        if carried_world is not None:
            boxes, carried, c = k.boxes, k.carried, _index_args(carried_world.index)
        else:
            boxes, carried, c = k.boxes_free, -1, _NO_INDEX
        starts, first, second, pose_starts, pose_ids, ambiguous = scene_kernels.chunk_pairs(
            movers_T,
            *boxes,
            KDOP_AXES,
            BOUNDS_EPS_M,
            k.robot,
            *w,
            carried,
            *c,
            *k.spheres,
            scene_kernels.SPHERE_TOL_M,
        )
        if ambiguous:
            return None
        return starts.tolist(), first.tolist(), second.tolist(), pose_starts.tolist(), pose_ids.tolist()

    def _numpy_pairs(
        self,
        movers_T: FloatArray,
        poses: FloatArray,
        tool_T: FloatArray,
        carried_T: FloatArray | None,
        carried_world: CollisionWorld | None,
    ) -> _Pairs:
        """The numpy pre-test (:mod:`.scene_fast`, the reference of the kernel): the pairs of
        :meth:`_kernel_pairs`, from the same poses."""
        col = self.collider
        n = len(movers_T)
        n_links = self._n_links
        centres = np.einsum("nlij,lj->nli", poses[:, :, :3, :3], col.sphere_c) + poses[:, :, :3, 3]
        m_all = movers_T.shape[1]
        boxes = self._boxes if carried_world is not None else self._boxes_free
        lo, hi, box_c, box_R = boxes.bounds(movers_T)
        # candidate pairs (configuration, first object, second object) over a table of the
        # movers followed by the world's objects (and the carried part's world's); every
        # category keeps the reference's argument order
        world = self.worlds.world
        rm = self._robot_movers
        k, mi, wi = world.index.query_swept(lo[:, rm], hi[:, rm])
        cfg = [k]
        first = [rm[mi]]
        second = [wi + m_all]
        # mover-mover pairs: the reference's sphere pre-tests, then the bounds and the boxes
        # on the few left (one pass for the three kinds)
        mk: list[IntArray] = []
        ma: list[IntArray] = []
        mb: list[IntArray] = []
        if len(self._pi):
            pi, pj = self._pi, self._pj
            k, p = np.nonzero(np.linalg.norm(centres[:, pi] - centres[:, pj], axis=2) <= self._pr)
            mk.append(k)
            ma.append(pi[p])
            mb.append(pj[p])
        links = self.tool_links
        if len(links):
            c_tool = tool_T[:, :, :3, 3]  # (N, K, 3)
            k, li, ti = np.nonzero(
                np.linalg.norm(centres[:, links][:, :, None] - c_tool[:, None], axis=3)
                <= col.sphere_r[links][:, None] + self._tool_r[None]
            )  # (N, L, K)
            mk.append(k)
            ma.append(ti + n_links)
            mb.append(links[li])
        if carried_world is not None:
            assert carried_T is not None
            c = m_all - 1
            off = m_all + len(world.objects)
            k, _, wj = carried_world.index.query_swept(lo[:, c : c + 1], hi[:, c : c + 1])
            cfg.append(k)
            first.append(wj + off)  # the world's object first, as in the manager's callback
            second.append(np.full(len(k), c, dtype=np.intp))
            if len(links):
                c_loc, r_c = self._carried_sphere
                c_car = np.einsum("nij,j->ni", carried_T[:, :3, :3], c_loc) + carried_T[:, :3, 3]
                k, li = np.nonzero(
                    np.linalg.norm(centres[:, links] - c_car[:, None], axis=2) <= col.sphere_r[links] + r_c
                )
                mk.append(k)
                ma.append(np.full(len(k), c, dtype=np.intp))
                mb.append(links[li])
        if mk:
            k, a, b = np.concatenate(mk), np.concatenate(ma), np.concatenate(mb)
            keep = overlap(lo[k, a], hi[k, a], lo[k, b], hi[k, b])
            keep[keep] = ~boxes.separated(box_c, box_R, k[keep], a[keep], b[keep])
            cfg.append(k[keep])
            first.append(a[keep])
            second.append(b[keep])
        k_all = np.concatenate(cfg)
        order = np.argsort(k_all, kind="stable")
        a_all = np.concatenate(first)[order].tolist()
        b_all = np.concatenate(second)[order].tolist()
        starts = np.searchsorted(k_all[order], np.arange(n + 1)).tolist()
        pose_starts, pose_ids = [0], []
        for j in range(n):
            s, e = starts[j], starts[j + 1]
            pose_ids += sorted({x for x in (*a_all[s:e], *b_all[s:e]) if x < m_all})
            pose_starts.append(len(pose_ids))
        return starts, a_all, b_all, pose_starts, pose_ids

    def _check_reference(
        self,
        flange: FloatArray,
        poses: FloatArray,
        carrying: bool,
        ignore_neighbours: bool,
        ignore_static: bool,
    ) -> bool:
        """The plain check: every moving object posed, fcl's broad phase with one Python
        callback per overlapping pair (kept as the fast path's reference)."""
        col = self.collider
        objs = col.objects
        w = self.worlds
        n = len(flange)
        tool_T = np.einsum("nij,kjl->nkil", flange, self._tool_poses)  # (N, K, 4, 4)
        centres = np.einsum("nlij,lj->nli", poses[:, :, :3, :3], col.sphere_c) + poses[:, :, :3, 3]
        # bounding-sphere pre-tests, vectorised over the batch
        self_hit = (
            np.linalg.norm(centres[:, self._pi] - centres[:, self._pj], axis=2) <= self._pr
            if len(self._pi)
            else np.zeros((n, 0), dtype=bool)
        )
        links = self.tool_links
        c_tool = tool_T[:, :, :3, 3]  # (N, K, 3)
        tool_near = (
            np.linalg.norm(centres[:, links][:, :, None] - c_tool[:, None], axis=3)
            <= col.sphere_r[links][:, None] + self._tool_r[None]
        )  # (N, L, K)
        carry = carrying and self.carried_obj is not None and self.carried is not None
        if carry:
            assert self.carried is not None
            carried_T = flange @ self.carried.in_flange
            c_loc, r_c = self._carried_sphere
            c_car = np.einsum("nij,j->ni", carried_T[:, :3, :3], c_loc) + carried_T[:, :3, 3]
            carried_near = (
                np.linalg.norm(centres[:, links] - c_car[:, None], axis=2) <= col.sphere_r[links] + r_c
            )
            carried_world = w.for_carried(ignore_neighbours, ignore_static)
        for k in range(n):
            self.checks += 1
            self.counter[0] += 1
            col.pose_links(poses[k])
            for o, Tk in zip(self.tool_objs, tool_T[k], strict=True):
                set_pose(o, Tk)
            self.robot_manager.update()
            data = _HitData()
            self.robot_manager.collide(w.world.manager, data, _first_hit)
            if data.hit:
                return False
            for p in np.flatnonzero(self_hit[k]):
                if fcl.collide(objs[self._pi[p]], objs[self._pj[p]], _REQUEST, fcl.CollisionResult()) > 0:
                    return False
            for li_pos, ti in zip(*np.nonzero(tool_near[k]), strict=True):
                if fcl.collide(self.tool_objs[ti], objs[links[li_pos]], _REQUEST, fcl.CollisionResult()) > 0:
                    return False
            if carry:
                o = self.carried_obj
                assert o is not None
                set_pose(o, carried_T[k])
                if carried_world.collides(o):
                    return False
                for li in links[carried_near[k]]:
                    if fcl.collide(o, objs[li], _REQUEST, fcl.CollisionResult()) > 0:
                        return False
        return True
