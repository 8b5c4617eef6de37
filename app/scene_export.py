"""The two glTF exports, as pure builders: the assembly model and the animated disassembly.

Frames (both files): glTF is +y up, the service is +z up (metres). The root node turns one
into the other (-90 deg about x), so every node below keeps the service's coordinates:

* ``model.glb``: root ``assembly`` (assembly frame: the CAD frame after import, metres, +z up)
  -> one node per sub-assembly (path kept) -> one mesh node per part, named as the part, with
  ``extras`` {part, name, kind, tool, subassembly, fastener_type}.
* ``animation.glb``: root ``cell`` (cell frame: origin on the stage axis at the stage top,
  +z up) -> ``stage`` (turns about z as the schedule's pose adjustments do) -> ``product``
  (the assembly frame placed on the fixture; re-poses at each re-fixture) -> the same
  sub-assembly / part nodes as the model; beside the stage one ``tcp:<arm>`` marker per arm
  following the tool centre point of the planned trajectories (cell frame), and the arms'
  links ``arm:<arm>/<link>`` moving with them (forward kinematics). One animation,
  ``disassembly``, in schedule time: its length is the makespan.

Inputs are plain data (numpy arrays, the plan JSON as a dict): no planning, web or database
code here. :mod:`app.scene_sources` loads the assembly and computes the tool paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.gltf import Z_UP_TO_Y_UP, Channel, GlbBuilder, Material, Node, quat_about_z, quat_from_matrix

GENERATOR = "disasm scene export"
FRAME_NOTE = (
    "metres; the root node turns the service's +z-up frame into glTF's +y-up; "
    "below it every node is in the service's coordinates"
)
# part colours by kind (linear RGBA): fasteners stand out, the base is dark, the rest light
KIND_RGBA: dict[str, tuple[float, float, float, float]] = {
    "fastener": (0.93, 0.55, 0.10, 1.0),
    "base": (0.25, 0.32, 0.42, 1.0),
    "regular": (0.72, 0.74, 0.78, 1.0),
}
TCP_RGBA = (0.85, 0.10, 0.45, 1.0)
ARM_RGBA = (0.96, 0.62, 0.12, 0.35)  # see-through: the product stays visible behind the arms
STAGE_RGBA = (0.55, 0.58, 0.62, 1.0)
EPS_S = 1e-3  # a STEP key just after a change (glTF times must strictly increase)
MAX_TURN_KEY_RAD = math.pi / 3  # a stage turn is keyed every 60 deg: slerp takes the short way


@dataclass(frozen=True)
class PartMesh:
    """One part as imported: ``vertices`` (N, 3) metres in the assembly frame, ``faces`` (M, 3)."""

    index: int
    name: str
    subassembly: str
    kind: str
    tool: str
    vertices: np.ndarray
    faces: np.ndarray
    fastener_type: str | None = None
    extras: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Removal:
    """A part (or a unit: its member parts) leaving: still from 0 to ``start_s``, moving
    ``distance_m`` along ``direction`` (unit, assembly frame) until ``end_s``, then gone."""

    step: int
    name: str
    parts: list[int]
    direction: np.ndarray
    start_s: float
    end_s: float


@dataclass(frozen=True)
class StageTurn:
    start_s: float
    end_s: float
    from_rad: float
    to_rad: float


@dataclass(frozen=True)
class ProductPose:
    """From ``end_s`` on the product sits at ``matrix`` (4x4, assembly frame -> stage frame at
    angle 0); it moves there from the previous pose during [start_s, end_s] (a re-fixture)."""

    start_s: float
    end_s: float
    matrix: np.ndarray


@dataclass(frozen=True)
class ToolPath:
    """The TCP of one arm: ``times`` (s, increasing), ``positions`` (N, 3) cell frame."""

    arm: str
    times: np.ndarray
    positions: np.ndarray


@dataclass(frozen=True)
class ArmMotion:
    """One arm's links along its planned trajectories: ``meshes`` (vertices, faces) per link in
    the link frame, ``poses`` (N, L, 4, 4) cell frame at ``times`` (s, increasing)."""

    arm: str
    links: list[str]
    meshes: list[tuple[np.ndarray, np.ndarray]]
    times: np.ndarray
    poses: np.ndarray


@dataclass
class Timeline:
    makespan_s: float
    removals: list[Removal]
    turns: list[StageTurn]
    initial_angle_rad: float = 0.0


# ------------------------------------------------------------------------------ the model
def _part_nodes(b: GlbBuilder, parts: list[PartMesh], parent: int) -> dict[int, int]:
    """Sub-assembly group nodes (the tree of '/'-separated paths) and one mesh node per part."""
    mats = {kind: b.material(Material(kind, rgba)) for kind, rgba in KIND_RGBA.items()}
    groups: dict[str, int] = {"": parent}

    def group(path: str) -> int:
        if path in groups:
            return groups[path]
        head, _, tail = path.rpartition("/")
        node = b.node(Node(name=tail, extras={"subassembly": path}), parent=group(head))
        groups[path] = node
        return node

    out: dict[int, int] = {}
    for p in parts:
        mesh = b.mesh(p.name, p.vertices, p.faces, mats.get(p.kind, mats["regular"]))
        extras = {
            "part": p.index,
            "name": p.name,
            "kind": p.kind,
            "tool": p.tool,
            "subassembly": p.subassembly,
            "fastener_type": p.fastener_type,
            **p.extras,
        }
        out[p.index] = b.node(Node(name=p.name, mesh=mesh, extras=extras), parent=group(p.subassembly))
    return out


def model_glb(name: str, parts: list[PartMesh]) -> bytes:
    """The assembly as a GLB: parts as named mesh nodes under their sub-assembly nodes."""
    b = GlbBuilder(GENERATOR, extras={"assembly": name, "frame": "assembly", "note": FRAME_NOTE})
    root = b.node(
        Node(name="assembly", rotation=Z_UP_TO_Y_UP, extras={"frame": "assembly (+z up)", "units": "m"})
    )
    _part_nodes(b, parts, root)
    return b.to_bytes()


# -------------------------------------------------------------------------- the timeline
def _steps_of(plan: dict[str, Any]) -> list[tuple[dict[str, Any], dict[str, Any] | None, np.ndarray]]:
    """Every removal step of the plan (first pose, then each re-fixture's pose) with its motion
    and the rotation taking that pose's frame back to the imported assembly frame."""
    out = []
    eye = np.eye(3)
    motions = {m["step"]: m for m in plan.get("motions") or []}
    for st in plan.get("sequence") or []:
        out.append((st, motions.get(st["step"]), eye))
    for ph in plan.get("fixture_phases") or []:
        back = np.asarray(ph["rotation"], dtype=float).T  # imported -> pose is R; back is R^T
        pm = {m["step"]: m for m in ph.get("motions") or []}
        for st in ph.get("sequence") or []:
            out.append((st, pm.get(st["step"]), back))
    return out


def timeline_from_plan(
    plan: dict[str, Any], part_index: dict[str, list[int]], extract_fraction: float = 0.5
) -> Timeline:
    """What moves when, from the plan document: each planned disassembly task's part leaves
    during the task's extract + retreat phases (the second half of the task when the plan has no
    phase ranges), and the stage turns during each pose adjustment to the next step's angle.

    ``part_index``: plan part name -> indices of the imported parts it moves (a unit: its
    members). Raises ValueError when the plan has no schedule."""
    sched = plan.get("schedule")
    if not sched:
        raise ValueError("the plan has no schedule")
    makespan = float(sched["makespan_s"])
    tasks = sched["tasks"]
    dis = {t["job"]: t for t in tasks if t["kind"] == "disassembly"}
    adjust = {t["job"]: t for t in tasks if t["kind"] == "pose_adjustment"}
    refix = {t["job"]: t for t in tasks if t["kind"] == "refixture"}
    phases = (plan.get("motion_stats") or {}).get("phases") or []

    removals: list[Removal] = []
    turns: list[StageTurn] = []

    def start_of(x: tuple[dict[str, Any], Any, Any]) -> float:
        task = dis.get(x[0]["step"])
        return float(task["start_s"]) if task is not None else math.inf

    steps = sorted(_steps_of(plan), key=start_of)
    angle: float | None = None
    initial = 0.0
    for st, motion, back in steps:
        task = dis.get(st["step"])
        if task is None or motion is None or motion.get("reason") is not None:
            continue  # not planned: the part stays
        a = float(motion["stage_angle_rad"])
        if angle is None:
            initial = angle = a if st["step"] not in adjust else 0.0
        if abs(a - angle) > 1e-9:
            window = adjust.get(st["step"]) or refix.get(st["step"])
            if window is not None:
                turns.append(StageTurn(window["start_s"], window["end_s"], angle, a))
            else:  # no task turns it (cannot happen in a checked schedule): turn just before
                turns.append(StageTurn(max(task["start_s"] - EPS_S, 0.0), task["start_s"], angle, a))
            angle = a
        start, end = float(task["start_s"]), float(task["end_s"])
        ranges = phases[st["step"]] if st["step"] < len(phases) else None
        traj = motion.get("trajectory") or []
        if ranges and "extract" in ranges and traj:
            i0 = min(int(ranges["extract"][0]), len(traj) - 1)
            leave = start + float(traj[i0]["t_s"])
        else:
            leave = start + extract_fraction * (end - start)
        direction = back @ np.asarray(st["direction"], dtype=float)
        members = part_index.get(st["name"], [])
        if members:
            removals.append(Removal(st["step"], st["name"], members, direction, min(leave, end), end))
    return Timeline(makespan_s=makespan, removals=removals, turns=turns, initial_angle_rad=initial)


# ------------------------------------------------------------------------- the animation
def _strict(times: list[float], values: list[Any], makespan: float) -> tuple[np.ndarray, np.ndarray]:
    """Keys clipped to [0, makespan], a later key at the same time replacing the earlier one,
    and a last key at the makespan (every channel spans the whole animation)."""
    kt: list[float] = []
    kv: list[Any] = []
    for t, v in zip(times, values, strict=True):
        t = min(max(float(t), 0.0), makespan)
        if kt and t <= kt[-1] + 1e-6:
            if t < kt[-1] - 1e-6:
                continue  # out of order: keep the earlier timeline
            kv[-1] = v
            continue
        kt.append(t)
        kv.append(v)
    if not kt or kt[0] > 1e-9:
        kt.insert(0, 0.0)
        kv.insert(0, kv[0] if kv else values[0])
    if kt[-1] < makespan - 1e-6:
        kt.append(makespan)
        kv.append(kv[-1])
    return np.asarray(kt, dtype=float), np.asarray(kv, dtype=float)


def _stage_channel(node: int, tl: Timeline) -> Channel:
    times: list[float] = [0.0]
    angles: list[float] = [tl.initial_angle_rad]
    for turn in tl.turns:
        n = max(1, math.ceil(abs(turn.to_rad - turn.from_rad) / MAX_TURN_KEY_RAD))
        for k in range(n + 1):
            f = k / n
            times.append(turn.start_s + f * (turn.end_s - turn.start_s))
            angles.append(turn.from_rad + f * (turn.to_rad - turn.from_rad))
    t, a = _strict(times, angles, tl.makespan_s)
    return Channel(node, "rotation", t, np.array([quat_about_z(float(x)) for x in a]))


def _product_channels(node: int, poses: list[ProductPose], makespan: float) -> list[Channel]:
    times: list[float] = []
    trans: list[Any] = []
    rots: list[Any] = []
    for i, p in enumerate(poses):
        if i > 0:  # hold the previous pose until the re-fixture starts
            times.append(p.start_s)
            trans.append(trans[-1])
            rots.append(rots[-1])
        times.append(p.end_s if i > 0 else 0.0)
        trans.append(list(np.asarray(p.matrix, dtype=float)[:3, 3]))
        q = np.asarray(quat_from_matrix(np.asarray(p.matrix)[:3, :3]))
        if rots and float(np.dot(q, rots[-1])) < 0:
            q = -q  # same rotation, the hemisphere of the previous key: no long way round
        rots.append(list(q))
    t1, tv = _strict(times, trans, makespan)
    t2, rv = _strict(times, rots, makespan)
    return [Channel(node, "translation", t1, tv), Channel(node, "rotation", t2, rv)]


def _removal_channels(node: int, r: Removal, distance_m: float, makespan: float) -> list[Channel]:
    d = np.asarray(r.direction, dtype=float)
    d = d / (np.linalg.norm(d) or 1.0)
    t, v = _strict([0.0, r.start_s, r.end_s], [[0, 0, 0], [0, 0, 0], list(d * distance_m)], makespan)
    gone = min(r.end_s, makespan)
    if gone <= 1e-6:
        st = np.array([0.0])
        sv = np.array([[0.0, 0.0, 0.0]])
    else:
        st = np.array([0.0, gone])
        sv = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    if st[-1] < makespan - 1e-6:
        st = np.append(st, makespan)
        sv = np.vstack([sv, sv[-1]])
    return [Channel(node, "translation", t, v), Channel(node, "scale", st, sv, interpolation="STEP")]


def _marker(size_m: float) -> tuple[np.ndarray, np.ndarray]:
    """An octahedron of half-diagonal ``size_m`` (the TCP marker)."""
    s = size_m
    v = np.array([[s, 0, 0], [-s, 0, 0], [0, s, 0], [0, -s, 0], [0, 0, s], [0, 0, -s]], dtype=float)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, f


def _arm_channels(b: GlbBuilder, root: int, arm: ArmMotion, material: int, makespan: float) -> list[Channel]:
    """A node per link under the cell root, keyed at every trajectory sample."""
    out: list[Channel] = []
    for k, (link, (v, f)) in enumerate(zip(arm.links, arm.meshes, strict=True)):
        poses = np.asarray(arm.poses[:, k], dtype=float)
        quats: list[Any] = []
        for T in poses:
            q = np.asarray(quat_from_matrix(T[:3, :3]))
            if quats and float(np.dot(q, quats[-1])) < 0:
                q = -q  # keep consecutive keys in one hemisphere: slerp takes the short way
            quats.append(list(q))
        p0, q0 = poses[0, :3, 3], quats[0]
        node = b.node(
            Node(
                name=f"arm:{arm.arm}/{link}",
                mesh=b.mesh(f"arm:{arm.arm}/{link}", v, f, material),
                translation=(float(p0[0]), float(p0[1]), float(p0[2])),
                rotation=(float(q0[0]), float(q0[1]), float(q0[2]), float(q0[3])),
                extras={"arm": arm.arm, "link": link},
            ),
            parent=root,
        )
        if makespan > 0:
            t1, tv = _strict(list(arm.times), [list(p[:3, 3]) for p in poses], makespan)
            t2, rv = _strict(list(arm.times), quats, makespan)
            out += [Channel(node, "translation", t1, tv), Channel(node, "rotation", t2, rv)]
    return out


def animation_glb(
    name: str,
    parts: list[PartMesh],
    timeline: Timeline,
    poses: list[ProductPose],
    tool_paths: list[ToolPath],
    distance_m: float,
    extras: dict[str, Any] | None = None,
    arms: list[ArmMotion] | None = None,
    stage_meshes: list[tuple[str, np.ndarray, np.ndarray]] | None = None,
) -> bytes:
    """The disassembly as an animated GLB (see the module docstring for the node tree).
    ``poses``: at least the first product pose; ``distance_m``: how far a part travels along its
    removal direction before it disappears; ``stage_meshes``: (name, vertices, faces) in the
    stage frame (the stage body, the fixture), drawn turning with the stage."""
    if not poses:
        raise ValueError("at least one product pose is needed")
    makespan = float(timeline.makespan_s)
    b = GlbBuilder(
        GENERATOR,
        extras={
            "assembly": name,
            "frame": "cell",
            "note": FRAME_NOTE,
            "makespan_s": makespan,
            **(extras or {}),
        },
    )
    root = b.node(Node(name="cell", rotation=Z_UP_TO_Y_UP, extras={"frame": "cell (+z up)", "units": "m"}))
    stage = b.node(Node(name="stage", rotation=quat_about_z(timeline.initial_angle_rad)), parent=root)
    if stage_meshes:
        stage_mat = b.material(Material("stage", STAGE_RGBA))
        for mesh_name, v, f in stage_meshes:
            b.node(Node(name=mesh_name, mesh=b.mesh(mesh_name, v, f, stage_mat)), parent=stage)
    m0 = np.asarray(poses[0].matrix, dtype=float)
    product = b.node(
        Node(
            name="product",
            translation=tuple(float(x) for x in m0[:3, 3]),  # type: ignore[arg-type]
            rotation=quat_from_matrix(m0[:3, :3]),
        ),
        parent=stage,
    )
    nodes = _part_nodes(b, parts, product)
    channels: list[Channel] = []
    if makespan > 0:
        channels.append(_stage_channel(stage, timeline))
        channels += _product_channels(product, poses, makespan)
        for r in timeline.removals:
            for p in r.parts:
                if p in nodes:
                    b.nodes[nodes[p]].translation = (0.0, 0.0, 0.0)
                    channels += _removal_channels(nodes[p], r, distance_m, makespan)
    tcp_mat = b.material(Material("tcp", TCP_RGBA))
    mv, mf = _marker(max(0.008, distance_m * 0.03))
    for path in tool_paths:
        if len(path.times) == 0:
            continue
        mesh = b.mesh(f"tcp:{path.arm}", mv, mf, tcp_mat)
        p0 = np.asarray(path.positions[0], dtype=float)
        node = b.node(
            Node(
                name=f"tcp:{path.arm}",
                mesh=mesh,
                translation=(float(p0[0]), float(p0[1]), float(p0[2])),
                extras={"tcp": path.arm},
            ),
            parent=root,
        )
        if makespan > 0:
            t, v = _strict(list(path.times), [list(p) for p in path.positions], makespan)
            channels.append(Channel(node, "translation", t, v))
    if arms:
        arm_mat = b.material(Material("arm", ARM_RGBA))
        for arm in arms:
            if len(arm.times):
                channels += _arm_channels(b, root, arm, arm_mat, makespan)
    b.animation("disassembly", channels)
    return b.to_bytes()
