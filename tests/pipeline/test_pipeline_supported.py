"""Supported removal on real CAD (issue 10): the CR-10 hot end's heater cartridge is held in
the heat block by one screw (GPLv3 CAD, ``examples/assemblies/cr10/Sprinkler_assembly``).
Taking the screw out would leave the heater unsupported, so one arm holds it while the other
drives the screw out, then carries it off."""

from __future__ import annotations

from pathlib import Path

import pytest

from planning_core.assembly import load_assembly
from planning_core.cell import default_cell
from planning_core.document import PlanDocument
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.verify import verify_plan


def _options(supported: bool) -> PlanOptions:
    o = PlanOptions(seed=1)
    o.sequence.population = 40
    o.sequence.generations = 20
    o.task.population = 16
    o.task.generations = 10
    o.schedule.time_limit_s = 5.0
    o.feedback.rounds = 0
    o.fixture.refixture = False
    o.sequence.supported_removal = supported
    return o


@pytest.fixture(scope="module")
def sprinkler(real_assemblies: Path):
    return load_assembly(real_assemblies / "cr10" / "Sprinkler_assembly")


@pytest.fixture(scope="module")
def supported_plan(sprinkler):
    return plan(sprinkler, default_cell(), _options(True))


def test_the_heater_is_held_while_its_screw_comes_out(sprinkler, supported_plan) -> None:
    p = supported_plan
    assert p.status == "succeeded", (p.failed_level, p.failure_reason)
    steps = p.sequence.chosen.steps
    heater, screw = sprinkler.index_of("Heater"), sprinkler.index_of("M3_Screw001")
    k = next(i for i, st in enumerate(steps) if st.holds >= 0)
    assert (steps[k].part, steps[k].holds, steps[k + 1].part) == (screw, heater, heater)
    tasks = p.motion.tasks
    assert tasks[k].planned and tasks[k + 1].planned, (tasks[k].reason, tasks[k + 1].reason)
    assert tasks[k].supported_by == tasks[k + 1].arm != tasks[k].arm
    assert tasks[k + 1].holds_during == k and 0 < tasks[k + 1].held_s < tasks[k + 1].duration_s
    # the schedule reserves both arms for the supported step
    s3 = next(t for t in p.schedule.tasks if t.job == k and t.stage == 3)
    hold = next(t for t in p.schedule.tasks if t.job == k and t.kind == "hold")
    assert (hold.start_s, hold.end_s) == (s3.start_s, s3.end_s) and hold.resource != s3.resource
    assert verify_plan(p) == []
    doc = PlanDocument.model_validate(p.to_json())
    assert doc.motions is not None and doc.motions[k].supported_by == tasks[k].supported_by


def test_without_supported_removal_the_heater_stays(sprinkler, supported_plan) -> None:
    strict = plan(sprinkler, default_cell(), _options(False))
    heater = sprinkler.index_of("Heater")
    assert heater not in strict.planned_parts()
    assert heater in supported_plan.planned_parts()
    assert any("unsupported" in lp.reason for lp in strict.sequence.left_in_place)
