"""Robot re-fixture **(ours, issue 10)**: the two arms turn what is left of the product over.

The cell's two arms hold the product between their grippers, pressed against opposite faces
on a horizontal line through its centroid (a bimanual squeeze, the gripper pads as contact
surfaces), lift it clear of the fixture, turn it about that line, carry it over the fixture's
new place and set it down in the next fixture pose. The rotary stage first turns the product
so that the line runs from one arm towards the other: any change of the face that is down is
a turn about a horizontal line between two stage turns (Euler angles z-x-z), so the planner
searches the stage angle before (``before.allowed_angles``) and after the flip.

Checked like every other motion (not a sketch of one): both arms' inverse kinematics at every
waypoint (1 cm of travel, 5 degrees of turn), each solution the continuation of the previous
one (no joint moves more than :data:`MAX_JOINT_STEP_RAD` between waypoints: no branch jump
with the product held), every configuration checked for the arms' self collision, arm vs
arm, arm and tool vs the product and vs the cell's static obstacles, and the product vs the
static obstacles while it is off the fixture; the straight joint moves from home to the
approach and back are checked at the same spacing. Payload: the product's estimated mass
(the caller's: part volumes x the labelling's nominal density) must not exceed the sum of
the two grippers' payloads.

Frames and units: cell frame (metres, +z up), radians, seconds. ``before`` / ``after`` are
the cells of the current and of the next fixture pose (each places its posed product with
``product_transform``); ``rotation`` maps the current pose's assembly frame to the next one's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import fcl
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Tool
from planning_core.cell.runtime import ArmModel, Cell
from planning_core.collision import fcl_transform
from planning_core.motion.grasps import frame_from_z
from planning_core.motion.motions import tool_change_time
from planning_core.motion.scene import mesh_bvh

FloatArray = npt.NDArray[np.float64]

MAX_JOINT_STEP_RAD = 0.35
"""Largest joint change between two waypoints of a held motion (beyond: an IK branch jump)."""
LIFT_STEP_M = 0.01
TURN_STEP_RAD = float(np.deg2rad(5.0))
CLEARANCE_M = 0.02
"""Gap kept between the turning product and the fixture / stage below it."""
STANDOFF_M = 0.003
"""The TCP stops this far outside the product's face (the pads' compliance takes the rest)."""
PAD_ANGLE_RAD = float(np.deg2rad(30.0))
"""A pad presses on a face at most this far from square to the squeeze line (else it slips)."""
APPROACH_M = 0.06
"""Pre-grasp distance along the approach axis."""


@dataclass
class FlipMotion:
    """A planned (or refused) two-arm re-fixture; see the module docstring.

    ``reason``: why it is not feasible (None: feasible). ``axis``: the turn's unit axis,
    cell frame, horizontal, pointing from arm 0's side to arm 1's; ``angle_rad`` the turn
    about it; ``stage_angle_rad`` the stage angle at which the arms take the product and
    ``place_stage_angle_rad`` the one of the next pose. ``trajectories[k]``: arm k's timed
    joint waypoints ``(t_s, q)``, from home back to home. ``tool_change_s[k]``: the time arm k
    spends mounting its gripper first (0: it holds it already), included in ``duration_s``.
    """

    reason: str | None
    stage_angle_rad: float = 0.0
    place_stage_angle_rad: float = 0.0
    axis: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    angle_rad: float = 0.0
    lift_m: float = 0.0
    mass_kg: float = 0.0
    tools: list[str] = field(default_factory=list)
    grasp_poses: list[list[list[float]]] = field(default_factory=list)
    trajectories: list[list[tuple[float, list[float]]]] = field(default_factory=list)
    tool_change_s: list[float] = field(default_factory=list)
    duration_s: float = 0.0
    held: list[int] = field(default_factory=list)  # [first, last] waypoint index with the product held

    @property
    def feasible(self) -> bool:
        return self.reason is None

    def to_json(self) -> dict[str, object]:
        return {
            "feasible": self.feasible,
            "reason": self.reason,
            "stage_angle_rad": self.stage_angle_rad,
            "place_stage_angle_rad": self.place_stage_angle_rad,
            "axis": list(self.axis),
            "angle_rad": self.angle_rad,
            "lift_m": self.lift_m,
            "mass_kg": self.mass_kg,
            "tools": list(self.tools),
            "grasp_poses": self.grasp_poses,
            "trajectories": [[{"t_s": t, "q": q} for t, q in traj] for traj in self.trajectories],
            "tool_change_s": list(self.tool_change_s),
            "duration_s": self.duration_s,
            "held": list(self.held),
        }


def _axis_angle(R: FloatArray) -> tuple[FloatArray, float]:
    angle = float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-9:
        return np.array([1.0, 0.0, 0.0]), 0.0
    if abs(angle - np.pi) < 1e-6:  # axis from the symmetric part
        B = (R + np.eye(3)) / 2.0
        axis = B[int(np.argmax(np.diag(B)))]
        return axis / np.linalg.norm(axis), angle
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * np.sin(angle))
    return axis / np.linalg.norm(axis), angle


def _rot(axis: FloatArray, angle: float, centre: FloatArray) -> FloatArray:
    """4x4 turn by ``angle`` about the line through ``centre`` along unit ``axis``."""
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    R = np.eye(3) + s * K + (1 - c) * K @ K
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = centre - R @ centre
    return T


def _trans(v: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


class _Checker:
    """Collision checks of both arms, their grippers, the held product and the cell."""

    def __init__(self, before: Cell, after: Cell, product: trimesh.Trimesh, tools: list[str]) -> None:
        self.arms = before.arms
        self.tools = [before.tool_geometries(t) for t in tools]
        self.static = fcl.DynamicAABBTreeCollisionManager()
        # the fixture pedestals of both poses (each sized for its pose) and the rest of the cell
        objs = list(before.static_objects) + list(after.static_objects)
        self.static.registerObjects(objs)
        self.static.setup()
        self.product = fcl.CollisionObject(mesh_bvh(product))

    def _arm_objects(self, k: int, q: FloatArray) -> list[fcl.CollisionObject]:
        arm = self.arms[k]
        objs = arm.collision_objects(q)
        flange = arm.fk(q)
        for g, T in self.tools[k]:
            objs.append(fcl.CollisionObject(g, fcl_transform(flange @ T)))
        return objs

    def _hits_static(self, obj: fcl.CollisionObject) -> bool:
        data = fcl.CollisionData(request=fcl.CollisionRequest())
        self.static.collide(obj, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def check(self, qs: list[FloatArray], pose: FloatArray | None, product_free: bool) -> str | None:
        """None when the configuration is free; else what collides. ``pose``: the product's
        placement (None: not held, not checked against the arms)."""
        req = fcl.CollisionRequest()
        per_arm = []
        for k, q in enumerate(qs):
            arm: ArmModel = self.arms[k]
            if arm.in_self_collision(q):
                return f"arm {arm.name} in self collision"
            objs = self._arm_objects(k, q)
            # links below the shoulder stand on the floor next to the stage: only the moving
            # links and the tool are checked against the cell
            for i, o in enumerate(objs):
                if i in arm.base_links:
                    continue
                if self._hits_static(o):
                    return f"arm {arm.name} hits the cell (stage / fixture / station)"
            per_arm.append(objs)
        if pose is not None:
            self.product.setTransform(fcl_transform(pose))
            for k, objs in enumerate(per_arm):
                for i, o in enumerate(objs[: len(self.arms[k].collision_geometries)]):
                    if i in self.arms[k].flange_links:
                        continue  # the wrist carries the gripper that presses on the product
                    if fcl.collide(o, self.product, req, fcl.CollisionResult()):
                        return f"arm {self.arms[k].name} hits the held product"
            if product_free and self._hits_static(self.product):
                return "the turning product hits the fixture or the stage"
        if len(per_arm) == 2:
            for a in per_arm[0]:
                for b in per_arm[1]:
                    if fcl.collide(a, b, req, fcl.CollisionResult()):
                        return "the two arms collide"
        return None


def _grasp_line(mesh: trimesh.Trimesh, axis: FloatArray) -> tuple[FloatArray, list[FloatArray]] | None:
    """The pads' line: parallel to ``axis``, nearest the centroid among a grid of offsets, that
    leaves the product on both sides through faces within :data:`PAD_ANGLE_RAD` of square to
    it. Returns its middle point and the two contact points (arm 0's side first)."""
    c = np.asarray(mesh.centroid, dtype=float)
    helper = np.array([0.0, 0.0, 1.0])
    v = helper - (helper @ axis) * axis
    v /= np.linalg.norm(v)
    w = np.cross(axis, v)
    half = 0.5 * float(np.linalg.norm(mesh.extents))
    steps = np.linspace(-0.4, 0.4, 9) * half
    offsets = sorted(((a, b) for a in steps for b in steps), key=lambda o: o[0] ** 2 + o[1] ** 2)
    span = 2.0 * half + 1.0
    cos_pad = np.cos(PAD_ANGLE_RAD)
    for a, b in offsets:
        mid = c + a * v + b * w
        pts: list[FloatArray] = []
        for sign in (-1.0, 1.0):  # arm 0 on the -axis side, arm 1 on the +axis side
            d = -sign * axis
            loc, _, tri = mesh.ray.intersects_location(
                (mid - d * span)[None, :], d[None, :], multiple_hits=False
            )
            if len(loc) == 0 or abs(float(mesh.face_normals[tri[0]] @ axis)) < cos_pad:
                break
            pts.append(np.asarray(loc[0], dtype=float))
        if len(pts) == 2:
            return (pts[0] + pts[1]) / 2.0, pts
    return None


def _ik_path(
    arm: ArmModel, flanges: list[FloatArray], seed: FloatArray
) -> tuple[list[FloatArray] | None, str | None]:
    out: list[FloatArray] = []
    q = seed
    for i, F in enumerate(flanges):
        sol = arm.ik(F, seed=q, rng=np.random.default_rng(i), attempts=4)
        if sol is None:
            return None, f"arm {arm.name}: no IK solution at waypoint {i} of {len(flanges)}"
        if out and float(np.max(np.abs(sol - q))) > MAX_JOINT_STEP_RAD:
            return (
                None,
                f"arm {arm.name}: IK branch change at waypoint {i} (joint jump > {MAX_JOINT_STEP_RAD} rad)",
            )
        out.append(sol)
        q = sol
    return out, None


def _joint_line(a: FloatArray, b: FloatArray, step: float = 0.05) -> list[FloatArray]:
    n = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / step)))
    return [a + (b - a) * (i / n) for i in range(n + 1)]


