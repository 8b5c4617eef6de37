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
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from planning_core.assembly.model import Tool

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class Pose(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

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


class AngleHeadConfig(BaseModel):
    """The right-angle gear head of an angle nut-runner (ours, issue 10), metres.

    The body runs along the flange's z axis (``ToolGeometry.length_m``); the head is a
    cylinder of ``radius_m`` coaxial with it, ``length_m`` long, after the body's end. The
    output spindle leaves the head halfway along it, across the body, in the direction of
    the TCP z axis (the orientation of ``ToolConfig.tcp``, which must be perpendicular to the
    flange's z axis); the bit / socket and extension of the library sit on the spindle, so
    the TCP lies ``radius_m`` + extension + bit / socket length from the body's axis. Such a
    driver reaches heads that face sideways inside an open box, where an inline driver's
    body would have to pass through the wall the head faces.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    radius_m: float = Field(0.0125, gt=0, description="radius of the head housing")
    length_m: float = Field(0.035, gt=0, description="length of the head housing along the body")


class ToolGeometry(BaseModel):
    """Collision geometry of a tool: a body cylinder along the TCP z axis from the flange,
    optionally followed by a slim tip (bit / socket) cylinder that ends at the TCP.

    The tip models e.g. a nut-runner's socket in front of its motor body: ``tip_radius_m`` is
    its outer radius (for a driver: the largest socket of the set; the motion level fits a
    socket to each fastener head, never larger than this) and ``tip_length_m`` its length,
    measured back from the TCP. Without a tip (``tip_radius_m`` None) only the body exists.
    With an ``angle_head`` the body runs along the flange's z axis instead and the bit leaves
    the head across it (:class:`AngleHeadConfig`).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    radius_m: float = Field(0.04, gt=0)
    length_m: float = Field(0.15, gt=0)
    tip_radius_m: float | None = Field(None, gt=0, description="bit / socket outer radius")
    tip_length_m: float = Field(0.0, ge=0, description="bit / socket length, ending at the TCP")
    angle_head: AngleHeadConfig | None = Field(
        None,
        description="driver only: a right-angle head at the end of the body (an angle nut-runner); "
        "the bit leaves it across the body, along the TCP z axis",
    )


DriveType = Literal["phillips", "pozidriv", "hex", "torx", "slot"]
"""Recess of a screw head a bit drives: cross (Phillips / Pozidriv), hexagon socket (Allen),
Torx (hexalobular), slot."""


def _head_range(cls: type[BaseModel], v: float, info: ValidationInfo) -> float:
    """``head_max_m`` is not below ``head_min_m`` (the head sizes a bit or socket fits)."""
    lo = info.data.get("head_min_m")
    if lo is not None and v < lo:
        raise ValueError(f"head_max_m ({v}) is smaller than head_min_m ({lo})")
    return v


class BitConfig(BaseModel):
    """A screwdriver bit (in its holder) that drives a screw's recess.

    The bit is a cylinder of ``tip_radius_m`` and ``length_m`` ending at the TCP, whose last
    ``point_length_m`` is its drive profile, slimmer (``point_radius_m``): the fluted point of an
    insert bit enters the recess and stands just above the head, so it fits the counterbore a
    pan or cheese head sits in where the bit's full shank would not (ours, issue 10). It is
    meant for screw heads whose diameter (across corners for a hex head) lies in
    [``head_min_m``, ``head_max_m``] (the recess size follows the thread: a PH2 drives M3.5-M5).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(description="label shown in plans, e.g. 'PH2'")
    drive: DriveType = Field(description="recess type the bit drives")
    head_min_m: float = Field(ge=0, description="smallest head diameter it is meant for, metres")
    head_max_m: float = Field(gt=0, description="largest head diameter it is meant for, metres")
    tip_radius_m: float = Field(gt=0, description="outer radius of the bit / its holder, metres")
    length_m: float = Field(gt=0, description="length of the bit in front of the chuck, metres")
    point_length_m: float = Field(
        0.008, ge=0, description="length of the drive profile at the bit's end, metres (0: none)"
    )
    point_radius_m: float | None = Field(
        None, gt=0, description="outer radius of the drive profile, metres; null: 0.75 x tip_radius_m"
    )

    _range = field_validator("head_max_m")(classmethod(_head_range))

    @model_validator(mode="after")
    def _point(self) -> BitConfig:
        if self.point_length_m >= self.length_m:
            raise ValueError(f"point_length_m ({self.point_length_m}) must be shorter than length_m")
        if self.point_radius_m is not None and self.point_radius_m > self.tip_radius_m:
            raise ValueError(f"point_radius_m ({self.point_radius_m}) is wider than tip_radius_m")
        return self

    @property
    def point_radius(self) -> float:
        """Radius of the drive profile (m)."""
        return self.point_radius_m if self.point_radius_m is not None else 0.75 * self.tip_radius_m


class SocketConfig(BaseModel):
    """A hex socket that closes around a hex head or nut.

    Fits heads whose across-corners width lies in [``head_min_m``, ``head_max_m``]; its outer
    radius ``outer_radius_m`` (> ``head_max_m`` / 2: the wall) and its ``length_m`` make the
    cylinder ending at the TCP. A ``deep`` socket is a tube whose hex bore (across flats of its
    largest head / 2) takes a bolt end or threaded rod protruding from the nut.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(description="label shown in plans, e.g. '13 mm deep'")
    head_min_m: float = Field(ge=0, description="smallest head it fits, across corners, metres")
    head_max_m: float = Field(gt=0, description="largest head it fits, across corners, metres")
    outer_radius_m: float = Field(gt=0, description="outer radius of the socket, metres")
    length_m: float = Field(gt=0, description="length of the socket in front of the chuck, metres")
    deep: bool = Field(True, description="deep socket: its bore takes a protruding bolt end")

    _range = field_validator("head_max_m")(classmethod(_head_range))

    @field_validator("outer_radius_m")
    @classmethod
    def _wall(cls, v: float, info: ValidationInfo) -> float:
        hi = info.data.get("head_max_m")
        if hi is not None and v <= hi / 2:
            raise ValueError(
                f"outer_radius_m ({v}) must exceed half the largest head it fits ({hi / 2}): no wall"
            )
        return v


class ExtensionConfig(BaseModel):
    """An extension bar between the driver's body and the bit / socket.

    It moves the bit / socket (and the TCP) ``length_m`` further from the body, as a cylinder of
    ``radius_m``; a long bar is slower to engage and run down (wobble, torsion): every
    operation with it takes ``extra_time_s`` longer (added to the tool's ``operation_time_s``).
    ``length_m`` 0 is the bit / socket straight in the chuck.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str = Field(description="label shown in plans, e.g. '75 mm extension'")
    length_m: float = Field(ge=0, description="added length between the body and the bit, metres")
    radius_m: float = Field(0.008, gt=0, description="outer radius of the bar, metres")
    extra_time_s: float = Field(0.0, ge=0, description="added to each operation with it, seconds")


class ToolLibrary(BaseModel):
    """The bits, sockets and extensions a driver can use (a bit / socket changer at the arm).

    With a library the motion level picks, per fastener, the smallest bit or socket that fits
    the head and the shortest extension that reaches it collision-free; the tool's own ``tcp``
    translation and ``geometry.tip_*`` are then unused: the TCP lies on the body axis (the
    ``tcp`` orientation) at body length + extension + bit / socket length from the flange.
    Changing bit, socket or extension between two steps of an arm takes ``change_time_s``
    (a quick-change chuck at the arm, shorter than a tool change at the station).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    bits: list[BitConfig] = Field(default_factory=list)
    sockets: list[SocketConfig] = Field(default_factory=list)
    extensions: list[ExtensionConfig] = Field(
        default_factory=list, description="none: the bit / socket sits in the chuck (no extension)"
    )
    change_time_s: float = Field(3.0, ge=0, description="change of bit, socket or extension, seconds")


class ToolConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str
    kind: Tool
    tcp: Pose = Field(default_factory=lambda: Pose(xyz=[0.0, 0.0, 0.15]), description="flange -> TCP")
    geometry: ToolGeometry = Field(default_factory=lambda: ToolGeometry())
    operation_time_s: float = Field(2.0, ge=0, description="time at the part: grip / seal / unscrew")
    # parallel gripper: finger opening; suction: cup diameter; driver: largest head diameter
    max_opening_m: float = Field(0.08, gt=0)
    min_opening_m: float = Field(0.0, ge=0)
    payload_kg: float = Field(5.0, gt=0)
    library: ToolLibrary | None = Field(
        None,
        description="driver only: bits, sockets and extensions to choose from per fastener; "
        "null: the driver's one fitted socket set (geometry.tip_radius_m)",
    )

    @field_validator("library")
    @classmethod
    def _library_on_driver(cls, v: ToolLibrary | None, info: ValidationInfo) -> ToolLibrary | None:
        kind = info.data.get("kind")
        if v is not None and kind is not None and kind is not Tool.DRIVER:
            raise ValueError(f"only a driver carries a bit / socket library (this tool is a {kind.value})")
        return v

    @model_validator(mode="after")
    def _angle_head(self) -> ToolConfig:
        if self.geometry.angle_head is None:
            return self
        if self.kind is not Tool.DRIVER or self.library is None:
            raise ValueError(
                f"tool {self.name!r}: geometry.angle_head needs a driver with a library "
                "(the bit / socket on the head comes from it)"
            )
        z = self.tcp.matrix()[:3, 2]
        if abs(float(z[2])) > 1e-3:
            raise ValueError(
                f"tool {self.name!r}: with geometry.angle_head the TCP z axis (the spindle) must be "
                f"perpendicular to the flange z axis (the body); tcp.rpy gives z = {np.round(z, 3).tolist()}"
            )
        return self


class ToolStationConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    pose: Pose  # TCP-free flange pose at which tools are docked, cell frame
    change_time_s: float = Field(8.0, ge=0, description="undock + dock, excluding travel")


class ArmConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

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
    own_side_m: float | None = Field(
        None,
        ge=0,
        description="the arm works only on its own side of the stage: no flange pose (IK target) "
        "more than this many metres past the stage axis, measured horizontally away from the "
        "arm's base (a cell whose arms share the product by halves, as in the paper); null: "
        "anywhere it reaches",
    )
    tool_station: ToolStationConfig
    dropoff: Pose

    @field_validator("urdf")
    @classmethod
    def _known_builtin(cls, v: str) -> str:
        # a typo in a built-in robot name is refused when the cell is stored, not when planning
        from planning_core.cell.urdf_builtin import BUILTIN_ROBOTS

        if v.startswith("builtin:") and v.removeprefix("builtin:") not in BUILTIN_ROBOTS:
            known = ", ".join(f"builtin:{k}" for k in BUILTIN_ROBOTS)
            raise ValueError(f"unknown built-in robot {v!r} (known: {known}, or a path to a URDF file)")
        return v


class RotaryStageConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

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
    inspect_when_fixed: bool = Field(
        True,
        description="with the stage disabled, screw / bolt / nut heads must still face a camera "
        "(true: a head facing no fixed camera cannot be removed); false: the camera rule is one "
        "for turning the stage (paper SV-C) and a fixed stage has none (the paper's comparison "
        "method, cell paper-no-stage)",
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
    ``operator: false``. ``robot``: the two arms flip the product themselves when the flip
    plans (payload, grasps, reach, collisions); otherwise the operator does, if allowed.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    operator: bool = Field(True, description="an operator may turn the product over (manual re-fixture)")
    robot: bool = Field(
        False,
        description="the two arms may turn the product over (a planned, collision-checked flip with "
        "both grippers, planning_core.motion.flip); tried first, the operator when it is infeasible",
    )
    operator_time_s: float = Field(
        45.0, ge=0, le=3600, description="seconds per manual re-fixture: unclamp, turn, clamp, confirm"
    )
    orientations: list[FixtureOrientation] = Field(
        default_factory=lambda: list(_ALL_ORIENTATIONS),
        description="faces the fixture can hold the product on (the imported orientation is 'upright')",
    )

    @property
    def offered(self) -> bool:
        return (self.operator or self.robot) and len(set(self.orientations)) > 1


class CameraConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str
    pose: Pose  # optical axis = +z of this pose, cell frame
    fov_rad: float = Field(float(np.deg2rad(60)), gt=0, lt=np.pi)
    facing_tolerance_rad: float = Field(
        float(np.deg2rad(30)), gt=0, description="max angle between head normal and camera ray"
    )


class CellConfig(BaseModel):
    """A whole disassembly cell (paper Fig. 1)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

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
        if self.refixture.robot:
            if len(self.arms) != 2:
                raise ValueError(
                    f"refixture.robot: a robot flip needs two arms (the cell has {len(self.arms)})"
                )
            for a in self.arms:
                if not any(self.tool(t).kind is Tool.GRIPPER for t in a.tools):
                    raise ValueError(f"refixture.robot: arm {a.name!r} has no gripper to hold the product")
        return self

    def tool(self, name: str) -> ToolConfig:
        for t in self.tools:
            if t.name == name:
                return t
        raise KeyError(name)

    def tools_of_kind(self, arm: int, kind: Tool) -> list[ToolConfig]:
        return [self.tool(n) for n in self.arms[arm].tools if self.tool(n).kind is kind]
