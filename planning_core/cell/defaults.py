"""The default cell, modelled on the paper's Fig. 1.

Layout (cell frame: origin on the stage axis at the stage top, +z up, metres):

* Rotary stage: radius 0.3 m, 0.1 m thick, on a column down to the floor at z = -0.75
  (a 0.75 m working height). Angles every 45 deg, offsets up to 3 cm, 2 s per turn.
* Two KUKA KR16-2 arms on the floor facing each other across the stage, bases at
  x = -0.95 (``kr16_a``, facing +x) and x = +0.95 (``kr16_b``, facing -x). Measured with IK
  (5x5 grid per face, tool 0.15 m, 4 tool yaws): each arm reaches 100 % of the top and of
  its own side of a 0.5 m cube on the stage, 100 % of the two lateral faces (+-y) and 0 % of
  the far side -- which is what the rotary stage is for. (An ABB IRB140, reach 0.81 m,
  could not reach the whole top of a 0.5 m cube from outside the stage, so the default uses
  two KR16s; ``builtin:abb_irb140`` remains available for user cells.)
* Each arm has its own tool station (parallel gripper, suction cup, and three drivers: an
  inline nut-runner with a bit / socket / extension library, a compact screwdriver and an
  angle nut-runner for heads facing sideways inside a housing; all kinds on both arms, one
  set per station) beside it on its -y/+y side and a drop-off bin on the opposite side.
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
    AngleHeadConfig,
    ArmConfig,
    BitConfig,
    CameraConfig,
    CellConfig,
    DriveType,
    ExtensionConfig,
    Pose,
    RotaryStageConfig,
    SocketConfig,
    ToolConfig,
    ToolGeometry,
    ToolLibrary,
    ToolStationConfig,
)

FLOOR_Z_M = -0.75
ARM_BASE_X_M = 0.95
KR16_HOME_Q = [0.0, -2.4, 2.3, 0.0, 1.65, 0.0]
DOWN = [np.pi, 0.0, 0.0]  # rpy turning +z to point down


def _bits() -> list[BitConfig]:
    """Power bits (1/4-inch E6.3 hex shank, 50 mm; catalogue figures of Wera / Wiha ranges):
    the radius is that of the slim torsion zone in front of the chuck (reduced-shank bits for
    recessed heads: 5 mm across for the small sizes, 6 mm for the middle ones, 8 mm for the
    large). Head ranges follow the head diameters of ISO 7045 / 7046 (cross recess), ISO 4762 /
    7380 (hex socket) and ISO 14580 / 14583 (Torx) for M2-M8: e.g. ISO 7045 M3 (5.6 mm) takes a
    PH1, M3.5-M5 a PH2, M6-M8 a PH3; ISO 4762 M3 (5.5 mm) a 2.5 mm hex key."""
    table: list[tuple[str, DriveType, float, float, float]] = [
        # name, drive, head from / to (mm), radius (mm)
        ("PH1", "phillips", 2.5, 6.0, 2.5),
        ("PH2", "phillips", 6.0, 10.5, 3.0),
        ("PH3", "phillips", 10.5, 20.0, 4.0),
        ("H1.5", "hex", 2.5, 4.2, 2.5),
        ("H2", "hex", 4.2, 5.0, 2.5),
        ("H2.5", "hex", 5.0, 6.2, 2.5),
        ("H3", "hex", 6.2, 8.0, 3.0),
        ("H4", "hex", 8.0, 9.8, 3.0),
        ("H5", "hex", 9.8, 12.0, 4.0),
        ("H6", "hex", 12.0, 20.0, 4.0),
        ("T10", "torx", 2.5, 6.2, 2.5),
        ("T20", "torx", 6.2, 8.0, 3.0),
        ("T25", "torx", 8.0, 9.8, 3.0),
        ("T30", "torx", 9.8, 12.0, 4.0),
        ("T40", "torx", 12.0, 20.0, 4.0),
    ]
    return [
        BitConfig(
            name=n,
            drive=d,
            head_min_m=round(lo / 1000, 6),
            head_max_m=round(hi / 1000, 6),
            tip_radius_m=round(r / 1000, 6),
            length_m=0.05,
        )
        for n, d, lo, hi, r in table
    ]


def _sockets() -> list[SocketConfig]:
    """Deep hex sockets (DIN 3124-like sets: 1/4-inch drive up to 8 mm, 3/8-inch to 19 mm,
    1/2-inch above). Each fits heads up to its across-corners width (across flats / cos 30 deg,
    rounded up to 0.1 mm), from the previous size's; the largest (40 mm across flats) takes
    heads up to 46 mm across corners, e.g. an M30 plastic nut (40 mm). Outer radius = half that
    width + the wall (1.5 mm at 1/4-inch, 2-2.5 mm at 3/8-inch, 3-3.5 mm at 1/2-inch: catalogue
    outer diameters of 15 mm for 10 mm, 19 mm for 13 mm, 34 mm for 24 mm, 49 mm for 36 mm);
    lengths 50 / 63 / 78 mm (deep sockets of those drives)."""
    table = [  # across flats (mm), wall (mm), length (mm)
        (4.0, 1.5, 50.0),
        (5.5, 1.5, 50.0),
        (7.0, 1.5, 50.0),
        (8.0, 1.5, 50.0),
        (10.0, 2.0, 63.0),
        (13.0, 2.0, 63.0),
        (17.0, 2.5, 63.0),
        (19.0, 2.5, 63.0),
        (24.0, 3.0, 78.0),
        (30.0, 3.5, 78.0),
        (36.0, 3.5, 78.0),
        (40.0, 3.5, 78.0),
    ]
    out: list[SocketConfig] = []
    lo = 0.0
    for af, wall, length in table:
        hi = min(float(np.ceil(af / np.cos(np.pi / 6) * 10.0)) / 10.0, 46.0)
        out.append(
            SocketConfig(
                name=f"{af:g} mm",
                head_min_m=round(lo / 1000, 6),
                head_max_m=round(hi / 1000, 6),
                outer_radius_m=round((hi / 2 + wall) / 1000, 5),
                length_m=length / 1000,
                deep=True,
            )
        )
        lo = hi
    return out


def driver_library() -> ToolLibrary:
    """The default driver's library: bits for M2-M8 screws, deep sockets up to 46 mm across
    corners, extensions of 0 / 75 / 150 mm (1/4-inch bit-holder extension bars, 10 mm across;
    the larger sockets' 3/8- and 1/2-inch bars are wider but sit behind a socket wider still, so
    one bar radius is kept; a long bar slows the engagement and run-down: +0.5 s / +1.0 s per
    operation); an automatic bit changer at the arm swaps a bit, socket or extension in 3 s (the
    station's tool change takes 8 s plus the travel)."""
    return ToolLibrary(
        bits=_bits(),
        sockets=_sockets(),
        extensions=[
            ExtensionConfig(name="no extension", length_m=0.0, radius_m=0.005, extra_time_s=0.0),
            ExtensionConfig(name="75 mm extension", length_m=0.075, radius_m=0.005, extra_time_s=0.5),
            ExtensionConfig(name="150 mm extension", length_m=0.15, radius_m=0.005, extra_time_s=1.0),
        ],
        change_time_s=3.0,
    )


def bits_only_library(bit_length_m: float | None = None) -> ToolLibrary:
    """The default library's bits (``bit_length_m`` long, when given) and no sockets or
    extension bars: what a screwdriver without a socket drive carries."""
    lib = driver_library()
    bits = lib.bits
    if bit_length_m is not None:
        bits = [b.model_copy(update={"length_m": bit_length_m}) for b in bits]
    return lib.model_copy(
        update={"bits": bits, "sockets": [], "extensions": [e for e in lib.extensions if e.length_m == 0]}
    )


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
            # the bit / socket / extension library: the planner picks the fitting per fastener
            # (the tip above is then unused; it stays for cells that copy this tool without it)
            library=driver_library(),
        ),
        ToolConfig(
            name=f"{prefix}_compact_driver",
            kind=Tool.DRIVER,
            tcp=Pose(xyz=[0.0, 0.0, 0.14]),
            # A compact inline electric screwdriver (body 90 mm, r 20 mm, e.g. a 1/4-inch hex
            # drive of 18-24 N cm class): for screws deep between parts where the nut-runner's
            # longer body does not fit; slower, bits only (no sockets, no extension bars).
            geometry=ToolGeometry(radius_m=0.02, length_m=0.09),
            operation_time_s=5.0,
            max_opening_m=0.012,
            min_opening_m=0.002,
            payload_kg=0.5,
            library=bits_only_library(),
        ),
        ToolConfig(
            name=f"{prefix}_angle_driver",
            kind=Tool.DRIVER,
            # An angle nut-runner (an electric angle tool of the 2-10 N m class): body r 20 mm,
            # 220 mm, then a right-angle head 25 mm across and 40 mm long whose spindle drives a
            # 30 mm insert bit across the body. It reaches heads that face sideways inside an
            # open housing (screws of boards and fans on a box's inner walls), which an inline
            # driver could only reach through the wall. Slower (5 s), bits only.
            tcp=Pose(xyz=[0.0125 + _ANGLE_BIT_M, 0.0, 0.22 + 0.02], rpy=[0.0, np.pi / 2, 0.0]),
            geometry=ToolGeometry(
                radius_m=0.02, length_m=0.22, angle_head=AngleHeadConfig(radius_m=0.0125, length_m=0.04)
            ),
            operation_time_s=5.0,
            max_opening_m=0.012,
            min_opening_m=0.002,
            payload_kg=0.5,
            library=bits_only_library(bit_length_m=_ANGLE_BIT_M),
        ),
    ]


