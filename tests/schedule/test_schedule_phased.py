"""Manual re-fixtures in the schedule: barrier tasks, per-pose solves, the checker's rule 10."""

from __future__ import annotations

import dataclasses

import numpy as np

from planning_core.schedule import check_schedule, solve
from planning_core.schedule.build import synthetic_problem
from planning_core.schedule.phased import solve_phased, split_at_refixtures


def _with_refixtures(seed: int, n: int = 24, at: tuple[int, ...] = (8, 17), secs: float = 45.0):
    p = synthetic_problem(n, np.random.default_rng(seed), s1_share=0.3, s2_share=0.3)
    p.time_limit_s = 5.0
    p.ordered_setups = True
    p.jobs = [dataclasses.replace(j, refixture_s=secs if j.step in at else None) for j in p.jobs]
    return p


def test_refixture_is_a_manual_barrier_and_the_schedule_passes_the_checker() -> None:
    p = _with_refixtures(3)
    sched = solve_phased(p)
    assert check_schedule(p, sched) == []
    refix = [t for t in sched.tasks if t.kind == "refixture"]
    assert [t.job for t in refix] == [8, 17]
    assert all(t.resource == "Operator" and t.stage == 0 for t in refix)
    doc = sched.to_json()
    assert sum(1 for t in doc["tasks"] if t["manual"]) == 2
    for r in refix:
        assert abs((r.end_s - r.start_s) - 45.0) < 1e-9
        for t in sched.tasks:
            if t is r:
                continue
            if t.job < r.job:
                assert t.end_s <= r.start_s + 1e-9
            else:
                assert t.start_s >= r.end_s - 1e-9


def test_makespan_is_the_sum_of_the_poses_optima_plus_the_refixtures() -> None:
    p = _with_refixtures(5)
    sched = solve_phased(p)
    parts = split_at_refixtures(p)
    assert len(parts) == 3
    expected = sum(solve(part).makespan_s for part in parts) + 2 * 45.0
    assert abs(sched.makespan_s - expected) < 1e-6
    assert sched.solver_status == "OPTIMAL"
    assert sched.tool_changes == sum(1 for t in sched.tasks if t.stage == 1)


def test_checker_rejects_work_during_a_refixture() -> None:
    p = _with_refixtures(7)
    sched = solve_phased(p)
    r = next(t for t in sched.tasks if t.kind == "refixture")
    later = next(t for t in sched.tasks if t.job > r.job and t.stage == 3)
    moved = dataclasses.replace(
        later, start_s=r.start_s + 1.0, end_s=r.start_s + 1.0 + later.end_s - later.start_s
    )
    broken = dataclasses.replace(sched, tasks=[moved if t is later else t for t in sched.tasks])
    errors = check_schedule(p, broken)
    assert any("before the re-fixture" in e for e in errors), errors
    # a missing re-fixture task is reported too
    dropped = dataclasses.replace(sched, tasks=[t for t in sched.tasks if t is not r])
    assert any("stage-0 task missing" in e for e in check_schedule(p, dropped))


def test_without_refixtures_the_ordinary_solve_is_used() -> None:
    p = synthetic_problem(12, np.random.default_rng(1))
    p.time_limit_s = 5.0
    a, b = solve_phased(p), solve(p)
    assert a.makespan_s == b.makespan_s and not any(t.kind == "refixture" for t in a.tasks)
