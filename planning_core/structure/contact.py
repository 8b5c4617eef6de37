"""Contact matrix ``C``: parts whose surfaces are within ``tol`` or that overlap.

Broad phase: axis-aligned boxes grown by ``tol`` (vectorised interval test). Narrow
phase on the candidates only, with python-fcl: a BVH collision test (surfaces
intersect -> overlap), else the BVH distance (<= tol -> touching). Each part's BVH
holds only its triangles whose boxes meet a candidate partner's box grown by ``tol``:
every pair of points closer than ``tol`` survives this clipping. A BVH is a surface,
so a part lying entirely inside another reports neither: when one box contains the
other, a point of the inner part is tested for being inside the outer one with rays
(the first hit on the outer part leaves it, along +z, -z and +x).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import fcl
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.structure.raycast import SceneSet, aabb_overlap


@dataclass(frozen=True)
class ContactResult:
    contact: npt.NDArray[np.bool_]  # (n, n) symmetric
    overlap: npt.NDArray[np.bool_]  # (n, n) symmetric: surfaces intersect or one inside the other
    distance: npt.NDArray[np.float64]  # (n, n) min distance of candidate pairs (0 overlap, inf far)
    candidates: int


def _bvh(vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]) -> fcl.CollisionObject:
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(vertices, faces.astype(np.int32))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


def _clipped_bvh(mesh: trimesh.Trimesh, boxes: npt.NDArray[np.float64]) -> fcl.CollisionObject | None:
    """BVH of the triangles of ``mesh`` that meet at least one of ``boxes`` (k, 2, 3).

    Building a BVH costs ~3.5 us per triangle in python-fcl; a casing only needs the
    triangles near the parts that may touch it.
    """
    verts = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    tris = verts[faces]
    lo, hi = tris.min(axis=1), tris.max(axis=1)
    keep = np.zeros(len(faces), dtype=bool)
    for box in boxes:
        keep |= np.all((lo <= box[1]) & (hi >= box[0]), axis=1)
    if not keep.any():
        return None
    return _bvh(verts, faces[keep])


def _box_contains(outer: npt.NDArray[np.float64], inner: npt.NDArray[np.float64]) -> bool:
    return bool(np.all(outer[0] <= inner[0]) and np.all(inner[1] <= outer[1]))


def point_inside(scenes: SceneSet, point: npt.NDArray[np.float64], part: int, owner: int) -> bool:
    """True when ``point`` lies inside ``part``: the first hit on it along +z, -z and +x leaves it."""
    dirs = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    hits = scenes.cast(np.repeat(point[None, :], 3, axis=0), dirs, np.full(3, owner), graze_cos=0.0)
    for r in range(3):
        sel = (hits.ray == r) & (hits.part == part) & (hits.sense != 0)
        if not sel.any():
            return False
        first = np.argmin(np.where(sel, hits.t, np.inf))
        if hits.sense[first] != -1:
            return False
    return True


def compute_contacts(
    meshes: list[trimesh.Trimesh],
    bounds: npt.NDArray[np.float64],
    tol: float,
    scenes: SceneSet,
    check_cancel: Callable[[], None],
) -> ContactResult:
    """Contacts between all parts (see module docstring). ``tol`` in metres."""
    n = len(meshes)
    cand = np.triu(aabb_overlap(bounds, tol))
    ii, jj = np.nonzero(cand)
    sym = cand | cand.T
    grow = np.array([[-tol], [tol]])
    objs: dict[int, fcl.CollisionObject | None] = {}
    for k, p in enumerate(np.flatnonzero(sym.any(axis=1))):
        objs[int(p)] = _clipped_bvh(meshes[int(p)], bounds[np.flatnonzero(sym[p])] + grow)
        if k % 16 == 0:
            check_cancel()
    contact = np.zeros((n, n), dtype=bool)
    overlap = np.zeros((n, n), dtype=bool)
    dist = np.full((n, n), np.inf)
    creq = fcl.CollisionRequest()
    dreq = fcl.DistanceRequest()
    for k, (i, j) in enumerate(zip(ii.tolist(), jj.tolist(), strict=True)):
        if k % 32 == 0:
            check_cancel()
        oi, oj = objs[i], objs[j]
        cres = fcl.CollisionResult()
        if oi is not None and oj is not None and fcl.collide(oi, oj, creq, cres) > 0:
            overlap[i, j] = contact[i, j] = True
            dist[i, j] = 0.0
            continue
        dres = fcl.DistanceResult()
        d = float(fcl.distance(oi, oj, dreq, dres)) if oi is not None and oj is not None else np.inf
        dist[i, j] = max(d, 0.0)
        if d <= tol:
            contact[i, j] = True
            continue
        # Disjoint surfaces: one part may still be entirely inside the other.
        for inner, outer in ((i, j), (j, i)):
            if _box_contains(bounds[outer], bounds[inner]):
                pt = np.asarray(meshes[inner].vertices[0], dtype=float)
                if point_inside(scenes, pt, outer, inner):
                    overlap[i, j] = contact[i, j] = True
                    dist[i, j] = 0.0
                    break
    contact |= contact.T
    overlap |= overlap.T
    dist = np.minimum(dist, dist.T)
    return ContactResult(contact, overlap, dist, len(ii))
