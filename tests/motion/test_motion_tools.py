"""Driver tip (bit / socket) geometry, socket sizing, and grasps on open meshes."""

from __future__ import annotations

import fcl
import numpy as np
import trimesh

from planning_core.assembly.model import Tool
from planning_core.cell import Cell
from planning_core.motion.context import BIT_MIN_RADIUS_M, SOCKET_WALL_M, socket_radius
from planning_core.motion.grasps import AnalyticGraspSampler, GraspTarget, frame_from_z
from planning_core.motion.scene import CollisionWorld, ToolSpec, mesh_bvh


def _obj(mesh: trimesh.Trimesh) -> fcl.CollisionObject:
    return fcl.CollisionObject(mesh_bvh(mesh), fcl.Transform())


def _box(extents: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    return b


def test_default_driver_is_a_slim_socket_in_front_of_its_body(stage_cell: Cell) -> None:
    pieces = stage_cell.tool_geometries("a_driver")
    assert len(pieces) == 2
    (body, body_pose), (tip, tip_pose) = pieces
    tcp = stage_cell.tool_tcp("a_driver")
    assert isinstance(tip, fcl.Cylinder) and isinstance(body, fcl.Cylinder)
    assert tip.radius < body.radius  # even the largest socket is slimmer than the motor body
    # the tip ends at the TCP, the body ends where the tip begins (or before)
    tip_end = tip_pose[:3, 3] + tip_pose[:3, 2] * tip.lz / 2
    assert np.allclose(tip_end, tcp[:3, 3])
    body_end = body_pose[:3, 3] + body_pose[:3, 2] * body.lz / 2
    tip_start = tip_pose[:3, 3] - tip_pose[:3, 2] * tip.lz / 2
    assert float(np.linalg.norm(body_end)) <= float(np.linalg.norm(tip_start)) + 1e-9
    # a smaller socket of the set is honoured, a larger one is capped at the largest
    assert stage_cell.tool_geometries("a_driver", 0.005)[1][0].radius == 0.005
    assert stage_cell.tool_geometries("a_driver", 1.0)[1][0].radius == tip.radius
    # tools without a tip have only their body
    assert len(stage_cell.tool_geometries("a_gripper")) == 1


def test_socket_sizes_follow_the_head() -> None:
    largest = 0.0175
    nut = socket_radius(0.0046, True, largest)  # M5 nut, 9.2 mm across corners
    assert 0.0046 + SOCKET_WALL_M <= nut < 0.0046 + SOCKET_WALL_M + 0.0005 + 1e-12
    assert socket_radius(0.016, True, largest) == largest  # capped at the largest of the set
    assert socket_radius(0.0028, False, largest) == BIT_MIN_RADIUS_M  # small screw: bit holder
    assert socket_radius(0.005, False, largest) == 0.005  # screw bit no wider than the head


def test_deep_socket_takes_a_protruding_rod_but_not_a_neighbour(stage_cell: Cell) -> None:
    """A nut on a threaded rod: the rod end goes into the socket's bore; a wall beside the nut
    closer than the socket's outer radius is still hit."""
    tube = ToolSpec.of(stage_cell, "a_driver", tip_radius_m=0.0075, tip_bore_m=0.0045)
    solid = ToolSpec.of(stage_cell, "a_driver", tip_radius_m=0.0075)
    # TCP on the nut top at z = 0, approach -z (tool comes from above)
    G = frame_from_z(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]), np.zeros(3))
    rod = trimesh.creation.cylinder(radius=0.003, height=0.04)  # protrudes 20 mm above the nut
    world = CollisionWorld([_obj(rod)])
    assert tube.collides_at_tcp(G, [world]) is False
    assert solid.collides_at_tcp(G, [world]) is True
    wall = CollisionWorld([_obj(_box((0.004, 0.05, 0.05), (0.008, 0.0, 0.03)))])
    assert tube.collides_at_tcp(G, [wall]) is True


def test_socket_end_flush_with_a_surface_is_clear_at_every_pose_noise(stage_cell: Cell) -> None:
    """A nut seated in a pocket, its top flush with the plate around it: the socket ends on the
    TCP (the nut's top), i.e. on the plate's face. Touching is not a collision, and the verdict
    must not depend on the last bits of the pose (the planner and the verifier compute it from
    two FK chains: the Controller_Box M30 nut was accepted by one and flagged by the other).
    A plate 0.3 mm higher still collides: the standoff hides no real overlap."""
    tube = ToolSpec.of(stage_cell, "a_driver", tip_radius_m=0.0075, tip_bore_m=0.0045)
    solid = ToolSpec.of(stage_cell, "a_driver", tip_radius_m=0.0075)
    flush = CollisionWorld([_obj(_box((0.1, 0.1, 0.01), (0.0, 0.0, -0.005)))])  # top face at z = 0
    proud = CollisionWorld([_obj(_box((0.1, 0.1, 0.01), (0.0, 0.0, -0.0047)))])  # 0.3 mm above
    rng = np.random.default_rng(3)
    for spec in (tube, solid):
        for _ in range(50):
            x = np.array([1.0, 0.0, 0.0]) + rng.normal(scale=1e-13, size=3)
            G = frame_from_z(
                np.array([0.0, 0.0, -1.0]) + rng.normal(scale=1e-13, size=3),
                x,
                rng.normal(scale=1e-15, size=3),
            )
            assert spec.collides_at_tcp(G, [flush]) is False
            assert spec.collides_at_tcp(G, [proud]) is True


