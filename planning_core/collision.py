"""python-fcl helpers shared by the cell model and the motion level (no planning here).

Besides the transform conversion this holds the *conservative bounds* the motion level's fast
collision path (:mod:`planning_core.motion.scene_fast`) uses to skip narrow-phase pairs that
cannot touch: a 13-direction k-DOP (the intervals of an object's projections onto the three
axes, the six face diagonals and the four body diagonals), computed from an oriented box or a
point set that contains the object, and grown by ``BOUNDS_EPS_M``. python-fcl does not expose
an object's geometry or its broad-phase box, so :class:`PosedObject` carries the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def fcl_transform(T: npt.NDArray[np.float64]) -> fcl.Transform:
    """The fcl transform of a 4x4 homogeneous pose (rotation and translation, metres)."""
    return fcl.Transform(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _kdop13() -> FloatArray:
    d = np.array(
        [
            (1, 0, 0),
            (0, 1, 0),
            (0, 0, 1),
            (1, 1, 0),
            (1, -1, 0),
            (1, 0, 1),
            (1, 0, -1),
            (0, 1, 1),
            (0, 1, -1),
            (1, 1, 1),
            (1, 1, -1),
            (1, -1, 1),
            (1, -1, -1),
        ],
        dtype=float,
    )
    return d / np.linalg.norm(d, axis=1, keepdims=True)


KDOP_AXES = _kdop13()
"""The 13 directions of the bounds (unit vectors, axes first)."""

BOUNDS_EPS_M = 1e-5
"""Growth of every bound (m): orders of magnitude above the rounding of the two ways of
transforming a vertex (ours in numpy, fcl's in C++) and above fcl's GJK tolerances, so a pair
whose bounds are apart can never be reported colliding by fcl; far below any clearance."""

CYLINDER_SIDES = 12


@dataclass(frozen=True)
class LocalBox:
    """An oriented box containing a geometry, in the geometry's own frame: centre, axes
    (columns, orthonormal) and half extents."""

    centre: FloatArray
    axes: FloatArray
    half: FloatArray


def box_of_points(points: FloatArray) -> LocalBox:
    """The smaller (by volume) of the frame-aligned box and the principal-axes box of the
    points; both contain every point exactly (extents from the projections)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    best = LocalBox(0.5 * (lo + hi), np.eye(3), 0.5 * (hi - lo))
    if len(p) >= 4:
        c = p - p.mean(axis=0)
        _, vecs = np.linalg.eigh(c.T @ c)
        proj = p @ vecs
        plo, phi = proj.min(axis=0), proj.max(axis=0)
        if np.prod(phi - plo) < np.prod(hi - lo):
            best = LocalBox(vecs @ (0.5 * (plo + phi)), vecs, 0.5 * (phi - plo))
    return best


def box_of_geometry(geom: fcl.CollisionGeometry) -> LocalBox | None:
    """The exact box of an fcl primitive (box, cylinder, sphere); None for other geometry."""
    if isinstance(geom, fcl.Box):
        return LocalBox(np.zeros(3), np.eye(3), 0.5 * np.asarray(geom.side, dtype=float))
    if isinstance(geom, fcl.Cylinder):
        r, h = float(geom.radius), float(geom.lz) / 2
        return LocalBox(np.zeros(3), np.eye(3), np.array([r, r, h]))
    if isinstance(geom, fcl.Sphere):
        r = float(geom.radius)
        return LocalBox(np.zeros(3), np.eye(3), np.array([r, r, r]))
    return None


def points_of_geometry(geom: fcl.CollisionGeometry) -> FloatArray | None:
    """Points whose convex hull contains an fcl primitive (a cylinder as the circumscribed
    prism); None for other geometry."""
    if isinstance(geom, fcl.Cylinder):
        r, h = float(geom.radius) / np.cos(np.pi / CYLINDER_SIDES), float(geom.lz) / 2
        a = np.arange(CYLINDER_SIDES) * (2 * np.pi / CYLINDER_SIDES)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        return np.vstack([np.hstack([ring, np.full((len(a), 1), z)]) for z in (-h, h)])
    b = box_of_geometry(geom)
    if b is None:
        return None
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    return np.asarray(b.centre + (s * b.half) @ b.axes.T)


def points_bounds(points: FloatArray, T: FloatArray) -> FloatArray:
    """(2, 13) k-DOP bounds (min row, max row) of points (local frame) posed by ``T``."""
    proj = np.asarray(points, dtype=float) @ (T[:3, :3].T @ KDOP_AXES.T) + T[:3, 3] @ KDOP_AXES.T
    return np.stack([proj.min(axis=0) - BOUNDS_EPS_M, proj.max(axis=0) + BOUNDS_EPS_M])


def unbounded() -> FloatArray:
    """Bounds of an object of unknown extent: overlaps everything (always narrow-phase)."""
    return np.stack([np.full(len(KDOP_AXES), -np.inf), np.full(len(KDOP_AXES), np.inf)])


class PosedObject(fcl.CollisionObject):
    """An fcl collision object at a fixed pose that also carries its k-DOP bounds in the cell
    frame (``bounds``: (2, 13), :func:`points_bounds`; None: unbounded). It behaves exactly
    like the plain object it extends; only the fast path reads ``bounds``. Construct it with
    (geometry, transform) only: python-fcl's ``__cinit__`` sees every constructor argument."""

    bounds: FloatArray | None = None


def posed_object(geom: fcl.CollisionGeometry, T: FloatArray, points: FloatArray | None = None) -> PosedObject:
    """A :class:`PosedObject` of ``geom`` at ``T``; ``points`` (local frame, their hull must
    contain the geometry) give its bounds, by default those of an fcl primitive."""
    T = np.asarray(T, dtype=float)
    obj = PosedObject(geom, fcl_transform(T))
    pts = points_of_geometry(geom) if points is None else points
    if pts is not None:
        obj.bounds = points_bounds(pts, T)
    return obj
