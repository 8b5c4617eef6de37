"""Independent schedule checker, written from the constraint list (not from the CP model).

Rules (paper §IV-E, PLANNING.md §Scheduling), times in seconds:

1. every job has exactly its tasks: S3 always, S1 iff it has a tool change, S2 iff it
   has a pose adjustment; each on the right resource, with the right kind, part and
   name, starting at >= 0 and lasting at least the job's duration; no unknown tasks;
2. intra-job precedence S1 -> S2 -> S3;
3. one task at a time per resource;
4. no S2 overlaps any S3;
5. no S1 overlaps any S2;
6. S1 and S3 of the same arm never overlap;
7. S3 in removal order: each S3 ends before the next job's S3 starts; with
   ``allow_parallel_s3`` only pairs on the same arm, or not listed in ``independent``; the
   listed pairs may overlap but start in removal order;
8. with ``ordered_setups``: S1 after the previous S3 of its arm, S2 after every earlier S3;
9. the reported makespan is the largest end; the tool-change / pose-adjustment counts
   match the S1 / S2 tasks;
10. a supported removal's hold (stage 4, on the holding arm's S3) has the same start and end
    as its job's S3 and comes after the holding arm's tool change (stage 5, its S1); for rules
    3-6 a hold counts as a disassembly and stage 5 as a tool change;
12. with ``allow_parallel_s3``: a pose adjustment (S2) starts after every S3 of an earlier job
    ended and ends before every S3 of a later job starts (each S3 at its planned stage pose);
11. a re-fixture (stage 0: ``Operator`` when manual, ``Arm1+Arm2`` for a robot flip) is a
    barrier: every task of an earlier job ends before it starts, every other task of its job
    and of later jobs starts after it ends (so it overlaps nothing).

Plain loops over pairs of intervals: slow (quadratic) but obviously right.
"""

from __future__ import annotations

import itertools

from planning_core.schedule.model import (
    Job,
    Schedule,
    ScheduledTask,
    ScheduleProblem,
    refixture_resource,
    resource_name,
)

# Tolerance in seconds: the CP model works in whole milliseconds and rounds durations up,
# so a valid schedule never needs more than float noise here.
EPS = 1e-6

_KIND = {
    0: "refixture",
    1: "tool_change",
    2: "pose_adjustment",
    3: "disassembly",
    4: "hold",
    5: "tool_change",
}
_AS = {0: 0, 1: 1, 2: 2, 3: 3, 4: 3, 5: 1}  # the stage each task counts as in rules 3-6


def _overlap(a: ScheduledTask, b: ScheduledTask) -> bool:
    return a.start_s < b.end_s - EPS and b.start_s < a.end_s - EPS


def _label(t: ScheduledTask) -> str:
    return f"{t.id} ({t.resource} {t.start_s:.3f}-{t.end_s:.3f} s)"


def _expected(job: Job) -> dict[int, float]:
    out: dict[int, float] = {}
    if job.refixture_s is not None:
        out[0] = job.refixture_s
    if job.tool_change_s is not None:
        out[1] = job.tool_change_s
    if job.pose_adjust_s is not None:
        out[2] = job.pose_adjust_s
    out[3] = job.disassembly_s
    if job.holding_arm is not None:
        out[4] = job.disassembly_s
        if job.holding_tool_change_s is not None:
            out[5] = job.holding_tool_change_s
    return out


def _arm_of(resource: str) -> int | None:
    """0-based arm of an ``Arm{k}_S{p}`` resource, None for the external axis."""
    if resource.startswith("Arm") and "_S" in resource:
        return int(resource[3 : resource.index("_S")]) - 1
    return None


Tasks = dict[tuple[int, int], ScheduledTask]
"""The schedule's tasks by (job, stage)."""


def _index(problem: ScheduleProblem, schedule: Schedule, errors: list[str]) -> Tasks:
    """Tasks by (job, stage); a task of an unknown job or a second task of a stage is an error."""
    jobs = {j.step for j in problem.jobs}
    tasks: Tasks = {}
    for t in schedule.tasks:
        if t.job not in jobs:
            errors.append(f"{t.id}: job {t.job} is not in the problem")
        elif (t.job, t.stage) in tasks:
            errors.append(f"{t.id}: job {t.job} has two stage-{t.stage} tasks")
        else:
            tasks[(t.job, t.stage)] = t
    return tasks


