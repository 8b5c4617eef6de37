"""Re-fixturing and motion feedback on real CAD (issue 10): step_as1's nuts face down.

The AS1 test assembly (BSD-3, ``examples/assemblies/step_as1``) stands on its plate with six
nuts under it: heads facing down never face a camera and nothing leaves through the fixture,
so one pose cannot take the product apart. These tests check that the planner turns it over,
that every pose's plan is physically valid, and that the feedback loop's precedences are
obeyed by the sequence model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from planning_core.assembly import load_assembly
from planning_core.assembly.model import Assembly, Label, Part, PartKind, Tool
from planning_core.cell import default_cell
from planning_core.document import PlanDocument
from planning_core.errors import InputError
from planning_core.feedback import hit_names, learn_precedences
from planning_core.fixture import (
    ORIENTATIONS,
    downward_directions,
    flip_drops,
    posed_structure,
    posed_subassembly,
    unheld_parts,
    with_fixture_below,
    with_precedences,
)
from planning_core.motion.model import MotionPlan, TaskMotion
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.sequence.result import RemovalStep
from planning_core.sequence.state import SequenceModel
from planning_core.structure import analyze
from planning_core.verify import verify_plan


def _small(seed: int = 1) -> PlanOptions:
    o = PlanOptions(seed=seed)
    o.sequence.population = 24
    o.sequence.generations = 15
    o.task.population = 16
    o.task.generations = 10
    o.schedule.time_limit_s = 5.0
    return o


@pytest.fixture(scope="module")
def as1(real_assemblies: Path):
    return load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")


@pytest.fixture(scope="module")
def as1_structure(as1):
    return analyze(as1)


@pytest.fixture(scope="module")
def as1_plan(as1):
    return plan(as1, default_cell(), _small())


def test_nothing_leaves_through_the_fixture(as1, as1_structure) -> None:
    s = with_fixture_below(as1_structure)
    down = downward_directions(s)
    assert down, "the direction set has -z"
    nut = as1.index_of("nut_3")
    for d in down:
        assert s.blocking[d, nut, as1.base]
    # upward stays as the analysis said
    up = int(np.argmax(np.asarray(s.directions) @ np.array([0.0, 0.0, 1.0])))
    assert (s.blocking[up] == as1_structure.blocking[up]).all()


def test_flipped_pose_turns_directions_and_gravity(as1, as1_structure) -> None:
    keep = list(range(len(as1.parts)))
    posed = posed_subassembly(as1, keep, "flipped")
    derived = posed_structure(as1_structure, posed)
    assert derived is not None
    # the product's +z face is now down: gravity blocking is the old blocking along +z
    up_old = int(np.argmax(np.asarray(as1_structure.directions) @ np.array([0.0, 0.0, 1.0])))
    assert (derived.gravity_blocking == as1_structure.blocking[up_old]).all()
    # the nuts' removal axis (down before) points up now, and is free once the fixture is below
    nut = as1.index_of("nut_3")
    fixed = with_fixture_below(derived)
    up_new = int(np.argmax(np.asarray(fixed.directions) @ np.array([0.0, 0.0, 1.0])))
    assert up_new in fixed.free_directions(nut)
    assert np.allclose(posed.assembly.parts[nut].mesh.bounds[:, 2], -as1.parts[nut].mesh.bounds[::-1, 2])
    # turning all of AS1 over drops nothing (everything is fastened to the plate)
    assert flip_drops(derived, exempt=set()) == []
    assert unheld_parts(derived) == []


def test_a_flip_that_would_drop_a_part_is_refused() -> None:
    """A block resting loose on a plate falls when the product is turned over; a post standing
    beside the plate on the same floor keeps the plate off the ground, so the block is not
    caught by the fixture plane either."""

    def part(
        i: int, name: str, extents: tuple[float, ...], centre: tuple[float, ...], kind: PartKind
    ) -> Part:
        mesh = trimesh.creation.box(
            extents=extents, transform=trimesh.transformations.translation_matrix(centre)
        )
        return Part(i, name, mesh, Label(kind, Tool.GRIPPER, reason="test", source="manifest"))

    asm = Assembly(
        "loose block",
        [
            part(0, "plate", (0.2, 0.2, 0.02), (0.0, 0.0, 0.05), PartKind.BASE),
            part(1, "post", (0.02, 0.2, 0.12), (0.11, 0.0, 0.06), PartKind.REGULAR),
            part(2, "block", (0.05, 0.05, 0.03), (0.0, 0.0, 0.075), PartKind.REGULAR),
        ],
        base=0,
    )
    s = analyze(asm)
    upright = posed_structure(s, posed_subassembly(asm, [0, 1, 2], "upright"))
    flipped = posed_structure(s, posed_subassembly(asm, [0, 1, 2], "flipped"))
    assert upright is not None and flipped is not None
    assert flip_drops(upright, exempt=set()) == []
    assert flip_drops(flipped, exempt=set()) == ["block"]
    # a part already loose in the assembled state is exempt, as in the sequence level
    assert flip_drops(flipped, exempt={"block"}) == []


def test_operator_flip_plans_the_heads_facing_down(as1, as1_plan) -> None:
    p = as1_plan
    assert p.status == "succeeded", (p.failed_level, p.failure_reason)
    first = {as1.parts[i].name for i in (t.part for t in p.motion.tasks if t.planned)}
    assert not any(n.startswith("nut_3") or n == "nut_4" for n in first), "no nut under the plate upright"
    assert p.phases, p.fixture_notes
    later = {as1.parts[i].name for ph in p.phases for i in ph.planned_parts()}
    assert any(n.startswith("nut_3") or n == "nut_4" for n in later), later
    assert len(set(p.planned_parts())) > len(first)
    assert p.phases[0].orientation in ORIENTATIONS and p.phases[0].orientation != "upright"
    assert all(a.orientation != b.orientation for a, b in zip(p.phases, p.phases[1:], strict=False))
    refix = [t for t in p.schedule.tasks if t.kind == "refixture"]
    assert len(refix) == len(p.phases)
    assert all(t.resource == "Operator" for t in refix)
    assert verify_plan(p) == []


def test_plan_document_describes_poses_and_coverage(as1, as1_plan) -> None:
    doc = PlanDocument.model_validate(as1_plan.to_json()).model_dump()
    assert len(doc["fixture_phases"]) == len(as1_plan.phases)
    cov = doc["coverage"]
    assert cov["parts"] == len(as1.parts) - 1
    assert cov["planned"] == len(set(as1_plan.planned_parts()))
    assert cov["planned"] + len(cov["not_planned"]) == cov["parts"]
    for x in cov["not_planned"]:
        assert x["reason"], x
    steps = [m["step"] for ph in doc["fixture_phases"] for m in ph["motions"]]
    assert steps == sorted(steps) and steps[0] == len(doc["sequence"])
    manual = [t for t in doc["schedule"]["tasks"] if t["manual"]]
    assert len(manual) == len(as1_plan.phases)


def test_refixture_off_keeps_one_pose(as1) -> None:
    o = _small()
    o.fixture.refixture = False
    o.feedback.rounds = 0
    p = plan(as1, default_cell(), o)
    assert p.phases == [] and p.schedule is not None
    assert not any(t.kind == "refixture" for t in p.schedule.tasks)
    assert any("one pose only" in n for n in p.fixture_notes)


def test_refixture_asked_on_a_cell_without_it_names_the_field(as1) -> None:
    cell = default_cell()
    cell.refixture.operator = False
    o = _small()
    o.fixture.refixture = True
    with pytest.raises(InputError) as err:
        plan(as1, cell, o)
    assert err.value.field == "options.fixture.refixture"


def test_a_tool_collision_becomes_a_precedence_the_sequence_obeys(as1, as1_structure) -> None:
    """The motion level's own wording for a socket hitting a neighbour nut, on AS1's parts."""
    s = as1_structure
    a, b = as1.index_of("nut_3_6"), as1.index_of("nut_3_8")
    reason = (
        "angle 90 deg, direction 5: grasp: all 7 driver grasp candidates: the tool collides with "
        "tip: nut_3_7, nut_3_8 (best candidate); angle 270 deg: grasp: all 7 driver grasp candidates: "
        "the tool collides with body: plate_1 / tip: nut_3_8 +2 (best candidate)"
    )
    assert hit_names(reason) == {"nut_3_7", "nut_3_8", "plate_1"}
    task = TaskMotion(a, a, "nut_3_6", 0, s.tools[a], 0.0, (0.0, 0.0, 0.0), None, [], 0.0, 0.0, reason=reason)
    motion = MotionPlan(tasks=[task], tool_changes=[], pose_adjustments=[])
    learned = learn_precedences([RemovalStep(a, 0)], motion, s.part_names, s.base)
    pairs = {(c.first, c.then) for c in learned}
    assert (b, a) in pairs and (as1.index_of("nut_3_7"), a) in pairs
    assert all(c.first != s.base for c in learned), "the base is never asked to go first"
    flipped = posed_structure(s, posed_subassembly(as1, list(range(len(as1.parts))), "flipped"))
    assert flipped is not None
    model = SequenceModel.build(with_precedences(with_fixture_below(flipped), sorted(pairs)), stability=False)
    every = model.all_bits
    assert not model.removable(a, every)[0]
    without = every & ~(1 << b) & ~(1 << as1.index_of("nut_3_7"))
    assert model.removable(a, without)[0]


def test_the_alternative_cheapest_to_free_is_learned_not_the_union(as1, as1_structure) -> None:
    """One freed alternative is enough: the inline driver's body hits three nuts, the other
    tool only one (and an alternative hitting the base can never be freed)."""
    s = as1_structure
    a = as1.index_of("nut_3_6")
    reason = (
        "angle 0 deg: grasp: all 7 driver grasp candidates: the tool collides with body: nut_3_7, "
        "nut_3_8, nut_3_5 (best candidate); angle 90 deg: grasp: the tool collides with body: "
        f"{s.part_names[s.base]} (best candidate); with b_angle_driver instead: angle 0 deg: grasp: "
        "the tool collides with body: nut_3_8 (best candidate)"
    )
    task = TaskMotion(a, a, "nut_3_6", 0, s.tools[a], 0.0, (0.0, 0.0, 0.0), None, [], 0.0, 0.0, reason=reason)
    motion = MotionPlan(tasks=[task], tool_changes=[], pose_adjustments=[])
    learned = learn_precedences([RemovalStep(a, 0)], motion, s.part_names, s.base)
    assert [(c.first, c.then) for c in learned] == [(as1.index_of("nut_3_8"), a)]
    # a list cut short ("+2") counts its unnamed hits: two named + 2 > three named
    cut = reason.replace("nut_3_8 (best candidate)", "nut_3_8, nut_3_5 +2 (best candidate)")
    task.reason = cut
    learned = learn_precedences([RemovalStep(a, 0)], motion, s.part_names, s.base)
    three = sorted(as1.index_of(n) for n in ("nut_3_7", "nut_3_8", "nut_3_5"))
    assert sorted(c.first for c in learned) == three
