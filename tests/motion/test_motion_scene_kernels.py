"""The compiled pre-test of the fast collision check (:mod:`planning_core.motion.scene_kernels`)
against the numpy one it replaces (:mod:`planning_core.motion.scene_fast`, kept as its reference),
and the chunked FK of ``TaskScene.valid_many`` against the whole-batch FK.

The scenes are those of ``test_motion_scene_fast.py`` (a generated product and bundled real CAD,
several product states, both arms, every tool kind, free and carrying with the extraction's
sliding worlds; configurations near the product, on segments between them, and uniform). Per
configuration: the kernel's candidate pairs against the numpy pre-test's (the same pairs, in the
same argument order, up to pairs at a bound's margin), against the pairs that truly collide (fcl
on every pair the reference would test: a superset of them), the verdicts and the check counts.
Two tests break the kernel's inputs on purpose and check the comparison notices.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import fcl
import numpy as np
import pytest
from test_motion_scene_fast import _product, _scenes

from planning_core.cell import Cell, default_cell, product_on_stage
from planning_core.collision import BOUNDS_EPS_M, KDOP_AXES, LocalBox
from planning_core.motion import MotionOptions, scene_fast, scene_kernels
from planning_core.motion import scene as scene_mod
from planning_core.motion.context import MotionContext
from planning_core.motion.scene import CollisionWorld, TaskScene, set_pose
from planning_core.structure import analyze

Pair = tuple[int, int]


@pytest.fixture(scope="module", params=["generated-40", "Controller_Box"])
def context(request: pytest.FixtureRequest) -> MotionContext:
    asm = _product(request.param)
    cell = Cell.build(product_on_stage(default_cell(True), asm.bounds))
    return MotionContext.build(asm, analyze(asm), cell, MotionOptions(seed=0))


def _carried_world(scene: TaskScene, flags: dict[str, bool]) -> CollisionWorld | None:
    if not flags.get("carrying") or scene.carried_obj is None:
        return None
    return scene.worlds.for_carried(flags.get("ignore_neighbours", False), flags.get("ignore_static", False))


def _chunks(n: int) -> Iterator[tuple[int, int]]:
    """Chunks of 1, 8 and 32 configurations in turn (single configurations and batches)."""
    s, i = 0, 0
    while s < n:
        e = min(n, s + (1, 8, 32)[i % 3])
        yield s, e
        s, i = e, i + 1


def _per_config(pairs: scene_mod._Pairs, n: int) -> list[tuple[list[Pair], set[int]]]:
    """(ordered pairs, movers to pose) of each configuration of a chunk's pair list."""
    starts, first, second, pose_starts, pose_ids = pairs
    return [
        (
            list(zip(first[starts[j] : starts[j + 1]], second[starts[j] : starts[j + 1]], strict=True)),
            set(pose_ids[pose_starts[j] : pose_starts[j + 1]]),
        )
        for j in range(n)
    ]


def _sphere_pairs(scene: TaskScene, movers_T: np.ndarray, j: int, carrying: bool) -> set[Pair]:
    """The mover-mover pairs the reference tests at configuration ``j``: those whose bounding
    spheres meet (the reference's formulas, :meth:`TaskScene._check_reference`)."""
    col = scene.collider
    L, K = scene._n_links, scene._n_tool
    poses = movers_T[j : j + 1, :L]
    centres = np.einsum("nlij,lj->nli", poses[:, :, :3, :3], col.sphere_c) + poses[:, :, :3, 3]
    out: set[Pair] = set()
    if len(scene._pi):
        near = np.linalg.norm(centres[:, scene._pi] - centres[:, scene._pj], axis=2) <= scene._pr
        out |= {(int(scene._pi[p]), int(scene._pj[p])) for p in np.flatnonzero(near[0])}
    links = scene.tool_links
    c_tool = movers_T[j : j + 1, L : L + K, :3, 3]
    near = (
        np.linalg.norm(centres[:, links][:, :, None] - c_tool[:, None], axis=3)
        <= col.sphere_r[links][:, None] + scene._tool_r[None]
    )
    out |= {(L + int(t), int(links[li])) for li, t in zip(*np.nonzero(near[0]), strict=True)}
    if carrying:
        c_loc, r_c = scene._carried_sphere
        T = movers_T[j : j + 1, L + K]
        c_car = np.einsum("nij,j->ni", T[:, :3, :3], c_loc) + T[:, :3, 3]
        near = np.linalg.norm(centres[:, links] - c_car[:, None], axis=2) <= col.sphere_r[links] + r_c
        out |= {(L + K, int(links[li])) for li in np.flatnonzero(near[0])}
    return out


