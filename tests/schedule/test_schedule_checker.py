"""The independent checker: accepts valid hand-made schedules, rejects each broken rule."""

from __future__ import annotations

import dataclasses

import pytest

from planning_core.schedule import (
    Job,
    Schedule,
    ScheduledTask,
    ScheduleProblem,
    check_schedule,
    resource_name,
)

KIND = {1: "tool_change", 2: "pose_adjustment", 3: "disassembly"}


def problem(**kw: object) -> ScheduleProblem:
    jobs = [
        Job(step=0, part=10, name="lid", arm=0, disassembly_s=5.0),
        Job(step=1, part=11, name="screw_a", arm=1, disassembly_s=4.0, tool_change_s=3.0),
        Job(step=2, part=12, name="panel", arm=0, disassembly_s=6.0, pose_adjust_s=2.0),
        Job(step=3, part=13, name="screw_b", arm=1, disassembly_s=3.0, tool_change_s=2.0, pose_adjust_s=2.0),
    ]
    return ScheduleProblem(jobs=jobs, **kw)  # type: ignore[arg-type]


def task(p: ScheduleProblem, step: int, stage: int, start: float, end: float) -> ScheduledTask:
    job = next(j for j in p.jobs if j.step == step)
    return ScheduledTask(
        id=f"J{step}_S{stage}",
        job=step,
        part=job.part,
        name=job.name,
        stage=stage,  # type: ignore[arg-type]
        kind=KIND[stage],  # type: ignore[arg-type]
        resource=resource_name(stage, None if stage == 2 else job.arm),
        start_s=start,
        end_s=end,
    )


def schedule(tasks: list[ScheduledTask]) -> Schedule:
    return Schedule(
        tasks=tasks,
        makespan_s=max(t.end_s for t in tasks),
        solver_status="OPTIMAL",
        lower_bound_s=0.0,
        gap=0.0,
        solve_time_s=0.0,
        tool_changes=sum(t.stage == 1 for t in tasks),
        pose_adjustments=sum(t.stage == 2 for t in tasks),
    )


def valid_tasks(p: ScheduleProblem) -> list[ScheduledTask]:
    # Arm2's first tool change overlaps Arm1's disassembly (allowed: different arms).
    return [
        task(p, 0, 3, 0, 5),
        task(p, 1, 1, 0, 3),
        task(p, 1, 3, 5, 9),
        task(p, 2, 2, 9, 11),
        task(p, 2, 3, 11, 17),
        task(p, 3, 1, 11, 13),
        task(p, 3, 2, 17, 19),
        task(p, 3, 3, 19, 22),
    ]


def moved(
    tasks: list[ScheduledTask], tid: str, start: float, end: float | None = None
) -> list[ScheduledTask]:
    out = []
    for t in tasks:
        if t.id == tid:
            d = t.end_s - t.start_s
            t = dataclasses.replace(t, start_s=start, end_s=start + d if end is None else end)
        out.append(t)
    return out


def test_accepts_valid_schedule() -> None:
    p = problem()
    assert check_schedule(p, schedule(valid_tasks(p))) == []
    assert check_schedule(problem(ordered_setups=True), schedule(valid_tasks(p))) == []


def test_rejects_missing_task() -> None:
    p = problem()
    tasks = [t for t in valid_tasks(p) if t.id != "J1_S1"]
    errs = check_schedule(p, schedule(tasks))
    assert any("stage-1 task missing" in e for e in errs)