def _timed(
    arms: list[ArmModel], segments: list[list[list[FloatArray]]]
) -> list[list[tuple[float, list[float]]]]:
    """Common time stamps for both arms: per waypoint interval the slower arm's minimum time
    at its speed limits, plus a start-stop ramp (v / a) per segment."""
    out: list[list[tuple[float, list[float]]]] = [[] for _ in arms]
    t = 0.0
    for seg in segments:  # seg[k] = arm k's polyline
        ramp = max(float(np.max(a.max_velocity / a.max_acceleration)) for a in arms)
        n = len(seg[0])
        for i in range(n):
            if i > 0:
                dt = max(
                    float(np.max(np.abs(seg[k][i] - seg[k][i - 1]) / arms[k].max_velocity))
                    for k in range(len(arms))
                )
                t += dt + (ramp if i == n - 1 else 0.0)
            if i == 0 and out[0]:
                continue  # shared with the previous segment's end
            for k in range(len(arms)):
                out[k].append((round(t, 6), [float(x) for x in seg[k][i]]))
    return out


def plan_flip(
    before: Cell,
    after: Cell,
    product: trimesh.Trimesh,
    rotation: FloatArray,
    start_tools: list[str | None],
    mass_kg: float,
    current_angle_rad: float | None = None,
) -> FlipMotion:
    """Plan the two-arm re-fixture of ``product`` (mesh in the current pose's assembly frame,
    estimated ``mass_kg``; see the module docstring); a refusal names the reason.
    ``start_tools[k]``: the tool arm k holds now (None: none)."""
    if len(before.arms) != 2:
        return FlipMotion(reason=f"a robot flip needs two arms (the cell has {len(before.arms)})")
    tools: list[str] = []
    for k in range(2):
        grippers = before.tools_for(k, Tool.GRIPPER)
        if not grippers:
            return FlipMotion(reason=f"arm {before.arms[k].name} has no gripper")
        held = start_tools[k]
        tools.append(held if held is not None and held in grippers else grippers[0])
    payload = sum(before.config.tool(t).payload_kg for t in tools)
    mass = float(mass_kg)
    if mass > payload:
        return FlipMotion(
            reason=f"estimated mass {mass:.1f} kg exceeds the two grippers' payload {payload:.1f} kg",
            mass_kg=mass,
        )
    b0, b1 = before.arms[0].base_transform[:3, 3], before.arms[1].base_transform[:3, 3]
    line = np.array([b1[0] - b0[0], b1[1] - b0[1], 0.0])
    if np.linalg.norm(line) < 1e-6:
        return FlipMotion(reason="the two arms stand at the same place")
    line /= np.linalg.norm(line)
    R = np.eye(4)
    R[:3, :3] = rotation
    reasons: list[str] = []
    angles = sorted(
        before.allowed_angles, key=lambda a: 0.0 if current_angle_rad is None else abs(a - current_angle_rad)
    )
    for alpha in angles:
        T0 = before.product_transform(alpha)
        for alpha2 in after.allowed_angles:
            T1 = after.product_transform(alpha2)
            M = T1 @ R @ np.linalg.inv(T0)  # cell-frame motion of the product
            axis, angle = _axis_angle(M[:3, :3])
            if angle < 1e-6 or abs(float(axis @ line)) < 1 - 1e-6:
                continue  # not a turn about the line between the arms
            if axis @ line < 0:
                axis, angle = -axis, -angle
            got = _plan_at(before, after, product, T0, M, axis, angle, tools, start_tools)
            if got.feasible:
                got.stage_angle_rad, got.place_stage_angle_rad, got.mass_kg = alpha, alpha2, mass
                return got
            reasons.append(f"stage {np.degrees(alpha):.0f} deg: {got.reason}")
    if not reasons:
        return FlipMotion(
            reason="no stage angle turns the product so that the flip is a turn about the line "
            "between the arms"
        )
    return FlipMotion(reason="; ".join(reasons[:4]), mass_kg=mass)


