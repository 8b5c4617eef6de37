"""Inputs of the glTF exports (:mod:`app.scene_export`), computed in the import process pool.

Reading the CAD file and building the cell's arm models are CPU work (seconds on a large
product), so the routes run :func:`model_in_pool` / :func:`animation_in_pool` in the API's
import pool like an upload, and only bytes or an error dict cross the process boundary.
The assembly is read exactly as the worker reads it (:func:`app.importer.load_for_planning`);
the product poses and the tool paths repeat what the planner did (``product_on_stage`` of the
imported pose and of each re-fixture's remaining parts; forward kinematics of the planned
joint trajectories with the tool's TCP).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from app.importer import limits_from, load_for_planning
from app.scene_export import (
    ArmMotion,
    PartMesh,
    ProductPose,
    ToolPath,
    animation_glb,
    model_glb,
    timeline_from_plan,
)
from planning_core.assembly.model import Assembly
from planning_core.errors import InputError


def relations(assembly: Assembly) -> list[dict[str, Any]]:
    """Per part: the parts it touches, the fasteners that fix it and the parts it fixes (the
    structure level's contact and connection relations, default options), by name."""
    from planning_core.structure.analyze import analyze

    s = analyze(assembly)
    names = [p.name for p in assembly.parts]
    contact = np.asarray(s.contact, dtype=bool)
    conn = np.asarray(s.connection, dtype=bool)
    out = []
    for i in range(len(names)):
        out.append(
            {
                "contacts": [names[j] for j in np.flatnonzero(contact[i]) if j != i],
                "fastened_by": [names[f] for f in np.flatnonzero(conn[:, i]) if f != i],
                "fastens": [names[j] for j in np.flatnonzero(conn[i]) if j != i],
            }
        )
    return out


def part_meshes(assembly: Assembly, extras: list[dict[str, Any]] | None = None) -> list[PartMesh]:
    return [
        PartMesh(
            index=p.index,
            name=p.name,
            subassembly=p.subassembly,
            kind=p.label.kind.value,
            tool=p.label.tool.value,
            fastener_type=p.label.fastener_type.value if p.label.fastener_type else None,
            vertices=np.asarray(p.mesh.vertices, dtype=float),
            faces=np.asarray(p.mesh.faces, dtype=np.int64),
            extras=extras[p.index] if extras else {},
        )
        for p in assembly.parts
    ]


def _load(blob: str, file_name: str, manifest: Any, overrides: Any, limits: tuple[int, int, int]) -> Assembly:
    with tempfile.TemporaryDirectory(prefix="disasm-scene-") as tmp:
        link = Path(tmp) / (Path(file_name).name or "upload.bin")
        link.symlink_to(blob)
        try:
            return load_for_planning(link, manifest, overrides or {}, limits_from(*limits))
        except InputError as err:
            raise err.without_prefix(str(tmp) + "/") from None


def model_in_pool(
    blob: str, file_name: str, manifest: Any, overrides: Any, limits: tuple[int, int, int]
) -> dict[str, Any]:
    """Process-pool entry point: ``{"glb": bytes}`` or ``{"error": InputError.to_dict()}``."""
    try:
        assembly = _load(blob, file_name, manifest, overrides, limits)
    except InputError as err:
        return {"error": err.to_dict()}
    try:
        rel = relations(assembly)
    except InputError as err:  # e.g. a single part: the model is still worth showing
        rel = [{"relations": f"not analysed: {err}"} for _ in assembly.parts]
    return {"glb": model_glb(assembly.name, part_meshes(assembly, rel))}


def part_index_by_plan_name(plan: dict[str, Any], assembly: Assembly) -> dict[str, list[int]]:
    """Plan part name -> imported part indices it moves (a unit moves all its members)."""
    out = {p.name: [p.index] for p in assembly.parts}
    for u in plan.get("units") or []:
        out[u["name"]] = [out[n][0] for n in u["member_names"] if n in out]
    return out


def product_poses(plan: dict[str, Any], assembly: Assembly, cell: Any) -> list[ProductPose]:
    """The product on the stage (assembly frame -> stage frame at angle 0): the imported pose,
    then each re-fixture's pose, centred on its remaining parts as the planner placed it."""
    from planning_core.cell import product_on_stage

    first = cell if cell.product_pose is not None else product_on_stage(cell, assembly.bounds)
    assert first.product_pose is not None
    poses = [ProductPose(0.0, 0.0, first.product_pose.matrix())]
    phases = plan.get("fixture_phases") or []
    if not phases or cell.product_pose is not None:
        return poses
    refix = sorted(
        (t for t in (plan.get("schedule") or {}).get("tasks", []) if t["kind"] == "refixture"),
        key=lambda t: t["start_s"],
    )
    for ph, task in zip(phases, refix, strict=False):
        R = np.asarray(ph["rotation"], dtype=float)
        present = [i for i in ph["parts"] if 0 <= i < len(assembly.parts)] or range(len(assembly.parts))
        pts = np.vstack([np.asarray(assembly.parts[i].mesh.vertices) for i in present]) @ R.T
        bounds = np.array([pts.min(axis=0), pts.max(axis=0)])
        placed = product_on_stage(cell.model_copy(update={"product_pose": None}), bounds)
        assert placed.product_pose is not None
        T = np.eye(4)
        T[:3, :3] = R
        matrix = placed.product_pose.matrix() @ T
        poses.append(ProductPose(float(task["start_s"]), float(task["end_s"]), matrix))
    return poses


def tool_paths(plan: dict[str, Any], cell: Any) -> tuple[list[ToolPath], list[ArmMotion]]:
    """Per arm, the TCP and the links (cell frame) along every planned trajectory, in schedule
    time; an arm stands at its home pose until its first trajectory."""
    from planning_core.cell import Cell

    built = Cell.build(cell, check_reachability=False)
    starts = {
        t["job"]: float(t["start_s"])
        for t in (plan.get("schedule") or {}).get("tasks", [])
        if t["kind"] == "disassembly"
    }
    motions = list(plan.get("motions") or [])
    for ph in plan.get("fixture_phases") or []:
        motions += ph.get("motions") or []
    per_arm: dict[int, list[tuple[float, np.ndarray]]] = {}
    per_arm_q: dict[int, list[tuple[float, np.ndarray]]] = {}
    for m in motions:
        traj = m.get("trajectory") or []
        if m.get("reason") is not None or not traj or m["step"] not in starts or m["arm"] >= len(built.arms):
            continue
        arm = built.arms[m["arm"]]
        q = np.array([w["q"] for w in traj], dtype=float)
        flange = arm.fk(q)
        tcp = built.tool_tcp(m["tool_name"]) if m.get("tool_name") else np.eye(4)
        pos = (flange @ tcp)[:, :3, 3]
        t0 = starts[m["step"]]
        for w, p, qi in zip(traj, pos, q, strict=True):
            per_arm.setdefault(m["arm"], []).append((t0 + float(w["t_s"]), p))
            per_arm_q.setdefault(m["arm"], []).append((t0 + float(w["t_s"]), qi))
    arms = []
    for k, arm in enumerate(built.arms):
        keys = sorted(per_arm_q.get(k, []), key=lambda x: x[0])
        if not keys or keys[0][0] > 0:
            keys.insert(0, (0.0, np.asarray(arm.home_q, dtype=float)))
        qs = np.array([qi for _, qi in keys])
        arms.append(
            ArmMotion(
                arm=arm.name,
                links=list(arm.collision_link_names),
                meshes=[(np.asarray(m.vertices), np.asarray(m.faces)) for m in arm.robot.collision_meshes],
                times=np.array([t for t, _ in keys]),
                poses=arm.link_poses_batch(qs),
            )
        )
    out = []
    for k in sorted(per_arm):
        keys = sorted(per_arm[k], key=lambda x: x[0])
        out.append(
            ToolPath(
                arm=built.arms[k].name,
                times=np.array([t for t, _ in keys]),
                positions=np.array([p for _, p in keys]),
            )
        )
    return out, arms


def stage_meshes(cell: Any, assembly: Assembly) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The stage body (below z = 0) and the fixture pedestal on its axis, stage frame: octagonal
    prisms, so that a turn of the stage shows."""
    import trimesh

    from planning_core.cell import product_on_stage

    placed = cell if cell.product_pose is not None else product_on_stage(cell, assembly.bounds)
    st = placed.stage
    out = []
    body = trimesh.creation.cylinder(radius=st.radius_m, height=st.height_m, sections=8)
    body.apply_translation([0.0, 0.0, -st.height_m / 2])
    out.append(("stage body", np.asarray(body.vertices), np.asarray(body.faces)))
    if st.fixture_height_m > 0 and st.fixture_radius_m:
        ped = trimesh.creation.cylinder(radius=st.fixture_radius_m, height=st.fixture_height_m, sections=8)
        ped.apply_translation([0.0, 0.0, st.fixture_height_m / 2])
        out.append(("fixture", np.asarray(ped.vertices), np.asarray(ped.faces)))
    return out


def animation_in_pool(
    blob: str,
    file_name: str,
    manifest: Any,
    overrides: Any,
    limits: tuple[int, int, int],
    plan_json: str,
    cell_config: dict[str, Any],
) -> dict[str, Any]:
    """Process-pool entry point: ``{"glb": bytes}`` or ``{"error": {...}}``."""
    from planning_core.cell import load_cell

    try:
        assembly = _load(blob, file_name, manifest, overrides, limits)
        plan = json.loads(plan_json)
        cell = load_cell(cell_config)
        if (plan.get("options") or {}).get("rotary_stage") is False:
            cell.stage.enabled = False
        timeline = timeline_from_plan(plan, part_index_by_plan_name(plan, assembly))
        poses = product_poses(plan, assembly, cell)
        paths, arms = tool_paths(plan, cell)
        fixture = stage_meshes(cell, assembly)
    except InputError as err:
        return {"error": err.to_dict()}
    except ValueError as err:
        return {"error": {"code": "no-schedule", "message": str(err)}}
    b = assembly.bounds
    distance = max(0.05, float(np.linalg.norm(b[1] - b[0])) * 0.6)
    glb = animation_glb(
        assembly.name,
        part_meshes(assembly),
        timeline,
        poses,
        paths,
        distance,
        extras={"removal_distance_m": distance},
        arms=arms,
        stage_meshes=fixture,
    )
    return {"glb": glb}
