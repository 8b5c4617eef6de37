"""Geometry checks shared by the sample tests (exact booleans via manifold3d, rays via trimesh)."""

from __future__ import annotations

import manifold3d
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Assembly


def solid(mesh: trimesh.Trimesh) -> manifold3d.Manifold:
    """The mesh as a manifold3d solid (raises if it is not a closed 2-manifold)."""
    m = manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )
    assert m.status() == manifold3d.Error.NoError, m.status()
    return m


def overlap_volume(a: trimesh.Trimesh, b: trimesh.Trimesh) -> float:
    """Exact volume (m^3) of the intersection of two closed meshes."""
    return float((solid(a) ^ solid(b)).volume())


def aabb_pairs(assembly: Assembly, pad: float = 0.0) -> list[tuple[int, int]]:
    """Pairs i < j whose bounding boxes overlap or are within ``pad`` (metres)."""
    b = np.array([p.bounds for p in assembly.parts])
    lo, hi = b[:, 0] - pad, b[:, 1] + pad
    ov = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    i, j = np.nonzero(np.triu(ov, 1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


def first_hits(
    moving: trimesh.Trimesh, others: list[trimesh.Trimesh], direction: npt.ArrayLike, min_dist: float = 1e-6
) -> set[int]:
    """Indices of ``others`` hit by rays from ``moving``'s surface along ``direction``
    at a distance > ``min_dist`` (hits on touching faces at distance 0 are ignored)."""
    d = np.asarray(direction, dtype=float)
    # Vertices miss obstacles facing the middle of a face: add seeded surface samples.
    samples, _ = trimesh.sample.sample_surface(moving, 2000, seed=0)
    origins = np.vstack([np.asarray(moving.vertices), samples])
    # One scene for all obstacles; a triangle's owner is recovered from face offsets.
    scene = trimesh.util.concatenate(others)
    assert isinstance(scene, trimesh.Trimesh)
    owner = np.repeat(np.arange(len(others)), [len(m.faces) for m in others])
    locs, ray_idx, tri = scene.ray.intersects_location(
        origins, np.tile(d, (len(origins), 1)), multiple_hits=True
    )
    far = np.linalg.norm(locs - origins[ray_idx], axis=1) > min_dist
    return {int(k) for k in np.unique(owner[tri[far]])}