def _product_path(
    mesh: trimesh.Trimesh, axis: FloatArray, angle: float, c0: FloatArray, M: FloatArray
) -> tuple[list[FloatArray], list[int], float]:
    """The held product's placements (4x4, applied to the resting mesh), the index of the last
    pose of each segment (lift, turn, move, lower) and the lift: high enough that the product,
    turning about the grasp line, clears what it stood on."""
    verts = np.asarray(mesh.vertices)
    rel = verts - c0
    r_perp = float(np.max(np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)))
    lift = max(CLEARANCE_M, float(verts[:, 2].min()) + CLEARANCE_M + r_perp - float(c0[2]))
    c1 = c0 + np.array([0.0, 0.0, lift])
    poses: list[FloatArray] = []
    segs: list[int] = []
    n_lift = max(2, int(np.ceil(lift / LIFT_STEP_M)))
    poses += [_trans(np.array([0.0, 0.0, lift * i / n_lift])) for i in range(n_lift + 1)]
    segs.append(len(poses) - 1)
    n_turn = max(2, int(np.ceil(abs(angle) / TURN_STEP_RAD)))
    up = poses[-1]
    poses += [_rot(axis, angle * i / n_turn, c1) @ up for i in range(1, n_turn + 1)]
    segs.append(len(poses) - 1)
    delta = M[:3, 3] - poses[-1][:3, 3]  # same rotation: what is left is a translation
    horiz = np.array([delta[0], delta[1], 0.0])
    vert = np.array([0.0, 0.0, delta[2]])
    for move in [vert, horiz] if delta[2] > 0 else [horiz, vert]:
        n = max(1, int(np.ceil(np.linalg.norm(move) / LIFT_STEP_M)))
        base = poses[-1]
        poses += [_trans(move * i / n) @ base for i in range(1, n + 1)]
        segs.append(len(poses) - 1)
    poses[-1] = M  # exact final placement (float drift of the composed steps)
    return poses, segs, lift


