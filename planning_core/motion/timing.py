"""Time parameterisation of joint-space paths under joint speed and acceleration limits.

A path is a list of *segments*; each segment is a polyline of joint configurations
(radians, URDF joint order) that the arm follows rest-to-rest: it starts and ends at zero
velocity. Along a segment the arm moves with one trapezoidal (or, when too short to reach
cruise speed, triangular) profile of the arc length ``s``; all joints are synchronised to
the slowest one, i.e. the path speed limit is ``min_j v_j / |dq_j/ds|`` over the whole
polyline (likewise for acceleration). RRT-Connect edges are separate segments (they meet at
corners, where the arm must stop); a densely sampled straight Cartesian approach is one
segment (its joint-space polyline is nearly straight).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def trapezoid_time(distance: float, v_max: float, a_max: float) -> float:
    """Rest-to-rest time (s) to cover ``distance`` with speed and acceleration limits."""
    if distance <= 0.0:
        return 0.0
    if distance >= v_max * v_max / a_max:  # reaches cruise speed
        return distance / v_max + v_max / a_max
    return 2.0 * float(np.sqrt(distance / a_max))


def invert_profile(s: FloatArray, length: float, v: float, a: float) -> FloatArray:
    """Times at which the rest-to-rest profile reaches arc lengths ``s``."""
    total = trapezoid_time(length, v, a)
    t_acc = v / a
    if length < v * t_acc:
        t_acc = float(np.sqrt(length / a))
        v = a * t_acc
        total = 2.0 * t_acc
    s_acc = 0.5 * a * t_acc**2
    t = np.where(
        s <= s_acc,
        np.sqrt(2.0 * np.clip(s, 0.0, None) / a),
        np.where(
            s <= length - s_acc,
            t_acc + (s - s_acc) / max(v, 1e-12),
            total - np.sqrt(2.0 * np.clip(length - s, 0.0, None) / a),
        ),
    )
    return np.asarray(t, dtype=float)


def segment_timing(polyline: FloatArray, v_max: FloatArray, a_max: FloatArray) -> FloatArray:
    """Times (s, from the segment start) of the vertices of one rest-to-rest segment.

    ``polyline``: (N, J) configurations; ``v_max``/``a_max``: (J,) joint limits (rad/s,
    rad/s^2). The arc length is Euclidean in joint space; the path speed/acceleration
    limits are those of the most constrained joint on the most constrained piece.
    """
    q = np.asarray(polyline, dtype=float)
    if len(q) < 2:
        return np.zeros(len(q))
    dq = np.diff(q, axis=0)
    ds = np.linalg.norm(dq, axis=1)
    length = float(ds.sum())
    if length <= 1e-12:
        return np.zeros(len(q))
    moving = ds > 1e-12
    v, a = path_limits(dq[moving], ds[moving], v_max, a_max)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    return invert_profile(s, length, v, a)


def path_limits(dq: FloatArray, ds: FloatArray, v_max: FloatArray, a_max: FloatArray) -> tuple[float, float]:
    """(speed, acceleration) limits along the arc length of polyline pieces ``dq`` (P, J) of
    lengths ``ds`` (P,): those of the most constrained joint on the most constrained piece."""
    ratio = np.abs(dq) / ds[:, None]  # |dq_j/ds| per piece, <= 1
    with np.errstate(divide="ignore"):
        v = float(np.min(np.where(ratio > 1e-12, v_max[None, :] / ratio, np.inf)))
        a = float(np.min(np.where(ratio > 1e-12, a_max[None, :] / ratio, np.inf)))
    return v, a


def time_path(
    segments: list[FloatArray],
    v_max: FloatArray,
    a_max: FloatArray,
    dwell_after: dict[int, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Timed waypoints of a path made of rest-to-rest segments.

    Consecutive segments share their end/start configuration (it appears once in the
    output). ``dwell_after[k]`` adds a stop of that many seconds after segment ``k`` (e.g.
    the tool's operation time at the grasp), emitted as a second waypoint at the same
    configuration. Returns ``(times (N,), q (N, J))``.
    """
    dwell_after = dwell_after or {}
    ts: list[float] = []
    qs: list[FloatArray] = []
    t0 = 0.0
    for k, seg in enumerate(segments):
        seg = np.asarray(seg, dtype=float)
        times = segment_timing(seg, v_max, a_max) + t0
        start = 1 if qs else 0
        for i in range(start, len(seg)):
            ts.append(float(times[i]))
            qs.append(seg[i])
        t0 = float(times[-1]) if len(seg) else t0
        extra = dwell_after.get(k, 0.0)
        if extra > 0.0 and qs:
            t0 += extra
            ts.append(t0)
            qs.append(qs[-1].copy())
    if not qs:
        return np.zeros(0), np.zeros((0, len(v_max)))
    return np.asarray(ts), np.asarray(qs)


def path_length(q: FloatArray) -> float:
    """Joint-space length (rad, Euclidean) of a polyline of configurations."""
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())


def travel_time(q_from: FloatArray, q_to: FloatArray, v_max: FloatArray, a_max: FloatArray) -> float:
    """Rest-to-rest time of a straight joint-space move, all joints synchronised."""
    d = np.abs(np.asarray(q_to, dtype=float) - np.asarray(q_from, dtype=float))
    return float(
        max(
            (trapezoid_time(float(dj), float(v), float(a)) for dj, v, a in zip(d, v_max, a_max, strict=True)),
            default=0.0,
        )
    )
