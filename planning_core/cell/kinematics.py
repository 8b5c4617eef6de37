"""Serial-chain kinematics in numpy: forward kinematics and a damped-least-squares IK.

Frames: everything here is in the robot's *base-link* frame (the URDF root of the chain);
``planning_core.cell.runtime.ArmModel`` composes with the arm's base pose in the cell.
Lengths in metres, angles in radians.

The chain is precomputed once from the URDF (fixed origin transform + joint axis per step),
so FK is a handful of batched 4x4 products, vectorised over many configurations at once
(``q`` of shape ``(N, J)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


_EYE3 = np.eye(3)
_EYE4 = np.eye(4)


@dataclass(frozen=True)
class ChainStep:
    """One URDF joint between two links on the base -> tip path.

    ``origin`` is the joint's fixed 4x4 origin (parent link -> joint frame); ``axis`` the unit
    axis in the joint frame; ``q_index`` the index in the actuated-joint vector, or -1 for a
    fixed joint; ``kind`` is ``revolute``/``continuous``/``prismatic``/``fixed``.
    """

    joint_name: str
    child_link: str
    origin: np.ndarray
    axis: np.ndarray
    q_index: int
    kind: str
    K: np.ndarray = field(init=False, repr=False)  # skew(axis), for Rodrigues
    K2: np.ndarray = field(init=False, repr=False)  # skew(axis)^2

    def __post_init__(self) -> None:
        K = _skew(self.axis)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "K2", K @ K)


def _axis_angle(st: ChainStep, angle: np.ndarray) -> np.ndarray:
    """Batched Rodrigues: rotations (N, 3, 3) about the step's unit axis by ``angle`` (N,)."""
    s = np.sin(angle)[:, None, None]
    c1 = (1.0 - np.cos(angle))[:, None, None]
    return _EYE3 + s * st.K + c1 * st.K2


def chain_frames(steps: list[ChainStep], q: np.ndarray) -> np.ndarray:
    """Frames of the base link and every child link on the chain, base-link frame.

    ``q``: (N, J). Returns (N, len(steps) + 1, 4, 4); index 0 is the identity (base link),
    index k+1 the child link of ``steps[k]``.
    """
    n = q.shape[0]
    if n == 1:
        return _single_frames(steps, q[0])[None]
    out = np.empty((n, len(steps) + 1, 4, 4))
    out[:, 0] = _EYE4
    T = out[:, 0]
    for k, st in enumerate(steps):
        A = T @ st.origin  # (n, 4, 4)
        if st.q_index >= 0:
            if st.kind == "prismatic":
                A[:, :3, 3] += (A[:, :3, :3] @ st.axis) * q[:, st.q_index, None]
            else:
                # a rotation about the joint origin leaves the translation unchanged
                A[:, :3, :3] = A[:, :3, :3] @ _axis_angle(st, q[:, st.q_index])
        out[:, k + 1] = A
        T = A
    return out


def _single_frames(steps: list[ChainStep], q: np.ndarray) -> np.ndarray:
    """:func:`chain_frames` for one configuration, with scalar trigonometry (~5x faster for N = 1)."""
    out = np.empty((len(steps) + 1, 4, 4))
    out[0] = _EYE4
    T = _EYE4
    for k, st in enumerate(steps):
        T = T @ st.origin
        if st.q_index >= 0:
            v = float(q[st.q_index])
            if st.kind == "prismatic":
                T = T.copy()
                T[:3, 3] += T[:3, :3] @ (v * st.axis)
            else:
                x, y, z = float(st.axis[0]), float(st.axis[1]), float(st.axis[2])
                c, s = math.cos(v), math.sin(v)
                C = 1.0 - c
                R = np.array(
                    (
                        (c + x * x * C, x * y * C - z * s, x * z * C + y * s),
                        (y * x * C + z * s, c + y * y * C, y * z * C - x * s),
                        (z * x * C - y * s, z * y * C + x * s, c + z * z * C),
                    )
                )
                T = T.copy()
                T[:3, :3] = T[:3, :3] @ R
        out[k + 1] = T
    return out


