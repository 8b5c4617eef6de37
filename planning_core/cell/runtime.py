"""Runtime cell: arms with kinematics and collision geometry, tools, stage and static obstacles.

Implements the interface of ``/work/briefs/CELL_RUNTIME.md``.

Frames: the *cell frame* has its origin on the rotary-stage axis at the stage top surface,
+z up. The *flange* is the arm's tip link frame (``tool0`` for the built-ins); TCP =
flange @ ``ToolConfig.tcp.matrix()``. Units: metres, radians, seconds. All poses returned
here are 4x4 homogeneous numpy arrays in the cell frame unless stated otherwise.

Collision conventions (for the motion planner):

* ``ArmModel.collision_geometries[i]`` is the convex hull of collision link
  ``ArmModel.collision_link_names[i]``, posed by ``link_poses(q)[i]``.
* ``ArmModel.self_collision_pairs`` lists the link pairs worth checking against each other
  (adjacent links and pairs whose hulls overlap in almost every configuration are left out).
* ``ArmModel.flange_links`` are the links rigidly attached to the flange: a mounted tool
  touches them by construction, so skip tool-vs-those-links checks.
* ``ArmModel.base_links`` are the links that never move (the arm's base): skip them against
  the floor / pedestal they stand on (they are clear of it by 2 mm anyway).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import fcl
import numpy as np

from planning_core.assembly.model import Tool
from planning_core.cell.config import CellConfig, ToolConfig
from planning_core.cell.robot import RobotModel, load_robot
from planning_core.collision import fcl_transform, posed_object
from planning_core.errors import InputError

log = logging.getLogger(__name__)

ANGLE_TOL_RAD = 1e-6
EARLY_ACCEPT_RAD = 0.3  # an IK solution this close (joint-space norm) to the seed ends the restarts
SELF_COLLISION_SAMPLES = 200
FLOOR_GAP_M = 0.002
FLOOR_HALF_SIZE_M = 4.0
FLOOR_THICKNESS_M = 0.05
RACK_CLEARANCE_M = 0.03
CAMERA_BODY_M = 0.08

OTHER_HAND: dict[Tool, Tool] = {Tool.GRIPPER: Tool.SUCTION, Tool.SUCTION: Tool.GRIPPER}
"""The hand tool that stands in for the other one (ours): a part labelled for the suction cup
may be gripped at its edges, one labelled for the gripper may be lifted by a flat face."""


FIXTURE_DEFAULT_RADIUS_M = 0.05
"""Pedestal radius when neither the config nor the placement sized it."""


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)
    T = np.eye(4)
    T[:3, :3] = R
    return T


def _self_collision_pairs(robot: RobotModel, rng: np.random.Generator) -> list[tuple[int, int]]:
    """Link pairs to check for self-collision.

    Leaves out chain-adjacent links and pairs whose hulls overlap in >= 95 % of random
    configurations (hulls around a wrist overlap by construction). Deterministic: fixed seed.
    """
    n = len(robot.collision_links)
    frame_idx = robot.collision_frame_index
    candidates = [(i, j) for i in range(n) for j in range(i + 1, n) if frame_idx[j] - frame_idx[i] > 1]
    if not candidates:
        return []
    qs = rng.uniform(robot.lower, robot.upper, size=(SELF_COLLISION_SAMPLES, robot.n_joints))
    frames = robot.link_frames(qs)
    objs = [fcl.CollisionObject(g, fcl.Transform()) for g in robot.collision_geometries]
    hits = np.zeros(len(candidates), dtype=int)
    req = fcl.CollisionRequest()
    for s in range(SELF_COLLISION_SAMPLES):
        for k, o in enumerate(objs):
            o.setTransform(fcl_transform(frames[s, k]))
        for c, (i, j) in enumerate(candidates):
            hits[c] += fcl.collide(objs[i], objs[j], req, fcl.CollisionResult())
    return [p for p, h in zip(candidates, hits, strict=True) if h < 0.95 * SELF_COLLISION_SAMPLES]


_SELF_PAIRS_CACHE: dict[int, list[tuple[int, int]]] = {}


@dataclass
class ArmModel:
    """One arm placed in the cell. See the module docstring for frames and conventions."""

    index: int
    name: str
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    base_transform: np.ndarray
    home_q: np.ndarray
    robot: RobotModel
    collision_geometries: list[fcl.CollisionGeometry]
    collision_link_names: list[str]
    self_collision_pairs: list[tuple[int, int]]
    flange_links: list[int]
    base_links: list[int]
    # ArmConfig.own_side_m: flange targets at most this far past the stage axis, away from the
    # arm's base (None: no such limit); the direction is horizontal, from the axis to the base
    own_side_m: float | None = None
    _base_inv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._base_inv = _inv(self.base_transform)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Flange pose in the cell frame: (4, 4) for q (J,), or (N, 4, 4) for q (N, J)."""
        return self.base_transform @ self.robot.fk(q)

    def link_poses(self, q: np.ndarray) -> list[np.ndarray]:
        """4x4 pose (cell frame) of every collision link, same order as ``collision_geometries``."""
        F = self.base_transform @ self.robot.link_frames(np.asarray(q, dtype=float)[None, :])[0]
        return list(F)

    def link_poses_batch(self, q: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`link_poses`: (N, L, 4, 4) for q (N, J)."""
        return self.base_transform @ self.robot.link_frames(q)

    def collision_objects(self, q: np.ndarray) -> list[fcl.CollisionObject]:
        """Fresh fcl objects of the links posed at ``q`` (convenience; reuse objects in hot loops)."""
        return [
            fcl.CollisionObject(g, fcl_transform(T))
            for g, T in zip(self.collision_geometries, self.link_poses(q), strict=True)
        ]

    def in_self_collision(self, q: np.ndarray) -> bool:
        """True if any checked link pair (``self_collision_pairs``) collides at ``q``."""
        objs = self.collision_objects(q)
        req = fcl.CollisionRequest()
        return any(
            fcl.collide(objs[i], objs[j], req, fcl.CollisionResult()) for i, j in self.self_collision_pairs
        )

    def on_own_side(self, point: np.ndarray) -> bool:
        """Whether a cell-frame point is on this arm's side of the stage axis (within
        ``own_side_m`` past it); always True without that limit."""
        if self.own_side_m is None:
            return True
        toward = np.asarray(self.base_transform[:2, 3], dtype=float)
        norm = float(np.linalg.norm(toward))
        if norm < 1e-9:  # an arm on the axis has no side
            return True
        return float(np.dot(np.asarray(point, dtype=float)[:2], toward / norm)) >= -self.own_side_m

    def no_ik_reason(self, flange_pose: np.ndarray, what: str) -> str:
        """Why IK found nothing for ``flange_pose`` (``what``: "grasp", "pre-grasp", ...): the
        half-stage limit when that is what refused it, else the plain IK failure."""
        if not self.on_own_side(np.asarray(flange_pose, dtype=float)[:3, 3]):
            limit = f"own_side_m {self.own_side_m:g} m"
            return f"reach: the {what} lies past {self.name}'s half of the stage ({limit})"
        return f"IK: no solution at the {what}"

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def ik(
        self,
        flange_pose: np.ndarray,
        seed: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
        attempts: int = 8,
    ) -> np.ndarray | None:
        """Joint solution for a flange pose in the cell frame, or None.

        Returns the FK-verified (position < 1 mm, rotation < 1e-3 rad) solution within the
        joint limits closest to ``seed`` (default ``home_q``; joint-space Euclidean, wide joints
        taken at their 2 pi equivalent nearest the seed).

        Solvers: arms whose chain has a spherical wrist and a planar arm (the KR16; see
        ``analytic_ik``) use the closed form: all branches, exact, deterministic; ``rng`` and
        ``attempts`` are then unused. Chains within 1 cm of that layout (the built-in IRB140,
        whose axis 6 misses the wrist point by 5 mm) use the closed form on the ideal layout
        plus a damped-least-squares polish (deterministic), and TRAC-IK only where polishing
        fails next to a singularity. Other arms use TRAC-IK (numpy DLS if no
        TRAC-IK solver could be built) from the seed, then from ``attempts - 1`` random seeds
        drawn from ``rng`` (default: a fixed-seed generator), stopping early once a solution
        lies within ``EARLY_ACCEPT_RAD`` of the seed. TRAC-IK is time-bounded and restarts
        internally at random, so on such arms the branch returned can vary between runs.
        """
        sols = self._solve(flange_pose, seed, rng, attempts, early_stop=True)
        return sols[0] if sols else None

    def ik_all(
        self,
        flange_pose: np.ndarray,
        seed: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
        attempts: int = 8,
    ) -> list[np.ndarray]:
        """Every distinct IK solution found (same solvers and checks as :meth:`ik`), closest to
        ``seed`` first. With the closed form these are all the branches within the limits (up
        to 8 for a 6R arm), so a caller can pick the first collision-free one."""
        return self._solve(flange_pose, seed, rng, attempts, early_stop=False)

    def _solve(
        self,
        flange_pose: np.ndarray,
        seed: np.ndarray | None,
        rng: np.random.Generator | None,
        attempts: int,
        early_stop: bool,
    ) -> list[np.ndarray]:
        T = np.asarray(flange_pose, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError("flange_pose must be a finite 4x4 matrix")
        target = self._base_inv @ T
        if np.linalg.norm(target[:3, 3]) > self.robot.max_reach_m + 1e-6:
            return []
        if not self.on_own_side(T[:3, 3]):
            return []
        s0 = self.home_q if seed is None else np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
        if self.robot.has_analytic_ik:
            Q = self.robot.analytic_solutions(target, s0)
            if len(Q):
                return _sorted_by_distance(Q, s0)
            # An exact closed form is complete: no solution means unreachable. A near one can
            # fail to polish branches close to a singularity: then let TRAC-IK try.
            if self.robot.analytic_is_exact or not self.robot.analytic_has_branches(target):
                return []
        gen = rng if rng is not None else np.random.default_rng(0)
        found: list[np.ndarray] = []
        for a in range(max(1, attempts)):
            s = s0 if a == 0 else gen.uniform(self.lower, self.upper)
            cand = self.robot.ik_candidates(target, s[None, :])
            if cand:
                Q = self.robot.nearest_equivalent(np.asarray(cand), s0)
                Q = Q[np.all((self.lower - 1e-9 <= Q) & (self.upper + 1e-9 >= Q), axis=1)]
                found.extend(Q)
            if early_stop and found and min(float(np.linalg.norm(q - s0)) for q in found) < EARLY_ACCEPT_RAD:
                break
        if not found:
            return []
        return _distinct(_sorted_by_distance(np.asarray(found), s0))


def _sorted_by_distance(Q: np.ndarray, seed: np.ndarray) -> list[np.ndarray]:
    order = np.argsort(np.linalg.norm(Q - seed, axis=1), kind="stable")
    return [np.asarray(Q[i], dtype=float) for i in order]


def _distinct(sols: list[np.ndarray], tol: float = 1e-4) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for q in sols:
        if all(float(np.linalg.norm(q - o)) > tol for o in out):
            out.append(q)
    return out


@dataclass
class Cell:
    """A built cell: the configuration plus everything the motion level needs at run time."""

    config: CellConfig
    arms: list[ArmModel]
    static_objects: list[fcl.CollisionObject]
    static_names: list[str]
    stage_enabled: bool
    floor_z: float

    # ---- tools --------------------------------------------------------------------------
    def tool_tcp(self, tool_name: str) -> np.ndarray:
        """4x4 flange -> TCP of a tool."""
        return self._tool(tool_name).tcp.matrix()

    def tool_geometry(self, tool_name: str) -> tuple[fcl.CollisionGeometry, np.ndarray]:
        """Tool collision cylinder and its 4x4 pose in the flange frame.

        The cylinder starts at the flange origin and runs ``length_m`` along the TCP z axis.
        """
        t = self._tool(tool_name)
        tcp = t.tcp.matrix()
        L = t.geometry.length_m
        pose = np.eye(4)
        pose[:3, :3] = tcp[:3, :3]
        pose[:3, 3] = tcp[:3, :3] @ np.array([0.0, 0.0, L / 2])
        return fcl.Cylinder(t.geometry.radius_m, L), pose

    def tool_geometries(
        self, tool_name: str, tip_radius_m: float | None = None
    ) -> list[tuple[fcl.CollisionGeometry, np.ndarray]]:
        """All collision cylinders of a tool with their 4x4 poses in the flange frame.

        The body (:meth:`tool_geometry`) and, when the tool has a tip (bit / socket,
        ``ToolGeometry.tip_radius_m``), a cylinder of ``tip_length_m`` ending at the TCP, on
        the TCP z axis. ``tip_radius_m`` overrides the configured tip radius (a smaller
        socket of the set, fitted to a fastener head); it is capped at the configured one.
        """
        out = [self.tool_geometry(tool_name)]
        g = self._tool(tool_name).geometry
        if g.tip_radius_m is not None and g.tip_length_m > 0:
            r = g.tip_radius_m if tip_radius_m is None else min(float(tip_radius_m), g.tip_radius_m)
            tcp = self.tool_tcp(tool_name)
            pose = np.eye(4)
            pose[:3, :3] = tcp[:3, :3]
            pose[:3, 3] = tcp[:3, 3] - tcp[:3, :3] @ np.array([0.0, 0.0, g.tip_length_m / 2])
            out.append((fcl.Cylinder(r, g.tip_length_m), pose))
        return out

    def tools_for(self, arm: int, kind: Tool) -> list[str]:
        """Names of the tools of ``kind`` that arm ``arm`` can mount (config order)."""
        return [t.name for t in self.config.tools_of_kind(arm, kind)]

    def hand_tools_for(self, arm: int, kind: Tool) -> tuple[Tool, list[str]]:
        """The kind arm ``arm`` works with on a part labelled ``kind``, and its tools of it.

        An arm with no tool of a hand kind (gripper, suction) takes the part with its other
        hand tool (ours: the paper cell's arms carry different hand tools, so without the
        stage the gripper arm must lift a panel labelled for suction on its own side); the
        motion level fails over from one hand tool to the other on grasp failures anyway.
        Drivers have no substitute. ``(kind, [])`` when the arm has neither."""
        names = self.tools_for(arm, kind)
        other = OTHER_HAND.get(kind)
        if names or other is None:
            return kind, names
        alt = self.tools_for(arm, other)
        return (other, alt) if alt else (kind, [])

    def _tool(self, name: str) -> ToolConfig:
        try:
            return self.config.tool(name)
        except KeyError:
            raise InputError(f"unknown tool {name!r}", code="unknown-tool", field="tools") from None

    # ---- stage / poses ------------------------------------------------------------------
    def product_transform(self, angle_rad: float, offset_m: np.ndarray | None = None) -> np.ndarray:
        """4x4 assembly frame -> cell frame.

        ``T = Trans(offset) @ Rot(stage axis, angle) @ product_pose``: the product sits on the
        stage at ``config.product_pose`` (None: the assembly frame as is; ``plan()`` first
        replaces None by the centred pose of each product), the stage turns by ``angle_rad`` about its axis
        through the cell origin, then the stage is shifted by the small translational
        ``offset_m`` (cell frame, norm <= ``stage.max_offset_m``). ``angle_rad`` must be one of
        ``stage.allowed_angles_rad`` (mod 2 pi). With the stage disabled only angle 0 and a
        zero offset are allowed; anything else raises :class:`InputError` (``stage-disabled``).
        """
        st = self.config.stage
        off = np.zeros(3) if offset_m is None else np.asarray(offset_m, dtype=float).reshape(3)
        if not self.stage_enabled:
            if abs(_wrap(angle_rad)) > ANGLE_TOL_RAD or np.linalg.norm(off) > 1e-9:
                raise InputError(
                    "the rotary stage is disabled: only angle 0 and offset 0 are allowed",
                    code="stage-disabled",
                    field="stage.enabled",
                )
        else:
            if not any(abs(_wrap(angle_rad - a)) <= ANGLE_TOL_RAD for a in st.allowed_angles_rad):
                raise InputError(
                    f"stage angle {angle_rad:.6f} rad is not one of the allowed angles "
                    f"{st.allowed_angles_rad}",
                    code="stage-angle",
                    field="stage.allowed_angles_rad",
                )
            if np.linalg.norm(off) > st.max_offset_m + 1e-9:
                raise InputError(
                    f"stage offset {np.linalg.norm(off):.4f} m exceeds max_offset_m={st.max_offset_m}",
                    code="stage-offset",
                    field="stage.max_offset_m",
                )
        pose = self.config.product_pose
        T = _rotation_about(np.asarray(st.axis), angle_rad) @ (np.eye(4) if pose is None else pose.matrix())
        T[:3, 3] += off
        return T

    def tool_station_pose(self, arm: int) -> np.ndarray:
        """Flange pose (cell frame) at which arm ``arm`` docks / undocks tools."""
        return self.config.arms[arm].tool_station.pose.matrix()

    def dropoff_pose(self, arm: int) -> np.ndarray:
        """Flange pose (cell frame) above arm ``arm``'s drop-off bin, where parts are released."""
        return self.config.arms[arm].dropoff.matrix()

    @property
    def allowed_angles(self) -> list[float]:
        """Stage angles the planner may use: the configured list, or [0] without the stage."""
        return list(self.config.stage.allowed_angles_rad) if self.stage_enabled else [0.0]

    # ---- construction -------------------------------------------------------------------
    @staticmethod
    def build(config: CellConfig, check_reachability: bool = True) -> Cell:
        """Load the arms (URDFs cached per file), place the static obstacles, validate geometry.

        Raises :class:`InputError` naming the field for every problem
        ``planning_core.cell.validate`` checks (that module's ``validate_cell`` is this build).
        """
        from planning_core.cell.validate import check_arm_models, check_cell_reachability, check_static

        check_static(config)
        arms = [_build_arm(config, i) for i in range(len(config.arms))]
        check_arm_models(config, arms)
        floor_z = min(float(a.base_transform[2, 3]) for a in arms)
        static, names = _static_objects(config, arms, floor_z)
        cell = Cell(
            config=config,
            arms=arms,
            static_objects=static,
            static_names=names,
            stage_enabled=config.stage.enabled,
            floor_z=floor_z,
        )
        if check_reachability:
            check_cell_reachability(cell)
        return cell


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _build_arm(config: CellConfig, i: int) -> ArmModel:
    ac = config.arms[i]
    robot = load_robot(ac.urdf, ac.base_link, ac.tip_link, field=f"arms.{i}.urdf")
    J = robot.n_joints
    fieldp = f"arms.{i}"

    def vec(values: list[float] | None, name: str, default: np.ndarray) -> np.ndarray:
        if values is None:
            return default.copy()
        if len(values) != J:
            raise InputError(
                f"arm {ac.name!r}: {name} has {len(values)} values, the robot has {J} joints",
                code="joint-count",
                field=f"{fieldp}.{name}",
            )
        v = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(v)):
            raise InputError(f"arm {ac.name!r}: {name} must be finite", field=f"{fieldp}.{name}")
        return v

    home = vec(ac.home_q, "home_q", np.clip(np.zeros(J), robot.lower, robot.upper))
    if np.any(home < robot.lower - 1e-9) or np.any(home > robot.upper + 1e-9):
        raise InputError(
            f"arm {ac.name!r}: home_q {home.round(4).tolist()} is outside the joint limits",
            code="joint-limits",
            field=f"{fieldp}.home_q",
        )
    speed = vec(ac.joint_speed_rad_s, "joint_speed_rad_s", robot.velocity)
    if np.any(speed <= 0):
        raise InputError(
            f"arm {ac.name!r}: joint speed limits must be positive (got {speed.round(4).tolist()}; "
            "set joint_speed_rad_s if the URDF has no velocity limits)",
            code="joint-limits",
            field=f"{fieldp}.joint_speed_rad_s",
        )
    accel = vec(ac.joint_accel_rad_s2, "joint_accel_rad_s2", 2.0 * speed)
    if np.any(accel <= 0):
        raise InputError(
            f"arm {ac.name!r}: joint acceleration limits must be positive",
            code="joint-limits",
            field=f"{fieldp}.joint_accel_rad_s2",
        )
    key = id(robot)
    if key not in _SELF_PAIRS_CACHE:
        _SELF_PAIRS_CACHE[key] = _self_collision_pairs(robot, np.random.default_rng(12345))
    fi = robot.collision_frame_index
    steps = robot.steps
    # Links with no actuated joint between them and the flange / the base.
    last_actuated = max(k for k, s in enumerate(steps) if s.q_index >= 0) + 1
    first_actuated = min(k for k, s in enumerate(steps) if s.q_index >= 0) + 1
    flange_links = [n for n, f in enumerate(fi) if f >= last_actuated]
    base_links = [n for n, f in enumerate(fi) if f < first_actuated]
    return ArmModel(
        index=i,
        name=ac.name,
        joint_names=list(robot.joint_names),
        lower=robot.lower.copy(),
        upper=robot.upper.copy(),
        max_velocity=speed * ac.speed_scale,
        max_acceleration=accel * ac.speed_scale,
        base_transform=ac.base_pose.matrix(),
        home_q=home,
        robot=robot,
        collision_geometries=list(robot.collision_geometries),
        collision_link_names=list(robot.collision_links),
        self_collision_pairs=list(_SELF_PAIRS_CACHE[key]),
        flange_links=flange_links,
        base_links=base_links,
        own_side_m=ac.own_side_m,
    )