def _open_slab() -> trimesh.Trimesh:
    """A 40 x 200 x 200 mm slab exported as an open shell: no +-y faces, +-x faces wound inward."""
    b = trimesh.creation.box(extents=(0.04, 0.2, 0.2))
    n = b.face_normals
    keep = np.abs(n[:, 1]) < 0.5
    faces = b.faces[keep].copy()
    flip = np.abs(b.face_normals[keep][:, 0]) > 0.5
    faces[flip] = faces[flip][:, ::-1]
    m = trimesh.Trimesh(b.vertices.copy(), faces, process=False)
    m.apply_translation((0.0, 0.0, 0.15))
    return m


def test_antipodal_grasps_on_an_open_mesh_touch_the_real_surface(stage_cell: Cell) -> None:
    mesh = _open_slab()
    assert not (mesh.is_watertight and mesh.is_winding_consistent)
    cfg, spec = stage_cell.config.tool("a_gripper"), ToolSpec.of(stage_cell, "a_gripper")
    target = GraspTarget(0, "slab", Tool.GRIPPER, np.array([0.0, 0.0, 1.0]))
    sampler = AnalyticGraspSampler()
    # the plain ray search finds nothing: the x faces point inward, the others are too wide
    assert sampler._antipodal_on(target, mesh, cfg, np.random.default_rng(0)) == []
    grasps = sampler.sample(target, mesh, [], (cfg, spec), np.random.default_rng(0), 8)
    assert grasps
    for g in grasps:
        x = g.tcp[:3, 0]
        assert abs(abs(x[0]) - 1.0) < 1e-6  # closes across the 40 mm
        assert abs(g.width_m - 0.04) < 1e-6
        contacts = g.tcp[:3, 3] + np.outer([-0.5, 0.5], g.width_m * x)
        _, d, _ = trimesh.proximity.closest_point(mesh, contacts)
        assert float(d.max()) < 1e-6


def test_grasp_failure_names_what_the_tool_hits(stage_cell: Cell) -> None:
    cfg, spec = stage_cell.config.tool("a_suction"), ToolSpec.of(stage_cell, "a_suction")
    part = _box((0.1, 0.1, 0.02), (0.0, 0.0, 0.05))
    lid = _box((0.3, 0.3, 0.01), (0.0, 0.0, 0.1))  # a cover right above the part
    world = CollisionWorld([_obj(lid)], labels=["cover"])
    sampler = AnalyticGraspSampler()
    target = GraspTarget(0, "p", Tool.SUCTION, np.array([0.0, 0.0, 1.0]))
    assert sampler.sample(target, part, [world], (cfg, spec), np.random.default_rng(0), 4) == []
    assert "cover" in sampler.last_reason


def test_default_cameras_cover_up_and_sideways_heads_never_down(stage_cell: Cell, fixed_cell: Cell) -> None:
    """Heads facing up, -y or +y are seen at angle 0; with the stage, every sideways head is
    turned toward a side camera; a head facing down (into the stage) is seen by none."""
    from planning_core.motion.stage import allowed_angles, facing_camera

    cams = list(stage_cell.config.cameras)
    head = np.array([0.0, 0.0, 0.03])
    for n in ([0, 0, 1], [0, -1, 0], [0, 1, 0]):
        assert facing_camera(head, np.asarray(n, dtype=float), cams) is not None
    for n in ([1, 0, 0], [-1, 0, 0]):
        normal = np.asarray(n, dtype=float)
        assert facing_camera(head, normal, list(fixed_cell.config.cameras)) is None  # points at an arm
        seen = [
            facing_camera(
                stage_cell.product_transform(a)[:3, :3] @ head,
                stage_cell.product_transform(a)[:3, :3] @ normal,
                cams,
            )
            for a in allowed_angles(stage_cell)
        ]
        assert any(s is not None for s in seen)
    down = np.array([0.0, 0.0, -1.0])
    assert all(
        facing_camera(stage_cell.product_transform(a)[:3, :3] @ head, down, cams) is None
        for a in allowed_angles(stage_cell)
    )
