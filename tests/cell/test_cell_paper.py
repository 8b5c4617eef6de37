"""The ``paper`` cell preset: different tools per arm, each arm on its own half of the stage."""

from __future__ import annotations

import numpy as np
import pytest

from app.services.cells import BUILTIN_CELLS as SERVICE_CELLS
from planning_core.assembly.model import Tool
from planning_core.cell import Cell, default_cell, paper_cell
from planning_core.cell.defaults import BUILTIN_CELLS, builtin_cell
from planning_core.errors import InputError

DOWN = np.diag([1.0, -1.0, -1.0])  # flange z pointing down


def _pose(x: float, y: float = 0.0, z: float = 0.35) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = DOWN
    T[:3, 3] = (x, y, z)
    return T


def test_the_arms_carry_different_tools() -> None:
    cfg = paper_cell()
    kinds = [{cfg.tool(n).kind for n in arm.tools} for arm in cfg.arms]
    # a driver on both (a fixed stage leaves fasteners on each side), the hand tools differ
    assert Tool.DRIVER in kinds[0] and Tool.DRIVER in kinds[1]
    assert Tool.SUCTION in kinds[1] and Tool.SUCTION not in kinds[0]
    drivers = [[n for n in arm.tools if cfg.tool(n).kind is Tool.DRIVER] for arm in cfg.arms]
    assert len(drivers[0]) == 3 and len(drivers[1]) == 1  # only kr16_a has the compact / angle drivers
    assert all(arm.speed_scale == 1.0 for arm in cfg.arms)
    assert cfg.stage.pose_adjust_time_s == 2.0
    assert cfg.arms[0].initial_tool is not None and cfg.tool(cfg.arms[0].initial_tool).kind is Tool.DRIVER
    assert cfg.arms[1].initial_tool is not None and cfg.tool(cfg.arms[1].initial_tool).kind is Tool.SUCTION


def test_the_gripper_arm_stands_in_for_suction() -> None:
    cell = Cell.build(paper_cell())
    assert cell.hand_tools_for(0, Tool.SUCTION) == (Tool.GRIPPER, ["a_gripper"])
    assert cell.hand_tools_for(1, Tool.SUCTION) == (Tool.SUCTION, ["b_suction"])
    assert cell.hand_tools_for(1, Tool.DRIVER) == (Tool.DRIVER, ["b_driver"])
    drivers_only = paper_cell().model_copy(deep=True)
    drivers_only.arms[0].tools = [n for n in drivers_only.arms[0].tools if n != "a_gripper"]
    # no hand tool at all: nothing stands in; a driver never does
    assert Cell.build(drivers_only).hand_tools_for(0, Tool.SUCTION) == (Tool.SUCTION, [])


def test_the_fixed_stage_of_the_comparison_has_no_camera_rule() -> None:
    # both variants: ``disasm compare --cell paper`` disables the stage of ``paper`` itself
    assert paper_cell(rotary_stage=False).stage.inspect_when_fixed is False
    assert paper_cell().stage.inspect_when_fixed is False
    assert default_cell(rotary_stage=False).stage.inspect_when_fixed is True  # the default keeps it


def test_each_arm_works_only_on_its_own_half() -> None:
    paper, default = Cell.build(paper_cell()), Cell.build(default_cell())
    a_paper, b_paper, a_default = paper.arms[0], paper.arms[1], default.arms[0]  # a at -x, b at +x
    near_a, near_b = _pose(-0.10), _pose(0.10)
    assert a_paper.ik(near_a) is not None and b_paper.ik(near_b) is not None
    assert a_paper.ik(near_b) is None and b_paper.ik(near_a) is None  # past the axis by 10 cm
    assert a_default.ik(near_b) is not None  # the default cell's arms reach across
    assert a_paper.ik(_pose(0.015)) is not None  # within the 2 cm past the axis
    assert a_paper.on_own_side(np.array([-0.3, 0.2, 0.0])) and not a_paper.on_own_side(np.array([0.05, 0, 0]))
    # the reason a step gets names the limit, not just "no IK"
    assert "past kr16_a's half of the stage" in a_paper.no_ik_reason(near_b, "grasp")
    assert a_paper.no_ik_reason(near_a, "grasp") == "IK: no solution at the grasp"
    assert a_default.no_ik_reason(near_b, "grasp") == "IK: no solution at the grasp"


def test_builtin_names() -> None:
    assert set(BUILTIN_CELLS) == set(SERVICE_CELLS)
    assert builtin_cell("paper-no-stage").stage.enabled is False
    assert builtin_cell("paper").name == "paper" and builtin_cell("default").name == "default"
    with pytest.raises(InputError, match="unknown built-in cell"):
        builtin_cell("papers")
