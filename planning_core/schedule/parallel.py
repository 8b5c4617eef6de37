"""Parallel S3 made safe: solve, check every overlap as placed, forbid the colliding ones, again.

The CP model may overlap the disassemblies of two steps on different arms when the pair is in
``ScheduleProblem.independent`` (parts that do not interact). Whether the two *motions*
collide depends on how they are placed in time, which only the solve decides, so the check
is lazy: every pair that overlaps in the schedule is tested at its scheduled offset by
``collides(a, b, offset_s)`` (True / False / None: undecided); pairs that are not clearly free
leave ``independent`` and the problem is solved again, until every overlap is free. Each
round removes at least one pair, so it ends; after ``max_rounds``, or once the solves have
taken ``time_budget_s`` of wall clock (the schedule level's own limit, so a job's cost stays
what its options say), the plan falls back to serial S3 (one more solve). Verdicts are cached
per (pair, offset in ms).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from planning_core.schedule.model import Schedule, ScheduleProblem

__all__ = ["ParallelReport", "overlapping_pairs", "verified_parallel"]

Collides = Callable[[int, int, float], bool | None]
"""``collides(step_a, step_b, offset_s)``: do the two motions collide, b starting offset_s
seconds after a (None: could not be decided)?"""


@dataclass
class ParallelReport:
    candidates: int  # independent pairs before the checks
    refused: set[tuple[int, int]]  # made serial: collided (or undecided) as placed
    rounds: int
    overlapping: list[tuple[int, int]]  # pairs that overlap in the final schedule
    fell_back: bool = False  # max_rounds or the time budget reached: serial S3
    solve_s: float = 0.0  # wall clock of the solves


def overlapping_pairs(problem: ScheduleProblem, schedule: Schedule) -> list[tuple[int, int]]:
    """Independent pairs (a < b) whose S3 tasks overlap in ``schedule``, with a's start first."""
    s3 = {t.job: t for t in schedule.tasks if t.stage == 3}
    out = []
    for a, b in sorted(problem.independent):
        ta, tb = s3.get(a), s3.get(b)
        if ta is not None and tb is not None and ta.start_s < tb.end_s and tb.start_s < ta.end_s:
            out.append((a, b))
    return out


def verified_parallel(
    problem: ScheduleProblem,
    solve: Callable[[ScheduleProblem], Schedule],
    collides: Collides,
    max_rounds: int = 25,
    time_budget_s: float | None = None,
) -> tuple[ScheduleProblem, Schedule, ParallelReport]:
    """(the problem as finally solved, its schedule, what was checked); see the module doc."""
    problem = replace(problem, independent=set(problem.independent))
    report = ParallelReport(candidates=len(problem.independent), refused=set(), rounds=0, overlapping=[])
    verdicts: dict[tuple[int, int, int], bool | None] = {}

    def timed(p: ScheduleProblem) -> Schedule:
        t0 = time.perf_counter()
        out = solve(p)
        report.solve_s += time.perf_counter() - t0
        return out

    schedule = timed(problem)
    while True:
        report.rounds += 1
        s3 = {t.job: t for t in schedule.tasks if t.stage == 3}
        bad = set()
        for a, b in overlapping_pairs(problem, schedule):
            offset = s3[b].start_s - s3[a].start_s
            key = (a, b, round(1000.0 * offset))
            if key not in verdicts:
                verdicts[key] = collides(a, b, offset)
            if verdicts[key] is not False:
                bad.add((a, b))
        if not bad:
            break
        report.refused |= bad
        if report.rounds >= max_rounds or (time_budget_s is not None and report.solve_s >= time_budget_s):
            problem = replace(problem, allow_parallel_s3=False, independent=set())
            schedule = timed(problem)
            report.fell_back = True
            break
        problem.independent -= bad
        schedule = timed(problem)
    report.overlapping = overlapping_pairs(problem, schedule) if problem.allow_parallel_s3 else []
    return problem, schedule, report
