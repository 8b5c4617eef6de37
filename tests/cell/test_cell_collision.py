"""Link collision geometry: conservative hulls, home clear of the cell, obstacles detected."""

from __future__ import annotations

import fcl
import numpy as np
import pytest

from planning_core.cell import Cell, default_cell
from planning_core.collision import fcl_transform


@pytest.fixture(scope="module")
def cell() -> Cell:
    return Cell.build(default_cell())


def _hits(obj: fcl.CollisionObject, others: list[fcl.CollisionObject]) -> bool:
    req = fcl.CollisionRequest()
    return any(fcl.collide(obj, o, req, fcl.CollisionResult()) for o in others)


def test_hulls_contain_the_link_meshes(cell: Cell) -> None:
    robot = cell.arms[0].robot
    for mesh in robot.collision_meshes:
        hull = mesh.convex_hull
        # every mesh vertex lies inside (or on) the hull
        d = hull.nearest.signed_distance(mesh.vertices[:: max(1, len(mesh.vertices) // 200)])
        assert np.all(d > -1e-6)


def test_arms_at_home_clear_of_stage_floor_and_each_other(cell: Cell) -> None:
    for arm in cell.arms:
        for k, obj in enumerate(arm.collision_objects(arm.home_q)):
            if k in arm.base_links:
                continue
            assert not _hits(obj, cell.static_objects), arm.collision_link_names[k]
    a, b = cell.arms
    objs_b = b.collision_objects(b.home_q)
    assert not any(_hits(o, objs_b) for o in a.collision_objects(a.home_q))


def test_mounted_tool_at_home_clear_of_cell(cell: Cell) -> None:
    for arm in cell.arms:
        flange = arm.fk(arm.home_q)
        for name in cell.config.arms[arm.index].tools:
            geom, pose = cell.tool_geometry(name)
            obj = fcl.CollisionObject(geom, fcl_transform(flange @ pose))
            assert not _hits(obj, cell.static_objects), name


def test_reaching_into_the_stage_collides(cell: Cell) -> None:
    """A flange pose inside the stage body must put a link into collision with the stage."""
    arm = cell.arms[0]
    stage = cell.static_objects[cell.static_names.index("stage")]
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # flange pointing down
    T[:3, 3] = [-0.1, 0.0, -0.05]  # 5 cm below the stage top
    q = arm.ik(T, seed=arm.home_q, rng=np.random.default_rng(0))
    assert q is not None
    objs = arm.collision_objects(q)
    assert _hits(objs[-1], [stage])
    # and link_poses(q) agrees with fk(q) for the flange link (tool0 is rigidly on link_6)
    last = arm.link_poses(q)[-1]
    assert np.allclose(arm.fk(q)[:3, 3], last[:3, :3] @ [0.158, 0, 0] + last[:3, 3], atol=1e-9)


def test_batch_link_poses_match_single(cell: Cell) -> None:
    arm = cell.arms[1]
    qs = np.random.default_rng(1).uniform(arm.lower, arm.upper, size=(5, 6))
    batch = arm.link_poses_batch(qs)
    for k, q in enumerate(qs):
        assert np.allclose(batch[k], np.stack(arm.link_poses(q)))
