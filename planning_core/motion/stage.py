"""Rotary-stage angle choice and the camera-facing rule for fasteners.

Frames: directions and points of the product are given in the *assembly frame* and
mapped to the *cell frame* with ``Cell.product_transform(angle, offset)``; cameras look
along the +z axis of their pose (cell frame).

Rules (issue 4, PLANNING.md "Motion level"):

* the removal side of the part (its removal direction) is turned toward the assigned arm:
  the score of an angle is the cosine between the removal direction and the horizontal
  direction from the part to the arm base, both in the cell frame; an angle is acceptable
  when that cosine is at least ``MotionOptions.facing_min`` (the direction does not face
  away from the arm);
* for screws, bolts and nuts the head normal (``-fastener_axes[p]``) must face a camera:
  the angle between the head normal and the ray head -> camera is within the camera's
  ``facing_tolerance_rad`` and the head lies inside the camera's field of view;
* the current angle is kept whenever it is acceptable (each change costs a pose
  adjustment of ``stage.pose_adjust_time_s``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import FastenerType

if TYPE_CHECKING:
    from planning_core.cell.config import CameraConfig
    from planning_core.cell.runtime import Cell
    from planning_core.motion.options import MotionOptions

CAMERA_FASTENERS = (FastenerType.SCREW, FastenerType.BOLT, FastenerType.NUT)
"""Fastener types whose head must face a recognition camera before removal (paper)."""

ANGLE_EPS = 1e-9


@dataclass(frozen=True)
class FastenerHead:
    """Head of a fastener in the assembly frame: centre point, outward normal, radius (m)."""

    point: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]  # = -axis (axis runs head -> tip)
    radius: float


@dataclass(frozen=True)
class StageChoice:
    """One admissible (angle, removal direction) pair for a step, best first in a ranking."""

    angle: float
    direction: int
    facing: float  # cosine between removal direction and the direction to the arm
    camera: str | None


def allowed_angles(cell: Cell) -> list[float]:
    """Stage angles the planner may use (only 0 when the stage is disabled)."""
    if not cell.stage_enabled:
        return [0.0]
    angles = [float(a) for a in cell.config.stage.allowed_angles_rad]
    return angles or [0.0]


def fastener_head(vertices: npt.NDArray[np.float64], axis: npt.NDArray[np.float64]) -> FastenerHead:
    """Head of a fastener from its mesh vertices (assembly frame) and its head->tip axis.

    The head centre is the point on the axis line at the smallest projection onto the axis;
    the radius is the largest distance of the vertices near the head (first 30 % of the
    length) from the axis line.
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    centre = vertices.mean(axis=0)
    s = (vertices - centre) @ a
    s_min, s_max = float(s.min()), float(s.max())
    radial = np.linalg.norm((vertices - centre) - np.outer(s, a), axis=1)
    near_head = s <= s_min + 0.3 * max(s_max - s_min, 1e-9)
    radius = float(radial[near_head].max()) if near_head.any() else float(radial.max())
    return FastenerHead(point=centre + s_min * a, normal=-a, radius=radius)


def _angle_between(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> float:
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-12 or nv < 1e-12:
        return float(np.pi)
    return float(np.arccos(np.clip(float(u @ v) / (nu * nv), -1.0, 1.0)))


def facing_camera(
    head_point_c: npt.NDArray[np.float64],
    head_normal_c: npt.NDArray[np.float64],
    cameras: list[CameraConfig],
) -> str | None:
    """Name of the camera the head faces best (cell frame inputs), or None.

    A camera qualifies when the angle between the head normal and the ray from the head to
    the camera is within its facing tolerance and the head lies inside its field of view.
    """
    best: tuple[float, str] | None = None
    for cam in cameras:
        T = cam.pose.matrix()
        c, optical = T[:3, 3], T[:3, 2]
        ray = c - head_point_c
        off_normal = _angle_between(head_normal_c, ray)
        off_axis = _angle_between(optical, -ray)
        if (
            off_normal <= cam.facing_tolerance_rad
            and off_axis <= cam.fov_rad / 2
            and (best is None or off_normal < best[0])
        ):
            best = (off_normal, cam.name)
    return None if best is None else best[1]


def arm_facing(
    direction_c: npt.NDArray[np.float64],
    point_c: npt.NDArray[np.float64],
    arm_base_c: npt.NDArray[np.float64],
) -> float:
    """Cosine between a removal direction and the horizontal direction point -> arm base."""
    h = np.asarray(arm_base_c[:3], dtype=float) - np.asarray(point_c, dtype=float)
    h[2] = 0.0
    n = float(np.linalg.norm(h))
    if n < 1e-9:  # arm right above the part: any horizontal orientation is as good
        return float(direction_c[2])
    return float(direction_c @ (h / n))


def rank_stage_choices(
    cell: Cell,
    arm: int,
    directions: npt.NDArray[np.float64],
    candidate_dirs: list[int],
    part_point: npt.NDArray[np.float64],
    current_angle: float,
    options: MotionOptions,
    head: FastenerHead | None = None,
    ahead: dict[float, int] | None = None,
) -> tuple[list[StageChoice], list[str]]:
    """Admissible (angle, direction) choices for one step, in the order to try them.

    ``directions`` are the assembly-frame unit vectors of ``StructureAnalysis``;
    ``candidate_dirs`` the indices to consider (the step's own direction first);
    ``part_point`` is a point of the part in the assembly frame; ``head`` is given for
    fasteners that must face a camera. Order: the step's own direction before re-chosen
    ones; within those, the current angle first when it is admissible, then the others by
    how many following steps accept them in a row (``ahead``: angle -> run, given when the
    arm assignment is known; a longer run means fewer turns) and the facing score; choices
    whose direction faces away from the arm come last. Returns the ranking and the reasons
    why angles were rejected or are only a last resort.
    """
    base_c = cell.arms[arm].base_transform[:3, 3]
    cams = list(cell.config.cameras)
    choices: list[tuple[float, int, StageChoice]] = []
    reasons: list[str] = []
    for angle in allowed_angles(cell):
        T = cell.product_transform(angle)
        R, t = T[:3, :3], T[:3, 3]
        p_c = R @ part_point + t
        camera: str | None = None
        if head is not None:
            camera = facing_camera(R @ head.point + t, R @ head.normal, cams)
            if camera is None:
                reasons.append(f"angle {np.rad2deg(angle):.0f} deg: fastener head faces no camera")
                continue
        admissible = False
        keep = abs(angle - current_angle) < ANGLE_EPS
        for rank, d in enumerate(candidate_dirs):
            f = arm_facing(R @ directions[d], p_c, base_c)
            ok = f >= options.facing_min
            admissible |= ok
            # sort key: admissible first, then the step's own direction (the sequence level
            # chose it; others are re-chosen only when it fails), then the current angle,
            # then the facing score; directions facing away stay as a last resort because
            # the arm may still reach around the product
            # a change costs 10 less up to 7 for its run: keeping the angle stays first (the
            # facing score spans 2), a run beats none (3.5 apart), long runs differ little
            run = 0 if ahead is None else ahead.get(angle, 0)
            key = (
                (0.0 if ok else 100.0)
                + (0.0 if rank == 0 else 20.0)
                + (0.0 if keep else 10.0 - 7.0 * run / (run + 1))
                - f
                + 1e-3 * rank
            )
            choices.append((key, len(choices), StageChoice(angle, d, f, camera)))
        if not admissible:
            reasons.append(f"angle {np.rad2deg(angle):.0f} deg: removal direction faces away from the arm")
    choices.sort(key=lambda c: (c[0], c[1]))
    return [c[2] for c in choices], reasons
