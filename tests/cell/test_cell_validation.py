"""Bad cells get an InputError naming the field; loading JSON / YAML files and user URDFs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planning_core.cell import Cell, default_cell, load_cell, validate_cell
from planning_core.errors import InputError


def _cfg() -> dict[str, Any]:
    return default_cell().model_dump(mode="json")


def _expect(data: dict[str, Any], field: str, code: str | None = None) -> InputError:
    with pytest.raises(InputError) as e:
        validate_cell(load_cell(data))
    assert e.value.field == field, str(e.value)
    if code is not None:
        assert e.value.code == code, str(e.value)
    assert e.value.message
    return e.value


def test_base_inside_stage() -> None:
    d = _cfg()
    d["arms"][0]["base_pose"]["xyz"] = [0.1, 0.0, -0.75]
    _expect(d, "arms.0.base_pose", "base-in-stage")


def test_base_footprint_overlapping_stage() -> None:
    d = _cfg()
    # origin outside the radius, but the KR16 base (0.28 m in front of its origin) reaches in
    d["arms"][0]["base_pose"]["xyz"] = [-0.45, 0.0, -0.75]
    _expect(d, "arms.0.base_pose", "base-in-stage")


def test_bases_overlap() -> None:
    d = _cfg()
    d["arms"][1]["base_pose"] = {"xyz": [-0.95, 0.2, -0.75], "rpy": [0, 0, 0]}
    _expect(d, "arms.1.base_pose", "bases-overlap")


def test_unknown_tool_names_the_list_entry() -> None:
    d = _cfg()
    d["arms"][1]["tools"].append("laser_cutter")
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.field == f"arms.1.tools.{len(d['arms'][1]['tools']) - 1}"
    assert e.value.code == "unknown-tool"
    assert "laser_cutter" in e.value.message


def test_unknown_tool_kind_names_the_field() -> None:
    d = _cfg()
    d["tools"][2]["kind"] = "welder"
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.field == "tools.2.kind"


def test_schema_error_names_the_field() -> None:
    d = _cfg()
    d["arms"][0]["speed_scale"] = 2.0
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.field == "arms.0.speed_scale"


def test_unreachable_tool_station() -> None:
    d = _cfg()
    d["arms"][0]["tool_station"]["pose"]["xyz"] = [-4.0, -3.0, 0.0]
    _expect(d, "arms.0.tool_station.pose", "unreachable")


def test_unreachable_dropoff() -> None:
    d = _cfg()
    d["arms"][1]["dropoff"]["xyz"] = [3.0, 3.0, 0.0]
    _expect(d, "arms.1.dropoff", "unreachable")


def test_missing_urdf(tmp_path: Path) -> None:
    d = _cfg()
    d["arms"][0]["urdf"] = str(tmp_path / "nope.urdf")
    err = _expect(d, "arms.0.urdf", "missing-urdf")
    assert "nope.urdf" in err.message


def test_unknown_builtin() -> None:
    """Refused when the configuration is read (the schema), naming the field and the known robots."""
    d = _cfg()
    d["arms"][1]["urdf"] = "builtin:ur5"
    err = _expect(d, "arms.1.urdf")
    assert "builtin:ur5" in err.message and "builtin:kuka_kr16" in err.message


def test_unparsable_urdf(tmp_path: Path) -> None:
    p = tmp_path / "broken.urdf"
    p.write_text("<robot name='x'><link name='a'></robot")
    d = _cfg()
    d["arms"][0]["urdf"] = str(p)
    _expect(d, "arms.0.urdf", "bad-urdf")


def test_tip_link_missing() -> None:
    d = _cfg()
    d["arms"][0]["tip_link"] = "flange_that_does_not_exist"
    err = _expect(d, "arms.0.urdf", "bad-urdf")
    assert "flange_that_does_not_exist" in err.message


def test_home_q_outside_limits_and_wrong_length() -> None:
    d = _cfg()
    d["arms"][0]["home_q"] = [0.0, 1.5, 0.0, 0.0, 0.0, 0.0]  # A2 upper limit is 0.61
    _expect(d, "arms.0.home_q", "joint-limits")
    d["arms"][0]["home_q"] = [0.0, 0.0]
    _expect(d, "arms.0.home_q", "joint-count")


def test_home_in_collision_with_cell() -> None:
    d = _cfg()
    d["arms"][0]["home_q"] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # stretched through the other arm's space
    with pytest.raises(InputError) as e:
        validate_cell(load_cell(d))
    assert e.value.code == "home-collision"
    assert e.value.field in ("arms.0.home_q", "arms.1.home_q")


def test_camera_fov_nonsense() -> None:
    d = _cfg()
    d["cameras"][0]["fov_rad"] = 0.001
    _expect(d, "cameras.0.fov_rad", "bad-camera")
    d = _cfg()
    d["cameras"][1]["pose"]["rpy"] = [np.pi / 2, 0.0, 0.0]  # side camera looking away from the stage
    _expect(d, "cameras.1.pose", "bad-camera")
    d = _cfg()
    d["cameras"][0]["fov_rad"] = 4.0  # pydantic: must be < pi
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.field == "cameras.0.fov_rad"


def test_inconsistent_joint_limits(tmp_path: Path) -> None:
    p = tmp_path / "arm.urdf"
    p.write_text(_two_link_urdf(lower=1.0, upper=-1.0))
    d = _cfg()
    d["arms"][0]["urdf"] = str(p)
    _expect(d, "arms.0.urdf", "joint-limits")


def _two_link_urdf(lower: float = -3.0, upper: float = 3.0) -> str:
    """A small 3-joint arm with primitive collision geometry (box / cylinder / sphere)."""
    return f"""<?xml version="1.0"?>
