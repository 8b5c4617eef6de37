"""The batched grasp geometry equals the per-candidate functions bit for bit.

The sampler builds all candidate frames of a call at once (``frames_from_z``,
``_rotate_rows``, ``_nearest_hits``); plans must not change by it, so every row is compared
with ``np.array_equal`` (not a tolerance) against ``frame_from_z`` / ``_rotate`` / the
per-ray loop, on random inputs and on the degenerate ones (x hint along z).
"""

from __future__ import annotations

import numpy as np
import trimesh

from planning_core.assembly.model import Tool
from planning_core.cell import Cell
from planning_core.motion.grasps import (
    AnalyticGraspSampler,
    GraspTarget,
    _nearest_hits,
    _rotate,
    _rotate_rows,
    frame_from_z,
    frames_from_z,
    sample_surface,
)


def _vectors(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random directions of mixed scales, some axis-aligned (exact zeros in the products)."""
    v = rng.normal(size=(n, 3)) * rng.choice([1e-4, 1.0, 1e3], size=(n, 1))
    axes = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [-1.0, 0, 0], [0, 0, -1.0]])
    v[: n // 5] = axes[rng.integers(0, len(axes), n // 5)]
    return v


def test_frames_equal_frame_from_z_bitwise_including_degenerate_hints() -> None:
    rng = np.random.default_rng(3)
    n = 3000
    z, hint, origin = _vectors(rng, n), _vectors(rng, n), rng.normal(size=(n, 3))
    # x hint (anti)parallel to z or nearly so: the first fallback (cross with +x) ...
    hint[::7] = z[::7] * rng.choice([-2.0, 0.5, 1.0], size=(len(z[::7]), 1))
    hint[1::11] = z[1::11] + 1e-9 * rng.normal(size=(len(z[1::11]), 3))
    hint[2::13] = 0.0
    # ... and z along +-x with the hint along z: the second fallback (cross with +y)
    z[3::17] = [[1.0, 0.0, 0.0]] * len(z[3::17])
    z[4::17] = [[-3.0, 0.0, 0.0]] * len(z[4::17])
    hint[3::17], hint[4::17] = z[3::17], -z[4::17]
    batch = frames_from_z(z, hint, origin)
    for i in range(n):
        assert np.array_equal(batch[i], frame_from_z(z[i], hint[i], origin[i])), i
    # one hint / one origin for all rows, as the suction and driver samplers pass them
    x = np.array([1.0, 0.0, 0.0])
    batch = frames_from_z(z, x, origin[0])
    for i in range(n):
        assert np.array_equal(batch[i], frame_from_z(z[i], x, origin[0])), i
    assert frames_from_z(np.zeros((0, 3)), x, origin[0]).shape == (0, 4, 4)


def test_rotated_rows_equal_rotate_bitwise() -> None:
    rng = np.random.default_rng(4)
    n = 2000
    v, axis = _vectors(rng, n), _vectors(rng, n)
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    cols = frames_from_z(v, axis, np.zeros(3))[:, :3, 0]  # strided rows, as the suction sampler
    for angle in (0.0, np.pi / 6, -np.pi / 3, 2.5, float(rng.random()) * np.pi):
        batch, strided = _rotate_rows(v, axis, angle), _rotate_rows(cols, axis, angle)
        one_axis = _rotate_rows(v, axis[0], angle)
        for i in range(n):
            assert np.array_equal(batch[i], _rotate(v[i], axis[i], angle)), (angle, i)
            assert np.array_equal(strided[i], _rotate(cols[i], axis[i], angle)), (angle, i)
            assert np.array_equal(one_axis[i], _rotate(v[i], axis[0], angle)), (angle, i)


def _nearest_loop(ray_idx: np.ndarray, d: np.ndarray, ok: np.ndarray) -> list[tuple[int, int]]:
    best: dict[int, int] = {}
    for hit in np.flatnonzero(ok).tolist():
        ray = int(ray_idx[hit])
        if ray not in best or d[hit] < d[best[ray]]:
            best[ray] = int(hit)
    return list(best.items())


def test_nearest_hits_equal_the_per_ray_loop() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        m = int(rng.integers(0, 60))
        ray_idx = rng.integers(0, 12, m)
        d = rng.choice([0.01, 0.02, 0.03, 0.05], m)  # repeated distances: ties go to the first hit
        ok = rng.random(m) > 0.3
        rays, hits = _nearest_hits(ray_idx, d, ok)
        assert list(zip(rays.tolist(), hits.tolist(), strict=True)) == _nearest_loop(ray_idx, d, ok)


def _antipodal_per_candidate(
    s: AnalyticGraspSampler, part: GraspTarget, mesh: trimesh.Trimesh, max_open: float, min_open: float, rng
) -> list[tuple[np.ndarray, float, float]]:
    """The gripper candidates one at a time, as the sampler computed them before batching."""
    pts, nrm = sample_surface(mesh, s.surface_samples, rng)
    loc, ray_idx, tri_idx = mesh.ray.intersects_location(pts - nrm * 1e-5, -nrm, multiple_hits=True)
    d = np.einsum("ij,ij->i", loc - pts[ray_idx], -nrm[ray_idx])
    removal = part.removal_dir / np.linalg.norm(part.removal_dir)
    out = []
    for r, h in _nearest_loop(ray_idx, d, d > max(min_open, 1e-4)):
        width = float(d[h])
        if width > max_open or float(nrm[r] @ mesh.face_normals[tri_idx[h]]) > -np.cos(s.cone):
            continue
        x = -nrm[r]
        base = -removal - (-removal @ x) * x
        if np.linalg.norm(base) < 1e-3:
            base = np.cross(x, [0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.cross(x, [1.0, 0.0, 0.0])
        base = base / np.linalg.norm(base)
        for j in range(s.rotations):
            z = _rotate(base, x, float((j + 1) // 2 * (np.pi / 6) * (1 if j % 2 else -1)))
            score = float(-z @ removal) + 0.2 * (1.0 - width / max_open)
            out.append((frame_from_z(z, x, 0.5 * (pts[r] + loc[h])), width, score))
    return out


def test_antipodal_grasps_equal_the_per_candidate_computation(stage_cell: Cell) -> None:
    cfg = stage_cell.config.tool("a_gripper")
    box = trimesh.creation.box(extents=(0.04, 0.03, 0.05))
    cyl = trimesh.creation.cylinder(radius=0.02, height=0.06, sections=24)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(0.4, [1.0, 0.3, 0.0]))
    s = AnalyticGraspSampler(approach_rotations=7)
    # removal along +z puts the base degenerate for closing axes along z (the box's top / bottom)
    for mesh, removal in ((box, (0.0, 0.0, 1.0)), (cyl, (0.3, -0.2, 0.9)), (box, (1.0, 0.0, 0.0))):
        part = GraspTarget(0, "p", Tool.GRIPPER, np.asarray(removal, dtype=float))
        for seed in range(3):
            r_new, r_ref = np.random.default_rng(seed), np.random.default_rng(seed)
            got = s._antipodal_on(part, mesh, cfg, r_new)
            ref = _antipodal_per_candidate(s, part, mesh, cfg.max_opening_m, cfg.min_opening_m, r_ref)
            assert got and len(got) == len(ref)
            for g, (T, w, sc) in zip(got, ref, strict=True):
                assert np.array_equal(g.tcp, T) and g.width_m == w and g.score == sc
            assert r_new.bit_generator.state == r_ref.bit_generator.state
