"""verified_parallel: solve, check the overlaps as placed, forbid the colliding ones, again."""

from __future__ import annotations

import pytest

from planning_core.schedule import Job, ScheduleProblem, check_schedule, solve
from planning_core.schedule.parallel import overlapping_pairs, verified_parallel


def _problem() -> ScheduleProblem:
    # arms alternate; every cross-arm pair may overlap as far as the parts go
    jobs = [Job(step=k, part=k, name=f"p{k}", arm=k % 2, disassembly_s=10.0) for k in range(4)]
    pairs = {(a, b) for a in range(4) for b in range(a + 1, 4) if a % 2 != b % 2}
    return ScheduleProblem(jobs=jobs, allow_parallel_s3=True, independent=pairs, time_limit_s=5.0)


def test_free_motions_keep_every_overlap() -> None:
    calls: list[tuple[int, int, float]] = []

    def never(a: int, b: int, offset: float) -> bool | None:
        calls.append((a, b, offset))
        return False

    problem, schedule, report = verified_parallel(_problem(), solve, never)
    assert check_schedule(problem, schedule) == []
    assert schedule.makespan_s == pytest.approx(20.0)  # two arms, two removals each, side by side
    assert report.rounds == 1 and not report.refused and report.overlapping
    assert {(a, b) for a, b, _ in calls} == set(report.overlapping)


def test_colliding_pairs_are_made_serial_and_the_rest_is_rechecked() -> None:
    seen: list[tuple[int, int, float]] = []

    def only_0_3_free(a: int, b: int, offset: float) -> bool | None:
        seen.append((a, b, offset))
        return None if (a, b) == (1, 2) else (a, b) != (0, 3)  # (1, 2) undecided: also refused

    problem, schedule, report = verified_parallel(_problem(), solve, only_0_3_free)
    assert check_schedule(problem, schedule) == []
    assert set(overlapping_pairs(problem, schedule)) <= {(0, 3)}
    assert report.refused and (0, 3) not in report.refused
    assert all(p not in problem.independent for p in report.refused)
    assert schedule.makespan_s <= solve(ScheduleProblem(jobs=problem.jobs)).makespan_s + 1e-9
    # every overlap of the final schedule was checked at its own offset
    s3 = {t.job: t for t in schedule.tasks if t.stage == 3}
    for a, b in report.overlapping:
        assert (a, b, s3[b].start_s - s3[a].start_s) in seen


def test_gives_up_to_serial_after_max_rounds() -> None:
    problem, schedule, report = verified_parallel(_problem(), solve, lambda a, b, o: True, max_rounds=1)
    assert report.fell_back and not problem.allow_parallel_s3
    assert check_schedule(problem, schedule) == []
    assert schedule.makespan_s == pytest.approx(40.0)
    assert report.overlapping == []


def test_gives_up_to_serial_when_the_time_budget_is_spent() -> None:
    problem, schedule, report = verified_parallel(_problem(), solve, lambda a, b, o: True, time_budget_s=0.0)
    assert report.fell_back and report.rounds == 1 and not problem.allow_parallel_s3
    assert report.solve_s > 0.0
    assert check_schedule(problem, schedule) == []
