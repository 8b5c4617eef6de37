"""Grasp candidates per tool, behind a :class:`GraspSampler` protocol.

Grasp frame (cell frame, metres): a grasp is the 4x4 *TCP pose* at which the tool holds
the part. Its +z axis is the **approach** direction (the tool moves along +z to reach the
grasp, and backs off along -z); for the parallel gripper its +x axis is the closing axis
(the line between the two finger contacts).

Analytic samplers (the paper uses GraspGen, a learned GPU model; a learned sampler can
replace :class:`AnalyticGraspSampler` by implementing the protocol):

* parallel gripper: antipodal pairs; a surface point p with outward normal n, a ray from p
  along -n to the opposite surface q with normal n_q, ``n . n_q <= -cos(cone)`` and the
  width |p - q| within the finger opening range; the approach is perpendicular to the
  closing axis, as close as possible to the reverse removal direction (the tool comes from
  the side the part leaves toward), rotated about the closing axis for alternatives; on an
  open or inconsistently wound mesh (exported CAD shells) the search runs on the convex hull
  and keeps pairs whose two contacts lie on the real surface;
* suction: flat-patch seals; a point whose tangent plane coincides with the surface on a
  ring of the cup's radius (rays along -n land within ``suction_flatness_m``), normal facing
  out of the product (toward the removal direction), approach = -n;
* driver: coaxial approach onto the fastener head, approach = fastener axis (head -> tip),
  TCP at the head centre, rotated about the axis; only when the head fits the largest
  socket of the set (``max_opening_m``, across corners; a driver with a library gets the
  opening of the fitting chosen for the head, ``MotionContext.grasp_config``).

Every returned grasp has its tool geometry collision-free against ``obstacles`` (the
remaining parts and the cell's static objects).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Tool
from planning_core.cell.config import ToolConfig
from planning_core.motion.scene import CollisionWorld, ToolSpec

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Grasp:
    tcp: FloatArray  # 4x4 TCP pose, cell frame; +z = approach
    tool: Tool
    width_m: float  # finger opening / cup diameter / head diameter
    score: float  # higher is better


@dataclass(frozen=True)
class GraspTarget:
    """What a sampler needs to know about the part (cell frame)."""

    index: int
    name: str
    tool: Tool
    removal_dir: FloatArray  # unit vector the part leaves along
    fastener_axis: FloatArray | None = None  # head -> tip, for fasteners
    head_point: FloatArray | None = None
    head_radius: float = 0.0


class GraspSampler(Protocol):
    def sample(
        self,
        part: GraspTarget,
        mesh: trimesh.Trimesh,
        obstacles: list[CollisionWorld],
        tool: tuple[ToolConfig, ToolSpec],
        rng: np.random.Generator,
        k: int,
    ) -> list[Grasp]:
        """Up to ``k`` collision-free grasps, best first (mesh and obstacles in the cell frame)."""
        ...


def frame_from_z(z: FloatArray, x_hint: FloatArray, origin: FloatArray) -> FloatArray:
    """4x4 pose with +z along ``z`` and +x as close as possible to ``x_hint``."""
    z = z / np.linalg.norm(z)
    x = x_hint - (x_hint @ z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [1.0, 0.0, 0.0])
        if np.linalg.norm(x) < 1e-6:
            x = np.cross(z, [0.0, 1.0, 0.0])
    x = x / np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, origin
    return T


def _rotate(v: FloatArray, axis: FloatArray, angle: float) -> FloatArray:
    """Rodrigues rotation of ``v`` about unit ``axis``."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1 - c)


# Batched forms of the two functions above, over the rows of (N, 3) arrays: one numpy call per
# candidate set instead of several per candidate. Each row is bit-identical to the 1-D
# function (tests/motion/test_motion_grasp_batches.py): np.vecdot runs, per row, the same dot
# kernel as 1-D ``a @ b`` and ``np.linalg.norm`` (einsum or ``(a * b).sum(1)`` may sum in
# another order and differ in the last bit); the rest is element-wise.


