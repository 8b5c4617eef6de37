"""The glTF builders (app.scene_export), loaded back with pygltflib and trimesh."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pygltflib
import pytest
import trimesh

from app.gltf import Channel, GlbBuilder, Node, quat_about_z, quat_from_matrix
from app.scene_export import (
    ArmMotion,
    PartMesh,
    ProductPose,
    ToolPath,
    animation_glb,
    model_glb,
    timeline_from_plan,
)


def box(lo: list[float], hi: list[float]) -> tuple[np.ndarray, np.ndarray]:
    m = trimesh.creation.box(bounds=np.array([lo, hi]))
    return np.asarray(m.vertices), np.asarray(m.faces)


def parts() -> list[PartMesh]:
    specs = [
        ("plate", "", "base", "gripper", [0, 0, 0], [0.2, 0.1, 0.01]),
        ("bracket", "frame", "regular", "gripper", [0, 0, 0.01], [0.05, 0.1, 0.06]),
        ("screw", "frame/screws", "fastener", "driver", [0.02, 0.04, 0.06], [0.03, 0.05, 0.08]),
    ]
    out = []
    for i, (name, sub, kind, tool, lo, hi) in enumerate(specs):
        v, f = box(lo, hi)
        out.append(PartMesh(index=i, name=name, subassembly=sub, kind=kind, tool=tool, vertices=v, faces=f))
    return out


def load(data: bytes) -> pygltflib.GLTF2:
    return pygltflib.GLTF2.load_from_bytes(data)


def mesh_nodes(g: pygltflib.GLTF2) -> list[Any]:
    return [n for n in g.nodes if n.mesh is not None and "part" in (n.extras or {})]


def test_model_parts_are_named_nodes_under_their_subassemblies() -> None:
    g = load(model_glb("demo", parts()))
    assert [n.name for n in mesh_nodes(g)] == ["plate", "bracket", "screw"]
    by_name = {n.name: i for i, n in enumerate(g.nodes)}
    root = g.nodes[g.scenes[0].nodes[0]]
    assert root.name == "assembly"
    assert np.allclose(root.rotation, [-np.sqrt(0.5), 0, 0, np.sqrt(0.5)])  # +z up -> +y up
    assert by_name["plate"] in root.children and by_name["frame"] in root.children
    assert set(g.nodes[by_name["frame"]].children) == {by_name["bracket"], by_name["screws"]}
    assert g.nodes[by_name["screws"]].children == [by_name["screw"]]
    screw = g.nodes[by_name["screw"]]
    assert screw.extras == {
        "part": 2,
        "name": "screw",
        "kind": "fastener",
        "tool": "driver",
        "subassembly": "frame/screws",
        "fastener_type": None,
    }
    colours = {g.materials[g.meshes[n.mesh].primitives[0].material].name for n in mesh_nodes(g)}
    assert colours == {"base", "regular", "fastener"}


def test_model_loads_in_trimesh_in_metres_y_up() -> None:
    scene = trimesh.load(io.BytesIO(model_glb("demo", parts())), file_type="glb")
    assert len(scene.graph.nodes_geometry) == 3
    # assembly z (0 .. 0.08 m) is glTF y; assembly y (0 .. 0.1) is glTF -z
    assert np.allclose(scene.bounds, [[0, 0, -0.1], [0.2, 0.08, 0]], atol=1e-6)


def plan_doc() -> dict[str, Any]:
    traj = [{"t_s": t, "q": [0.0] * 6} for t in (0.0, 2.0, 4.0, 6.0)]
    return {
        "sequence": [
            {"step": 0, "part": 2, "name": "screw", "direction": [0, 0, 1]},
            {"step": 1, "part": 1, "name": "bracket", "direction": [-1, 0, 0]},
        ],
        "motions": [
            {"step": 0, "stage_angle_rad": np.pi, "trajectory": traj, "reason": None},
            {"step": 1, "stage_angle_rad": np.pi, "trajectory": traj, "reason": None},
        ],
        "motion_stats": {"phases": [{"extract": [2, 3]}, None]},
        "schedule": {
            "makespan_s": 20.0,
            "tasks": [
                {"job": 0, "kind": "pose_adjustment", "start_s": 0.0, "end_s": 2.0},
                {"job": 0, "kind": "disassembly", "start_s": 2.0, "end_s": 8.0},
                {"job": 1, "kind": "disassembly", "start_s": 12.0, "end_s": 18.0},
            ],
        },
    }


def test_timeline_from_plan() -> None:
    tl = timeline_from_plan(plan_doc(), {"screw": [2], "bracket": [1]})
    assert tl.makespan_s == 20.0 and tl.initial_angle_rad == 0.0
    assert [(t.start_s, t.end_s, t.to_rad) for t in tl.turns] == [(0.0, 2.0, np.pi)]
    screw, bracket = tl.removals
    assert (screw.start_s, screw.end_s) == (6.0, 8.0)  # extract starts at waypoint 2 (t = 4 s)
    assert (bracket.start_s, bracket.end_s) == (15.0, 18.0)  # no phase ranges: second half
    with pytest.raises(ValueError, match="no schedule"):
        timeline_from_plan({"schedule": None}, {})


def sample(g: pygltflib.GLTF2, node: int, path: str) -> tuple[np.ndarray, np.ndarray, str]:
    """(times, values, interpolation) of the channel animating ``path`` of ``node``."""
    blob = g.binary_blob()
    anim = g.animations[0]

    def read(acc_i: int, width: int) -> np.ndarray:
        acc = g.accessors[acc_i]
        view = g.bufferViews[acc.bufferView]
        raw = blob[view.byteOffset : view.byteOffset + view.byteLength]
        return np.frombuffer(raw, dtype=np.float32).reshape(acc.count, width)

    for ch in anim.channels:
        if ch.target.node == node and ch.target.path == path:
            s = anim.samplers[ch.sampler]
            width = 4 if path == "rotation" else 3
            return read(s.input, 1)[:, 0], read(s.output, width), s.interpolation
    raise AssertionError(f"no {path} channel on node {node}")


def test_animation_length_is_the_makespan_and_parts_leave_along_their_direction() -> None:
    ps = parts()
    tl = timeline_from_plan(plan_doc(), {"screw": [2], "bracket": [1]})
    pose = np.eye(4)
    pose[:3, 3] = [-0.1, -0.05, 0.08]
    path = ToolPath("arm_a", np.array([2.0, 8.0]), np.array([[0.5, 0, 0.3], [0.4, 0, 0.2]]))
    turned = np.eye(4)
    turned[:2, :2] = [[0, -1], [1, 0]]  # 90 deg about z
    turned[:3, 3] = [0.3, 0.0, 0.5]
    link = box([0, 0, 0], [0.1, 0.1, 0.4])
    arm = ArmMotion("arm_a", ["link_1"], [link], np.array([2.0, 8.0]), np.array([[np.eye(4)], [turned]]))
    data = animation_glb("demo", ps, tl, [ProductPose(0.0, 0.0, pose)], [path], distance_m=0.3, arms=[arm])
    g = load(data)
    assert len(mesh_nodes(g)) == len(ps)
    assert len(g.animations) == 1 and g.animations[0].name == "disassembly"
    inputs = [g.accessors[s.input] for s in g.animations[0].samplers]
    assert max(a.max[0] for a in inputs) == pytest.approx(20.0, abs=1e-4)
    assert min(a.min[0] for a in inputs) == 0.0
    names = {n.name: i for i, n in enumerate(g.nodes)}
    t, v, _ = sample(g, names["screw"], "translation")
    assert np.allclose(v[np.searchsorted(t, 6.0)], 0) and np.allclose(v[np.searchsorted(t, 8.0)], [0, 0, 0.3])
    t, v, interp = sample(g, names["bracket"], "scale")
    assert interp == "STEP" and np.allclose(v[t < 18.0], 1) and np.allclose(v[t >= 18.0], 0)
    t, v, _ = sample(g, names["stage"], "rotation")
    assert np.allclose(np.abs(v[-1]), np.abs(quat_about_z(np.pi)), atol=1e-6)
    assert len(t) >= 4  # 180 deg keyed every 60 deg, slerp cannot take the other way round
    t, v, _ = sample(g, names["tcp:arm_a"], "translation")
    assert np.allclose(v[np.searchsorted(t, 8.0)], [0.4, 0, 0.2])
    t, v, _ = sample(g, names["arm:arm_a/link_1"], "rotation")
    assert np.allclose(v[0], [0, 0, 0, 1]) and np.allclose(np.abs(v[-1]), np.abs(quat_about_z(np.pi / 2)))
    t, v, _ = sample(g, names["arm:arm_a/link_1"], "translation")
    assert np.allclose(v[-1], [0.3, 0.0, 0.5]) and t[-1] == pytest.approx(20.0)
    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    assert len([n for n in scene.graph.nodes_geometry if not n.startswith(("tcp:", "arm:"))]) == len(ps)


def test_builder_refuses_times_that_do_not_increase() -> None:
    b = GlbBuilder("t")
    n = b.node(Node(name="n"))
    with pytest.raises(ValueError, match="strictly increase"):
        b.animation("a", [Channel(n, "translation", np.array([0.0, 0.0]), np.zeros((2, 3)))])


def test_quaternion_of_a_matrix() -> None:
    for angle in (0.0, 0.5, np.pi / 2, np.pi, -2.0):
        c, s = np.cos(angle), np.sin(angle)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        q, ref = np.array(quat_from_matrix(R)), np.array(quat_about_z(angle))
        assert np.allclose(q, ref, atol=1e-9) or np.allclose(q, -ref, atol=1e-9)
