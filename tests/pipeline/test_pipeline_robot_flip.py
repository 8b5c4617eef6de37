"""Robot re-fixture on real CAD (issue 10, planning_core.motion.flip): step_as1's nuts face
down (BSD-3, ``examples/assemblies/step_as1``), so the product must be turned; a cell that
offers it lets the two arms turn it with their grippers, a planned and collision-checked
motion, instead of the operator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from planning_core.assembly import load_assembly
from planning_core.cell import default_cell
from planning_core.cell.config import CellConfig
from planning_core.document import PlanDocument
from planning_core.motion.flip import MAX_JOINT_STEP_RAD
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.schedule import check_schedule
from planning_core.schedule.model import ROBOT_FLIP
from planning_core.verify import verify_plan


def _small() -> PlanOptions:
    o = PlanOptions(seed=1)
    o.sequence.population = 24
    o.sequence.generations = 15
    o.task.population = 16
    o.task.generations = 10
    o.schedule.time_limit_s = 5.0
    o.feedback.rounds = 0
    return o


def _robot_cell(operator: bool = True) -> CellConfig:
    cell = default_cell()
    cell.refixture.robot = True
    cell.refixture.operator = operator
    return cell


@pytest.fixture(scope="module")
def as1(real_assemblies: Path):
    return load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")


@pytest.fixture(scope="module")
def flip_plan(as1):
    return plan(as1, _robot_cell(operator=False), _small())


def test_the_arms_turn_the_product_and_the_nuts_come_out(as1, flip_plan) -> None:
    p = flip_plan
    assert p.status == "succeeded", (p.failed_level, p.failure_reason)
    assert p.phases and all(ph.method == "robot" for ph in p.phases), p.fixture_notes
    later = {as1.parts[i].name for ph in p.phases for i in ph.planned_parts()}
    assert any(n.startswith("nut_3") or n == "nut_4" for n in later), later
    refix = [t for t in p.schedule.tasks if t.kind == "refixture"]
    assert len(refix) == len(p.phases) and all(t.resource == ROBOT_FLIP for t in refix)
    assert check_schedule(p.schedule_problem, p.schedule) == []
    assert verify_plan(p) == []


def test_the_flip_is_a_continuous_closed_chain_motion(flip_plan) -> None:
    p = flip_plan
    ph = p.phases[0]
    f = ph.flip
    assert f is not None and f.feasible
    assert abs(f.axis[2]) < 1e-9, "the turn is about a horizontal line"
    assert abs(abs(f.angle_rad) - np.pi / 2) < 1e-6 or abs(abs(f.angle_rad) - np.pi) < 1e-6
    assert 0.0 < f.mass_kg <= 10.0
    cell = p.cell_runtime
    q = [np.array([w for _, w in tr]) for tr in f.trajectories]
    t = [np.array([s for s, _ in tr]) for tr in f.trajectories]
    assert np.array_equal(t[0], t[1]), "both arms move on one clock"
    assert np.all(np.diff(t[0]) >= 0)
    for k in range(2):
        assert np.max(np.abs(np.diff(q[k], axis=0))) <= MAX_JOINT_STEP_RAD + 1e-9
        assert np.allclose(q[k][0], cell.arms[k].home_q) and np.allclose(q[k][-1], cell.arms[k].home_q)
    # while held, the two grippers keep their relative pose (the product is rigid)
    a, b = f.held
    tcp = [np.linalg.inv(cell.arms[k].fk(q[k][a])) for k in range(2)]
    rel0 = tcp[0] @ cell.arms[1].fk(q[1][a])
    for i in range(a, b + 1):
        rel = np.linalg.inv(cell.arms[0].fk(q[0][i])) @ cell.arms[1].fk(q[1][i])
        assert np.allclose(rel[:3, 3], rel0[:3, 3], atol=2e-3), i
        assert np.allclose(rel[:3, :3], rel0[:3, :3], atol=5e-3), i
    # the held product is lifted before it turns
    assert f.lift_m > 0.0
    assert ph.refixture_s == pytest.approx(f.duration_s)


def test_plan_document_describes_the_flip(flip_plan) -> None:
    doc = PlanDocument.model_validate(flip_plan.to_json()).model_dump()
    phase = doc["fixture_phases"][0]
    assert phase["method"] == "robot" and phase["flip"]["feasible"]
    assert len(phase["flip"]["trajectories"]) == 2
    assert not any(t["manual"] for t in doc["schedule"]["tasks"])


def test_too_heavy_for_the_grippers_falls_back_to_the_operator(as1) -> None:
    cell = _robot_cell(operator=True)
    for t in cell.tools:
        t.payload_kg = 0.01
    p = plan(as1, cell, _small())
    assert p.phases and all(ph.method == "operator" for ph in p.phases)
    assert any("exceeds the two grippers' payload" in n for n in p.fixture_notes), p.fixture_notes


def test_a_robot_flip_needs_a_gripper_on_each_arm() -> None:
    data = default_cell().model_dump()
    data["refixture"]["robot"] = True
    data["arms"][1]["tools"] = [t for t in data["arms"][1]["tools"] if "gripper" not in t]
    data["arms"][1]["initial_tool"] = None
    with pytest.raises(ValidationError, match=r"refixture\.robot: arm .* has no gripper"):
        CellConfig.model_validate(data)