def _rule1_tasks_of_each_job(problem: ScheduleProblem, tasks: Tasks) -> list[str]:
    """Presence, resources, kinds, parts, start >= 0 and durations."""
    errors: list[str] = []
    for job in problem.jobs:
        want = _expected(job)
        for stage in (0, 1, 2, 3, 4, 5):
            t = tasks.get((job.step, stage))
            if stage not in want:
                if t is not None:
                    errors.append(f"{t.id}: job {job.step} has no stage-{stage} work but a task is scheduled")
                continue
            if t is None:
                errors.append(f"job {job.step} ({job.name}): stage-{stage} task missing")
                continue
            arm = None if stage in (0, 2) else job.holding_arm if stage in (4, 5) else job.arm
            resource = refixture_resource(job.refixture_by) if stage == 0 else resource_name(stage, arm)
            if t.resource != resource:
                errors.append(f"{_label(t)}: resource should be {resource}")
            if t.kind != _KIND[stage]:
                errors.append(f"{_label(t)}: kind {t.kind!r}, expected {_KIND[stage]!r}")
            if t.part != job.part or t.name != job.name:
                errors.append(f"{_label(t)}: part {t.part} {t.name!r}, expected {job.part} {job.name!r}")
            if t.start_s < -EPS:
                errors.append(f"{_label(t)}: starts before 0")
            if t.end_s - t.start_s < want[stage] - EPS:
                errors.append(
                    f"{_label(t)}: lasts {t.end_s - t.start_s:.6f} s < required {want[stage]:.6f} s"
                )
    return errors


def _rule2_precedence_in_a_job(problem: ScheduleProblem, tasks: Tasks) -> list[str]:
    """S0 -> S1 -> S2 -> S3 within a job (rule 2), and the hold of a supported removal (rule 10)."""
    errors: list[str] = []
    for job in problem.jobs:
        present = [tasks[(job.step, p)] for p in (0, 1, 2, 3) if (job.step, p) in tasks]
        for a, b in itertools.pairwise(present):
            if a.end_s > b.start_s + EPS:
                errors.append(f"job {job.step}: {_label(a)} must end before {_label(b)} starts")
        hold, own_s3, s5 = (tasks.get((job.step, p)) for p in (4, 3, 5))
        if hold is not None and own_s3 is not None:
            if abs(hold.start_s - own_s3.start_s) > EPS or abs(hold.end_s - own_s3.end_s) > EPS:
                errors.append(f"job {job.step}: the hold {_label(hold)} must span {_label(own_s3)}")
            if s5 is not None and s5.end_s > hold.start_s + EPS:
                errors.append(f"job {job.step}: {_label(s5)} must end before the hold {_label(hold)} starts")
    return errors


def _rules3to6_exclusions(all_tasks: list[ScheduledTask]) -> list[str]:
    """One task per resource; no S2 with S3, no S1 with S2, no S1 and S3 of one arm at once."""
    errors: list[str] = []
    for a, b in itertools.combinations(all_tasks, 2):
        if not _overlap(a, b):
            continue
        stages = {_AS[a.stage], _AS[b.stage]}
        if a.resource == b.resource:
            errors.append(f"{_label(a)} and {_label(b)} overlap on one resource")
        elif stages == {2, 3}:
            errors.append(f"pose adjustment and disassembly overlap: {_label(a)}, {_label(b)}")
        elif stages == {1, 2}:
            errors.append(f"tool change and pose adjustment overlap: {_label(a)}, {_label(b)}")
        elif stages == {1, 3} and _arm_of(a.resource) == _arm_of(b.resource):
            errors.append(f"tool change and disassembly of one arm overlap: {_label(a)}, {_label(b)}")
    return errors


def _rule7_removal_order(problem: ScheduleProblem, tasks: Tasks) -> list[str]:
    """S3 in removal order (only dependent pairs, or pairs on one arm, with parallel S3)."""
    errors: list[str] = []
    s3 = [(j, tasks.get((j.step, 3))) for j in sorted(problem.jobs, key=lambda j: j.step)]
    for x, y in itertools.combinations(range(len(s3)), 2):
        (ja, ta), (jb, tb) = s3[x], s3[y]
        if ta is None or tb is None:
            continue
        if problem.allow_parallel_s3:
            if ja.arm != jb.arm and (ja.step, jb.step) in problem.independent:
                if ta.start_s > tb.start_s + EPS:
                    errors.append(
                        f"disassembly starts out of order: {_label(ta)} must start before {_label(tb)}"
                    )
                continue
        elif y != x + 1:
            continue  # serial order is transitive: consecutive pairs suffice
        if ta.end_s > tb.start_s + EPS:
            errors.append(f"disassembly out of order: {_label(ta)} must end before {_label(tb)} starts")
    return errors


