"""Analytic grasp samplers: antipodal pairs, flat suction patches, coaxial driver approach."""

from __future__ import annotations

import fcl
import numpy as np
import trimesh

from planning_core.assembly.model import Tool
from planning_core.cell import Cell
from planning_core.motion.grasps import AnalyticGraspSampler, GraspTarget
from planning_core.motion.scene import CollisionWorld, ToolSpec, mesh_bvh


def _box(extents: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    return b


def _tool(cell: Cell, name: str) -> tuple:
    return cell.config.tool(name), ToolSpec.of(cell, name)


def _target(tool: Tool, removal=(0.0, 0.0, 1.0), **kw: object) -> GraspTarget:
    return GraspTarget(index=0, name="p", tool=tool, removal_dir=np.asarray(removal, dtype=float), **kw)  # type: ignore[arg-type]


def test_antipodal_grasps_straddle_the_part(stage_cell: Cell) -> None:
    mesh = _box((0.04, 0.03, 0.05), (0.0, 0.0, 0.1))
    cfg, spec = _tool(stage_cell, "a_gripper")
    grasps = AnalyticGraspSampler().sample(
        _target(Tool.GRIPPER), mesh, [], (cfg, spec), np.random.default_rng(0), 8
    )
    assert grasps
    for g in grasps:
        x, z = g.tcp[:3, 0], g.tcp[:3, 2]
        assert abs(float(x @ z)) < 1e-9  # closing axis perpendicular to the approach
        k = int(np.argmax(np.abs(x)))  # closing along a box axis, width = that extent
        assert abs(abs(x[k]) - 1.0) < 1e-6
        assert abs(g.width_m - (0.04, 0.03, 0.05)[k]) < 1e-6
        assert g.width_m <= cfg.max_opening_m
        assert float(z @ [0, 0, 1]) < 0.6  # approach comes from the removal side (+z), i.e. z points down-ish
    # best grasp approaches straight against the removal direction
    assert float(grasps[0].tcp[:3, 2] @ [0, 0, -1]) > 0.99


def test_gripper_rejects_parts_wider_than_its_opening(stage_cell: Cell) -> None:
    mesh = _box((0.2, 0.2, 0.2), (0.0, 0.0, 0.2))
    grasps = AnalyticGraspSampler().sample(
        _target(Tool.GRIPPER), mesh, [], _tool(stage_cell, "a_gripper"), np.random.default_rng(0), 8
    )
    assert grasps == []


def test_suction_needs_a_flat_patch_facing_out(stage_cell: Cell) -> None:
    cfg, spec = _tool(stage_cell, "a_suction")
    big = _box((0.12, 0.12, 0.02), (0.0, 0.0, 0.05))
    grasps = AnalyticGraspSampler().sample(
        _target(Tool.SUCTION), big, [], (cfg, spec), np.random.default_rng(1), 6
    )
    assert grasps
    for g in grasps:
        np.testing.assert_allclose(g.tcp[:3, 2], [0, 0, -1], atol=1e-9)  # onto the top face
        assert abs(g.tcp[2, 3] - 0.06) < 1e-9
    small = _box((0.02, 0.02, 0.02), (0.0, 0.0, 0.05))  # smaller than the 40 mm cup
    assert (
        AnalyticGraspSampler().sample(
            _target(Tool.SUCTION), small, [], (cfg, spec), np.random.default_rng(1), 6
        )
        == []
    )


def test_driver_goes_coaxially_onto_the_head(stage_cell: Cell) -> None:
    cfg, spec = _tool(stage_cell, "a_driver")
    head = np.array([0.01, 0.02, 0.08])
    axis = np.array([0.0, 0.0, -1.0])
    mesh = _box((0.01, 0.01, 0.02), (0.01, 0.02, 0.07))
    t = _target(Tool.DRIVER, fastener_axis=axis, head_point=head, head_radius=0.005)
    grasps = AnalyticGraspSampler().sample(t, mesh, [], (cfg, spec), np.random.default_rng(0), 4)
    assert len(grasps) == 4
    for g in grasps:
        np.testing.assert_allclose(g.tcp[:3, 3], head)
        np.testing.assert_allclose(g.tcp[:3, 2], axis, atol=1e-12)
    too_big = _target(Tool.DRIVER, fastener_axis=axis, head_point=head, head_radius=0.05)
    assert AnalyticGraspSampler().sample(too_big, mesh, [], (cfg, spec), np.random.default_rng(0), 4) == []


def test_grasps_are_collision_free_against_obstacles(stage_cell: Cell) -> None:
    cfg, spec = _tool(stage_cell, "a_gripper")
    part = _box((0.03, 0.03, 0.03), (0.0, 0.0, 0.015))
    # a wall right next to the part on +x and a lid above: approaches from +x / +z collide
    wall = _box((0.02, 0.3, 0.3), (0.026, 0.0, 0.15))
    lid = _box((0.3, 0.3, 0.02), (0.0, 0.0, 0.05))
    objs = [fcl.CollisionObject(mesh_bvh(m), fcl.Transform()) for m in (wall, lid)]
    world = CollisionWorld(objs)
    sampler = AnalyticGraspSampler(surface_samples=300)
    free = sampler.sample(
        _target(Tool.GRIPPER, removal=(-1.0, 0.0, 0.0)),
        part,
        [world],
        (cfg, spec),
        np.random.default_rng(2),
        20,
    )
    unconstrained = sampler.sample(
        _target(Tool.GRIPPER, removal=(-1.0, 0.0, 0.0)), part, [], (cfg, spec), np.random.default_rng(2), 200
    )
    assert len(free) < len(unconstrained)
    for g in free:
        for obj in spec.objects_at_tcp(g.tcp):
            for o in objs:
                assert fcl.collide(obj, o, fcl.CollisionRequest(), fcl.CollisionResult()) == 0
