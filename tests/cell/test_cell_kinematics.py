"""FK against yourdfpy, IK round trips, DLS fallback."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
import yourdfpy

from planning_core.cell import Cell, default_cell
from planning_core.cell.kinematics import dls_ik
from planning_core.cell.robot import RobotModel, load_robot
from planning_core.cell.runtime import ArmModel

BUILTINS = ["builtin:kuka_kr16", "builtin:abb_irb140"]


@pytest.fixture(scope="module")
def cell() -> Cell:
    return Cell.build(default_cell())


@pytest.mark.parametrize("spec", BUILTINS)
def test_fk_matches_yourdfpy(spec: str) -> None:
    robot = load_robot(spec)
    urdf = yourdfpy.URDF.load(
        io.StringIO(robot.source.xml),
        load_meshes=False,
        load_collision_meshes=False,
        filename_handler=lambda f: f,
    )
    rng = np.random.default_rng(7)
    qs = rng.uniform(robot.lower, robot.upper, size=(20, robot.n_joints))
    batch = robot.fk(qs)
    frames = robot.frames(qs)
    for k, q in enumerate(qs):
        urdf.update_cfg(q)
        ref = urdf.get_transform(robot.tip_link, robot.base_link)
        assert np.allclose(batch[k], ref, atol=1e-9)
        assert np.allclose(robot.fk(q), ref, atol=1e-9)
        for li, name in zip(robot.collision_frame_index, robot.collision_links, strict=True):
            assert np.allclose(frames[k, li], urdf.get_transform(name, robot.base_link), atol=1e-9)


def test_irb140_is_scaled_to_real_size() -> None:
    robot = load_robot("builtin:abb_irb140")
    T = robot.fk(np.zeros(robot.n_joints))
    # real IRB140 at zero: flange 0.07 + 0.38 + 0.065 m ahead, shoulder 0.352 + 0.36 m up (within ~3 %)
    assert T[0, 3] == pytest.approx(0.515, rel=0.03)
    assert T[2, 3] == pytest.approx(0.712, rel=0.03)
    extent = np.ptp(np.vstack([m.vertices for m in robot.collision_meshes]), axis=0)
    assert extent.max() < 1.0  # meshes scaled with the joints


def _round_trip(arm: ArmModel, n: int, rng: np.random.Generator) -> tuple[int, float]:
    ok = 0
    t = 0.0
    for _ in range(n):
        q_true = rng.uniform(arm.lower, arm.upper)
        target = arm.fk(q_true)
        t0 = time.perf_counter()
        q = arm.ik(target, seed=arm.home_q, rng=rng)
        t += time.perf_counter() - t0
        if q is None:
            continue
        assert arm.within_limits(q)
        T = arm.fk(q)
        assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-3
        cos = (np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2
        assert np.arccos(np.clip(cos, -1, 1)) < 1e-3
        ok += 1
    return ok, t / n


def test_ik_round_trip_default_arms(cell: Cell) -> None:
    rng = np.random.default_rng(11)
    for arm in cell.arms:
        ok, _ = _round_trip(arm, 50, rng)
        assert ok >= 48, f"{arm.name}: {ok}/50"


def test_ik_round_trip_irb140() -> None:
    robot = load_robot("builtin:abb_irb140")
    arm = _standalone_arm(robot, base=np.eye(4))
    ok, _ = _round_trip(arm, 50, np.random.default_rng(5))
    assert ok >= 48


def _standalone_arm(robot: RobotModel, base: np.ndarray) -> ArmModel:
    return ArmModel(
        index=0,
        name="x",
        joint_names=robot.joint_names,
        lower=robot.lower,
        upper=robot.upper,
        max_velocity=robot.velocity,
        max_acceleration=2 * robot.velocity,
        base_transform=base,
        home_q=np.clip(np.zeros(robot.n_joints), robot.lower, robot.upper),
        robot=robot,
        collision_geometries=list(robot.collision_geometries),
        collision_link_names=list(robot.collision_links),
        self_collision_pairs=[],
        flange_links=[],
        base_links=[0],
    )


def test_ik_prefers_the_seed_branch_and_is_in_cell_frame(cell: Cell) -> None:
    arm = cell.arms[1]  # rotated base: catches a missing base transform
    rng = np.random.default_rng(2)
    for _ in range(10):
        q_true = rng.uniform(arm.lower * 0.5, arm.upper * 0.5)
        q = arm.ik(arm.fk(q_true), seed=q_true + 0.01, rng=rng)
        assert q is not None
        assert np.linalg.norm(q - q_true) < 1e-3


def test_ik_unreachable_returns_none(cell: Cell) -> None:
    arm = cell.arms[0]
    T = np.eye(4)
    T[:3, 3] = arm.base_transform[:3, 3] + [3.0, 0.0, 0.5]
    assert arm.ik(T, rng=np.random.default_rng(0)) is None
    # inside the reach sphere but far out of the joint range: straight up through the base column
    T2 = np.eye(4)
    T2[:3, 3] = arm.base_transform[:3, 3] + [0.0, 0.0, 0.05]
    assert arm.ik(T2, rng=np.random.default_rng(0), attempts=3) is None


def test_dls_fallback_solves_and_verifies() -> None:
    robot = load_robot("builtin:kuka_kr16")
    rng = np.random.default_rng(4)
    solved = 0
    for _ in range(10):
        q_true = rng.uniform(robot.lower, robot.upper)
        target = robot.fk(q_true)
        seeds = rng.uniform(robot.lower, robot.upper, size=(8, robot.n_joints))
        qs, ok = dls_ik(robot.steps, robot.n_joints, target, seeds, robot.lower, robot.upper)
        if ok.any():
            solved += 1
            T = robot.fk(qs[ok][0])
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-4
    assert solved >= 8


def test_kr16_uses_closed_form_ik_and_finds_all_branches() -> None:
    robot = load_robot("builtin:kuka_kr16")
    assert robot.ik_backend == "analytic"
    rng = np.random.default_rng(9)
    counts = []
    for _ in range(20):
        q_true = rng.uniform(robot.lower * 0.8, robot.upper * 0.8)
        target = robot.fk(q_true)
        Q = robot.analytic_solutions(target, seed=q_true)
        # the configuration itself is among the solutions (closest to itself)
        assert np.min(np.linalg.norm(Q - q_true, axis=1)) < 1e-6
        for q in Q:
            assert np.allclose(robot.fk(q), target, atol=1e-6)
        counts.append(len(Q))
    # a 6R arm with a spherical wrist has up to 8 branches; limits remove some
    assert max(counts) >= 4


def test_closed_form_ik_is_deterministic_and_globally_closest(cell: Cell) -> None:
    arm = cell.arms[0]
    rng = np.random.default_rng(21)
    for _ in range(10):
        target = arm.fk(rng.uniform(arm.lower, arm.upper))
        seed = rng.uniform(arm.lower, arm.upper)
        q1 = arm.ik(target, seed=seed, rng=np.random.default_rng(1))
        q2 = arm.ik(target, seed=seed, rng=np.random.default_rng(2))
        assert q1 is not None and q2 is not None
        assert np.array_equal(q1, q2)
        # no TRAC-IK solution from many restarts is closer to the seed
        base_target = np.linalg.inv(arm.base_transform) @ target
        seeds = np.vstack([seed, rng.uniform(arm.lower, arm.upper, size=(15, 6))])
        others = arm.robot.ik_candidates(base_target, seeds)
        if others:
            near = arm.robot.nearest_equivalent(np.asarray(others), seed)
            near = near[np.all((near >= arm.lower) & (near <= arm.upper), axis=1)]
            if len(near):
                assert np.linalg.norm(q1 - seed) <= np.min(np.linalg.norm(near - seed, axis=1)) + 1e-4


def test_irb140_near_closed_form_is_deterministic() -> None:
    robot = load_robot("builtin:abb_irb140")
    assert robot.has_analytic_ik and not robot.analytic_is_exact
    arm = _standalone_arm(robot, base=np.eye(4))
    rng = np.random.default_rng(8)
    for _ in range(10):
        target = arm.fk(rng.uniform(arm.lower, arm.upper))
        q1 = arm.ik(target, rng=np.random.default_rng(1))
        q2 = arm.ik(target, rng=np.random.default_rng(2))
        assert (q1 is None) == (q2 is None)
        if q1 is not None and q2 is not None:
            assert np.allclose(q1, q2, atol=1e-9)


def test_ik_all_lists_every_branch_closest_first(cell: Cell) -> None:
    arm = cell.arms[0]
    T = cell.tool_station_pose(0)
    sols = arm.ik_all(T, seed=arm.home_q)
    assert len(sols) >= 2
    d = [float(np.linalg.norm(q - arm.home_q)) for q in sols]
    assert d == sorted(d)
    best = arm.ik(T, seed=arm.home_q)
    assert best is not None
    assert np.array_equal(sols[0], best)
    for q in sols:
        assert arm.within_limits(q)
        assert np.allclose(arm.fk(q), T, atol=1e-6)
    # distinct branches
    assert all(np.linalg.norm(a - b) > 1e-4 for i, a in enumerate(sols) for b in sols[i + 1 :])
