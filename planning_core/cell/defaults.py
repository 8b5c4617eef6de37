"""The default cell, modelled on the paper's Fig. 1.

Layout (cell frame: origin on the stage axis at the stage top, +z up, metres):

* Rotary stage: radius 0.3 m, 0.1 m thick, on a column down to the floor at z = -0.75
  (a 0.75 m working height). Angles 0/90/180/270 deg, offsets up to 3 cm, 2 s per turn.
* Two KUKA KR16-2 arms on the floor facing each other across the stage, bases at
  x = -0.95 (``kr16_a``, facing +x) and x = +0.95 (``kr16_b``, facing -x). Measured with IK
  (5x5 grid per face, tool 0.15 m, 4 tool yaws): each arm reaches 100 % of the top and of
  its own side of a 0.5 m cube on the stage, 100 % of the two lateral faces (+-y) and 0 % of
  the far side -- which is what the rotary stage is for. (An ABB IRB140, reach 0.81 m,
  could not reach the whole top of a 0.5 m cube from outside the stage, so the default uses
  two KR16s; ``builtin:abb_irb140`` remains available for user cells.)
* Each arm has its own tool station (parallel gripper, suction cup, air driver: all three
  kinds on both arms, one set per station) beside it on its -y/+y side and a drop-off bin on
  the opposite side.
* Cameras: one 1.4 m above the stage looking down, one at each of the -y and +y sides looking
  at the stage (heads facing up, -y or +y; the stage turns the others toward them).

The arms' home configuration folds the arm up and back (flange ~0.43 m in front of the
base, pointing down, ~1 m above the floor) so both arms are clear of the product and of
each other.
"""

from __future__ import annotations

import numpy as np

from planning_core.assembly.model import Tool
from planning_core.cell.config import (
    ArmConfig,
    CameraConfig,
    CellConfig,
    Pose,
    RotaryStageConfig,
    ToolConfig,
    ToolGeometry,
    ToolStationConfig,
)

FLOOR_Z_M = -0.75
ARM_BASE_X_M = 0.95
KR16_HOME_Q = [0.0, -2.4, 2.3, 0.0, 1.65, 0.0]
DOWN = [np.pi, 0.0, 0.0]  # rpy turning +z to point down


def _tools(prefix: str) -> list[ToolConfig]:
    """One gripper, suction cup and air driver for the station of arm ``prefix``."""
    return [
        ToolConfig(
            name=f"{prefix}_gripper",
            kind=Tool.GRIPPER,
            tcp=Pose(xyz=[0.0, 0.0, 0.18]),
            # The body ends 4 cm before the TCP: the thin fingers are not modelled.
            geometry=ToolGeometry(radius_m=0.045, length_m=0.14),
            operation_time_s=1.5,
            # a Robotiq 2F-85-like stroke (0-85 mm); below 2 mm a pinch is not reliable
            max_opening_m=0.085,
            min_opening_m=0.002,
            payload_kg=5.0,
        ),
        ToolConfig(
            name=f"{prefix}_suction",
            kind=Tool.SUCTION,
            tcp=Pose(xyz=[0.0, 0.0, 0.16]),
            geometry=ToolGeometry(radius_m=0.03, length_m=0.15),
            operation_time_s=1.0,
            max_opening_m=0.04,  # cup diameter
            min_opening_m=0.0,
            payload_kg=2.0,
        ),
        ToolConfig(
            name=f"{prefix}_driver",
            kind=Tool.DRIVER,
            tcp=Pose(xyz=[0.0, 0.0, 0.22]),
            # An inline air nut-runner: motor body (r 25 mm) ending 80 mm above the TCP, then a slim
            # socket / bit extension (80 mm) down to the head. The socket set covers heads up to
            # 30 mm across corners (M10-M12 hex nuts); the planner fits the socket of the set
            # to each head (head radius + 2.5 mm wall, whole mm), at most 17.5 mm outer radius.
            geometry=ToolGeometry(radius_m=0.025, length_m=0.14, tip_radius_m=0.0175, tip_length_m=0.08),
            operation_time_s=4.0,
            max_opening_m=0.03,  # largest fastener head (across corners) of the socket set
            min_opening_m=0.002,
            payload_kg=1.0,
        ),
    ]


def _arm(name: str, side: float, tools: list[ToolConfig]) -> ArmConfig:
    """A KR16 on the floor at x = side * ARM_BASE_X_M facing the stage; side is -1 or +1.

    The second arm is the first one turned by 180 deg about the stage axis, so its tool
    station and bin sit at the mirrored places.
    """
    yaw = 0.0 if side < 0 else np.pi
    return ArmConfig(
        name=name,
        urdf="builtin:kuka_kr16",
        base_pose=Pose(xyz=[side * ARM_BASE_X_M, 0.0, FLOOR_Z_M], rpy=[0.0, 0.0, yaw]),
        tools=[t.name for t in tools],
        initial_tool=tools[0].name,
        home_q=list(KR16_HOME_Q),
        speed_scale=0.5,
        tool_station=ToolStationConfig(
            pose=Pose(xyz=[side * 0.6, side * 0.7, -0.3], rpy=DOWN),
            change_time_s=8.0,
        ),
        dropoff=Pose(xyz=[side * 0.6, -side * 0.7, -0.2], rpy=DOWN),
    )


def default_cell(rotary_stage: bool = True) -> CellConfig:
    """The two-arm default cell (see the module docstring); ``rotary_stage=False`` fixes the stage
    at angle 0 with no offsets (the paper's comparison setup)."""
    tools_a = _tools("a")
    tools_b = _tools("b")
    if rotary_stage:
        stage = RotaryStageConfig(enabled=True)
    else:
        stage = RotaryStageConfig(enabled=False, allowed_angles_rad=[0.0], max_offset_m=0.0)
    return CellConfig(
        name="default" if rotary_stage else "default-no-stage",
        arms=[_arm("kr16_a", -1.0, tools_a), _arm("kr16_b", 1.0, tools_b)],
        tools=[*tools_a, *tools_b],
        stage=stage,
        cameras=[
            CameraConfig(name="top", pose=Pose(xyz=[0.0, 0.0, 1.4], rpy=DOWN), fov_rad=float(np.deg2rad(60))),
            # +z of Rx(-90 deg) is +y: the side camera looks across the stage from -y.
            CameraConfig(
                name="side",
                pose=Pose(xyz=[0.0, -1.2, 0.25], rpy=[-np.pi / 2, 0.0, 0.0]),
                fov_rad=float(np.deg2rad(60)),
            ),
            # ... and its twin from +y (Rx(+90 deg): +z is -y). Without the stage, heads facing
            # +y are seen too; heads facing +-x point at the arms (no fixed camera fits there)
            # and heads facing down (into the stage) can never be inspected.
            CameraConfig(
                name="side_b",
                pose=Pose(xyz=[0.0, 1.2, 0.25], rpy=[np.pi / 2, 0.0, 0.0]),
                fov_rad=float(np.deg2rad(60)),
            ),
        ],
        # product_pose stays None: the pipeline centres each product on the stage
        # (planning_core.cell.product_on_stage); a cell that sets it keeps it
    )