def _straight(start: FloatArray, step: FloatArray, length: float) -> list[FloatArray]:
    """Poses from ``start`` translated along unit ``step`` up to ``length`` metres, every LIFT_STEP_M."""
    n = max(2, int(np.ceil(length / LIFT_STEP_M)))
    return [_trans(step * length * i / n) @ start for i in range(n + 1)]


def _arm_paths(
    before: Cell, tools: list[str], grasps: list[FloatArray], poses: list[FloatArray], M: FloatArray
) -> tuple[list[list[FloatArray]], list[list[FloatArray]], list[list[FloatArray]]] | str:
    """Per arm: the approach (pre-grasp -> grasp), the held motion and the release (grasp ->
    back along the turned approach axis), each an IK path continuing the previous one; or why not."""
    approaches, held, backs = [], [], []
    for k, G in enumerate(grasps):
        arm = before.arms[k]
        tcp_inv = np.linalg.inv(before.tool_tcp(tools[k]))
        z = G[:3, 2]
        pre = G.copy()
        pre[:3, 3] -= z * APPROACH_M
        q_pre = arm.ik(pre @ tcp_inv, seed=arm.home_q, rng=np.random.default_rng(0), attempts=8)
        if q_pre is None:
            return f"arm {arm.name}: no IK solution at the pre-grasp"
        app, why = _ik_path(arm, [F @ tcp_inv for F in _straight(pre, z, APPROACH_M)], q_pre)
        if app is None:
            return f"approach: {why}"
        hold, why = _ik_path(arm, [P @ G @ tcp_inv for P in poses], app[-1])
        if hold is None:
            return f"held motion: {why}"
        Gf = M @ G
        back, why = _ik_path(arm, [F @ tcp_inv for F in _straight(Gf, -Gf[:3, 2], APPROACH_M)], hold[-1])
        if back is None:
            return f"release: {why}"
        approaches.append(app)
        held.append(hold)
        backs.append(back)
    return approaches, held, backs


