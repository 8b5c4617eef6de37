"""Robot models loaded from URDF: kinematic chain, limits, link collision hulls and an IK solver.

A :class:`RobotModel` is independent of where the arm stands in the cell; everything is in
the robot's base-link frame (metres, radians). Models are cached per (URDF file, scale,
base link, tip link), since loading meshes and building hulls takes 0.05-0.3 s.

Collision geometry: one ``fcl.Convex`` per link, the convex hull of all the link's URDF
collision elements. Hulls rather than BVH surfaces because (a) they are conservative (a
link can never be *inside* an obstacle unnoticed, which a BVH surface misses), (b) fcl's
GJK on hulls is several times faster than BVH-BVH, especially for distance queries, and (c)
the rtb-data collision meshes are coarse, near-convex link shells (the KR16's are convex
already: 3332 triangles in 7 links; the IRB140's 19656 triangles become 2974 hull faces).

IK backends, chosen per model at load time (``ik_backend``):

* ``analytic``: closed form (``analytic_ik``) for 6R chains with a planar arm and a spherical
  wrist (exact, e.g. the KR16) or within 1 cm of that layout (polished by DLS, e.g. the
  built-in IRB140). Deterministic; all branches.
* ``trac-ik``: TRAC-IK via ``pytracik`` (URDF in the base-link frame) for any other chain.
* ``numpy-dls``: batched damped least squares (``kinematics.dls_ik``) if no TRAC-IK solver
  can be built for the chain.

Every returned solution is checked by FK (position < 1 mm, rotation < 1e-3 rad) and limits.
"""

from __future__ import annotations

import io
import logging
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import fcl
import numpy as np
import trimesh
import yourdfpy

from planning_core.cell.analytic_ik import AnalyticIK, build_analytic_ik
from planning_core.cell.kinematics import ChainStep, chain_frames, dls_ik, rotation_error
from planning_core.cell.urdf_builtin import UrdfSource, resolve_urdf
from planning_core.errors import InputError
from planning_core.rotations import quat_xyzw

log = logging.getLogger(__name__)

IK_TIMEOUT_S = 0.005
IK_EPS = 1e-6
FK_POS_TOL_M = 1e-3
FK_ROT_TOL_RAD = 1e-3
NEAR_SELF_TEST_MIN = 0.9


def _origin_matrix(origin: np.ndarray | None) -> np.ndarray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def convex_geometry(mesh: trimesh.Trimesh) -> fcl.Convex:
    """fcl convex shape of a mesh's convex hull (outward faces)."""
    hull = mesh.convex_hull
    faces = np.hstack([np.full((len(hull.faces), 1), 3), hull.faces]).ravel()
    return fcl.Convex(np.asarray(hull.vertices, dtype=float), len(hull.faces), faces)


