"""Unit removal (issue 10, planning_core.units): a bushing captive in a wheel (lips above and
below it) cannot leave without the wheel, nor the wheel without it; the pair leaves upwards
as one body, gripped as a whole."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planning_core.assembly.model import Assembly, Label, Part, PartKind, Tool
from planning_core.cell import default_cell
from planning_core.document import PlanDocument
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.structure import analyze
from planning_core.units import contract_units
from planning_core.verify import verify_plan


def _ring(r_in: float, r_out: float, z0: float, z1: float) -> trimesh.Trimesh:
    m = trimesh.creation.annulus(r_min=r_in, r_max=r_out, height=z1 - z0, sections=48)
    m.apply_translation([0.0, 0.0, (z0 + z1) / 2])
    return m


def captive_wheel() -> Assembly:
    """Plate (base), a wheel whose bore has a 4 mm lip at each end, the bushing between the lips,
    and a loose block beside them (metres, +z up)."""
    plate = trimesh.creation.box([0.2, 0.2, 0.01])
    plate.apply_translation([0.0, 0.0, -0.005])
    wheel = trimesh.util.concatenate(
        [_ring(0.012, 0.025, 0.0, 0.02), _ring(0.008, 0.012, 0.0, 0.002), _ring(0.008, 0.012, 0.018, 0.02)]
    )
    bushing = _ring(0.003, 0.012, 0.002, 0.018)
    block = trimesh.creation.box([0.02, 0.02, 0.01])
    block.apply_translation([0.06, 0.0, 0.005])

    def label(kind: PartKind) -> Label:
        return Label(kind=kind, tool=Tool.GRIPPER, source="manifest")

    parts = [
        Part(0, "plate", plate, label(PartKind.BASE)),
        Part(1, "wheel", wheel, label(PartKind.REGULAR)),
        Part(2, "bushing", bushing, label(PartKind.REGULAR)),
        Part(3, "block", block, label(PartKind.REGULAR)),
    ]
    return Assembly("captive-wheel", parts, base=0)


def _options(units: bool) -> PlanOptions:
    o = PlanOptions(seed=1)
    o.sequence.population = 20
    o.sequence.generations = 10
    o.task.population = 12
    o.task.generations = 5
    o.feedback.rounds = 0
    o.fixture.refixture = False
    o.structure.unit_removal = units
    return o


def test_contraction_merges_the_interlocked_pair() -> None:
    a = captive_wheel()
    s = analyze(a)
    assert sorted(x.part for x in s.stuck) == [1, 2]
    c = contract_units(a, s)
    assert c is not None
    assert [u.members for u in c.units] == [[1, 2]]
    assert c.members == [[0], [1, 2], [3]]
    unit = c.units[0]
    assert unit.kind == "interlocked" and unit.part == 1
    # the unit is free upwards (and sideways) once merged: nothing outside blocks it there
    assert c.structure.stuck == []
    up = int(np.argmax(c.structure.directions[:, 2]))
    assert up in c.structure.free_directions(unit.part)
    # the relations are ORed: the plate stops the unit going down, as it stopped both members
    down = int(np.argmin(c.structure.directions[:, 2]))
    assert c.structure.blocking[down, unit.part, 0]
    assert len(c.assembly.parts[1].mesh.faces) == len(a.parts[1].mesh.faces) + len(a.parts[2].mesh.faces)
    # the caller's assembly is untouched
    assert [p.name for p in a.parts] == ["plate", "wheel", "bushing", "block"]


@pytest.fixture(scope="module")
def unit_plan():
    return plan(captive_wheel(), default_cell(), _options(True))


def test_plan_removes_the_pair_as_one_body(unit_plan) -> None:
    p = unit_plan
    assert p.status == "succeeded", p.failure_reason
    assert [u.member_names for u in p.units] == [["wheel", "bushing"]]
    assert sorted(p.planned_imported_parts()) == [1, 2, 3]
    assert verify_plan(p) == []
    doc = p.to_json()
    PlanDocument.model_validate(doc)
    assert doc["coverage"]["planned"] == doc["coverage"]["parts"] == 3
    assert doc["units"][0]["members"] == [1, 2]
    assert doc["assembly"]["imported_parts"] == ["plate", "wheel", "bushing", "block"]
    unit_step = next(s for s in doc["sequence"] if s["part"] == doc["units"][0]["part"])
    # leaves upwards or sideways, never down into the plate
    assert unit_step["direction"][2] > -0.5


def test_without_unit_removal_the_pair_stays() -> None:
    p = plan(captive_wheel(), default_cell(), _options(False))
    assert p.units == []
    doc = p.to_json()
    assert doc["coverage"]["planned"] == 1
    left = {x["name"]: x["reason"] for x in doc["coverage"]["not_planned"]}
    assert set(left) == {"wheel", "bushing"}
    assert "bushing" in left["wheel"] and "wheel" in left["bushing"]