def _rule8_ordered_setups(problem: ScheduleProblem, tasks: Tasks) -> list[str]:
    """With ``ordered_setups``: S1 after its arm's previous S3, S2 after every earlier S3."""
    errors: list[str] = []
    if not problem.ordered_setups:
        return errors
    ordered = sorted(problem.jobs, key=lambda j: j.step)
    for y, jb in enumerate(ordered):
        for x in range(y):
            ja = ordered[x]
            ta = tasks.get((ja.step, 3))
            if ta is None:
                continue
            t1 = tasks.get((jb.step, 1))
            if t1 is not None and ja.arm == jb.arm:
                later_same_arm = any(j.arm == jb.arm for j in ordered[x + 1 : y])
                if not later_same_arm and ta.end_s > t1.start_s + EPS:
                    errors.append(f"tool change {_label(t1)} before the arm finished {_label(ta)}")
            t2 = tasks.get((jb.step, 2))
            if t2 is not None and ta.end_s > t2.start_s + EPS:
                errors.append(f"pose adjustment {_label(t2)} before {_label(ta)} ended")
    return errors


def _rule9_reported_figures(schedule: Schedule, all_tasks: list[ScheduledTask]) -> list[str]:
    """Makespan = the last end; the tool-change / pose-adjustment counts match the tasks."""
    errors: list[str] = []
    if all_tasks:
        last = max(t.end_s for t in all_tasks)
        if abs(schedule.makespan_s - last) > EPS:
            errors.append(f"makespan {schedule.makespan_s:.6f} s, but the last task ends at {last:.6f} s")
    elif schedule.makespan_s != 0:
        errors.append("makespan of an empty schedule must be 0")
    n1 = sum(1 for t in all_tasks if t.stage in (1, 5))
    n2 = sum(1 for t in all_tasks if t.stage == 2)
    if schedule.tool_changes != n1:
        errors.append(f"tool_changes = {schedule.tool_changes}, but {n1} tool-change tasks")
    if schedule.pose_adjustments != n2:
        errors.append(f"pose_adjustments = {schedule.pose_adjustments}, but {n2} pose-adjustment tasks")
    return errors


def _rule12_pose_barriers(problem: ScheduleProblem, tasks: Tasks) -> list[str]:
    """With parallel S3: no disassembly runs across a pose adjustment of the stage."""
    errors: list[str] = []
    if not problem.allow_parallel_s3:
        return errors
    for job in problem.jobs:
        s2 = tasks.get((job.step, 2))
        if s2 is None:
            continue
        for other in problem.jobs:
            s3 = tasks.get((other.step, 3))
            if s3 is None or other.step == job.step:
                continue
            if other.step < job.step and s3.end_s > s2.start_s + EPS:
                errors.append(f"{_label(s3)} of an earlier job runs into the pose adjustment {_label(s2)}")
            if other.step > job.step and s3.start_s < s2.end_s - EPS:
                errors.append(
                    f"{_label(s3)} of a later job starts before the pose adjustment {_label(s2)} ended"
                )
    return errors


def _rule11_refixture_barriers(all_tasks: list[ScheduledTask]) -> list[str]:
    """Nothing of an earlier job runs into a re-fixture, nothing later starts before it ends."""
    errors: list[str] = []
    for r in (t for t in all_tasks if t.stage == 0):
        for t in all_tasks:
            if t is r:
                continue
            if t.job < r.job and t.end_s > r.start_s + EPS:
                errors.append(f"{_label(t)} of an earlier job runs into the re-fixture {_label(r)}")
            if t.job >= r.job and t.start_s < r.end_s - EPS:
                errors.append(f"{_label(t)} starts before the re-fixture {_label(r)} ended")
    return errors


def check_schedule(problem: ScheduleProblem, schedule: Schedule) -> list[str]:
    """Human-readable violations of ``schedule`` for ``problem``; ``[]`` means valid (rules:
    module docstring)."""
    errors: list[str] = []
    tasks = _index(problem, schedule, errors)
    all_tasks = list(tasks.values())
    errors += _rule1_tasks_of_each_job(problem, tasks)
    errors += _rule2_precedence_in_a_job(problem, tasks)
    errors += _rules3to6_exclusions(all_tasks)
    errors += _rule7_removal_order(problem, tasks)
    errors += _rule8_ordered_setups(problem, tasks)
    errors += _rule11_refixture_barriers(all_tasks)
    errors += _rule12_pose_barriers(problem, tasks)
    errors += _rule9_reported_figures(schedule, all_tasks)
    return errors