@dataclass
class RobotModel:
    """A serial arm from URDF, in its base-link frame.

    ``steps`` is the base -> tip joint path; ``collision_links`` the chain links that carry
    collision geometry, with ``collision_frame_index`` their index into :meth:`frames`
    output, ``collision_meshes`` the merged link meshes (link frame) and
    ``collision_geometries`` their convex hulls as fcl shapes.
    """

    source: UrdfSource
    base_link: str
    tip_link: str
    steps: list[ChainStep]
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    collision_links: list[str]
    collision_frame_index: list[int]
    collision_meshes: list[trimesh.Trimesh]
    collision_geometries: list[fcl.Convex]
    load_time_s: float = 0.0
    ik_backend: str = "trac-ik"
    _tracik: object | None = field(default=None, repr=False)
    _analytic: AnalyticIK | None = field(default=None, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def max_reach_m(self) -> float:
        """Upper bound of the tip's distance from the base origin (sum of joint offsets)."""
        reach = sum(float(np.linalg.norm(s.origin[:3, 3])) for s in self.steps)
        for s in self.steps:
            if s.kind == "prismatic" and s.q_index >= 0:
                reach += float(max(abs(self.lower[s.q_index]), abs(self.upper[s.q_index])))
        return reach

    # ---- forward kinematics -------------------------------------------------------------
    def frames(self, q: np.ndarray) -> np.ndarray:
        """All chain link frames (N, S+1, 4, 4) for q (N, J), base-link frame."""
        return chain_frames(self.steps, np.atleast_2d(np.asarray(q, dtype=float)))

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tip pose(s): (4, 4) for q (J,), (N, 4, 4) for q (N, J); base-link frame."""
        qa = np.asarray(q, dtype=float)
        T = self.frames(qa)[:, -1]
        return T[0] if qa.ndim == 1 else T

    def link_frames(self, q: np.ndarray) -> np.ndarray:
        """Frames of the collision links: (N, L, 4, 4) for q (N, J), base-link frame."""
        return self.frames(q)[:, self.collision_frame_index]

    # ---- inverse kinematics -------------------------------------------------------------
    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def _tracik_solve(self, target: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        import pytracik

        x, y, z = target[:3, 3]
        qx, qy, qz, qw = quat_xyzw(target[:3, :3])
        with self._lock:  # the solver object is not re-entrant
            out = np.asarray(
                pytracik.ik(self._tracik, np.asarray(seed, dtype=float), x, y, z, qx, qy, qz, qw)
            )
        if out.size < 1 + self.n_joints or out[0] <= 0:
            return None
        return np.asarray(out[1 : 1 + self.n_joints], dtype=float)

    @property
    def has_analytic_ik(self) -> bool:
        return self._analytic is not None

    @property
    def analytic_is_exact(self) -> bool:
        return self._analytic is not None and self._analytic.exact

    def analytic_has_branches(self, target: np.ndarray) -> bool:
        """Whether the (idealised) closed form finds any branch at all: False means out of reach."""
        return self._analytic is not None and bool(self._analytic.solve(target))

    def nearest_equivalent(self, Q: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Per joint, the ``q + 2 pi k`` (|k| <= 2) within limits closest to ``seed``; rows (N, J)."""
        ks = np.arange(-2, 3) * 2 * np.pi
        cand = Q[:, :, None] + ks[None, None, :]  # (N, J, 5)
        inside = (cand >= self.lower[None, :, None] - 1e-9) & (cand <= self.upper[None, :, None] + 1e-9)
        dist = np.where(inside, np.abs(cand - seed[None, :, None]), np.inf)
        best = np.argmin(dist, axis=2)
        out = np.take_along_axis(cand, best[:, :, None], axis=2)[:, :, 0]
        # joints with no equivalent inside the limits keep their value (and fail the limit check)
        none_inside = ~inside.any(axis=2)
        out[none_inside] = Q[none_inside]
        return out

    def _verified(self, Q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Rows of Q within the limits whose FK matches ``target`` (1 mm, 1e-3 rad)."""
        if len(Q) == 0:
            return Q
        T = self.fk(Q)
        pos = np.linalg.norm(T[:, :3, 3] - target[:3, 3], axis=1)
        rot = rotation_error(T[:, :3, :3], np.broadcast_to(target[:3, :3], T[:, :3, :3].shape))
        lim = np.all((self.lower - 1e-9 <= Q) & (self.upper + 1e-9 >= Q), axis=1)
        return Q[(pos < FK_POS_TOL_M) & (rot < FK_ROT_TOL_RAD) & lim]

    def analytic_solutions(self, target: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """All closed-form solutions (M, J) for a base-frame tip ``target``, each joint moved to
        its 2 pi equivalent nearest ``seed``, verified by FK and within limits."""
        if self._analytic is None:
            raise RuntimeError("this robot has no closed-form IK")
        sols = self._analytic.solve(target)
        if not sols:
            return np.zeros((0, self.n_joints))
        Q = self.nearest_equivalent(np.asarray(sols), seed)
        if not self._analytic.exact:
            # Branches of the idealised layout are within millimetres: polish the ones (nearly)
            # inside the limits by damped least squares (deterministic).
            near = np.all((self.lower - 0.05 <= Q) & (self.upper + 0.05 >= Q), axis=1)
            Q = Q[near]
            if len(Q) == 0:
                return Q
            Q, _ok = dls_ik(
                self.steps,
                self.n_joints,
                target,
                Q,
                self.lower,
                self.upper,
                iterations=12,
                pos_tol=1e-7,
                rot_tol=1e-7,
            )
            Q = self.nearest_equivalent(Q, seed)
        Q = self._verified(Q, target)
        if len(Q) > 1:
            # polished branches can converge onto the same solution: keep one of each
            keep = [0]
            for i in range(1, len(Q)):
                if np.min(np.linalg.norm(Q[keep] - Q[i], axis=1)) > 1e-6:
                    keep.append(i)
            Q = Q[keep]
        return Q

    def ik_candidates(self, target: np.ndarray, seeds: np.ndarray) -> list[np.ndarray]:
        """Solutions (within limits, FK-verified) for a base-frame tip ``target`` from each seed."""
        found: list[np.ndarray] = []
        if self._tracik is not None:
            for s in seeds:
                q = self._tracik_solve(target, s)
                if q is not None:
                    found.append(q)
        else:
            qs, ok = dls_ik(self.steps, self.n_joints, target, seeds, self.lower, self.upper)
            found.extend(qs[ok])
        if not found:
            return []
        Q = np.clip(np.asarray(found), self.lower, self.upper)
        return list(self._verified(Q, target))


def _link_mesh(link: yourdfpy.Link) -> trimesh.Trimesh | None:
    """Merge a yourdfpy link's collision elements into one mesh in the link frame."""
    parts: list[trimesh.Trimesh] = []
    for col in getattr(link, "collisions", []) or []:
        g = col.geometry
        T = _origin_matrix(col.origin)
        m: trimesh.Trimesh | None = None
        if g.mesh is not None:
            try:
                loaded = trimesh.load(g.mesh.filename, force="mesh")
            except Exception as exc:
                raise InputError(
                    f"cannot load collision mesh {g.mesh.filename!r}: {exc}",
                    code="bad-urdf",
                    file=str(g.mesh.filename),
                ) from exc
            m = loaded if isinstance(loaded, trimesh.Trimesh) else None
            if m is not None and g.mesh.scale is not None:
                sc = np.broadcast_to(np.asarray(g.mesh.scale, dtype=float), (3,))
                if not np.allclose(sc, 1.0):
                    m = m.copy()
                    m.apply_transform(np.diag([*sc, 1.0]))
        elif g.box is not None:
            m = trimesh.creation.box(extents=np.asarray(g.box.size, dtype=float))
        elif g.cylinder is not None:
            m = trimesh.creation.cylinder(radius=float(g.cylinder.radius), height=float(g.cylinder.length))
        elif g.sphere is not None:
            m = trimesh.creation.icosphere(subdivisions=2, radius=float(g.sphere.radius))
        if m is None or len(m.faces) == 0:
            continue
        m = m.copy()
        m.apply_transform(T)
        parts.append(m)
    if not parts:
        return None
    merged = trimesh.util.concatenate(parts)
    return merged if isinstance(merged, trimesh.Trimesh) else None


_CACHE: dict[tuple[str, float, str | None, str | None], RobotModel] = {}
_CACHE_LOCK = threading.Lock()


def load_robot(
    spec: str, base_link: str | None = None, tip_link: str | None = None, field: str | None = None
) -> RobotModel:
    """Load (or fetch from the cache) the robot ``spec`` (``builtin:<name>`` or a URDF path).

    Raises :class:`InputError` naming ``field`` for a missing or unparsable URDF, an unknown
    base/tip link, a chain without actuated joints, or inconsistent joint limits.
    """
    src = resolve_urdf(spec, field=field)
    # the file's mtime is part of the key so an edited URDF is reloaded
    key = (f"{src.path}@{src.path.stat().st_mtime_ns}", src.scale, base_link, tip_link)
    with _CACHE_LOCK:
        if key in _CACHE:
            return _CACHE[key]
    model = _build_robot(src, base_link, tip_link, field)
    with _CACHE_LOCK:
        _CACHE.setdefault(key, model)
        return _CACHE[key]


def _parse_urdf(src: UrdfSource, field: str | None) -> Any:
    """The URDF's robot description (no meshes loaded: the chain's are read per link)."""
    try:
        urdf = yourdfpy.URDF.load(
            io.StringIO(src.xml),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            filename_handler=lambda fname: fname,
        )
    except Exception as exc:
        raise InputError(
            f"cannot parse URDF: {exc}", code="bad-urdf", file=str(src.path), field=field
        ) from exc
    return urdf.robot


def _chain_path(
    robot: Any, src: UrdfSource, base_link: str | None, tip_link: str | None, field: str | None
) -> tuple[str, str, list[Any], dict[str, Any]]:
    """Base and tip links (given, or the URDF's root and the source's / deepest tip) and the
    joints from base to tip."""
    file = str(src.path)
    links = {lk.name: lk for lk in robot.links}
    child_joint = {j.child: j for j in robot.joints}
    roots = [name for name in links if name not in child_joint]
    if base_link is None and len(roots) != 1:
        raise InputError(
            f"URDF has {len(roots)} root links {roots}: set base_link",
            code="bad-urdf",
            file=file,
            field=field,
        )
    base = base_link or roots[0]
    if base not in links:
        raise InputError(
            f"base link {base!r} is not in the URDF (links: {sorted(links)})",
            code="bad-urdf",
            file=file,
            field=field,
        )
    tip = tip_link or src.default_tip
    if tip is None or tip not in links:
        if tip_link is not None or (src.default_tip is not None and tip is not None):
            raise InputError(
                f"tip link {tip!r} is not in the URDF (links: {sorted(links)})",
                code="bad-urdf",
                file=file,
                field=field,
            )
        tip = _deepest_link(links, child_joint, base)
    # Walk tip -> base through parent joints.
    path: list[Any] = []
    cur = tip
    while cur != base:
        j = child_joint.get(cur)
        if j is None:
            raise InputError(
                f"tip link {tip!r} is not below base link {base!r} in the URDF",
                code="bad-urdf",
                file=file,
                field=field,
            )
        path.append(j)
        cur = j.parent
    path.reverse()
    return base, tip, path, links


def _joint_limits(j: Any, kind: str, file: str, field: str | None) -> tuple[float, float, float]:
    """(lower, upper, velocity) of an actuated joint, checked (radians or metres, per second)."""
    lim = j.limit
    if kind == "continuous":
        lo, hi = -2 * np.pi, 2 * np.pi
    else:
        if lim is None or lim.lower is None or lim.upper is None:
            raise InputError(
                f"joint {j.name!r} has no position limits", code="joint-limits", file=file, field=field
            )
        lo, hi = float(lim.lower), float(lim.upper)
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
        raise InputError(
            f"joint {j.name!r} has inconsistent limits lower={lo} upper={hi}",
            code="joint-limits",
            file=file,
            field=field,
        )
    v = float(lim.velocity) if lim is not None and lim.velocity else 0.0
    if not np.isfinite(v) or v < 0:
        raise InputError(
            f"joint {j.name!r} has velocity limit {v}", code="joint-limits", file=file, field=field
        )
    return lo, hi, v


def _chain_steps(
    path: list[Any], file: str, field: str | None
) -> tuple[list[ChainStep], list[str], list[float], list[float], list[float]]:
    """The chain's steps and its actuated joints' names, lower / upper limits and speeds."""
    steps: list[ChainStep] = []
    names: list[str] = []
    lower: list[float] = []
    upper: list[float] = []
    vel: list[float] = []
    for j in path:
        kind = str(j.type)
        if kind == "floating" or kind == "planar":
            raise InputError(
                f"joint {j.name!r} of type {kind!r} is not supported", code="bad-urdf", file=file, field=field
            )
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0.0, 0.0], dtype=float)
        nrm = np.linalg.norm(axis)
        if kind != "fixed" and nrm < 1e-9:
            raise InputError(f"joint {j.name!r} has a zero axis", code="bad-urdf", file=file, field=field)
        axis = axis / (nrm if nrm > 0 else 1.0)
        qi = -1
        if kind != "fixed":
            qi = len(names)
            names.append(j.name)
            lo, hi, v = _joint_limits(j, kind, file, field)
            lower.append(lo)
            upper.append(hi)
            vel.append(v)
        steps.append(ChainStep(j.name, j.child, _origin_matrix(j.origin), axis, qi, kind))
    return steps, names, lower, upper, vel


