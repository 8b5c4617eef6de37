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
from dataclasses import dataclass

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


def _rot(w: np.ndarray, t: float) -> np.ndarray:
    """Rotation matrix about unit axis ``w`` by ``t`` (Rodrigues)."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    c, s = math.cos(t), math.sin(t)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def _sub1(w: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    """Angle about unit axis ``w`` (through the origin) turning vector ``p`` onto ``q``."""
    u = p - (w @ p) * w
    v = q - (w @ q) * w
    return float(np.arctan2(w @ _cross(u, v), u @ v))


def _sub2(w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray) -> list[tuple[float, float]]:
    """(t1, t2) with rot(w1, t1) rot(w2, t2) p = q, axes through the origin (0-2 solutions)."""
    c = float(w1 @ w2)
    den = c * c - 1.0
    if abs(den) < 1e-12:
        return []
    a = (c * (w2 @ p) - w1 @ q) / den
    b = (c * (w1 @ q) - w2 @ p) / den
    cr = _cross(w1, w2)
    g2 = (p @ p - a * a - b * b - 2 * a * b * c) / float(cr @ cr)
    if g2 < -1e-9:
        return []
    out = []
    for g in {np.sqrt(max(g2, 0.0)), -np.sqrt(max(g2, 0.0))}:
        z = a * w1 + b * w2 + g * cr
        t2 = _sub1(w2, p, z)
        t1 = -_sub1(w1, q, z)
        out.append((t1, t2))
    return out


def _sub3(w: np.ndarray, r: np.ndarray, p: np.ndarray, q: np.ndarray, delta: float) -> list[float]:
    """Angles about the axis (w through r) bringing point p to distance ``delta`` from q."""
    u = p - r
    v = q - r
    up = u - (w @ u) * w
    vp = v - (w @ v) * w
    d2 = delta * delta - float((w @ (p - q)) ** 2)
    if d2 < -1e-12:
        return []
    dp = np.sqrt(max(d2, 0.0))
    nu, nv = np.linalg.norm(up), np.linalg.norm(vp)
    if nu < 1e-12 or nv < 1e-12:
        return []
    t0 = float(np.arctan2(w @ _cross(up, vp), up @ vp))
    cosphi = (nu * nu + nv * nv - dp * dp) / (2 * nu * nv)
    if cosphi > 1.0 + 1e-9 or cosphi < -1.0 - 1e-9:
        return []
    phi = float(np.arccos(np.clip(cosphi, -1.0, 1.0)))
    return [t0 - phi, t0 + phi] if phi > 1e-12 else [t0]


@dataclass(frozen=True)
class AnalyticIK:
    """Spatial axes ``w`` (6, 3) and points ``p`` (6, 3) at q = 0, wrist centre ``c0`` and the
    wrist centre in the flange frame ``c_flange`` (homogeneous 4-vector); ``flange0`` is FK(0)."""

    w: np.ndarray
    p: np.ndarray
    c0: np.ndarray
    c_flange: np.ndarray
    flange0: np.ndarray
    exact: bool = True

    @property
    def w6_perp(self) -> np.ndarray:
        """A unit vector perpendicular to axis 6 (to read off the angle of joint 6)."""
        r = _cross(self.w[5], np.array([1.0, 0.0, 0.0]))
        if np.linalg.norm(r) < 1e-3:
            r = _cross(self.w[5], np.array([0.0, 1.0, 0.0]))
        return r / np.linalg.norm(r)

    def solve(self, target: np.ndarray) -> list[np.ndarray]:
        """All solutions (angles wrapped to (-pi, pi]) for a base-frame flange pose; unverified."""
        w, p = self.w, self.p
        c = (target @ self.c_flange)[:3]
        d = c - p[0]
        cr12 = _cross(w[0], w[1])
        base1 = float(np.arctan2(-(w[1] @ d), cr12 @ d))
        sols: list[np.ndarray] = []
        Rw_target = target[:3, :3] @ self.flange0[:3, :3].T
        for t1 in (base1, base1 + np.pi):
            R1 = _rot(w[0], t1)
            c1 = R1.T @ (c - p[0]) + p[0]  # wrist target with axis 1 undone
            delta = float(np.linalg.norm(c1 - p[1]))
            for t3 in _sub3(w[2], p[2], self.c0, p[1], delta):
                x3 = _rot(w[2], t3) @ (self.c0 - p[2]) + p[2]
                t2 = _sub1(w[1], x3 - p[1], c1 - p[1])
                R123 = R1 @ _rot(w[1], t2) @ _rot(w[2], t3)
                Rw = R123.T @ Rw_target
                for t4, t5 in _sub2(w[3], w[4], w[5], Rw @ w[5]):
                    R45 = _rot(w[3], t4) @ _rot(w[4], t5)
                    r = self.w6_perp
                    t6 = _sub1(w[5], r, R45.T @ Rw @ r)
                    sols.append(np.array([t1, t2, t3, t4, t5, t6]))
        return [(s + np.pi) % (2 * np.pi) - np.pi for s in sols]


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