_ANGLE_BIT_M = 0.03
"""Length of the insert bits an angle head drives (30 mm: a 1/4-inch insert bit in the spindle)."""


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
        # a servo-driven stage stops at any angle; every 45 deg lets heads on diagonal faces
        # (the 45-degree LCD screws of a controller box) face a side camera
        stage = RotaryStageConfig(
            enabled=True, allowed_angles_rad=[float(a) for a in np.deg2rad(range(0, 360, 45))]
        )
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


PAPER_OWN_SIDE_M = 0.02
"""How far past the stage axis a ``paper`` arm works (m): its own half of the product."""


BUILTIN_CELLS = ("default", "default-no-stage", "paper", "paper-no-stage")
"""Names of the built-in cells (CLI ``--cell NAME``, the service's built-in cell ids)."""


def builtin_cell(name: str) -> CellConfig:
    """A built-in cell by name (see ``BUILTIN_CELLS``)."""
    if name not in BUILTIN_CELLS:
        from planning_core.errors import InputError

        raise InputError(
            f"unknown built-in cell {name!r} (known: {', '.join(BUILTIN_CELLS)})",
            code="unknown-cell",
            field="cell",
        )
    build = paper_cell if name.startswith("paper") else default_cell
    return build(rotary_stage=not name.endswith("-no-stage"))