def _collide(table: list[fcl.CollisionObject], pairs: list[Pair] | set[Pair]) -> set[Pair]:
    return {
        (a, b)
        for a, b in pairs
        if fcl.collide(table[a], table[b], scene_mod._REQUEST, fcl.CollisionResult()) > 0
    }


def _truth(
    scene: TaskScene, movers_T: np.ndarray, j: int, cw: CollisionWorld | None
) -> tuple[set[Pair], set[Pair]]:
    """(every pair the reference would test at configuration ``j``, those that collide): the
    robot's movers against every world object, the carried part against every object of its
    world, the mover pairs whose spheres meet; fcl on all of them, no pre-test."""
    table = scene._table(cw)
    M = movers_T.shape[1]
    w = len(scene.worlds.world.objects)
    for m in range(M):
        set_pose(table[m], movers_T[j, m])
    every = {(int(m), M + o) for m in scene._robot_movers for o in range(w)}
    if cw is not None:
        every |= {(M + w + o, M - 1) for o in range(len(cw.objects))}
    every |= _sphere_pairs(scene, movers_T, j, cw is not None)
    return every, _collide(table, every)


def _compare(context: MotionContext, truth_every: int = 3) -> dict[str, int]:
    """Kernel vs numpy pre-test on every chunk of every scene; the truth on every
    ``truth_every``-th configuration. Returns counters; raises on a disagreement."""
    rng = np.random.default_rng(12)
    stats = dict(
        configs=0, truth=0, colliding=0, invalid=0, differ=0, kernel_pairs=0, numpy_pairs=0, ambiguous=0
    )
    for scene, Q, flags in _scenes(context, rng):
        cw = _carried_world(scene, flags)
        chain = scene.collider.chain
        for s, e in _chunks(len(Q)):
            flange, poses = chain.batch_rows(Q, s, e)
            movers_T, tool_T, carried_T = scene._mover_poses(flange, poses, cw)
            kp = scene._kernel_pairs(movers_T, cw)
            if kp is None:  # a sphere distance at its threshold: numpy decides the chunk
                stats["ambiguous"] += 1
                continue
            npp = scene._numpy_pairs(movers_T, poses, tool_T, carried_T, cw)
            table = scene._table(cw)
            for j, ((k_pairs, k_pose), (n_pairs, _)) in enumerate(
                zip(_per_config(kp, e - s), _per_config(npp, e - s), strict=True)
            ):
                stats["configs"] += 1
                stats["kernel_pairs"] += len(k_pairs)
                stats["numpy_pairs"] += len(n_pairs)
                assert len(set(k_pairs)) == len(k_pairs)  # no pair twice
                assert k_pose == {x for p in k_pairs for x in p if x < movers_T.shape[1]}
                for m in range(movers_T.shape[1]):
                    set_pose(table[m], movers_T[j, m])
                hits_k, hits_n = _collide(table, k_pairs), _collide(table, n_pairs)
                assert bool(hits_k) == bool(hits_n), (flags, s + j)  # the verdict
                if set(k_pairs) != set(n_pairs):
                    stats["differ"] += 1
                    assert hits_k == hits_n  # only pairs at a margin, none touching
                stats["invalid"] += bool(hits_k)
                if (s + j) % truth_every == 0:
                    every, colliding = _truth(scene, movers_T, j, cw)
                    assert set(k_pairs) <= every, (flags, s + j)  # no pair the reference skips
                    assert colliding <= set(k_pairs), (flags, s + j, colliding - set(k_pairs))
                    stats["truth"] += 1
                    stats["colliding"] += bool(colliding)
    return stats


def test_kernel_pairs_match_the_numpy_pretest(context: MotionContext) -> None:
    stats = _compare(context)
    # the comparison is not vacuous: many configurations, collisions and candidate pairs
    assert stats["configs"] > 1500 and stats["truth"] > 500, stats
    assert 150 < stats["invalid"] < stats["configs"] - 150, stats
    assert stats["colliding"] > 50 and stats["kernel_pairs"] > 5 * stats["configs"], stats
    # the same pairs but at a bound's margin (rounding: none here), so a kernel that prunes
    # less than numpy (a test dropped) is caught too, not only one that prunes too much
    assert stats["differ"] <= stats["configs"] // 1000, stats
    assert abs(stats["kernel_pairs"] - stats["numpy_pairs"]) <= stats["configs"] // 1000, stats
    assert stats["ambiguous"] <= 2, stats


