"""Typed results of the motion level.

Frames: the *cell frame* (world) has its origin on the rotary-stage axis at the stage's
top surface, +z up. The product sits on the stage; at stage angle 0 and zero offset the
assembly frame is placed by ``CellConfig.product_pose``. Joint values are radians,
times seconds, lengths metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planning_core.assembly.model import Tool
from planning_core.cell.library import Fitting


@dataclass(frozen=True)
class JointWaypoint:
    t_s: float  # time from the start of the task
    q: tuple[float, ...]  # joint values, radians, in URDF joint order


@dataclass
class TaskMotion:
    """The motion of one removal step (stage 3 of its job).

    ``reason`` is None when the task was planned; otherwise it says why not (no IK,
    no grasp, no path...) and ``trajectory`` is empty. No fake path is ever produced.
    """

    step: int
    part: int
    name: str
    arm: int  # 0-based
    tool: Tool
    stage_angle_rad: float
    stage_offset_m: tuple[float, float, float]
    grasp_pose: list[list[float]] | None  # 4x4 TCP pose in the cell frame
    trajectory: list[JointWaypoint]
    duration_s: float  # motion time + tool operation time
    operation_s: float
    path_length_rad: float = 0.0
    camera: str | None = None  # camera the fastener head faces, for fasteners
    reason: str | None = None
    planning_time_s: float = 0.0
    # a driver with a library: the bit / socket + extension used, e.g.
    # "a_driver + PH2 bit + 75 mm extension" (None: the tool as configured)
    tool_detail: str | None = None
    fitting: Fitting | None = field(default=None, repr=False)
    # the cell's tool that did the step (e.g. "a_angle_driver"; None when not planned): an arm
    # may carry several tools of one kind and try them in turn
    tool_name: str | None = None
    # supported removal (ours): ``supported_by`` is the arm holding another part during this
    # step; on the carry-off step, ``holds_during`` is the supported step during which this part
    # was grasped and held, and ``held_s`` the time of this task spent before it (approach,
    # grasp) -- the rest (extraction, drop-off) follows the supported step.
    supported_by: int | None = None
    holds_during: int | None = None
    held_s: float = 0.0

    @property
    def planned(self) -> bool:
        return self.reason is None

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "part": self.part,
            "name": self.name,
            "arm": self.arm,
            "tool": self.tool.value,
            "stage_angle_rad": self.stage_angle_rad,
            "stage_offset_m": list(self.stage_offset_m),
            "grasp_pose": self.grasp_pose,
            "trajectory": [{"t_s": w.t_s, "q": list(w.q)} for w in self.trajectory],
            "duration_s": self.duration_s,
            "operation_s": self.operation_s,
            "supported_by": self.supported_by,
            "holds_during": self.holds_during,
            "held_s": self.held_s,
            "path_length_rad": self.path_length_rad,
            "camera": self.camera,
            "reason": self.reason,
            "planning_time_s": self.planning_time_s,
            "tool_detail": self.tool_detail,
            "tool_name": self.tool_name,
        }


@dataclass(frozen=True)
class ToolChange:
    """A tool change before a step: at the tool station (``from_tool`` -> ``to_tool``) and / or
    of a driver's bit, socket or extension (``fitting_s`` of ``duration_s``; a change of the
    fitting only has ``from_tool == to_tool``). ``detail`` says which fittings, if any."""

    step: int  # happens before this removal step
    arm: int
    from_tool: Tool | None
    to_tool: Tool
    duration_s: float
    fitting_s: float = 0.0
    detail: str | None = None


Offset = tuple[float, float, float]
NO_OFFSET: Offset = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PoseAdjustment:
    """A move of the rotary stage before a step: a turn and / or a translational offset (cell
    frame, metres; ``MotionOptions.offset_attempts``), one S2 task either way."""

    step: int  # happens before this removal step
    from_angle_rad: float
    to_angle_rad: float
    duration_s: float
    from_offset_m: Offset = NO_OFFSET
    to_offset_m: Offset = NO_OFFSET


@dataclass
class MotionPlan:
    tasks: list[TaskMotion]
    tool_changes: list[ToolChange]
    pose_adjustments: list[PoseAdjustment]
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> list[TaskMotion]:
        return [t for t in self.tasks if not t.planned]

    def to_json(self) -> dict[str, Any]:
        return {
            "motions": [t.to_dict() for t in self.tasks],
            "tool_changes": [
                {
                    "step": c.step,
                    "arm": c.arm,
                    "from_tool": c.from_tool.value if c.from_tool else None,
                    "to_tool": c.to_tool.value,
                    "duration_s": c.duration_s,
                    "fitting_s": c.fitting_s,
                    "detail": c.detail,
                }
                for c in self.tool_changes
            ],
            "pose_adjustments": [
                {
                    "step": a.step,
                    "from_angle_rad": a.from_angle_rad,
                    "to_angle_rad": a.to_angle_rad,
                    "from_offset_m": list(a.from_offset_m),
                    "to_offset_m": list(a.to_offset_m),
                    "duration_s": a.duration_s,
                }
                for a in self.pose_adjustments
            ],
            "stats": self.stats,
        }