def _dots(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise ``a[i] @ b[i]`` (either may be a single 3-vector)."""
    return np.asarray(np.vecdot(a, b), dtype=float)


def _norms(v: FloatArray) -> FloatArray:
    """Row-wise ``np.linalg.norm(v[i])`` (which is sqrt(v . v) for a vector)."""
    return np.sqrt(_dots(v, v))


def frames_from_z(z: FloatArray, x_hint: FloatArray, origin: FloatArray) -> FloatArray:
    """(N, 4, 4) poses, pose i equal to ``frame_from_z(z[i], x_hint[i], origin[i])``
    (``x_hint`` and ``origin`` may be single 3-vectors)."""
    z = z / _norms(z)[:, None]
    x = x_hint - _dots(x_hint, z)[:, None] * z
    # x_hint along z: frame_from_z's fallbacks, on those rows only
    bad = np.flatnonzero(_norms(x) < 1e-6)
    if len(bad):
        xb = np.cross(z[bad], [1.0, 0.0, 0.0])
        again = _norms(xb) < 1e-6
        xb[again] = np.cross(z[bad][again], [0.0, 1.0, 0.0])
        x[bad] = xb
    x = x / _norms(x)[:, None]
    T = np.zeros((len(z), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, np.cross(z, x), z, origin
    T[:, 3, 3] = 1.0
    return T


def _rotate_rows(v: FloatArray, axis: FloatArray, angle: float) -> FloatArray:
    """``_rotate(v[i], axis[i], angle)`` for every row, one angle for all (``axis`` may be a
    single 3-vector)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * _dots(axis, v)[:, None] * (1 - c)


def sample_surface(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """``n`` area-weighted surface points and their face normals (seeded)."""
    areas = np.asarray(mesh.area_faces, dtype=float)
    if len(areas) == 0 or areas.sum() <= 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    faces = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r = rng.random((n, 2))
    flip = r.sum(axis=1) > 1
    r[flip] = 1 - r[flip]
    tri = np.asarray(mesh.triangles)[faces]
    pts = tri[:, 0] + r[:, :1] * (tri[:, 1] - tri[:, 0]) + r[:, 1:] * (tri[:, 2] - tri[:, 0])
    return pts, np.asarray(mesh.face_normals)[faces]


def _collision_free(tcp: FloatArray, spec: ToolSpec, obstacles: list[CollisionWorld]) -> bool:
    return not spec.collides_at_tcp(tcp, obstacles)


HULL_CONTACT_TOL_M = 0.0015
"""A finger contact found on the convex hull of an open mesh must lie this close to the real
surface (m)."""


def _what_is_hit(tcp: FloatArray, spec: ToolSpec, obstacles: list[CollisionWorld]) -> str:
    """'<names> (best candidate)': what the tool at the best-scored candidate hits, per piece
    (body / tip), so a reason says e.g. which not-yet-removed cover is in the way."""
    out = []
    for k, obj in enumerate(spec.objects_at_tcp(tcp)):
        names = sorted({n for w in obstacles for n in w.hits(obj)})
        if names:
            shown = ", ".join(names[:4]) + (f" +{len(names) - 4}" if len(names) > 4 else "")
            label = spec.labels[k] if k < len(spec.labels) else ("body" if k == 0 else "tip")
            out.append(f"{label}: {shown}")
    return (" / ".join(out) if out else "the product or the cell") + " (best candidate)"


def _nearest_hits(
    ray_idx: npt.NDArray[np.int64], d: FloatArray, ok: npt.NDArray[np.bool_]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """(rays, hits): per ray with an ``ok`` hit, its hit of least ``d`` (ties: the first),
    rays in the order of their first ``ok`` hit."""
    hits = np.flatnonzero(ok)
    rays = ray_idx[hits]
    order = np.lexsort((hits, d[hits], rays))  # by ray, then d, then hit index
    hits, rays = hits[order], rays[order]
    first = np.ones(len(rays), dtype=bool)
    first[1:] = rays[1:] != rays[:-1]
    hits, rays = hits[first], rays[first]
    _, first_ok = np.unique(ray_idx[ok], return_index=True)  # same ray order as ``rays``
    seen = np.argsort(first_ok, kind="stable")
    return rays[seen], hits[seen]


class AnalyticGraspSampler:
    """Antipodal / flat-patch / coaxial grasps from the part's mesh (see module doc)."""

    def __init__(
        self,
        surface_samples: int = 160,
        antipodal_cone_rad: float = 0.26,
        suction_flatness_m: float = 0.0015,
        approach_rotations: int = 4,
    ) -> None:
        self.surface_samples = surface_samples
        self.cone = antipodal_cone_rad
        self.flatness = suction_flatness_m
        self.rotations = approach_rotations
        self.last_reason = ""  # why the last call returned no grasp (diagnostics)

    def sample(
        self,
        part: GraspTarget,
        mesh: trimesh.Trimesh,
        obstacles: list[CollisionWorld],
        tool: tuple[ToolConfig, ToolSpec],
        rng: np.random.Generator,
        k: int,
    ) -> list[Grasp]:
        cfg, spec = tool
        if cfg.kind is Tool.GRIPPER:
            cands = self._antipodal(part, mesh, cfg, rng)
            none = f"no antipodal pair within the {cfg.max_opening_m * 1000:.0f} mm finger opening"
        elif cfg.kind is Tool.SUCTION:
            cands = self._suction(part, mesh, cfg, rng)
            none = f"no flat patch for the {cfg.max_opening_m * 1000:.0f} mm cup facing the removal side"
        else:
            cands = self._coaxial(part, mesh, cfg, rng)
            none = (
                "no fastener axis / head"
                if part.head_point is None
                else f"head {2000 * part.head_radius:.0f} mm wider than the driver's "
                f"{cfg.max_opening_m * 1000:.0f} mm"
            )
        cands.sort(key=lambda g: -g.score)
        out: list[Grasp] = []
        for g in cands:
            if _collision_free(g.tcp, spec, obstacles):
                # a pose of its own: the candidates' poses are views of one (N, 4, 4) batch,
                # which a kept grasp would otherwise hold on to
                out.append(replace(g, tcp=g.tcp.copy()))
                if len(out) >= k:
                    break
        if not cands:
            self.last_reason = none
        elif not out:
            self.last_reason = (
                f"all {len(cands)} {cfg.kind.value} grasp candidates: the tool collides with "
                + _what_is_hit(cands[0].tcp, spec, obstacles)
            )
        else:
            self.last_reason = ""
        return out

    # -- parallel gripper ------------------------------------------------------------------
    def _antipodal(
        self, part: GraspTarget, mesh: trimesh.Trimesh, cfg: ToolConfig, rng: np.random.Generator
    ) -> list[Grasp]:
        """Antipodal pairs; on an open / non-watertight mesh (exported CAD shells, single-sided
        faces) the ray from a face often finds no opposite face, so the search runs on the
        convex hull instead (for a closed mesh: when the direct search finds nothing) and a
        pair is kept only when both hull contacts lie on the real surface (within
        ``HULL_CONTACT_TOL_M``): the fingers close onto the outermost surface, which is where
        the hull touches the part."""
        closed = mesh.is_watertight and mesh.is_winding_consistent
        if closed:
            direct = self._antipodal_on(part, mesh, cfg, rng)
            if direct:
                return direct
            # a closed mesh whose faces never oppose within the cone (threads, knurls, fine
            # facets on a round part) may still be pinched on its outermost surface: the hull
        try:
            hull = mesh.convex_hull
        except Exception:  # degenerate (flat / collinear) geometry has no 3-D hull
            return [] if closed else self._antipodal_on(part, mesh, cfg, rng)
        out = self._antipodal_on(part, hull, cfg, rng)
        if not out:
            return [] if closed else self._antipodal_on(part, mesh, cfg, rng)
        # both finger contacts (centre -+ width/2 along the closing axis x) on the real mesh
        c = np.array([g.tcp[:3, 3] for g in out])
        x = np.array([g.tcp[:3, 0] for g in out])
        w = np.array([g.width_m for g in out])[:, None]
        contacts = np.vstack([c - 0.5 * w * x, c + 0.5 * w * x])
        _, dist, _ = trimesh.proximity.closest_point(mesh, contacts)
        ok = (dist[: len(out)] <= HULL_CONTACT_TOL_M) & (dist[len(out) :] <= HULL_CONTACT_TOL_M)
        return [g for g, k in zip(out, ok, strict=True) if k]

    def _antipodal_on(
        self, part: GraspTarget, mesh: trimesh.Trimesh, cfg: ToolConfig, rng: np.random.Generator
    ) -> list[Grasp]:
        pts, nrm = sample_surface(mesh, self.surface_samples, rng)
        if len(pts) == 0:
            return []
        eps = 1e-5
        loc, ray_idx, tri_idx = mesh.ray.intersects_location(pts - nrm * eps, -nrm, multiple_hits=True)
        if len(loc) == 0:
            return []
        # keep, per ray, the first hit beyond a minimal thickness
        d = np.einsum("ij,ij->i", loc - pts[ray_idx], -nrm[ray_idx])
        rays, hits = _nearest_hits(ray_idx, d, d > max(cfg.min_opening_m, 1e-4))
        cos_cone = np.cos(self.cone)
        removal = part.removal_dir / np.linalg.norm(part.removal_dir)
        # every candidate pair at once, rows in ray order (rays[i] with its hit hits[i])
        n_q = np.asarray(mesh.face_normals)[tri_idx[hits]]
        keep = ~((d[hits] > cfg.max_opening_m) | (_dots(nrm[rays], n_q) > -cos_cone))
        rays, hits = rays[keep], hits[keep]
        width = d[hits]
        x = -nrm[rays]  # closing axis p -> q
        centre = 0.5 * (pts[rays] + loc[hits])
        base = -removal - _dots(-removal, x)[:, None] * x  # approach from the removal side
        flat = _norms(base) < 1e-3
        if flat.any():
            xf = x[flat]
            base[flat] = np.where(
                np.abs(xf[:, 2:]) < 0.9, np.cross(xf, [0.0, 0.0, 1.0]), np.cross(xf, [1.0, 0.0, 0.0])
            )
        base = base / _norms(base)[:, None]
        rot = max(self.rotations, 0)
        z = np.empty((len(rays), rot, 3))  # [pair, rotation]: the output order
        score = np.empty((len(rays), rot))
        for j in range(rot):
            ang = (j + 1) // 2 * (np.pi / 6) * (1 if j % 2 else -1)  # 0, +30, -30, +60 ...
            z[:, j] = _rotate_rows(base, x, float(ang))
            align = _dots(-z[:, j], removal)
            score[:, j] = align + 0.2 * (1.0 - width / cfg.max_opening_m)
        T = frames_from_z(z.reshape(-1, 3), np.repeat(x, rot, axis=0), np.repeat(centre, rot, axis=0))
        widths = np.repeat(width, rot).tolist()
        return [
            Grasp(Tk, Tool.GRIPPER, w, s) for Tk, w, s in zip(T, widths, score.ravel().tolist(), strict=True)
        ]

    # -- suction ---------------------------------------------------------------------------
    def _suction(
        self, part: GraspTarget, mesh: trimesh.Trimesh, cfg: ToolConfig, rng: np.random.Generator
    ) -> list[Grasp]:
        pts, nrm = sample_surface(mesh, self.surface_samples, rng)
        removal = part.removal_dir / np.linalg.norm(part.removal_dir)
        facing = nrm @ removal
        keep = facing > 0.3  # the cup pulls along -approach = n: it must face the removal side
        pts, nrm, facing = pts[keep], nrm[keep], facing[keep]
        if len(pts) == 0:
            return []
        radius = 0.5 * cfg.max_opening_m
        m = 8
        ring_ang = np.linspace(0, 2 * np.pi, m, endpoint=False)
        frames = frames_from_z(-nrm, np.array([1.0, 0.0, 0.0]), pts)
        sealed: list[int] = []
        lift = 0.01
        # the ring casts stay one call per point: trimesh refines hit locations with a
        # matrix-vector product (util.diagonal_dot), which need not round a row the same way
        # within a larger batch
        for i, (p, n, T) in enumerate(zip(pts, nrm, frames, strict=True)):
            ring = p + radius * (np.outer(np.cos(ring_ang), T[:3, 0]) + np.outer(np.sin(ring_ang), T[:3, 1]))
            origins = ring + n * lift
            loc, ray_idx, _ = mesh.ray.intersects_location(origins, np.tile(-n, (m, 1)), multiple_hits=False)
            if len(loc) < m:
                continue  # the ring leaves the part: patch smaller than the cup
            dist = np.einsum("ij,j->i", loc - origins[ray_idx], -n)
            if np.any(np.abs(dist - lift) > self.flatness):
                continue
            sealed.append(i)
        rot = self.rotations
        if not sealed or rot < 1:
            return []
        ok = np.array(sealed)
        # the rotations of every sealed patch: [patch, rotation] rows, the output order; the
        # x axes rotated as the strided columns of the frames (as _rotate(T[:3, 0], ...) does)
        x0, approach = frames[ok][:, :3, 0], -nrm[ok]
        xr = np.stack([_rotate_rows(x0, approach, j * np.pi / rot) for j in range(rot)], axis=1)
        Tr = frames_from_z(
            np.repeat(approach, rot, axis=0), xr.reshape(-1, 3), np.repeat(pts[ok], rot, axis=0)
        )
        scores = np.repeat(facing[ok], rot).tolist()
        return [Grasp(Tk, Tool.SUCTION, cfg.max_opening_m, f) for Tk, f in zip(Tr, scores, strict=True)]

    # -- driver ----------------------------------------------------------------------------
    def _coaxial(
        self, part: GraspTarget, mesh: trimesh.Trimesh, cfg: ToolConfig, rng: np.random.Generator
    ) -> list[Grasp]:
        if part.fastener_axis is None or part.head_point is None:
            return []
        if 2.0 * part.head_radius > cfg.max_opening_m:
            return []
        axis = part.fastener_axis / np.linalg.norm(part.fastener_axis)
        phase = float(rng.random()) * np.pi
        # an inline driver is symmetric about its axis up to the wrist: half a turn of
        # candidates covers it; an angle head's body stands out to one side, so the full turn
        # at the same spacing
        turns = 1 if cfg.geometry.angle_head is None else 2
        n, span = max(turns * self.rotations, 0), turns * np.pi
        x0 = frame_from_z(axis, np.array([1.0, 0.0, 0.0]), part.head_point)[:3, 0]
        # a few candidates, each its own angle: per-candidate rotations, one batch of frames
        x = np.array([_rotate(x0, axis, phase + j * span / n) for j in range(n)]).reshape(n, 3)
        T = frames_from_z(np.tile(axis, (n, 1)), x, part.head_point)
        return [Grasp(T[j], Tool.DRIVER, 2 * part.head_radius, 1.0 - 0.01 * j) for j in range(n)]