def _batch(scene: TaskScene, Q: np.ndarray, flags: dict[str, bool], fast: bool) -> tuple[bool, int, int]:
    scene.fast = fast
    try:
        checks, counter = scene.checks, scene.counter[0]
        ok = scene.valid_many(Q, **flags)
        return ok, scene.checks - checks, scene.counter[0] - counter
    finally:
        scene.fast = True


def _singles(scene: TaskScene, Q: np.ndarray, flags: dict[str, bool], fast: bool) -> list[bool]:
    scene.fast = fast
    try:
        return [scene.valid(q, **flags) for q in Q]
    finally:
        scene.fast = True


def test_kernel_verdicts_and_check_counts(context: MotionContext, monkeypatch: pytest.MonkeyPatch) -> None:
    """valid / valid_many with the kernel against the reference path and against the numpy
    pre-test: verdicts, ``checks`` and the shared counter (the planner's budget)."""
    rng = np.random.default_rng(5)
    batches = 0
    for scene, Q, flags in _scenes(context, rng):
        ref = _singles(scene, Q, flags, fast=False)
        assert _singles(scene, Q, flags, fast=True) == ref
        for lo in range(0, len(Q), 20):
            chunk = Q[lo : lo + 70]
            want = _batch(scene, chunk, flags, fast=False)
            assert _batch(scene, chunk, flags, fast=True) == want
            monkeypatch.setattr(scene_mod, "KERNEL_PRETEST", False)
            assert _batch(scene, chunk, flags, fast=True) == want
            monkeypatch.setattr(scene_mod, "KERNEL_PRETEST", True)
            batches += 1
    assert batches > 100