def paper_cell(rotary_stage: bool = True) -> CellConfig:
    """The paper's set-up (§V): two arms "equipped with different types of tools".

    Split **(ours)**: ``kr16_a`` carries the three air drivers (inline nut-runner with its bit
    / socket library, compact screwdriver, angle nut-runner) and a parallel gripper;
    ``kr16_b`` the suction cup, a parallel gripper and one inline nut-runner. Each arm works
    only on its own half of the product (``ArmConfig.own_side_m`` = 2 cm past the stage
    axis). Why: the paper's comparison method without the stage takes the whole product
    apart (216 s and 272 s, with 12 and 14 tool changes), so with a fixed stage each arm must
    be able to unfasten and lift what lies on its side, changing tools to do so; with the
    stage the product turns toward the arm that already holds the right tool (4 and 2 tool
    changes). Hence a driver on both arms and different hand tools and driver sets: a panel
    labelled for suction on ``kr16_a``'s side is gripped (``Cell.hand_tools_for``), a screw
    on ``kr16_b``'s side that only the compact or the angle driver reaches waits for the
    stage. ``paper-no-stage`` is the paper's comparison method: the stage fixed at 0 and no
    camera rule for fastener heads (``RotaryStageConfig.inspect_when_fixed``: the paper
    states it as a rule for turning the stage, and a fixed cell that applied it could not
    remove the heads facing the arms, so the two runs would not take the same product apart).
    Motions at the arms' rated speed (``speed_scale`` 1.0); tool changes 8 s, a bit change
    3 s, pose adjustment 2 s, the drop-off bin as in the default cell. Everything else
    (stage, cameras) is the default cell's.
    """
    cfg = default_cell(rotary_stage)
    cfg.stage.inspect_when_fixed = False  # also when a caller disables the stage of ``paper``
    # kr16_a starts with the nut-runner mounted, kr16_b with the suction cup
    a_all, b_all = _tools("a"), _tools("b")
    a_tools = [t for t in a_all if t.kind is Tool.DRIVER] + [t for t in a_all if t.kind is Tool.GRIPPER]
    b_tools = (
        [t for t in b_all if t.kind is Tool.SUCTION]
        + [t for t in b_all if t.kind is Tool.GRIPPER]
        + [t for t in b_all if t.kind is Tool.DRIVER][:1]  # the inline nut-runner
    )
    arm_a = _arm("kr16_a", -1.0, a_tools)
    arm_b = _arm("kr16_b", 1.0, b_tools)
    for arm in (arm_a, arm_b):
        arm.speed_scale = 1.0
        arm.own_side_m = PAPER_OWN_SIDE_M
    return cfg.model_copy(
        update={
            "name": "paper" if rotary_stage else "paper-no-stage",
            "arms": [arm_a, arm_b],
            "tools": [*a_tools, *b_tools],
        }
    )
