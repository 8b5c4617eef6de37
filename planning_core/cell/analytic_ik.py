"""Closed-form IK for 6R arms with a spherical wrist and a planar (ortho-parallel) arm.

Most industrial 6-axis arms (KUKA KR, ABB IRB 2400/4600, Fanuc, ...) have this layout:
axis 1 perpendicular to the parallel axes 2 and 3, the shoulder, elbow and wrist centre in
one plane through axis 1 (no lateral offset), and axes 4, 5, 6 meeting in one point. For
such a chain every IK solution (up to 8 branches, times 2 pi multiples of wide joints) is
found exactly with the Paden-Kahan subproblems in product-of-exponentials form, so the
solution closest to a seed is *globally* closest and the result is deterministic (TRAC-IK
is time-bounded and restarts from random seeds internally, so its branch can vary from run
to run).

:func:`build_analytic_ik` inspects a chain at q = 0, returns None when the layout does not
match, and otherwise self-tests against FK on random configurations before it is used.
Frames: the robot's base-link frame; metres, radians.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from planning_core.cell.kinematics import ChainStep, chain_frames

log = logging.getLogger(__name__)

GEOM_TOL = 1e-6
# Chains within this of the ideal layout (e.g. a wrist whose axes miss by a few mm) are solved
# on the ideal layout and every branch is then polished by damped least squares.
NEAR_TOL_M = 0.01
SELF_TEST_SAMPLES = 40


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross has ~10 us of overhead per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


# The solver works on Python floats: for 3-vectors and 3x3 matrices that is several times
# faster than numpy, whose per-call overhead dominates at this size.
V3 = tuple[float, float, float]
M3 = tuple[V3, V3, V3]  # rows


def _dot(a: V3, b: V3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _vcross(a: V3, b: V3) -> V3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _sub(a: V3, b: V3) -> V3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add(a: V3, b: V3) -> V3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(a: V3, k: float) -> V3:
    return (a[0] * k, a[1] * k, a[2] * k)


def _mv(M: M3, v: V3) -> V3:
    return (_dot(M[0], v), _dot(M[1], v), _dot(M[2], v))


def _mtv(M: M3, v: V3) -> V3:
    """M^T v."""
    return (
        M[0][0] * v[0] + M[1][0] * v[1] + M[2][0] * v[2],
        M[0][1] * v[0] + M[1][1] * v[1] + M[2][1] * v[2],
        M[0][2] * v[0] + M[1][2] * v[1] + M[2][2] * v[2],
    )


def _mm(A: M3, B: M3) -> M3:
    Bt = ((B[0][0], B[1][0], B[2][0]), (B[0][1], B[1][1], B[2][1]), (B[0][2], B[1][2], B[2][2]))
    return (
        (_dot(A[0], Bt[0]), _dot(A[0], Bt[1]), _dot(A[0], Bt[2])),
        (_dot(A[1], Bt[0]), _dot(A[1], Bt[1]), _dot(A[1], Bt[2])),
        (_dot(A[2], Bt[0]), _dot(A[2], Bt[1]), _dot(A[2], Bt[2])),
    )


def _mtm(A: M3, B: M3) -> M3:
    """A^T B."""
    At = ((A[0][0], A[1][0], A[2][0]), (A[0][1], A[1][1], A[2][1]), (A[0][2], A[1][2], A[2][2]))
    return _mm(At, B)


def _rot3(w: V3, t: float) -> M3:
    """Rotation about unit axis ``w`` by ``t`` (Rodrigues)."""
    x, y, z = w
    c, s = math.cos(t), math.sin(t)
    C = 1.0 - c
    return (
        (c + x * x * C, x * y * C - z * s, x * z * C + y * s),
        (y * x * C + z * s, c + y * y * C, y * z * C - x * s),
        (z * x * C - y * s, z * y * C + x * s, c + z * z * C),
    )


def _v(a: np.ndarray) -> V3:
    return (float(a[0]), float(a[1]), float(a[2]))


def _m(a: np.ndarray) -> M3:
    return (_v(a[0]), _v(a[1]), _v(a[2]))


def _sub1(w: V3, p: V3, q: V3) -> float:
    """Angle about unit axis ``w`` (through the origin) turning vector ``p`` onto ``q``."""
    u = _sub(p, _scale(w, _dot(w, p)))
    v = _sub(q, _scale(w, _dot(w, q)))
    return math.atan2(_dot(w, _vcross(u, v)), _dot(u, v))


def _sub2(w1: V3, w2: V3, p: V3, q: V3) -> list[tuple[float, float]]:
    """(t1, t2) with rot(w1, t1) rot(w2, t2) p = q, axes through the origin (0-2 solutions)."""
    c = _dot(w1, w2)
    den = c * c - 1.0
    if abs(den) < 1e-12:
        return []
    a = (c * _dot(w2, p) - _dot(w1, q)) / den
    b = (c * _dot(w1, q) - _dot(w2, p)) / den
    cr = _vcross(w1, w2)
    g2 = (_dot(p, p) - a * a - b * b - 2 * a * b * c) / _dot(cr, cr)
    if g2 < -1e-9:
        return []
    g = math.sqrt(max(g2, 0.0))
    out = []
    for gg in (g, -g) if g > 0 else (0.0,):
        z = _add(_add(_scale(w1, a), _scale(w2, b)), _scale(cr, gg))
        out.append((-_sub1(w1, q, z), _sub1(w2, p, z)))
    return out


def _sub3(w: V3, r: V3, p: V3, q: V3, delta: float) -> list[float]:
    """Angles about the axis (w through r) bringing point p to distance ``delta`` from q."""
    u = _sub(p, r)
    v = _sub(q, r)
    up = _sub(u, _scale(w, _dot(w, u)))
    vp = _sub(v, _scale(w, _dot(w, v)))
    d2 = delta * delta - _dot(w, _sub(p, q)) ** 2
    if d2 < -1e-12:
        return []
    dp2 = max(d2, 0.0)
    nu, nv = math.sqrt(_dot(up, up)), math.sqrt(_dot(vp, vp))
    if nu < 1e-12 or nv < 1e-12:
        return []
    t0 = math.atan2(_dot(w, _vcross(up, vp)), _dot(up, vp))
    cosphi = (nu * nu + nv * nv - dp2) / (2 * nu * nv)
    if cosphi > 1.0 + 1e-9 or cosphi < -1.0 - 1e-9:
        return []
    phi = math.acos(min(1.0, max(-1.0, cosphi)))
    return [t0 - phi, t0 + phi] if phi > 1e-12 else [t0]


@dataclass(frozen=True)
class AnalyticIK:
    """Spatial axes ``w`` (6, 3) and points ``p`` (6, 3) at q = 0, wrist centre ``c0`` and the
    wrist centre in the flange frame ``c_flange`` (homogeneous 4-vector); ``flange0`` is FK(0).
    ``exact`` is False for a near layout (branches need polishing)."""

    w: np.ndarray
    p: np.ndarray
    c0: np.ndarray
    c_flange: np.ndarray
    flange0: np.ndarray
    exact: bool = True
    _f: dict[str, object] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        r = _cross(self.w[5], np.array([1.0, 0.0, 0.0]))
        if np.linalg.norm(r) < 1e-3:
            r = _cross(self.w[5], np.array([0.0, 1.0, 0.0]))
        self._f.update(
            w=[_v(a) for a in self.w],
            p=[_v(a) for a in self.p],
            c0=_v(self.c0),
            cf=_v(self.c_flange[:3]),
            R0=_m(self.flange0[:3, :3]),
            w6_perp=_v(r / np.linalg.norm(r)),
        )

    def solve(self, target: np.ndarray) -> list[np.ndarray]:
        """All solutions (angles wrapped to (-pi, pi]) for a base-frame flange pose; unverified."""
        f = self._f
        w: list[V3] = f["w"]  # type: ignore[assignment]
        p: list[V3] = f["p"]  # type: ignore[assignment]
        c0: V3 = f["c0"]  # type: ignore[assignment]
        cf: V3 = f["cf"]  # type: ignore[assignment]
        R0: M3 = f["R0"]  # type: ignore[assignment]
        r6: V3 = f["w6_perp"]  # type: ignore[assignment]
        Rt = _m(target[:3, :3])
        c = _add(_mv(Rt, cf), _v(target[:3, 3]))  # wrist centre of the target (c_flange[3] == 1)
        d = _sub(c, p[0])
        base1 = math.atan2(-_dot(w[1], d), _dot(_vcross(w[0], w[1]), d))
        # R_target R_flange0^T = R1 R2 R3 R4 R5 R6 (product of exponentials)
        Rw_target = _mm(Rt, (tuple(zip(*R0, strict=True))))  # type: ignore[arg-type]
        sols: list[list[float]] = []
        for t1 in (base1, base1 + math.pi):
            R1 = _rot3(w[0], t1)
            c1 = _add(_mtv(R1, d), p[0])  # wrist target with axis 1 undone
            e = _sub(c1, p[1])
            delta = math.sqrt(_dot(e, e))
            for t3 in _sub3(w[2], p[2], c0, p[1], delta):
                R3 = _rot3(w[2], t3)
                x3 = _add(_mv(R3, _sub(c0, p[2])), p[2])
                t2 = _sub1(w[1], _sub(x3, p[1]), e)
                R123 = _mm(_mm(R1, _rot3(w[1], t2)), R3)
                Rw = _mtm(R123, Rw_target)
                for t4, t5 in _sub2(w[3], w[4], w[5], _mv(Rw, w[5])):
                    R45 = _mm(_rot3(w[3], t4), _rot3(w[4], t5))
                    t6 = _sub1(w[5], r6, _mtv(R45, _mv(Rw, r6)))
                    sols.append([t1, t2, t3, t4, t5, t6])
        if not sols:
            return []
        S = np.asarray(sols)
        return list((S + np.pi) % (2 * np.pi) - np.pi)


def _line_point_distance(w: np.ndarray, p: np.ndarray, x: np.ndarray) -> float:
    v = x - p
    return float(np.linalg.norm(v - (w @ v) * w))


def _closest_point_of_lines(
    w1: np.ndarray, p1: np.ndarray, w2: np.ndarray, p2: np.ndarray
) -> tuple[np.ndarray, float] | None:
    """Midpoint of the closest points of two lines and their distance (None if parallel)."""
    n = _cross(w1, w2)
    nn = float(n @ n)
    if nn < 1e-12:
        return None
    t1 = float(_cross(p2 - p1, w2) @ n) / nn
    t2 = float(_cross(p2 - p1, w1) @ n) / nn
    x1, x2 = p1 + t1 * w1, p2 + t2 * w2
    return (x1 + x2) / 2, float(np.linalg.norm(x1 - x2))


def build_analytic_ik(
    steps: list[ChainStep], n_joints: int, lower: np.ndarray, upper: np.ndarray
) -> AnalyticIK | None:
    """The closed-form solver for this chain, or None if its layout does not fit (or an exact
    layout fails the self-test). A *near* layout (offsets up to ``NEAR_TOL_M``) returns a solver
    with ``exact=False`` whose branches the caller must polish (``RobotModel`` does, and
    self-tests the combination)."""
    if n_joints != 6 or any(s.kind not in ("revolute", "continuous", "fixed") for s in steps):
        return None
    F = chain_frames(steps, np.zeros((1, n_joints)))[0]
    w = np.zeros((6, 3))
    p = np.zeros((6, 3))
    for k, st in enumerate(steps):
        if st.q_index >= 0:
            w[st.q_index] = F[k + 1, :3, :3] @ st.axis
            p[st.q_index] = F[k + 1, :3, 3]
    flange0 = F[-1]
    # Planar arm: axes 2 and 3 parallel, perpendicular to axis 1; shoulder, elbow, wrist in one
    # plane through axis 1 with normal w2. Directions must match exactly; offsets may be near.
    if np.linalg.norm(_cross(w[1], w[2])) > GEOM_TOL or abs(w[0] @ w[1]) > GEOM_TOL:
        return None
    meet = _closest_point_of_lines(w[3], p[3], w[4], p[4])
    if meet is None:
        return None
    c0, miss45 = meet
    miss6 = _line_point_distance(w[5], p[5], c0)
    w2 = w[1]
    off_plane = max(abs(w2 @ (x - p[0])) for x in (p[1], p[2], c0))
    worst = max(miss45, miss6, off_plane)
    if worst > NEAR_TOL_M:
        return None
    c_flange = np.linalg.inv(flange0) @ np.append(c0, 1.0)
    solver = AnalyticIK(w=w, p=p, c0=c0, c_flange=c_flange, flange0=flange0, exact=worst <= GEOM_TOL)
    if not solver.exact:
        return solver  # near layout: the caller polishes and verifies every branch
    # Self-test: the solver must recover random configurations (mod 2 pi).
    rng = np.random.default_rng(2024)
    qs = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi), size=(SELF_TEST_SAMPLES, 6))
    T = chain_frames(steps, qs)[:, -1]
    for q, Tq in zip(qs, T, strict=True):
        sols = solver.solve(Tq)
        if not sols:
            log.info("analytic IK self-test found no solution; not used")
            return None
        diff = np.abs((np.asarray(sols) - q + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
        if diff.min() > 1e-6:
            log.info("analytic IK self-test missed a configuration (%.2e rad); not used", diff.min())
            return None
    return solver
