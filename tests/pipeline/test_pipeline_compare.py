"""Like-for-like comparison (planning_core.compare): schedules over the common removals."""

from __future__ import annotations

import pytest

from planning_core.cell import default_cell
from planning_core.compare import _restricted, compare_plans, station_changes
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.samples import fig3_example

OPTIONS = {"sequence": {"population": 16, "generations": 6}, "task": {"population": 12, "generations": 5}}


@pytest.fixture(scope="module")
def fig3_plan():  # type: ignore[no-untyped-def]
    p = plan(fig3_example(), default_cell(), PlanOptions.model_validate({**OPTIONS, "seed": 2}))
    assert p.status == "succeeded" and p.schedule is not None
    return p


def test_restricted_schedule_drops_the_other_removals_only(fig3_plan) -> None:  # type: ignore[no-untyped-def]
    planned = fig3_plan.planned_imported_parts()
    keep = set(planned[:-1])  # the last removal "not planned in the other run"
    before = fig3_plan.to_json()["schedule"]
    view = _restricted(fig3_plan, keep)
    sched = view.schedule
    assert sched is not None
    s3_parts = {t.part for t in sched.tasks if t.stage == 3}
    assert s3_parts == keep
    assert sched.makespan_s < fig3_plan.schedule.makespan_s
    # the original plan is untouched
    assert fig3_plan.to_json()["schedule"] == before


def test_identical_runs_cut_nothing(fig3_plan) -> None:  # type: ignore[no-untyped-def]
    c = compare_plans(fig3_plan, fig3_plan)
    assert c.common == len(fig3_plan.planned_imported_parts())
    assert c.cut["makespan"] == pytest.approx(0.0) and c.cut_full["makespan"] == pytest.approx(0.0)
    assert c.like_for_like["with_stage"].makespan_s == fig3_plan.schedule.makespan_s


def test_station_changes_are_the_motion_levels_station_visits(fig3_plan) -> None:  # type: ignore[no-untyped-def]
    motion = fig3_plan.motion
    assert all(t.planned for t in motion.tasks)
    # the motion level's own record: a change that is not only a bit / socket swap
    at_station = sum(1 for c in motion.tool_changes if c.duration_s > c.fitting_s + 1e-9)
    assert at_station > 0
    assert station_changes(fig3_plan) == at_station <= fig3_plan.schedule.tool_changes
    c = compare_plans(fig3_plan, fig3_plan)
    assert c.with_stage.station_changes == at_station and c.cut["station_changes"] == pytest.approx(0.0)
