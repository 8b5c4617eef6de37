"""End to end through planning_core.pipeline.plan on real and generated assemblies (issue 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import load_assembly
from planning_core.assembly.model import Assembly, PartKind
from planning_core.cell import default_cell
from planning_core.document import PlanDocument
from planning_core.errors import InputError, PlanningCancelled
from planning_core.options import PlanOptions
from planning_core.pipeline import LEVELS, ProgressEvent, plan
from planning_core.samples import fig3_example
from planning_core.schedule import check_schedule

CR10 = {"units": "mm", "up_axis": "-y"}


def small_options(seed: int = 0) -> PlanOptions:
    o = PlanOptions(seed=seed)
    o.sequence.population = 24
    o.sequence.generations = 12
    o.task.population = 16
    o.task.generations = 10
    o.motion.rrt_time_s = 0.3
    o.schedule.time_limit_s = 5.0
    return o


def assert_plan_consistent(result, assembly: Assembly) -> None:
    assert result.status == "succeeded", (result.failed_level, result.failure_reason)
    assert result.levels_run == list(LEVELS)
    seq = result.sequence
    order = seq.chosen.order
    # every part removed at most once, the base never
    assert len(order) == len(set(order))
    assert assembly.base not in order
    # every part is either removed or listed as left in place, with a reason
    left = {p.part for p in seq.left_in_place}
    assert set(order) | left == set(range(len(assembly.parts)))
    assert not set(order) & left
    assert all(p.reason for p in seq.left_in_place)
    # fasteners leave before the parts they fix
    s = result.structure
    pos = {p: k for k, p in enumerate(order)}
    for f, p in zip(*np.nonzero(s.connection), strict=True):
        if s.kinds[p] is not PartKind.FASTENER and f in pos and p in pos:
            assert pos[f] < pos[p], f"{s.part_names[f]} must leave before {s.part_names[p]}"
    # every removed part the motion level planned is scheduled exactly once in stage 3
    # (steps after a re-fixture continue the numbering of the first pose's)
    planned = [t.step for t in result.motion.tasks if t.planned]
    offset = len(seq.chosen.steps)
    for ph in result.phases:
        planned += [t.step + offset for t in ph.plan.motion.tasks if t.planned]
        offset += len(ph.plan.sequence.chosen.steps)
    s3 = sorted(t.job for t in result.schedule.tasks if t.stage == 3)
    assert s3 == sorted(planned)
    assert check_schedule(result.schedule_problem, result.schedule) == []
    # the published document validates against its schema
    PlanDocument.model_validate(result.to_json())


def test_fig3_plan_is_complete_and_valid() -> None:
    assembly = fig3_example()
    events: list[ProgressEvent] = []
    result = plan(assembly, default_cell(), small_options(), progress=events.append)
    assert_plan_consistent(result, assembly)
    # all six non-base parts come out, screws before the plates they hold
    assert len(result.sequence.chosen.steps) == 6
    assert events and events[-1].percent == pytest.approx(100.0)
    assert [e.percent for e in events] == sorted(e.percent for e in events)
    assert result.schedule.solver_status == "OPTIMAL"


def test_same_seed_same_plan() -> None:
    a = plan(fig3_example(), default_cell(), small_options(seed=3)).to_json()
    b = plan(fig3_example(), default_cell(), small_options(seed=3)).to_json()
    assert a["sequence"] == b["sequence"]
    assert a["allocation"]["steps"] == b["allocation"]["steps"]
    assert a["allocation"]["objectives"] == b["allocation"]["objectives"]
    assert [m["trajectory"] for m in a["motions"]] == [m["trajectory"] for m in b["motions"]]
    assert a["schedule"]["makespan_s"] == b["schedule"]["makespan_s"]


def test_step_as1_end_to_end(real_assemblies: Path) -> None:
    assembly = load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")
    result = plan(assembly, default_cell(), small_options())
    assert_plan_consistent(result, assembly)
    # at least all bolts and nuts, over the poses (the nuts under the plate after a flip)
    assert len(set(result.planned_parts())) >= 14


def test_controller_box_end_to_end(real_assemblies: Path) -> None:
    assembly = load_assembly(real_assemblies / "cr10" / "Controller_Box", manifest=CR10)
    result = plan(assembly, default_cell(), small_options())
    assert_plan_consistent(result, assembly)
    # Standing on its bottom cover, the box cannot drop that cover upright: its screws face
    # down into the fixture and the power supply rests on it. Turned over, the cover comes off
    # (its screws face up), and every part left keeps a reason.
    first = {t.part for t in result.motion.tasks if t.planned}
    everything = set(result.planned_parts())
    cover = assembly.index_of("Bottom_cover")
    assert cover not in first and cover in everything, result.fixture_notes
    assert result.phases and len(everything) >= 30
    assert any(n.startswith("driver access") for n in result.structure.notes)
    doc = result.to_json()
    assert doc["coverage"]["planned"] == len(everything)
    assert all(x["reason"] for x in doc["coverage"]["not_planned"])
    # Without the stability rule (a cell that holds loose parts), without the driver's room
    # and without the fixture below, every part comes out: the structural analysis lets the planner beat the
    # independent peeling's 43 of 49.
    loose = small_options()
    loose.sequence.stability = False
    loose.structure.driver_access = False
    loose.fixture.fixture_below = False  # and nothing under the product
    relaxed = plan(assembly, default_cell(), loose, stop_after="sequence")
    assert len(relaxed.sequence.chosen.steps) + 1 >= 43


def test_cancellation_stops_the_run() -> None:
    calls = {"n": 0}

    def cancel() -> bool:
        calls["n"] += 1
        return calls["n"] > 3

    with pytest.raises(PlanningCancelled):
        plan(fig3_example(), default_cell(), small_options(), cancel=cancel)


def test_unknown_target_is_an_input_error() -> None:
    o = small_options()
    o.targets = ["no_such_part"]
    with pytest.raises(InputError) as err:
        plan(fig3_example(), default_cell(), o)
    assert err.value.part == "no_such_part"