def rotation_error(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle (rad) of ``Ra^T Rb`` for stacks of rotations (..., 3, 3)."""
    tr = np.einsum("...ji,...ji->...", Ra, Rb)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def _log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) of rotations (N, 3, 3); accurate away from pi."""
    ang = rotation_error(np.broadcast_to(np.eye(3), R.shape), R)
    v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    s = np.sin(ang)
    small = s < 1e-6
    factor = np.where(small, 0.5, ang / (2.0 * np.where(small, 1.0, s)))
    w = v * factor[:, None]
    # Near pi the antisymmetric part vanishes: take the axis from the symmetric part.
    near_pi = small & (ang > 1.0)
    if np.any(near_pi):
        for i in np.flatnonzero(near_pi):
            B = (R[i] + np.eye(3)) / 2.0
            axis = B[np.argmax(np.diag(B))]
            axis = axis / np.linalg.norm(axis)
            w[i] = axis * ang[i]
    return w


def pose_error(T: np.ndarray, target: np.ndarray) -> np.ndarray:
    """6-vector errors (N, 6): position (target - T) and rotation vector, both in the base frame."""
    dp = target[:3, 3][None, :] - T[:, :3, 3]
    Rerr = target[None, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2)
    return np.concatenate([dp, _log_so3(Rerr)], axis=1)


def jacobians(steps: list[ChainStep], frames: np.ndarray, n_joints: int, tip_index: int) -> np.ndarray:
    """Geometric Jacobians (N, 6, J) of the frame ``frames[:, tip_index]`` (linear; angular)."""
    n = frames.shape[0]
    J = np.zeros((n, 6, n_joints))
    p_tip = frames[:, tip_index, :3, 3]
    for k, st in enumerate(steps[:tip_index]):
        if st.q_index < 0:
            continue
        F = frames[:, k + 1]  # joint frame after the motion: the axis is invariant under it
        z = F[:, :3, :3] @ st.axis
        if st.kind == "prismatic":
            J[:, :3, st.q_index] = z
        else:
            J[:, :3, st.q_index] = np.cross(z, p_tip - F[:, :3, 3])
            J[:, 3:, st.q_index] = z
    return J


def dls_ik(
    steps: list[ChainStep],
    n_joints: int,
    target: np.ndarray,
    seeds: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int = 60,
    pos_tol: float = 1e-5,
    rot_tol: float = 1e-5,
) -> tuple[np.ndarray, np.ndarray]:
    """Batched damped-least-squares IK from many seeds at once (deterministic).

    ``target``: 4x4 tip pose in the base frame; ``seeds``: (N, J). Returns ``(q, ok)`` with
    q (N, J) clipped to the limits and ok (N,) True where the pose error is within tolerance.
    """
    q = np.clip(seeds.astype(float).copy(), lower, upper)
    tip = len(steps)
    lam = 1e-2
    eye = np.eye(6)
    ok = np.zeros(q.shape[0], dtype=bool)
    for _ in range(iterations):
        frames = chain_frames(steps, q)
        err = pose_error(frames[:, tip], target)
        pos_err = np.linalg.norm(err[:, :3], axis=1)
        rot_err = np.linalg.norm(err[:, 3:], axis=1)
        ok = (pos_err < pos_tol) & (rot_err < rot_tol)
        if ok.all():
            break
        J = jacobians(steps, frames, n_joints, tip)
        JJt = J @ np.swapaxes(J, 1, 2) + (lam**2) * eye
        dq = np.einsum("nji,nj->ni", J, np.linalg.solve(JJt, err[:, :, None])[:, :, 0])
        # Limit the step so far-off seeds do not jump across the workspace.
        norm = np.linalg.norm(dq, axis=1, keepdims=True)
        dq = dq * np.minimum(1.0, 0.5 / np.maximum(norm, 1e-12))
        dq[ok] = 0.0
        q = np.clip(q + dq, lower, upper)
    return q, ok
