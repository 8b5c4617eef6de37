"""Fastener geometry: symmetry axis, head end, shank radius.

A fastener is (nearly) a solid of revolution. Its axis is the principal axis of the
convex hull's inertia whose moment differs most from the other two (the symmetry axis
of a screw, a nut or a washer alike). Along that axis the *head* is the end with the
larger radial extent; the axis is oriented head -> tip. Headless fasteners (nuts,
washers, set screws, T-slot nuts) have no distinct head: they are oriented later from
their partner bolt or from the side their host lies on (see ``connection``).

Frame: assembly frame, metres. ``t`` is the coordinate along the axis measured from the
fastener's centroid; ``r`` the distance from the axis line.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
import trimesh

Vec = npt.NDArray[np.float64]

# A head is a radial step of at least this factor over the shank radius.
_HEAD_STEP = 1.25
_END_SLAB = 0.2  # fraction of the axial length inspected at each end


@dataclass(frozen=True)
class FastenerGeometry:
    """Axis and profile of one fastener.

    ``axis`` unit vector head -> tip; ``center`` point on the axis (hull centroid);
    ``t_top`` / ``t_tip`` axial coordinates of the head end and the tip end;
    ``t_head`` the axial coordinate of the head's underside (== ``t_top`` when headless);
    ``r_shank`` / ``r_head`` radial extents (m); ``has_head`` whether a head was found;
    ``oriented`` False while the head -> tip sense is still a guess.
    """

    axis: Vec
    center: Vec
    t_top: float
    t_tip: float
    t_head: float
    r_shank: float
    r_head: float
    has_head: bool
    oriented: bool

    @property
    def length(self) -> float:
        return self.t_tip - self.t_top

    def axial(self, points: Vec) -> tuple[Vec, Vec]:
        """(t, r) of points: axial coordinate and distance from the axis (metres)."""
        rel = points - self.center
        t = rel @ self.axis
        r = np.linalg.norm(rel - t[:, None] * self.axis[None, :], axis=1)
        return t, r


def symmetry_axis(mesh: trimesh.Trimesh) -> tuple[Vec, Vec]:
    """(axis, centre) of a near-axisymmetric mesh, from its convex hull's inertia."""
    try:
        hull = mesh.convex_hull
        moments = np.asarray(hull.principal_inertia_components, dtype=float)
        vectors = np.asarray(hull.principal_inertia_vectors, dtype=float)
        center = np.asarray(hull.center_mass, dtype=float)
    except Exception:  # degenerate hull (flat part): fall back to vertex PCA
        v = np.asarray(mesh.vertices, dtype=float)
        center = v.mean(axis=0)
        w, vecs = np.linalg.eigh(np.cov((v - center).T))
        moments, vectors = w, vecs.T
    order = np.argsort(moments)
    m = moments[order]
    vecs = vectors[order]
    scale = max(float(m.max()), 1e-30)
    # The symmetry axis has the moment that stands apart: compare the two gaps.
    axis = vecs[0] if (m[1] - m[0]) > (m[2] - m[1]) else vecs[2]
    if abs(m[2] - m[1]) < 1e-9 * scale and abs(m[1] - m[0]) < 1e-9 * scale:
        axis = vecs[0]
    axis = axis / np.linalg.norm(axis)
    # Deterministic sign before orientation: largest component positive.
    if axis[np.argmax(np.abs(axis))] < 0:
        axis = -axis
    return axis, center


def profile_along(
    pts: Vec, axis: Vec, center: Vec, oriented: bool, find_head: bool = True
) -> FastenerGeometry:
    """Profile of vertices ``pts`` along the given axis (already oriented head -> tip)."""
    axis = axis / np.linalg.norm(axis)
    geo = FastenerGeometry(axis, center, 0.0, 0.0, 0.0, 0.0, 0.0, False, oriented)
    t, r = geo.axial(pts)
    t0, t1 = float(t.min()), float(t.max())
    length = max(t1 - t0, 1e-12)
    slab = _END_SLAB * length
    r_top = float(r[t <= t0 + slab].max())
    r_end = float(r[t >= t1 - slab].max())
    has_head = find_head and r_top > _HEAD_STEP * r_end
    geo = replace(geo, t_top=t0, t_tip=t1, t_head=t0, r_shank=r_end, r_head=max(r_top, r_end))
    if has_head:
        # Shank radius: typical radial extent over the tip half (robust to a pointed tip).
        tip_half = t >= t0 + 0.5 * length
        r_shank = float(np.quantile(r[tip_half], 0.9)) if tip_half.any() else r_end
        wide = r > _HEAD_STEP * 0.9 * max(r_shank, 1e-12)
        t_head = float(t[wide].max()) if wide.any() else t0
        geo = replace(geo, r_shank=r_shank, t_head=t_head, has_head=True)
    return geo


def fastener_geometry(mesh: trimesh.Trimesh) -> FastenerGeometry:
    """Axis, head end and radii of a fastener mesh (see module docstring)."""
    axis, center = symmetry_axis(mesh)
    pts = np.asarray(mesh.vertices, dtype=float)
    down = profile_along(pts, axis, center, oriented=False, find_head=False)
    t, r = down.axial(pts)
    slab = _END_SLAB * max(down.length, 1e-12)
    r_lo = float(r[t <= down.t_top + slab].max())
    r_hi = float(r[t >= down.t_tip - slab].max())
    if r_hi > r_lo:
        axis = -axis
    has_head = max(r_lo, r_hi) > _HEAD_STEP * min(r_lo, r_hi)
    return profile_along(pts, axis, center, oriented=has_head)


def oriented_towards(geo: FastenerGeometry, pts: Vec, point: Vec) -> FastenerGeometry:
    """Orient a not-yet-oriented fastener so that its tip points towards ``point`` (its host)."""
    if geo.oriented:
        return geo
    axis = geo.axis if float((point - geo.center) @ geo.axis) >= 0 else -geo.axis
    return profile_along(pts, axis, geo.center, oriented=True, find_head=geo.has_head)


def with_axis(geo: FastenerGeometry, pts: Vec, axis: Vec) -> FastenerGeometry:
    """Adopt a partner's axis (a nut or washer on a bolt), oriented as given."""
    return profile_along(pts, axis, geo.center, oriented=True, find_head=geo.has_head)