def _padded(paths: list[list[FloatArray]]) -> list[list[FloatArray]]:
    """Equal lengths (a shorter path waits at its end): both arms move on one clock."""
    n = max(len(x) for x in paths)
    return [x + [x[-1]] * (n - len(x)) for x in paths]


def _gripper_mount_s(before: Cell, k: int, holding: str | None, gripper: str) -> float:
    """Arm k's time to fetch its gripper first: station round trip from home + change (0 if held)."""
    if holding == gripper:
        return 0.0
    return tool_change_time(
        before, k, before.arms[k].home_q, before.config.arms[k].tool_station.change_time_s
    )


def _plan_at(
    before: Cell,
    after: Cell,
    product: trimesh.Trimesh,
    T0: FloatArray,
    M: FloatArray,
    axis: FloatArray,
    angle: float,
    tools: list[str],
    start_tools: list[str | None],
) -> FlipMotion:
    """The flip for one pair of stage angles (``T0``: the product's placement, ``M``: its motion)."""
    mesh = product.copy()
    mesh.apply_transform(T0)
    line = _grasp_line(mesh, axis)
    if line is None:
        return FlipMotion(
            reason="no line along the flip axis near the centroid meets faces the pads can squeeze "
            f"(within {np.degrees(PAD_ANGLE_RAD):.0f} deg of square to it) on both sides"
        )
    c0, grasp_pts = line
    poses, segs, lift = _product_path(mesh, axis, angle, c0, M)
    # arm 0 presses from the -axis side, arm 1 from the +axis side; the TCP z points inwards
    grasps = []
    for k, sign in enumerate((-1.0, 1.0)):
        z = -sign * axis
        grasps.append(frame_from_z(z, np.array([0.0, 0.0, 1.0]), grasp_pts[k] - z * STANDOFF_M))
    paths = _arm_paths(before, tools, grasps, poses, M)
    if isinstance(paths, str):
        return FlipMotion(reason=paths)
    approaches, held, backs = paths
    homes = [before.arms[k].home_q for k in range(2)]
    to_pre = _padded([_joint_line(homes[k], approaches[k][0]) for k in range(2)])
    home_back = _padded([_joint_line(backs[k][-1], homes[k]) for k in range(2)])
    # every configuration, in order: (what, both arms' q, product placement, product off the fixture)
    checker = _Checker(before, after, mesh, tools)
    checks: list[tuple[str, list[list[FloatArray]], list[FloatArray], bool]] = [
        ("from home to the pre-grasp", to_pre, [np.eye(4)] * len(to_pre[0]), False),
        ("approach", approaches, [np.eye(4)] * len(approaches[0]), False),
        ("held motion", held, poses, True),
        ("release", backs, [M] * len(backs[0]), False),
        ("back to home", home_back, [M] * len(home_back[0]), False),
    ]
    for what, qs, placements, held_phase in checks:
        for i, P in enumerate(placements):
            off_fixture = held_phase and 0 < i < len(placements) - 1
            why = checker.check([qs[0][i], qs[1][i]], P, off_fixture)
            if why:
                where = f" (waypoint {i} of {len(placements)})" if held_phase else ""
                return FlipMotion(reason=f"{what}{where}: {why}")
    segments: list[list[list[FloatArray]]] = [to_pre, approaches]
    start = 0
    for end in segs:
        segments.append([held[k][start : end + 1] for k in range(2)])
        start = end
    segments += [backs, home_back]
    trajectories = _timed(before.arms, segments)
    first_held = len(to_pre[0]) - 1 + len(approaches[0]) - 1
    op = max(before.config.tool(t).operation_time_s for t in tools)
    motion_s = trajectories[0][-1][0] if trajectories[0] else 0.0
    changes = [_gripper_mount_s(before, k, start_tools[k], tools[k]) for k in range(2)]
    pose_adjust = before.config.stage.pose_adjust_time_s if before.stage_enabled else 0.0
    return FlipMotion(
        reason=None,
        axis=[float(x) for x in axis],
        angle_rad=float(angle),
        lift_m=float(lift),
        tools=tools,
        grasp_poses=[[[float(x) for x in row] for row in G] for G in grasps],
        trajectories=trajectories,
        tool_change_s=changes,
        duration_s=float(max(changes) + pose_adjust + motion_s + 2.0 * op),
        held=[first_held, first_held + len(poses) - 1],
    )
