"""RRT-Connect wrapper, shortcutting, fast forward kinematics and the collision scene."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning_core.cell import Cell
from planning_core.motion.planner import RRTConnect, path_valid, shortcut
from planning_core.motion.scene import FastChain, _van_der_corput


@dataclass
class WallChecker:
    """6-D toy space with a wall |q0| < 0.5 except a gap at q1 > 2 (counts its checks)."""

    step: float = 0.01
    checks: int = 0

    def valid(self, q: np.ndarray) -> bool:
        self.checks += 1
        return not (abs(q[0]) < 0.5 and q[1] < 2.0)

    def segment(self, a: np.ndarray, b: np.ndarray) -> bool:
        n = max(2, int(np.ceil(np.max(np.abs(b - a)) / self.step)))
        return all(self.valid(a + s * (b - a)) for s in np.linspace(0, 1, n + 1)[1:])


@dataclass
class ClosedWall(WallChecker):
    """The same wall without its gap: start and goal are disconnected."""

    def valid(self, q: np.ndarray) -> bool:
        self.checks += 1
        return not abs(q[0]) < 0.5


def test_rrt_connect_finds_a_valid_deterministic_path() -> None:
    rrt = RRTConnect(-3 * np.ones(6), 3 * np.ones(6))
    start, goal = -np.ones(6), np.ones(6)
    paths = []
    for _ in range(2):
        chk = WallChecker()
        path, why = rrt.plan(start, goal, chk, np.random.default_rng(7), 20000, 5.0)
        assert path is not None, why
        assert why == "rrt-connect"
        np.testing.assert_allclose(path[0], start)
        np.testing.assert_allclose(path[-1], goal)
        assert path_valid(path, WallChecker())
        paths.append(path)
    np.testing.assert_allclose(paths[0], paths[1])  # same seed, same path


def test_rrt_reports_invalid_goal_and_direct_paths() -> None:
    rrt = RRTConnect(-3 * np.ones(6), 3 * np.ones(6))
    chk = WallChecker()
    path, why = rrt.plan(-np.ones(6), np.zeros(6), chk, np.random.default_rng(0), 1000, 1.0)
    assert path is None and "goal" in why
    path, why = rrt.plan(np.ones(6), 2 * np.ones(6), chk, np.random.default_rng(0), 1000, 1.0)
    assert path is not None and why == "direct" and len(path) == 2
    # a closed wall: the check budget ends the search, no path is returned
    closed = ClosedWall()
    path, why = rrt.plan(-np.ones(6), np.ones(6), closed, np.random.default_rng(0), 300, 5.0)
    assert path is None and "no path" in why
    assert closed.checks < 300 + 1000  # stopped near the budget (one edge may finish)


def test_shortcut_keeps_validity_and_never_lengthens() -> None:
    rng = np.random.default_rng(1)
    path = np.vstack([-np.ones(6), rng.uniform(1, 2, (6, 6)), np.ones(6)])
    path[:, 0] = np.abs(path[:, 0]) + 0.6  # all on the free side of the wall
    path[0, 0] = path[-1, 0] = 0.6
    out = shortcut(path, WallChecker())
    assert len(out) == 2  # free space: straight line
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()  # noqa: E731
    assert length(out) <= length(path)
    around = np.array(
        [[-1.0, 0, 0, 0, 0, 0], [-1.0, 2.5, 0, 0, 0, 0], [1.0, 2.5, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0]]
    )
    out = shortcut(around, WallChecker())
    assert path_valid(out, WallChecker())
    assert len(out) >= 3  # the wall forces a detour


def test_van_der_corput_is_a_permutation_middle_first() -> None:
    p = _van_der_corput(7)
    assert sorted(p.tolist()) == list(range(7))
    assert p[0] == 3


def test_fast_chain_matches_the_arm_model(stage_cell: Cell) -> None:
    arm = stage_cell.arms[0]
    chain = FastChain(arm)
    assert chain.ok
    Q = np.random.default_rng(0).uniform(arm.lower, arm.upper, (5, len(arm.lower)))
    F, L = chain.batch(Q)
    for k, q in enumerate(Q):
        flange, links = chain.poses(q)
        np.testing.assert_allclose(flange, arm.fk(q), atol=1e-12)
        np.testing.assert_allclose(np.asarray(links), np.asarray(arm.link_poses(q)), atol=1e-12)
        np.testing.assert_allclose(F[k], flange, atol=1e-12)
        np.testing.assert_allclose(L[k], np.asarray(links), atol=1e-12)
