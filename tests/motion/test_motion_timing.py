"""Time parameterisation: trapezoidal / triangular profiles, synchronised joints, dwell."""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.motion.timing import path_length, segment_timing, time_path, trapezoid_time, travel_time


def test_trapezoid_and_triangle_times() -> None:
    # cruise reached: d / v + v / a
    assert trapezoid_time(2.0, 1.0, 2.0) == pytest.approx(2.0 + 0.5)
    # too short to cruise: 2 sqrt(d / a)
    assert trapezoid_time(0.1, 1.0, 2.0) == pytest.approx(2 * np.sqrt(0.05))
    assert trapezoid_time(0.0, 1.0, 1.0) == 0.0


def test_segment_is_synchronised_to_the_slowest_joint() -> None:
    v = np.array([1.0, 0.25])
    a = np.array([4.0, 1.0])
    seg = np.array([[0.0, 0.0], [1.0, 1.0]])
    t = segment_timing(seg, v, a)
    # joint 2 (slow) alone needs trapezoid_time(1, 0.25, 1)
    assert t[-1] == pytest.approx(trapezoid_time(1.0, 0.25, 1.0))
    assert t[0] == 0.0


def test_dense_polyline_times_are_monotone_and_respect_speed() -> None:
    rng = np.random.default_rng(3)
    v = np.array([1.0, 2.0, 0.5])
    a = np.array([2.0, 4.0, 1.0])
    line = np.linspace([0.0, 0.0, 0.0], [0.4, -0.8, 0.3], 25) + rng.normal(0, 1e-3, (25, 3))
    t = segment_timing(line, v, a)
    dt = np.diff(t)
    assert np.all(dt > 0)
    speed = np.abs(np.diff(line, axis=0)) / dt[:, None]
    assert np.all(speed <= v * (1 + 1e-6))  # mean speed per piece never above the limit


def test_time_path_shares_vertices_and_dwells() -> None:
    v = np.ones(2)
    a = np.ones(2)
    s1 = np.array([[0.0, 0.0], [1.0, 0.0]])
    s2 = np.array([[1.0, 0.0], [1.0, 1.0]])
    ts, qs = time_path([s1, s2], v, a, dwell_after={0: 3.0})
    # 2 + dwell copy + 1 = 4 waypoints
    assert len(ts) == 4
    np.testing.assert_allclose(qs[1], qs[2])
    assert ts[2] - ts[1] == pytest.approx(3.0)
    one = trapezoid_time(1.0, 1.0, 1.0)
    assert ts[-1] == pytest.approx(2 * one + 3.0)
    assert path_length(np.vstack([s1, s2[1:]])) == pytest.approx(2.0)


def test_travel_time_uses_the_slowest_joint() -> None:
    t = travel_time(np.zeros(2), np.array([1.0, 0.1]), np.array([1.0, 1.0]), np.array([1.0, 1.0]))
    assert t == pytest.approx(trapezoid_time(1.0, 1.0, 1.0))