def test_rejects_task_the_job_does_not_have() -> None:
    p = problem()
    tasks = [*valid_tasks(p), task(p, 0, 1, 30, 31)]
    assert any("has no stage-1 work" in e for e in check_schedule(p, schedule(tasks)))
    tasks = [*valid_tasks(p), dataclasses.replace(task(p, 0, 3, 40, 45), job=7)]
    assert any("not in the problem" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_wrong_resource() -> None:
    p = problem()
    tasks = [dataclasses.replace(t, resource="Arm2_S3") if t.id == "J0_S3" else t for t in valid_tasks(p)]
    assert any("resource should be Arm1_S3" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_too_short_task() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J2_S3", 11, 16.5)
    assert any("lasts" in e and "required" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_negative_start() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J1_S1", -1.0)
    assert any("starts before 0" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_broken_intra_job_precedence() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J3_S1", 16.0)  # S1 ends at 18 > S2 start 17
    assert any("job 3:" in e and "must end before" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_same_resource_overlap() -> None:
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=2.0, tool_change_s=3.0),
            Job(step=1, part=1, name="b", arm=0, disassembly_s=2.0, tool_change_s=3.0),
        ]
    )
    tasks = [task(p, 0, 1, 0, 3), task(p, 1, 1, 1, 4), task(p, 0, 3, 4, 6), task(p, 1, 3, 6, 8)]
    assert any("overlap on one resource" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_pose_adjustment_during_disassembly() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J2_S2", 8.0)  # overlaps J1_S3 (5-9) on the other arm
    assert any("pose adjustment and disassembly overlap" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_tool_change_during_pose_adjustment() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J3_S1", 10.0)  # 10-12 overlaps J2_S2 (9-11)
    errs = check_schedule(p, schedule(tasks))
    assert any("tool change and pose adjustment overlap" in e for e in errs)


def test_rejects_tool_change_during_same_arm_disassembly() -> None:
    p = problem()
    tasks = moved(valid_tasks(p), "J1_S1", 2.0)  # 2-5 is fine; 6-9 would break precedence
    assert check_schedule(p, schedule(tasks)) == []
    p2 = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
            Job(step=1, part=1, name="b", arm=0, disassembly_s=2.0, tool_change_s=3.0),
        ]
    )
    tasks2 = [task(p2, 0, 3, 0, 5), task(p2, 1, 1, 1, 4), task(p2, 1, 3, 5, 7)]
    errs = check_schedule(p2, schedule(tasks2))
    assert any("tool change and disassembly of one arm overlap" in e for e in errs)


def test_rejects_disassembly_out_of_order() -> None:
    p = ScheduleProblem(
        jobs=[
            Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
            Job(step=1, part=1, name="b", arm=1, disassembly_s=4.0),
        ]
    )
    assert check_schedule(p, schedule([task(p, 0, 3, 0, 5), task(p, 1, 3, 5, 9)])) == []
    errs = check_schedule(p, schedule([task(p, 1, 3, 0, 4), task(p, 0, 3, 4, 9)]))
    assert any("disassembly out of order" in e for e in errs)


def test_parallel_s3_only_for_independent_pairs() -> None:
    jobs = [
        Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
        Job(step=1, part=1, name="b", arm=1, disassembly_s=5.0),
    ]
    serial = ScheduleProblem(jobs=jobs)
    par = ScheduleProblem(jobs=jobs, allow_parallel_s3=True, independent={(0, 1)})
    par_dep = ScheduleProblem(jobs=jobs, allow_parallel_s3=True, independent=set())
    tasks = [task(serial, 0, 3, 0, 5), task(serial, 1, 3, 0, 5)]
    assert check_schedule(par, schedule(tasks)) == []
    assert any("out of order" in e for e in check_schedule(serial, schedule(tasks)))
    assert any("out of order" in e for e in check_schedule(par_dep, schedule(tasks)))
    # an independent pair may overlap, not swap: the later step was planned with the earlier gone
    swapped = [task(serial, 0, 3, 3, 8), task(serial, 1, 3, 0, 5)]
    assert any("starts out of order" in e for e in check_schedule(par, schedule(swapped)))


def test_ordered_setups_rule() -> None:
    p = problem(ordered_setups=True)
    # J3_S1 at 3-5 is legal in the paper's model (no S2, no Arm2_S3 then) but precedes
    # J1_S3 (5-9), the previous disassembly of the same arm.
    tasks = moved(valid_tasks(p), "J3_S1", 3.0)
    assert check_schedule(problem(), schedule(tasks)) == []
    assert any("before the arm finished" in e for e in check_schedule(p, schedule(tasks)))


def test_rejects_wrong_makespan_and_counts() -> None:
    p = problem()
    s = schedule(valid_tasks(p))
    bad = dataclasses.replace(s, makespan_s=21.0, tool_changes=1, pose_adjustments=3)
    errs = check_schedule(p, bad)
    assert any("makespan" in e for e in errs)
    assert any("tool_changes" in e for e in errs)
    assert any("pose_adjustments" in e for e in errs)


@pytest.mark.parametrize("tid", ["J0_S3", "J2_S3", "J3_S3"])
def test_every_valid_task_matters(tid: str) -> None:
    p = problem()
    tasks = [t for t in valid_tasks(p) if t.id != tid]
    assert check_schedule(p, schedule(tasks)) != []


def test_ordered_setups_pose_adjustment_rule() -> None:
    jobs = [
        Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
        Job(step=1, part=1, name="b", arm=1, disassembly_s=4.0, pose_adjust_s=2.0),
    ]
    early = [
        task(ScheduleProblem(jobs=jobs), 1, 2, 0, 2),
        task(ScheduleProblem(jobs=jobs), 0, 3, 2, 7),
        task(ScheduleProblem(jobs=jobs), 1, 3, 7, 11),
    ]
    assert check_schedule(ScheduleProblem(jobs=jobs), schedule(early)) == []
    errs = check_schedule(ScheduleProblem(jobs=jobs, ordered_setups=True), schedule(early))
    assert any("pose adjustment" in e and "before" in e for e in errs)


def test_parallel_s3_across_a_pose_adjustment_is_refused() -> None:
    jobs = [
        Job(step=0, part=0, name="a", arm=0, disassembly_s=5.0),
        Job(step=1, part=1, name="b", arm=1, disassembly_s=5.0, pose_adjust_s=2.0),
    ]
    par = ScheduleProblem(jobs=jobs, allow_parallel_s3=True, independent={(0, 1)}, ordered_setups=False)
    ok = [task(par, 0, 3, 0, 5), task(par, 1, 2, 5, 7), task(par, 1, 3, 7, 12)]
    assert check_schedule(par, schedule(ok)) == []
    # job 1's S3 runs at the new pose while job 0 is still being taken apart at the old one:
    # the turn itself must wait for job 0, so the S2 starts too early
    early = [task(par, 0, 3, 3, 8), task(par, 1, 2, 0, 2), task(par, 1, 3, 2, 7)]
    errs = check_schedule(par, schedule(early))
    assert any("runs into the pose adjustment" in e for e in errs), errs
