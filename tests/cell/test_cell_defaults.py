"""Default cells: load, validate, build; stage transform; tools; static obstacles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planning_core.cell
from planning_core.assembly.model import Tool
from planning_core.cell import Cell, default_cell, dump_cell, load_cell, validate_cell
from planning_core.errors import InputError


@pytest.fixture(scope="module")
def cell() -> Cell:
    return Cell.build(default_cell())


@pytest.fixture(scope="module")
def cell_fixed() -> Cell:
    return Cell.build(default_cell(rotary_stage=False))


@pytest.mark.parametrize("stage", [True, False])
def test_default_cell_round_trips_validates_and_builds(stage: bool) -> None:
    cfg = default_cell(stage)
    again = load_cell(dump_cell(cfg))
    assert again == cfg
    validate_cell(again)
    c = Cell.build(again)
    assert c.stage_enabled is stage
    assert len(c.arms) == 2
    assert [a.index for a in c.arms] == [0, 1]
    assert len(c.static_objects) == len(c.static_names)
    for name in ("floor", "stage", "camera.top", "camera.side", "tool_station.kr16_a", "dropoff.kr16_b"):
        assert name in c.static_names


def test_arm_model_fields(cell: Cell) -> None:
    for a, ac in zip(cell.arms, cell.config.arms, strict=True):
        J = len(a.joint_names)
        assert J == 6
        assert a.lower.shape == a.upper.shape == a.max_velocity.shape == a.max_acceleration.shape == (J,)
        assert np.all(a.lower < a.upper)
        # scaled by speed_scale from the URDF velocity limits (KR16 A1: 2.7227 rad/s)
        assert a.max_velocity[0] == pytest.approx(2.72271363311 * ac.speed_scale)
        assert np.allclose(a.max_acceleration, 2 * a.max_velocity)
        assert np.allclose(a.base_transform, ac.base_pose.matrix())
        assert a.within_limits(a.home_q)
        assert len(a.collision_geometries) == len(a.link_poses(a.home_q)) == len(a.collision_link_names)
        # no adjacent pair is checked for self-collision
        fi = a.robot.collision_frame_index
        assert all(fi[j] - fi[i] > 1 for i, j in a.self_collision_pairs)
        assert not a.in_self_collision(a.home_q)


def test_both_arms_have_every_tool_kind(cell: Cell) -> None:
    for arm in range(2):
        for kind in Tool:
            names = cell.tools_for(arm, kind)
            # one of each, and a compact screwdriver and an angle nut-runner beside the
            # inline nut-runner (tried in that order)
            assert len(names) == (3 if kind is Tool.DRIVER else 1)
            assert all(cell.config.tool(n).kind is kind for n in names)
            assert all(n in cell.config.arms[arm].tools for n in names)
    assert cell.tools_for(0, Tool.GRIPPER) != cell.tools_for(1, Tool.GRIPPER)


def test_tool_tcp_and_geometry(cell: Cell) -> None:
    name = cell.tools_for(0, Tool.DRIVER)[0]
    cfg = cell.config.tool(name)
    tcp = cell.tool_tcp(name)
    assert np.allclose(tcp, cfg.tcp.matrix())
    geom, pose = cell.tool_geometry(name)
    assert geom.radius == pytest.approx(cfg.geometry.radius_m)
    assert geom.lz == pytest.approx(cfg.geometry.length_m)
    # the cylinder runs from the flange along the TCP z axis
    assert np.allclose(pose[:3, 3], tcp[:3, :3] @ [0, 0, cfg.geometry.length_m / 2])
    assert np.allclose(pose[:3, 2], tcp[:3, 2])
    with pytest.raises(InputError):
        cell.tool_tcp("no-such-tool")


def test_product_transform_rotates_about_stage_axis_then_offsets(cell: Cell) -> None:
    p = np.array([0.2, 0.0, 0.1, 1.0])
    T0 = cell.product_transform(0.0)
    assert np.allclose(T0 @ p, p)
    T90 = cell.product_transform(np.pi / 2)
    assert np.allclose(T90 @ p, [0.0, 0.2, 0.1, 1.0])
    off = np.array([0.01, -0.02, 0.0])
    T = cell.product_transform(np.pi, off)
    assert np.allclose(T @ p, [-0.2 + 0.01, -0.02, 0.1, 1.0])
    with pytest.raises(InputError) as e:
        cell.product_transform(0.3)
    assert e.value.code == "stage-angle"
    with pytest.raises(InputError) as e:
        cell.product_transform(0.0, np.array([0.5, 0.0, 0.0]))
    assert e.value.code == "stage-offset"


def test_stage_disabled_allows_only_angle_zero(cell_fixed: Cell) -> None:
    assert cell_fixed.allowed_angles == [0.0]
    assert np.allclose(cell_fixed.product_transform(0.0), np.eye(4))
    with pytest.raises(InputError) as e:
        cell_fixed.product_transform(np.pi / 2)
    assert e.value.code == "stage-disabled"
    with pytest.raises(InputError):
        cell_fixed.product_transform(0.0, np.array([0.01, 0.0, 0.0]))


def test_tool_station_and_dropoff_are_reachable(cell: Cell) -> None:
    rng = np.random.default_rng(3)
    for a in cell.arms:
        for pose in (cell.tool_station_pose(a.index), cell.dropoff_pose(a.index)):
            q = a.ik(pose, seed=a.home_q, rng=rng)
            assert q is not None
            assert a.within_limits(q)
            T = a.fk(q)
            assert np.linalg.norm(T[:3, 3] - pose[:3, 3]) < 1e-3
            assert np.allclose(T[:3, :3], pose[:3, :3], atol=1e-3)


def test_cameras_above_and_beside(cell: Cell) -> None:
    cams = {c.name: c.pose.matrix() for c in cell.config.cameras}
    assert cams["top"][2, 3] > 1.0 and cams["top"][2, 2] < -0.99  # looks down
    side = cams["side"]
    assert abs(side[2, 2]) < 0.1  # looks horizontally
    assert np.linalg.norm(side[:2, 3]) > cell.config.stage.radius_m


@pytest.mark.parametrize(
    ("stage", "name"), [(True, "default_cell.yaml"), (False, "default_cell_no_stage.yaml")]
)
def test_shipped_yaml_templates_match_default_cell(stage: bool, name: str) -> None:
    path = Path(planning_core.cell.__file__).parent / "data" / name
    assert load_cell(path) == default_cell(stage)


def test_three_arm_cell_builds() -> None:
    """Nothing assumes two arms: a third KR16 at +y facing the stage."""
    d = default_cell().model_dump(mode="json")
    third = {
        **d["arms"][0],
        "name": "kr16_c",
        "base_pose": {"xyz": [0.0, 1.05, -0.75], "rpy": [0.0, 0.0, -np.pi / 2]},
        "tool_station": {
            "pose": {"xyz": [-0.75, 0.75, -0.3], "rpy": [np.pi, 0.0, 0.0]},
            "change_time_s": 5.0,
        },
        "dropoff": {"xyz": [0.75, 0.75, -0.2], "rpy": [np.pi, 0.0, 0.0]},
    }
    d["arms"].append(third)
    # the third arm takes the +y side, where the default cell has its second side camera
    d["cameras"] = [c for c in d["cameras"] if c["pose"]["xyz"][1] < 0.5]
    c = Cell.build(load_cell(d))
    assert [a.index for a in c.arms] == [0, 1, 2]
    assert c.tools_for(2, Tool.SUCTION) == c.tools_for(0, Tool.SUCTION)  # shares arm 0's tool names
    assert "tool_station.kr16_c" in c.static_names
    assert c.arms[2].ik(c.tool_station_pose(2)) is not None
