"""Cell configuration: arms, tools, tool stations, rotary stage, cameras.

This is the validated, serialisable description a user (or the MES) supplies as
JSON/YAML. Frames: the *cell frame* has its origin on the rotary-stage axis at the
stage's top surface, +z up. Poses are ``xyz`` (metres) plus ``rpy`` (radians, fixed-axis
roll-pitch-yaw, i.e. R = Rz(yaw) Ry(pitch) Rx(roll)). Times are seconds.

Geometry-aware validation (reachability of tool stations, arm bases clear of the
stage, ...) lives in ``planning_core.cell.validate``; this module only checks what can
be checked without kinematics.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from planning_core.assembly.model import Tool

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class Pose(BaseModel):
    model_config = ConfigDict(extra="forbid")

    xyz: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="metres")
    rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="radians, fixed-axis XYZ")

    @field_validator("xyz", "rpy")
    @classmethod
    def _finite(cls, v: list[float]) -> list[float]:
        if not all(np.isfinite(v)):
            raise ValueError("must be finite numbers")
        return v

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform."""
        r, p, y = self.rpy
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        R = np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = self.xyz
        return T


class ToolGeometry(BaseModel):
    """Collision geometry of a tool: a body cylinder along the TCP z axis from the flange,
    optionally followed by a slim tip (bit / socket) cylinder that ends at the TCP.

    The tip models e.g. a nut-runner's socket in front of its motor body: ``tip_radius_m`` is
    its outer radius (for a driver: the largest socket of the set; the motion level fits a
    socket to each fastener head, never larger than this) and ``tip_length_m`` its length,
    measured back from the TCP. Without a tip (``tip_radius_m`` None) only the body exists.
    """

    model_config = ConfigDict(extra="forbid")
    radius_m: float = Field(0.04, gt=0)
    length_m: float = Field(0.15, gt=0)
    tip_radius_m: float | None = Field(None, gt=0, description="bit / socket outer radius")
    tip_length_m: float = Field(0.0, ge=0, description="bit / socket length, ending at the TCP")


class ToolConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str
    kind: Tool
    tcp: Pose = Field(default_factory=lambda: Pose(xyz=[0.0, 0.0, 0.15]), description="flange -> TCP")
    geometry: ToolGeometry = Field(default_factory=lambda: ToolGeometry())
    operation_time_s: float = Field(2.0, ge=0, description="time at the part: grip / seal / unscrew")
    # parallel gripper: finger opening; suction: cup diameter; driver: largest head diameter
    max_opening_m: float = Field(0.08, gt=0)
    min_opening_m: float = Field(0.0, ge=0)
    payload_kg: float = Field(5.0, gt=0)


class ToolStationConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    pose: Pose  # TCP-free flange pose at which tools are docked, cell frame
    change_time_s: float = Field(8.0, ge=0, description="undock + dock, excluding travel")


class ArmConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str
    urdf: str = Field(
        "builtin:kuka_kr16",
        description="'builtin:kuka_kr16', 'builtin:abb_irb140', or a path to a URDF file",
    )
    base_link: str | None = None
    tip_link: str | None = None
    base_pose: Pose
    tools: list[str] = Field(description="names of the tools this arm can mount")
    initial_tool: str | None = None
    home_q: list[float] | None = Field(None, description="radians; default: zeros within limits")
    joint_speed_rad_s: list[float] | None = Field(None, description="default: URDF velocity limits")
    joint_accel_rad_s2: list[float] | None = Field(None, description="default: 2x speed limits")
    speed_scale: float = Field(0.5, gt=0, le=1, description="fraction of the limits used when planning")
    tool_station: ToolStationConfig
    dropoff: Pose


class RotaryStageConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    enabled: bool = True
    axis: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 1.0])
    allowed_angles_rad: list[float] = Field(
        default_factory=lambda: [float(a) for a in np.deg2rad([0, 90, 180, 270])]
    )
    pose_adjust_time_s: float = Field(2.0, ge=0)
    max_offset_m: float = Field(0.03, ge=0, description="largest translational offset sampled")
    radius_m: float = Field(0.3, gt=0)
    height_m: float = Field(0.1, gt=0, description="stage body below z=0")
    fixture_height_m: float = Field(
        0.08,
        ge=0,
        description="height of the fixture (a pedestal on the stage axis) the product stands on: "
        "room for tools under the product's edges; 0: the product stands on the stage top",
    )
    fixture_radius_m: float | None = Field(
        None,
        gt=0,
        description="pedestal radius; null: sized per product when it is placed (a third of its "
        "smaller footprint side, 5-80 mm)",
    )


FixtureOrientation = Literal["upright", "flipped", "on_+x", "on_-x", "on_+y", "on_-y"]
"""Which face of the imported product is down on the fixture (planning_core.fixture.ORIENTATIONS)."""
_ALL_ORIENTATIONS: tuple[FixtureOrientation, ...] = ("upright", "flipped", "on_+x", "on_-x", "on_+y", "on_-y")


class RefixtureConfig(BaseModel):
    """How the cell can turn the product onto another face (re-fixturing, ours: issue 10).

    ``operator``: an operator turns what is left of the product over and clamps it again
    (a manual task of ``operator_time_s`` in the schedule; both arms wait at home). The
    orientations are the faces the fixture can hold the product on; turning about the
    vertical axis is the rotary stage's job. A cell without re-fixturing sets
    ``operator: false``.
    """

    model_config = ConfigDict(extra="forbid")

    operator: bool = Field(True, description="an operator may turn the product over (manual re-fixture)")
    operator_time_s: float = Field(
        45.0, ge=0, le=3600, description="seconds per manual re-fixture: unclamp, turn, clamp, confirm"
    )
    orientations: list[FixtureOrientation] = Field(
        default_factory=lambda: list(_ALL_ORIENTATIONS),
        description="faces the fixture can hold the product on (the imported orientation is 'upright')",
    )

    @property
    def offered(self) -> bool:
        return self.operator and len(set(self.orientations)) > 1


class CameraConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str
    pose: Pose  # optical axis = +z of this pose, cell frame
    fov_rad: float = Field(float(np.deg2rad(60)), gt=0, lt=np.pi)
    facing_tolerance_rad: float = Field(
        float(np.deg2rad(30)), gt=0, description="max angle between head normal and camera ray"
    )


class CellConfig(BaseModel):
    """A whole disassembly cell (paper Fig. 1)."""

    model_config = ConfigDict(extra="forbid")

    schema_version: Literal[1] = 1
    name: str
    arms: list[ArmConfig] = Field(min_length=1)
    tools: list[ToolConfig] = Field(min_length=1)
    stage: RotaryStageConfig = Field(default_factory=lambda: RotaryStageConfig())
    cameras: list[CameraConfig] = Field(default_factory=list)
    refixture: RefixtureConfig = Field(default_factory=lambda: RefixtureConfig())
    product_pose: Pose | None = Field(
        None,
        description="assembly frame -> stage top; null (default): each product is centred on the "
        "stage axis with its lowest point on the stage top",
    )

    @model_validator(mode="after")
    def _references(self) -> CellConfig:
        tool_names = [t.name for t in self.tools]
        if len(set(tool_names)) != len(tool_names):
            raise ValueError("tool names must be unique")
        arm_names = [a.name for a in self.arms]
        if len(set(arm_names)) != len(arm_names):
            raise ValueError("arm names must be unique")
        for a in self.arms:
            for t in a.tools:
                if t not in tool_names:
                    raise ValueError(f"arm {a.name!r} lists unknown tool {t!r} (known: {tool_names})")
            if a.initial_tool is not None and a.initial_tool not in a.tools:
                raise ValueError(f"arm {a.name!r}: initial_tool {a.initial_tool!r} is not in its tools")
        return self

    def tool(self, name: str) -> ToolConfig:
        for t in self.tools:
            if t.name == name:
                return t
        raise KeyError(name)

    def tools_of_kind(self, arm: int, kind: Tool) -> list[ToolConfig]:
        return [self.tool(n) for n in self.arms[arm].tools if self.tool(n).kind is kind]