def _tool_reach(config: CellConfig, name: str) -> float:
    """How far (m) a tool's collision geometry reaches from the flange along its axis."""
    t = config.tool(name)
    g = t.geometry
    if t.library is not None:  # the longest fitting (docked with it, it still clears the rack)
        from planning_core.cell.library import max_reach_m

        return max(g.length_m, max_reach_m(t))
    if g.tip_radius_m is not None and g.tip_length_m > 0:
        return max(g.length_m, float(np.linalg.norm(t.tcp.xyz)))
    return g.length_m


def _box_object(extents: np.ndarray, T: np.ndarray) -> fcl.CollisionObject:
    return posed_object(fcl.Box(*[float(e) for e in extents]), T)


def _translation(xyz: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _pedestal_below(
    name: str, flange: np.ndarray, tool_len: float, footprint: tuple[float, float], floor_z: float
) -> tuple[str, fcl.CollisionObject] | None:
    """A stand (box from the floor) whose top is ``RACK_CLEARANCE_M`` below the lowest point of
    the flange + tool-cylinder segment at ``flange``, centred under the segment's lowest end."""
    tip = flange[:3, :3] @ np.array([0.0, 0.0, tool_len]) + flange[:3, 3]
    low = tip if tip[2] < flange[2, 3] else flange[:3, 3]
    top = float(low[2]) - RACK_CLEARANCE_M
    if top <= floor_z + 0.01:
        return None
    h = top - floor_z
    centre = np.array([low[0], low[1], floor_z + h / 2])
    return name, _box_object(np.array([footprint[0], footprint[1], h]), _translation(centre))


def _static_objects(
    config: CellConfig, arms: list[ArmModel], floor_z: float
) -> tuple[list[fcl.CollisionObject], list[str]]:
    """Floor, stage body and its column, tool racks, drop-off bins and camera bodies/posts."""
    objs: list[tuple[str, fcl.CollisionObject]] = []
    floor_top = floor_z - FLOOR_GAP_M
    objs.append(
        (
            "floor",
            _box_object(
                np.array([2 * FLOOR_HALF_SIZE_M, 2 * FLOOR_HALF_SIZE_M, FLOOR_THICKNESS_M]),
                _translation(np.array([0.0, 0.0, floor_top - FLOOR_THICKNESS_M / 2])),
            ),
        )
    )
    st = config.stage
    # The stage (or the fixed table when disabled) is a cylinder below z = 0 on a column.
    objs.append(
        (
            "stage",
            posed_object(
                fcl.Cylinder(st.radius_m, st.height_m),
                _translation(np.array([0, 0, -st.height_m / 2])),
            ),
        )
    )
    if st.fixture_height_m > 0:
        # The fixture: a pedestal on the stage axis from the stage top up to the product.
        r_fix = st.fixture_radius_m if st.fixture_radius_m is not None else FIXTURE_DEFAULT_RADIUS_M
        objs.append(
            (
                "fixture",
                posed_object(
                    fcl.Cylinder(r_fix, st.fixture_height_m),
                    _translation(np.array([0, 0, st.fixture_height_m / 2])),
                ),
            )
        )
    col_h = -st.height_m - floor_top
    if col_h > 1e-3:
        objs.append(
            (
                "stage_column",
                posed_object(
                    fcl.Cylinder(0.6 * st.radius_m, col_h),
                    _translation(np.array([0, 0, floor_top + col_h / 2])),
                ),
            )
        )
    for a, ac in zip(arms, config.arms, strict=True):
        longest = max((_tool_reach(config, t) for t in ac.tools), default=0.0)
        rack = _pedestal_below(
            f"tool_station.{a.name}", ac.tool_station.pose.matrix(), longest, (0.5, 0.25), floor_top
        )
        if rack is not None:
            objs.append(rack)
        # A bin stand below the drop-off: the part hangs below the tool, so leave 0.1 m more.
        bin_ = _pedestal_below(
            f"dropoff.{a.name}", ac.dropoff.matrix(), longest + 0.1, (0.35, 0.35), floor_top
        )
        if bin_ is not None:
            objs.append(bin_)
    for cam in config.cameras:
        T = cam.pose.matrix()
        objs.append((f"camera.{cam.name}", _box_object(np.full(3, CAMERA_BODY_M), T)))
        r_xy = float(np.linalg.norm(T[:2, 3]))
        bottom = float(T[2, 3]) - CAMERA_BODY_M
        # Side cameras stand on a post beside the stage; overhead ones hang from the ceiling.
        if r_xy > st.radius_m + 0.15 and bottom > floor_top + 0.05:
            h = bottom - floor_top
            objs.append(
                (
                    f"camera_post.{cam.name}",
                    posed_object(
                        fcl.Cylinder(0.03, h),
                        _translation(np.array([T[0, 3], T[1, 3], floor_top + h / 2])),
                    ),
                )
            )
    return [o for _, o in objs], [n for n, _ in objs]