def test_a_sphere_distance_at_its_threshold_is_left_to_numpy(
    context: MotionContext, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With a band of 10 m around the sphere thresholds every chunk with a sphere test is
    ambiguous: the numpy pre-test decides them, with the reference's verdicts and counts."""
    monkeypatch.setattr(scene_kernels, "SPHERE_TOL_M", 10.0)
    calls = [0]
    numpy_pairs = TaskScene._numpy_pairs

    def spy(self: TaskScene, *args: Any) -> scene_mod._Pairs:
        calls[0] += 1
        return numpy_pairs(self, *args)

    monkeypatch.setattr(TaskScene, "_numpy_pairs", spy)
    rng = np.random.default_rng(7)
    for scene, Q, flags in _scenes(context, rng):
        assert _batch(scene, Q[:60], flags, fast=True) == _batch(scene, Q[:60], flags, fast=False)
    assert calls[0] > 20


def _broken_kernel(fn: Callable[..., Any], how: str) -> Callable[..., Any]:
    """``chunk_pairs`` with its inputs broken: ``bounds``, every k-DOP bound (world and
    mover-mover) 5 mm too small; ``boxes``, the movers' boxes half as large (bounds and
    separating axes)."""

    def broken(*args: Any) -> Any:
        a = list(args)
        if how == "bounds":
            a[6] = -0.005  # eps: the growth of every bound
        else:
            a[3] = a[3] * 0.5  # the movers' half extents
        return fn(*a)

    return broken


@pytest.mark.parametrize("how", ["bounds", "boxes"])
def test_a_broken_kernel_is_caught(context: MotionContext, monkeypatch: pytest.MonkeyPatch, how: str) -> None:
    monkeypatch.setattr(scene_kernels, "chunk_pairs", _broken_kernel(scene_kernels.chunk_pairs, how))
    with pytest.raises(AssertionError):
        _compare(context, truth_every=1)


@pytest.mark.parametrize("arm", [0, 1])
def test_chunked_fk_is_bit_identical(arm: int) -> None:
    """``FastChain.batch_rows`` (the FK of a chunk alone, as ``valid_many`` computes it)
    against the rows of the whole batch's FK, bit for bit, for the chunks ``_check_fast``
    makes and for arbitrary ones (a lone row of a longer batch included)."""
    cell = Cell.build(default_cell(True))
    chain = scene_mod.ArmCollider(cell.arms[arm]).chain
    assert chain.rows_independent
    a = cell.arms[arm]
    rng = np.random.default_rng(arm)
    rows = 0
    for n in (1, 2, 3, 8, 9, 33, 41, 170, 300):
        for _ in range(4):
            Q = rng.uniform(a.lower, a.upper, size=(n, len(a.lower)))
            F, P = chain.batch(Q)
            cuts: list[tuple[int, int]] = []
            s, size = 0, scene_mod.FAST_FIRST_CHUNK
            while s < n:
                cuts.append((s, min(n, s + size)))
                s, size = s + size, size * scene_mod.FAST_CHUNK_GROWTH
            for _ in range(6):
                s = int(rng.integers(0, n))
                cuts.append((s, int(rng.integers(s + 1, n + 1))))
            cuts += [(i, i + 1) for i in range(min(n, 5))] + [(n - 1, n)]
            for s, e in cuts:
                f, p = chain.batch_rows(Q, s, e)
                assert f.tobytes() == np.ascontiguousarray(F[s:e]).tobytes()
                assert p.tobytes() == np.ascontiguousarray(P[s:e]).tobytes()
                rows += e - s
    assert rows > 5000


def _rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random rotation matrices (n, 3, 3), with some near an axis (aligned boxes, where one
    face normal alone separates)."""
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    q *= np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1
    aligned = rng.random(n) < 0.3
    q[aligned] = np.eye(3) + rng.normal(scale=0.02, size=(int(aligned.sum()), 3, 3))
    q[aligned], _ = np.linalg.qr(q[aligned])
    return q


def test_kernel_bounds_match_moving_boxes() -> None:
    """:func:`scene_kernels.mover_bounds` against :meth:`scene_fast.MovingBoxes.bounds`, one
    box unknown: equal to rounding (both are grown by ``BOUNDS_EPS_M`` over the exact box)."""
    rng = np.random.default_rng(3)
    m = 9
    boxes: list[LocalBox | None] = [
        LocalBox(rng.normal(scale=0.1, size=3), _rotations(rng, 1)[0], rng.uniform(0.005, 0.3, size=3))
        for _ in range(m)
    ]
    boxes[4] = None
    mb = scene_fast.MovingBoxes(boxes)
    T = np.tile(np.eye(4), (50, m, 1, 1))
    T[:, :, :3, :3] = _rotations(rng, 50 * m).reshape(50, m, 3, 3)
    T[:, :, :3, 3] = rng.normal(scale=1.0, size=(50, m, 3))
    lo, hi, c, R = mb.bounds(T)
    klo, khi, kc, kR = scene_kernels.mover_bounds(T, *scene_mod._boxes_args(mb), KDOP_AXES, BOUNDS_EPS_M)
    assert np.isinf(klo[:, 4]).all() and np.isinf(khi[:, 4]).all()
    for a, b in ((lo, klo), (hi, khi), (c, kc), (R, kR)):
        fin = np.isfinite(a)
        assert (np.isfinite(b) == fin).all()
        assert np.abs(a[fin] - b[fin]).max() < 1e-12


def _sat_axes(A: np.ndarray, B: np.ndarray, ea: np.ndarray, eb: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Per pair (P, 15): which of the 15 axes separates the boxes (A's faces, B's faces, the
    nine edge pairs), from the plain formula (for the sample's coverage)."""
    rm = np.einsum("pki,pkj->pij", A, B)
    ra = np.abs(rm) + 1e-9
    t = np.einsum("pki,pk->pi", A, d)
    out = np.zeros((len(A), 15), dtype=bool)
    out[:, :3] = np.abs(t) > ea + np.einsum("pij,pj->pi", ra, eb)
    out[:, 3:6] = np.abs(np.einsum("pi,pij->pj", t, rm)) > np.einsum("pi,pij->pj", ea, ra) + eb
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            lhs = np.abs(t[:, i2] * rm[:, i1, j] - t[:, i1] * rm[:, i2, j])
            rhs = (
                ea[:, i1] * ra[:, i2, j]
                + ea[:, i2] * ra[:, i1, j]
                + eb[:, j1] * ra[:, i, j2]
                + eb[:, j2] * ra[:, i, j1]
            )
            out[:, 6 + 3 * i + j] = lhs > rhs
    return out


def test_kernel_separating_axes_match_numpy() -> None:
    """The kernel's box test against :func:`scene_fast.boxes_apart` on random pairs of boxes
    close to touching, among them pairs that each one of the 15 axes alone separates: the same
    answer for every pair (so a dropped or wrong axis is caught)."""
    rng = np.random.default_rng(4)
    n = 30000
    A, B = _rotations(rng, n), _rotations(rng, n)
    ha = rng.uniform(0.005, 0.2, size=(n, 3)) * rng.choice([1.0, 0.05], size=(n, 3), p=[0.7, 0.3])
    hb = rng.uniform(0.005, 0.2, size=(n, 3)) * rng.choice([1.0, 0.05], size=(n, 3), p=[0.7, 0.3])
    ca = rng.normal(scale=0.5, size=(n, 3))
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    reach = np.linalg.norm(ha, axis=1) + np.linalg.norm(hb, axis=1)
    cb = ca + u * (reach * rng.uniform(0.3, 1.0, size=n))[:, None]
    eps = BOUNDS_EPS_M
    want = scene_fast.boxes_apart(A, B, ha + eps, hb + eps, cb - ca)
    alone = _sat_axes(A, B, ha + eps, hb + eps, cb - ca)
    only = alone & (alone.sum(axis=1) == 1)[:, None]
    assert (only.sum(axis=0) >= 5).all(), only.sum(axis=0)  # every axis alone decides some pairs
    assert 0.2 < want.mean() < 0.8
    bR = np.stack([A, B], axis=1)[None].reshape(1, 2 * n, 3, 3)
    bc = np.stack([ca, cb], axis=1).reshape(1, 2 * n, 3)
    h = np.stack([ha, hb], axis=1).reshape(2 * n, 3)
    Rm, Ra, t = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    got = np.array(
        [
            scene_kernels._boxes_apart(
                bR, bc, h, 0, 2 * p, 2 * p + 1, eps, scene_kernels.SAT_COS_EPS, Rm, Ra, t
            )
            for p in range(n)
        ]
    )
    assert (got == want).all(), np.flatnonzero(got != want)[:10]


def test_kernel_world_candidates_match_the_index(context: MotionContext) -> None:
    """The kernel's walk of the world index (a mover's bounds united over a chunk) against
    :meth:`scene_fast.WorldIndex.query`: the same (mover, object) candidates, in order."""
    rng = np.random.default_rng(9)
    tested = found = 0
    for scene, Q, flags in _scenes(context, rng):
        if flags.get("carrying"):
            continue
        index = scene.worlds.world.index
        for s, e in _chunks(len(Q)):
            flange, poses = scene.collider.chain.batch_rows(Q, s, e)
            movers_T, _, _ = scene._mover_poses(flange, poses, None)
            lo, hi, _, _ = scene._boxes_free.bounds(movers_T)
            rm = scene._robot_movers
            want_m, want_w = index.query(lo[:, rm].min(axis=0), hi[:, rm].max(axis=0))
            w_lo, w_hi, leaf_lo, leaf_hi, members, size = scene_mod._index_args(index)
            got_m, got_w = scene_kernels._swept_candidates(
                lo, hi, rm, w_lo, w_hi, leaf_lo, leaf_hi, members, size
            )
            assert got_m.tolist() == want_m.tolist() and got_w.tolist() == want_w.tolist()
            tested += 1
            found += len(got_m)
    assert tested > 100 and found > 10 * tested, (tested, found)


def test_kernel_bound_tests_match_numpy() -> None:
    """The kernel's three k-DOP overlap tests against :func:`scene_fast.overlap` on bounds
    that overlap but along one direction (each of the 13 in turn) or along none, and that
    touch exactly: the same answer (a dropped direction or a strict test is caught; in the
    pipeline the boxes' test after it would hide a dropped direction)."""
    rng = np.random.default_rng(11)
    n, D = 2000, len(KDOP_AXES)
    lo = rng.uniform(-1.0, 0.0, size=(n, 2, D))
    lo[:, 1] = lo[:, 0] + rng.uniform(-0.4, 0.4, size=(n, D))  # overlapping along every direction
    hi = lo + rng.uniform(0.5, 1.5, size=(n, 2, D))
    apart = rng.integers(-1, D, size=n)  # the direction made apart, -1: none
    touch = rng.random(n) < 0.2
    for p in np.flatnonzero(apart >= 0):
        d = apart[p]
        lo[p, 1, d] = hi[p, 0, d] if touch[p] else hi[p, 0, d] + 1e-3  # touching still overlaps
        hi[p, 1, d] = lo[p, 1, d] + 0.5
    want = scene_fast.overlap(lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1])
    assert 0.2 < want.mean() < 0.8
    movers_lo, movers_hi = lo[None], hi[None]  # (1 configuration, 2n movers as pairs)
    for p in range(n):
        w_lo, w_hi = lo[p, 1:], hi[p, 1:]
        assert (
            scene_kernels._movers_meet(
                movers_lo.reshape(1, 2 * n, D), movers_hi.reshape(1, 2 * n, D), 0, 2 * p, 2 * p + 1
            )
            == want[p]
        )
        assert scene_kernels._mover_meets(movers_lo[:, p], movers_hi[:, p], 0, 0, w_lo, w_hi, 0) == want[p]
        assert scene_kernels._union_meets(lo[p, 0], hi[p, 0], w_lo, w_hi, 0) == want[p]