def _build_robot(
    src: UrdfSource, base_link: str | None, tip_link: str | None, field: str | None
) -> RobotModel:
    t0 = time.perf_counter()
    file = str(src.path)
    robot = _parse_urdf(src, field)
    base, tip, path, links = _chain_path(robot, src, base_link, tip_link, field)
    steps, names, lower, upper, vel = _chain_steps(path, file, field)
    if not names:
        raise InputError(
            f"no actuated joints between {base!r} and {tip!r}", code="bad-urdf", file=file, field=field
        )

    chain_links = [base, *(st.child_link for st in steps)]
    col_links: list[str] = []
    col_index: list[int] = []
    meshes: list[trimesh.Trimesh] = []
    for idx, name in enumerate(chain_links):
        m = _link_mesh(links[name])
        if m is None:
            continue
        col_links.append(name)
        col_index.append(idx)
        meshes.append(m)
    geoms = [convex_geometry(m) for m in meshes]

    model = RobotModel(
        source=src,
        base_link=base,
        tip_link=tip,
        steps=steps,
        joint_names=names,
        lower=np.asarray(lower),
        upper=np.asarray(upper),
        velocity=np.asarray(vel),
        collision_links=col_links,
        collision_frame_index=col_index,
        collision_meshes=meshes,
        collision_geometries=geoms,
    )
    model._tracik = _make_tracik(src, base, tip, model.n_joints)
    model._analytic = build_analytic_ik(steps, model.n_joints, model.lower, model.upper)
    if model._analytic is not None and not model._analytic.exact and not _near_layout_self_test(model):
        model._analytic = None
    if model._analytic is not None:
        model.ik_backend = "analytic"
    else:
        model.ik_backend = "trac-ik" if model._tracik is not None else "numpy-dls"
    model.load_time_s = time.perf_counter() - t0
    log.info(
        "loaded robot %s (%s -> %s, %d joints, %d collision links, %d hull faces) in %.3f s, IK %s",
        src.spec,
        base,
        tip,
        model.n_joints,
        len(col_links),
        sum(len(m.convex_hull.faces) for m in meshes),
        model.load_time_s,
        model.ik_backend,
    )
    return model


