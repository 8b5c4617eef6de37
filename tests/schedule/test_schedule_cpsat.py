"""CP-SAT schedules: optimality on realistic synthetic sizes, the checker on every result."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planning_core.errors import InputError
from planning_core.schedule import (
    Job,
    ScheduleProblem,
    check_schedule,
    solve,
    solve_detailed,
    synthetic_problem,
)
from planning_core.schedule.cpsat import to_ms


def serial_lower_bound(p: ScheduleProblem) -> float:
    return sum(j.disassembly_s + (j.pose_adjust_s or 0.0) for j in p.jobs)


@pytest.mark.parametrize("n_jobs", [74, 133])
@pytest.mark.parametrize("ordered", [False, True])
def test_optimal_on_realistic_sizes(n_jobs: int, ordered: bool) -> None:
    p = synthetic_problem(n_jobs, np.random.default_rng(n_jobs), time_limit_s=10.0)
    p.ordered_setups = ordered
    p.second_pass_time_limit_s = 1.0
    s, report = solve_detailed(p)
    assert s.solver_status == "OPTIMAL"
    assert report.first_time_s < p.time_limit_s
    assert check_schedule(p, s) == []
    assert s.makespan_s >= serial_lower_bound(p) - 1e-9
    assert s.makespan_s == pytest.approx(s.lower_bound_s, abs=1e-9)
    assert s.gap == pytest.approx(0.0, abs=1e-12)
    assert s.tool_changes == sum(j.tool_change_s is not None for j in p.jobs)
    assert s.pose_adjustments == sum(j.pose_adjust_s is not None for j in p.jobs)
    assert s.second_pass_status in ("OPTIMAL", "FEASIBLE")
    assert report.sum_starts_second_ms is not None and report.sum_starts_first_ms is not None
    assert report.sum_starts_second_ms <= report.sum_starts_first_ms


def test_ordered_setups_never_shorter_than_paper_model() -> None:
    p = synthetic_problem(40, np.random.default_rng(5))
    p.second_pass_time_limit_s = 0.5
    free = solve(p)
    ordered = solve(dataclasses.replace(p, ordered_setups=True))
    assert ordered.makespan_s >= free.makespan_s - 1e-9


def test_tool_change_hidden_behind_other_arm_and_earliest_start() -> None:
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
            Job(step=1, part=1, name="b", arm=1, disassembly_s=4.0, tool_change_s=3.0),
        ]
    )
    s = solve(p)
    by_id = {t.id: t for t in s.tasks}
    assert s.makespan_s == pytest.approx(9.0)
    # Any start in [0, 2] is makespan-optimal for the tool change; the earliest is 0.
    assert by_id["J1_S1"].start_s == pytest.approx(0.0)
    assert by_id["J1_S3"].start_s == pytest.approx(5.0)
    assert check_schedule(p, s) == []


def test_same_arm_tool_change_is_exposed() -> None:
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
            Job(step=1, part=1, name="b", arm=0, disassembly_s=4.0, tool_change_s=3.0),
        ],
        ordered_setups=True,
    )
    s = solve(p)
    assert s.makespan_s == pytest.approx(12.0)
    assert check_schedule(p, s) == []


@pytest.mark.parametrize("ordered", [False, True])
def test_parallel_s3_never_longer_and_uses_independence(ordered: bool) -> None:
    # The paper's model with parallel S3 rarely proves optimality quickly: a short limit
    # is enough for the property (the serial optimum is a feasible parallel schedule).
    base = synthetic_problem(60, np.random.default_rng(3), independent_share=0.6, time_limit_s=3.0)
    base.second_pass_time_limit_s = 0.5
    base.ordered_setups = ordered
    serial = solve(base)
    par_problem = dataclasses.replace(base, allow_parallel_s3=True)
    par = solve(par_problem)
    assert check_schedule(base, serial) == []
    assert check_schedule(par_problem, par) == []
    assert par.makespan_s <= serial.makespan_s + 1e-9

    two = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=10.0),
            Job(step=1, part=1, name="b", arm=1, disassembly_s=10.0),
        ],
        allow_parallel_s3=True,
        independent={(0, 1)},
    )
    assert solve(two).makespan_s == pytest.approx(10.0)
    # a longer first job: the second may overlap it but never start before it
    late = dataclasses.replace(two, jobs=[dataclasses.replace(two.jobs[0], tool_change_s=5.0), two.jobs[1]])
    by = {t.id: t for t in solve(late).tasks}
    assert by["J1_S3"].start_s >= by["J0_S3"].start_s - 1e-9
    assert solve(dataclasses.replace(two, independent=set())).makespan_s == pytest.approx(20.0)
    assert solve(dataclasses.replace(two, allow_parallel_s3=False)).makespan_s == pytest.approx(20.0)


def test_durations_rounded_up_to_milliseconds() -> None:
    assert to_ms(2.0) == 2000
    assert to_ms(0.0015) == 2
    assert to_ms(3.0001) == 3001
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=1.0004, pose_adjust_s=2.0),
            Job(step=1, part=1, name="b", arm=1, disassembly_s=0.0015, tool_change_s=0.3333),
        ]
    )
    s = solve(p)
    assert check_schedule(p, s) == []
    for t in s.tasks:
        assert t.end_s - t.start_s >= {1: 0.3333, 2: 2.0, 3: 0.0}[t.stage]


def test_empty_problem() -> None:
    s = solve(ScheduleProblem(jobs=[]))
    assert s.tasks == [] and s.makespan_s == 0.0 and s.solver_status == "OPTIMAL"


def test_bad_problems_are_input_errors() -> None:
    job = Job(step=0, part=0, name="a", arm=0, disassembly_s=1.0)
    with pytest.raises(InputError):
        solve(ScheduleProblem(jobs=[dataclasses.replace(job, arm=2)]))
    with pytest.raises(InputError):
        solve(ScheduleProblem(jobs=[dataclasses.replace(job, disassembly_s=-1.0)]))
    with pytest.raises(InputError):
        solve(ScheduleProblem(jobs=[job, job]))
    with pytest.raises(InputError):
        solve(ScheduleProblem(jobs=[dataclasses.replace(job, tool_change_s=float("nan"))]))


def test_same_problem_same_schedule() -> None:
    p = synthetic_problem(74, np.random.default_rng(11))
    p.ordered_setups = True
    a, ra = solve_detailed(p)
    b, rb = solve_detailed(p)
    assert ra.reproducible and rb.reproducible
    assert a.tasks == b.tasks


def test_parallel_s3_keeps_each_disassembly_at_its_stage_pose() -> None:
    """Job 1 turns the stage (S2): job 0 must not run after the turn and job 2 (other arm,
    independent of jobs 0 and 1) not before it, though as pairs all could overlap."""
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=10.0),
            Job(step=1, part=1, name="b", arm=0, disassembly_s=4.0, pose_adjust_s=2.0),
            Job(step=2, part=2, name="c", arm=1, disassembly_s=10.0),
        ],
        allow_parallel_s3=True,
        independent={(0, 2), (1, 2)},
        ordered_setups=False,
    )
    s = solve(p)
    assert check_schedule(p, s) == []
    by = {t.id: t for t in s.tasks}
    assert by["J1_S2"].start_s >= by["J0_S3"].end_s - 1e-9
    assert by["J2_S3"].start_s >= by["J1_S2"].end_s - 1e-9
    assert s.makespan_s == pytest.approx(10.0 + 2.0 + 10.0)
    # without the turn, job 2 runs beside job 1 (not before it: pairs start in removal order)
    flat = dataclasses.replace(p, jobs=[dataclasses.replace(j, pose_adjust_s=None) for j in p.jobs])
    assert solve(flat).makespan_s == pytest.approx(20.0)