<robot name="toy">
  <link name="root"><collision><origin xyz="0 0 0.1"/>
    <geometry><box size="0.3 0.3 0.2"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.25"/>
    <geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0.25 0 0"/>
    <geometry><box size="0.5 0.08 0.08"/></geometry></collision></link>
  <link name="l3"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="root"/><child link="l1"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="{lower}" upper="{upper}" velocity="1.5" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1.5" effort="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="2" effort="1"/></joint>
  <joint name="jt" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>
"""


def test_user_urdf_relative_to_yaml_file(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "toy.urdf").write_text(_two_link_urdf())
    d = _cfg()
    d["arms"][0]["urdf"] = "robots/toy.urdf"
    d["arms"][0]["home_q"] = None
    f = tmp_path / "cell.yaml"
    f.write_text(yaml.safe_dump(d))
    cfg = load_cell(f)
    assert Path(cfg.arms[0].urdf).is_absolute()
    cell = Cell.build(cfg, check_reachability=False)
    arm = cell.arms[0]
    assert arm.joint_names == ["j1", "j2", "j3"]
    assert arm.robot.tip_link == "tip"  # deepest link by default
    assert arm.collision_link_names == ["root", "l1", "l2", "l3"]
    assert np.allclose(arm.max_velocity, 0.5 * np.array([1.5, 1.5, 2.0]))
    # FK of the toy at zero: up 0.2 + 0.5, out 0.5 + 0.1
    T = arm.robot.fk(np.zeros(3))
    assert np.allclose(T[:3, 3], [0.6, 0.0, 0.7])
    # a 3-joint arm reaches positions but not arbitrary orientations: IK of its own FK works
    q = arm.ik(arm.fk(np.array([0.3, 0.4, -0.5])), rng=np.random.default_rng(0))
    assert q is not None
    assert np.allclose(arm.fk(q), arm.fk(np.array([0.3, 0.4, -0.5])), atol=1e-3)


def test_load_cell_errors_for_files(tmp_path: Path) -> None:
    with pytest.raises(InputError) as e:
        load_cell(tmp_path / "missing.json")
    assert e.value.code == "missing-file"
    bad = tmp_path / "bad.yaml"
    bad.write_text("arms: [\n")
    with pytest.raises(InputError) as e:
        load_cell(bad)
    assert e.value.file == str(bad)
    top = tmp_path / "list.json"
    top.write_text("[1, 2]")
    with pytest.raises(InputError):
        load_cell(top)


def test_tool_station_reachable_only_through_the_floor() -> None:
    d = _cfg()
    d["arms"][0]["tool_station"]["pose"]["xyz"] = [-0.6, -0.7, -0.78]  # flange 3 cm below the floor top
    _expect(d, "arms.0.tool_station.pose", "blocked")


def test_initial_tool_hitting_the_cell_at_home() -> None:
    d = _cfg()
    # a 1.5 m long driver hanging from the flange at home goes through the floor
    d["tools"][2]["geometry"]["length_m"] = 1.5
    d["arms"][0]["initial_tool"] = d["tools"][2]["name"]
    _expect(d, "arms.0.home_q", "home-collision")


def test_load_cell_from_one_line_json_text_and_duplicate_names() -> None:
    import json

    d = _cfg()
    assert load_cell(json.dumps(d)) == load_cell(d)  # one line, longer than a file name may be
    d["tools"][1]["name"] = d["tools"][0]["name"]
    d["arms"][0]["tools"] = [d["tools"][0]["name"]]
    with pytest.raises(InputError) as e:
        load_cell(d)
    assert e.value.field == "tools"