def _near_layout_self_test(model: RobotModel, samples: int = 40) -> bool:
    """Does the polished near-closed-form IK recover random configurations? (deterministic)"""
    rng = np.random.default_rng(2024)
    lo = np.maximum(model.lower, -np.pi)
    hi = np.minimum(model.upper, np.pi)
    qs = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), size=(samples, model.n_joints))
    T = model.fk(qs)
    misses = 0
    for q, Tq in zip(qs, T, strict=True):
        Q = model.analytic_solutions(Tq, q)
        if len(Q) == 0 or np.min(np.linalg.norm(Q - q, axis=1)) > 1e-3:
            misses += 1
    # Near singular wrists the idealised branches can be too far off to polish; ArmModel.ik then
    # falls back to TRAC-IK. Use the closed form only if that is rare.
    rate = 1.0 - misses / samples
    if rate < NEAR_SELF_TEST_MIN:
        log.info(
            "near closed-form IK of %s recovers %.0f %% in its self-test; using TRAC-IK",
            model.source.spec,
            100 * rate,
        )
        return False
    return True


def _deepest_link(links: dict[str, yourdfpy.Link], child_joint: dict[str, yourdfpy.Joint], base: str) -> str:
    """The link farthest (in joints) below ``base``: the default tip when none is given."""
    best, best_depth = base, 0
    for name in links:
        depth, cur = 0, name
        while cur != base and cur in child_joint:
            cur = child_joint[cur].parent
            depth += 1
        if cur == base and depth > best_depth:
            best, best_depth = name, depth
    return best


def _kdl_xml(xml: str, base: str) -> str:
    """The URDF for KDL: without an inertia on the chain root (KDL warns about it on stdout)."""
    root = ET.fromstring(xml)
    for link in root.iter("link"):
        if link.get("name") == base:
            for inertial in link.findall("inertial"):
                link.remove(inertial)
    return ET.tostring(root, encoding="unicode")


def _make_tracik(src: UrdfSource, base: str, tip: str, n_joints: int) -> object | None:
    """A TRAC-IK solver for base -> tip, or None (then IK falls back to numpy DLS)."""
    try:
        import pytracik

        solver = pytracik.TRAC_IK(
            base, tip, _kdl_xml(src.xml, base), IK_TIMEOUT_S, IK_EPS, pytracik.SolveType.Speed
        )
        if int(pytracik.get_num_joints(solver)) != n_joints:
            log.warning("TRAC-IK chain of %s has a different joint count; using numpy DLS IK", src.spec)
            return None
        return solver
    except Exception as exc:
        log.warning("TRAC-IK could not build a solver for %s (%s); using numpy DLS IK", src.spec, exc)
        return None
