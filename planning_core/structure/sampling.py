"""Surface samples (points + outward normals) that emit the analysis rays.

Each part contributes its vertices (with area-weighted vertex normals) and random
area-weighted points on its faces (with face normals). Meshes from CAD keep a
consistent outward winding even when they are not watertight (checked on the shared
assemblies: every part has a positive signed volume), so the normals are used as the
outward direction. Frame: assembly frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import trimesh

Points = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SurfaceSamples:
    """Samples of one part: ``points`` (m, 3) on the surface, ``normals`` (m, 3) outward unit."""

    points: Points
    normals: Points

    def __len__(self) -> int:
        return len(self.points)


def _unit(v: Points) -> Points:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    n[n == 0] = 1.0
    return v / n


def sample_surface(
    mesh: trimesh.Trimesh,
    n_face_samples: int,
    max_vertices: int,
    rng: np.random.Generator,
) -> SurfaceSamples:
    """Vertices (at most ``max_vertices``, evenly subsampled) plus ``n_face_samples`` face points."""
    verts = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0:
        return SurfaceSamples(np.zeros((0, 3)), np.zeros((0, 3)))
    tris = verts[faces]
    cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    face_normals = _unit(cross)
    # Area-weighted vertex normals (a box corner gets the diagonal, pointing outward).
    # One bincount per axis over the corners in (corner, face) order: the same additions in
    # the same order as np.add.at per corner (bit-identical), ~10x faster.
    corner = faces.T.ravel()
    vnorm = np.asarray(
        np.stack(
            [np.bincount(corner, weights=np.tile(cross[:, c], 3), minlength=len(verts)) for c in range(3)],
            axis=1,
        ),
        dtype=np.float64,
    )
    used = np.zeros(len(verts), dtype=bool)
    used[faces.ravel()] = True
    vidx = np.flatnonzero(used & (np.linalg.norm(vnorm, axis=1) > 0))
    if len(vidx) > max_vertices:
        vidx = vidx[np.linspace(0, len(vidx) - 1, max_vertices).astype(np.int64)]
    pts = [verts[vidx]]
    nrm = [_unit(vnorm[vidx])]
    total = float(area2.sum())
    if n_face_samples > 0 and total > 0:
        # Area-weighted random points on the faces.
        fid = rng.choice(len(faces), size=n_face_samples, p=area2 / total)
        r1 = np.sqrt(rng.random(n_face_samples))
        r2 = rng.random(n_face_samples)
        a, b, c = tris[fid, 0], tris[fid, 1], tris[fid, 2]
        p = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
        pts.append(p)
        nrm.append(face_normals[fid])
    # Plus the centroids of the largest faces (all faces of coarse meshes): big flat faces
    # get a ray at their middle even when the random draw is sparse.
    good = area2 > 0
    big = np.flatnonzero(good)
    if len(big) > n_face_samples:
        big = big[np.argsort(-area2[big], kind="stable")[: max(1, n_face_samples // 4)]]
    pts.append(tris[big].mean(axis=1))
    nrm.append(face_normals[big])
    return SurfaceSamples(np.concatenate(pts), np.concatenate(nrm))


def face_sample_count(area: float, spacing: float, lo: int, hi: int) -> int:
    """Number of random face samples for a surface of ``area`` m^2 at mean ``spacing`` m."""
    return int(np.clip(area / (spacing * spacing), lo, hi))
