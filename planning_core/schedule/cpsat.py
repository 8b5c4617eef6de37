"""CP-SAT model of the paper's schedule (§IV-E, PLANNING.md §Scheduling).

Time is integer **milliseconds** inside the model: every duration is rounded *up* (after
removing float noise below 1 ns), so a schedule feasible in milliseconds is feasible for
the real durations; the result is reported in seconds (ms / 1000).

Model, for jobs ``i`` in removal order with arm ``a(i)``:

* intra-job precedence S1 -> S2 -> S3 (absent stages are skipped);
* one no-overlap per arm ``a`` over ``{S1 of a} ∪ {all S2} ∪ {S3 of a}``. Together these
  are exactly: no S2 overlaps any S3; no S1 overlaps any S2; S1 and S3 of the same arm
  are mutually exclusive; each resource (Arm{k}_S1, ExternalAxis_S2, Arm{k}_S3) runs one
  task at a time. S1 of one arm may overlap S1 or S3 of another;
* all S3 serialised in removal order: ``end(S3_i) <= start(S3_{i+1})``. With
  ``allow_parallel_s3``, S3 of different arms may overlap for pairs in ``independent``
  (still starting in removal order); every other pair stays ordered (each arm's own S3
  always serial and in order);
* with ``allow_parallel_s3``, a pose adjustment is a barrier: every earlier S3 ends before
  it starts, every later S3 starts after it ends (each S3 runs at the stage pose its motion
  was planned at);
* optional ``ordered_setups`` (ours, off by default; see ``ScheduleProblem``);
* objective: minimise the makespan (largest end). Second pass: the makespan fixed at the
  first pass's value, minimise the sum of all starts (earliest-start schedule) with its
  own time limit, hinted with the first solution and with start windows derived from
  the fixed makespan; its result replaces the first only if it found a solution.

Redundant constraints (same solutions, better propagation): in serial mode a global
no-overlap over all S2 and S3 and ``makespan >= sum(S2) + sum(S3)``.

Hints: the first pass starts from the better of two feasible heuristic schedules (a list
schedule, and for the paper's model a packing that hides tool changes behind the other
arm's work, which usually reaches ``sum(S2) + sum(S3)`` and so is provably optimal at
once); its makespan is the horizon of every domain. Both passes are reproducible unless
the wall clock stops them (see :func:`_solver`).
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from ortools.sat.python import cp_model

from planning_core.errors import InputError, LevelFailure
from planning_core.schedule.model import (
    Job,
    Schedule,
    ScheduledTask,
    ScheduleProblem,
    TaskKind,
    resource_name,
)

log = logging.getLogger(__name__)

KINDS: dict[int, TaskKind] = {
    1: "tool_change",
    2: "pose_adjustment",
    3: "disassembly",
    4: "hold",
    5: "tool_change",
}


def to_ms(seconds: float) -> int:
    """Duration in integer milliseconds, rounded up (float noise below 1 ns ignored)."""
    return max(0, math.ceil(round(seconds * 1000.0, 6)))


def task_id(step: int, stage: int) -> str:
    return f"J{step}_S{stage}"


@dataclass
class SolveReport:
    """Figures of both passes (times in seconds of wall clock)."""

    first_status: str
    first_time_s: float
    makespan_ms: int | None
    bound_ms: float
    second_status: str | None = None
    second_time_s: float = 0.0
    sum_starts_first_ms: int | None = None
    sum_starts_second_ms: int | None = None
    reproducible: bool = True  # False when a wall-clock cap, not the deterministic limit, stopped a pass
    notes: list[str] = field(default_factory=list)


@dataclass
class _Task:
    job: int  # index into problem.jobs
    stage: int
    arm: int | None
    dur: int  # ms


@dataclass
class _Model:
    model: cp_model.CpModel
    tasks: list[_Task]
    starts: list[cp_model.IntVar]
    makespan: cp_model.IntVar
    by_job: dict[tuple[int, int], int]  # (job index, stage) -> task index


def _validate(problem: ScheduleProblem) -> None:
    steps = [j.step for j in problem.jobs]
    if any(b <= a for a, b in itertools.pairwise(steps)):
        raise InputError("Schedule jobs must be in strictly increasing step order.", field="jobs")
    for j in problem.jobs:
        if not 0 <= j.arm < problem.n_arms:
            raise InputError(f"Job of step {j.step} names arm {j.arm}.", field="arm", part=j.name)
        for name, d in (
            ("disassembly_s", j.disassembly_s),
            ("tool_change_s", j.tool_change_s),
            ("pose_adjust_s", j.pose_adjust_s),
        ):
            if d is not None and not (math.isfinite(d) and d >= 0):
                raise InputError(f"Job of step {j.step}: {name} = {d!r} s.", field=name, part=j.name)
    if problem.time_limit_s <= 0 or problem.second_pass_time_limit_s < 0:
        raise InputError("Scheduling time limits must be positive.", field="time_limit_s")


def _tasks(jobs: list[Job]) -> list[_Task]:
    out: list[_Task] = []
    for i, j in enumerate(jobs):
        if j.tool_change_s is not None:
            out.append(_Task(i, 1, j.arm, to_ms(j.tool_change_s)))
        if j.pose_adjust_s is not None:
            out.append(_Task(i, 2, None, to_ms(j.pose_adjust_s)))
        out.append(_Task(i, 3, j.arm, to_ms(j.disassembly_s)))
        if j.holding_arm is not None:
            # supported removal: the holding arm's tool change, then its hold spanning the S3
            if j.holding_tool_change_s is not None:
                out.append(_Task(i, 5, j.holding_arm, to_ms(j.holding_tool_change_s)))
            out.append(_Task(i, 4, j.holding_arm, to_ms(j.disassembly_s)))
    return out


def s3_order_pairs(problem: ScheduleProblem) -> list[tuple[int, int]]:
    """Job-index pairs (i, j), i < j, whose S3 must be ordered i before j (reduced).

    Serial mode: consecutive jobs. Parallel mode: same-arm pairs and cross-arm pairs not
    declared independent, minus the pairs implied through an intermediate job.
    """
    jobs = problem.jobs
    n = len(jobs)
    if not problem.allow_parallel_s3:
        return [(i, i + 1) for i in range(n - 1)]
    arms = np.array([j.arm for j in jobs])
    steps = [j.step for j in jobs]
    need = np.triu(np.ones((n, n), dtype=bool), 1)
    for i in range(n):
        for k in range(i + 1, n):
            if arms[i] != arms[k] and (steps[i], steps[k]) in problem.independent:
                need[i, k] = False
    e = need.astype(np.int32)
    implied = (e @ e) > 0
    reduced = need & ~implied
    return [(int(i), int(k)) for i, k in zip(*np.nonzero(reduced), strict=True)]


def _build(problem: ScheduleProblem, horizon: int, windows: list[tuple[int, int]] | None) -> _Model:
    m = cp_model.CpModel()
    tasks = _tasks(problem.jobs)
    starts: list[cp_model.IntVar] = []
    intervals: list[cp_model.IntervalVar] = []
    by_job: dict[tuple[int, int], int] = {}
    for t_idx, t in enumerate(tasks):
        lo, hi = (0, horizon - t.dur) if windows is None else windows[t_idx]
        s = m.new_int_var(lo, max(lo, hi), f"s_{t.job}_{t.stage}")
        starts.append(s)
        intervals.append(m.new_fixed_size_interval_var(s, t.dur, f"i_{t.job}_{t.stage}"))
        by_job[(t.job, t.stage)] = t_idx

    def end(t_idx: int) -> cp_model.LinearExpr:
        return starts[t_idx] + tasks[t_idx].dur

    # Intra-job precedence S1 -> S2 -> S3 over the stages the job has; a hold runs with the
    # S3 (same start, same length) after the holding arm's own tool change.
    for i in range(len(problem.jobs)):
        chain = [by_job[(i, p)] for p in (1, 2, 3) if (i, p) in by_job]
        for a, b in itertools.pairwise(chain):
            m.add(end(a) <= starts[b])
        if (i, 4) in by_job:
            m.add(starts[by_job[(i, 4)]] == starts[by_job[(i, 3)]])
            if (i, 5) in by_job:
                m.add(end(by_job[(i, 5)]) <= starts[by_job[(i, 4)]])
    s2 = [k for k, t in enumerate(tasks) if t.stage == 2]
    for arm in range(problem.n_arms):
        group = [k for k, t in enumerate(tasks) if t.arm == arm] + s2
        if len(group) > 1:
            m.add_no_overlap([intervals[k] for k in group])
    s3_of = [by_job[(i, 3)] for i in range(len(problem.jobs))]
    for i, k in s3_order_pairs(problem):
        m.add(end(s3_of[i]) <= starts[s3_of[k]])
    if problem.allow_parallel_s3:
        # an independent pair may overlap but starts in removal order: each motion was planned
        # with the earlier parts gone, and only overlaps are checked against the other's motion
        step_job = {j.step: i for i, j in enumerate(problem.jobs)}
        for a, b in problem.independent:
            if a in step_job and b in step_job:
                m.add(starts[s3_of[step_job[a]]] <= starts[s3_of[step_job[b]]])
    if problem.ordered_setups:
        _add_ordered_setups(problem, m, tasks, starts, by_job, s3_of)
    if problem.allow_parallel_s3:
        # the stage pose each disassembly was planned at: a pose adjustment is a barrier between
        # the S3 before it and those after it (serial S3 imply this through their order)
        for i in range(len(problem.jobs)):
            if (i, 2) in by_job:
                pose = by_job[(i, 2)]
                for h in range(i):
                    m.add(end(s3_of[h]) <= starts[pose])
                for k in range(i + 1, len(problem.jobs)):
                    m.add(end(pose) <= starts[s3_of[k]])
    makespan = m.new_int_var(0, horizon, "makespan")
    for k in s3_of:
        m.add(makespan >= end(k))
    if not problem.allow_parallel_s3:
        m.add_no_overlap([intervals[k] for k, t in enumerate(tasks) if t.stage in (2, 3)])
        m.add(makespan >= sum(t.dur for t in tasks if t.stage in (2, 3)))
    return _Model(m, tasks, starts, makespan, by_job)


def _add_ordered_setups(
    problem: ScheduleProblem,
    m: cp_model.CpModel,
    tasks: list[_Task],
    starts: list[cp_model.IntVar],
    by_job: dict[tuple[int, int], int],
    s3_of: list[int],
) -> None:
    """S1 after the previous S3 of its arm; S2 after every earlier S3 (ours, optional)."""
    last_on_arm: dict[int, int] = {}
    for i, j in enumerate(problem.jobs):
        if (i, 1) in by_job and j.arm in last_on_arm:
            prev = s3_of[last_on_arm[j.arm]]
            m.add(starts[prev] + tasks[prev].dur <= starts[by_job[(i, 1)]])
        if (i, 5) in by_job and j.holding_arm in last_on_arm:
            prev = s3_of[last_on_arm[j.holding_arm]]
            m.add(starts[prev] + tasks[prev].dur <= starts[by_job[(i, 5)]])
        if (i, 2) in by_job:
            # Serial S3: the previous job's S3 ends last among the earlier ones.
            earlier = range(i) if problem.allow_parallel_s3 else range(max(0, i - 1), i)
            for h in earlier:
                prev = s3_of[h]
                m.add(starts[prev] + tasks[prev].dur <= starts[by_job[(i, 2)]])
        last_on_arm[j.arm] = i
        if j.holding_arm is not None:
            last_on_arm[j.holding_arm] = i  # the hold ends with this job's S3


def _packing_hint(problem: ScheduleProblem, tasks: list[_Task]) -> list[int]:
    """A feasible serial schedule for the paper's model (``ordered_setups`` off), as a hint.

    S2 tasks of jobs without S1 first, back to back (the model lets them run any time
    before their S3); then the S3 chain without gaps, with the S2 of a job that also has
    an S1 right before its S3; each S1 of arm ``a`` goes into the smallest free
    stretch of time, before its S3, during which only other arms' S3 run (best fit, since
    every later S1 of that arm has a later deadline). When none is long enough, the S1
    takes the free stretch that ends where its S3 would start, if any, and the chain waits.
    The result usually reaches ``sum(S2) + sum(S3)``, the model's lower bound, which lets
    CP-SAT prove optimality at once; it is only a hint (CP-SAT repairs or improves it).
    """
    start = [0] * len(tasks)
    index = {(t.job, t.stage): k for k, t in enumerate(tasks)}
    t_now = 0
    for k, t in enumerate(tasks):
        if t.stage == 2 and (t.job, 1) not in index:
            start[k] = t_now
            t_now += t.dur
    # Free stretches per arm: [begin, end) ms while only other arms work on S3.
    free: dict[int, list[list[int]]] = {a: [] for a in range(problem.n_arms)}
    for i, job in enumerate(problem.jobs):
        k1 = index.get((i, 1))
        if k1 is not None:
            d1 = tasks[k1].dur
            windows = free[job.arm]
            fitting = [w for w in windows if w[1] - w[0] >= d1]
            if fitting:
                w = min(fitting, key=lambda w: (w[1] - w[0], w[0]))
                start[k1] = w[1] - d1
                w[1] -= d1
            else:
                tail = [w for w in windows if w[1] == t_now]
                s1 = tail[0][0] if tail else t_now
                if tail:
                    tail[0][1] = tail[0][0]
                start[k1] = s1
                t_now = max(t_now, s1 + d1)
            free[job.arm] = [w for w in windows if w[1] > w[0]]
        k2 = index.get((i, 2))
        if k1 is not None and k2 is not None:  # S1 -> S2 -> S3: S2 joins the chain
            start[k2] = t_now
            t_now += tasks[k2].dur
        k3 = index[(i, 3)]
        start[k3] = t_now
        d3 = tasks[k3].dur
        for a in range(problem.n_arms):
            if a == job.arm:
                continue
            ws = free[a]
            if ws and ws[-1][1] == t_now:
                ws[-1][1] = t_now + d3
            else:
                ws.append([t_now, t_now + d3])
        t_now += d3
    return start


def _list_hint(problem: ScheduleProblem, tasks: list[_Task]) -> list[int]:
    """A feasible list schedule that also satisfies ``ordered_setups``, as a hint.

    Jobs in order: S1 as soon as its arm finished its previous work and no S2 runs; S2
    after every S3 and S1 placed so far; S3 after its own setups, its arm's previous
    work, the last S2 and every earlier S3 it must follow (all of them in serial mode;
    with ``allow_parallel_s3`` not those of independent pairs on other arms, which it
    only starts after).
    """
    start = [0] * len(tasks)
    index = {(t.job, t.stage): k for k, t in enumerate(tasks)}
    arm_free = [0] * problem.n_arms  # end of the arm's last S1/S3
    s2_spans: list[tuple[int, int]] = []
    s1_end_max = 0
    s2_end = 0  # end of the last S2
    s3_start: list[int] = []
    s3_end: list[int] = []
    for i, job in enumerate(problem.jobs):
        ready = 0
        k1 = index.get((i, 1))
        if k1 is not None:
            d1 = tasks[k1].dur
            s1 = arm_free[job.arm]
            for a, b in s2_spans:  # spans are sorted: one pass pushes past every clash
                if s1 < b and a < s1 + d1:
                    s1 = b
            start[k1] = s1
            arm_free[job.arm] = s1 + d1
            s1_end_max = max(s1_end_max, s1 + d1)
            ready = s1 + d1
        k2 = index.get((i, 2))
        if k2 is not None:
            s2 = max(max(s3_end, default=0), s1_end_max, ready, s2_end)
            start[k2] = s2
            s2_spans.append((s2, s2 + tasks[k2].dur))
            s2_end = ready = s2 + tasks[k2].dur
        hold_ready = 0
        if job.holding_arm is not None:
            b_arm = job.holding_arm
            k5 = index.get((i, 5))
            hold_ready = arm_free[b_arm]
            if k5 is not None:
                d5 = tasks[k5].dur
                s5 = arm_free[b_arm]
                for a, b in s2_spans:
                    if s5 < b and a < s5 + d5:
                        s5 = b
                start[k5] = s5
                s1_end_max = max(s1_end_max, s5 + d5)
                hold_ready = s5 + d5
        after = 0
        for h in range(i):
            other = problem.jobs[h]
            free = (
                problem.allow_parallel_s3
                and other.arm != job.arm
                and (other.step, job.step) in problem.independent
            )
            # an independent pair may overlap, but starts in removal order
            after = max(after, s3_start[h] if free else s3_end[h])
        k3 = index[(i, 3)]
        s3 = max(ready, arm_free[job.arm], s2_end, after, hold_ready)
        start[k3] = s3
        s3_start.append(s3)
        s3_end.append(s3 + tasks[k3].dur)
        arm_free[job.arm] = s3_end[-1]
        if job.holding_arm is not None:
            start[index[(i, 4)]] = s3
            arm_free[job.holding_arm] = s3_end[-1]
    return start


def _solver(time_limit_s: float, workers: int) -> cp_model.CpSolver:
    """A CP-SAT solver that is reproducible whenever the wall clock does not cut it short.

    With several workers CP-SAT's default portfolio depends on thread timing, so the
    same problem could give different (equally valid) schedules. ``interleave_search``
    runs the workers in deterministic batches, and the limit is applied both as CP-SAT
    *deterministic* time and as wall-clock seconds. A pass that ends by proving its
    optimum or by the deterministic limit is reproducible (same problem => same
    schedule); one cut by the wall clock (a loaded machine) may not be, and says so.
    """
    solver = cp_model.CpSolver()
    solver.parameters.max_deterministic_time = float(time_limit_s)
    solver.parameters.max_time_in_seconds = float(time_limit_s)
    solver.parameters.num_workers = max(1, int(workers))
    solver.parameters.interleave_search = True
    solver.parameters.random_seed = 0
    return solver


def _wall_capped(wall_s: float, limit_s: float) -> bool:
    hit = wall_s >= limit_s * 0.98
    if hit:
        log.warning("CP-SAT stopped by the wall clock (%.1f s): the result may not be reproducible", wall_s)
    return hit


def _windows(built: _Model, values: list[int], makespan: int, serial: bool) -> list[tuple[int, int]]:
    """Start windows implied by a makespan of at most ``makespan`` ms, for the second pass.

    Every task must leave room for the later stages of its job before the makespan. In
    serial mode S3_i must also leave room for every later S3 (``tail``) and cannot start
    before every earlier S3 ended (``head``); S1/S2 of job i must end before that latest
    start of S3_i. These bounds are implied by the model: no schedule is lost.
    """
    tasks = built.tasks
    n_jobs = 1 + max(t.job for t in tasks)
    d3 = [0] * n_jobs
    setup = [0] * n_jobs  # S1 + S2 durations per job
    for t in tasks:
        if t.stage == 3:
            d3[t.job] = t.dur
        elif t.stage in (1, 2):
            setup[t.job] += t.dur
    tail = [0] * (n_jobs + 1)  # sum of S3 durations from job i to the last job
    for i in range(n_jobs - 1, -1, -1):
        tail[i] = tail[i + 1] + d3[i]
    head = [0] * (n_jobs + 1)  # sum of S3 durations before job i
    for i in range(n_jobs):
        head[i + 1] = head[i] + d3[i]
    out: list[tuple[int, int]] = []
    for t in tasks:
        if t.stage in (3, 4):  # a hold starts with its S3
            latest_s3 = makespan - (tail[t.job] if serial else d3[t.job])
            lo, hi = (head[t.job] if serial else 0), latest_s3
        elif t.stage == 5:  # the holding arm's tool change ends before the hold starts
            latest_s3 = makespan - (tail[t.job] if serial else d3[t.job])
            lo, hi = 0, latest_s3 - t.dur
        else:
            latest_s3 = makespan - (tail[t.job] if serial else d3[t.job])
            # S1 must leave room for S2 of its job too; S2 only for itself.
            before_s3 = setup[t.job] if t.stage == 1 else t.dur
            lo, hi = 0, latest_s3 - before_s3
        out.append((lo, hi))
    # The first-pass solution satisfies these bounds; widen defensively anyway.
    return [(min(lo, v), max(hi, v)) for (lo, hi), v in zip(out, values, strict=True)]


def solve_detailed(problem: ScheduleProblem) -> tuple[Schedule, SolveReport]:
    """Solve both passes; return the schedule and the figures of each pass."""
    _validate(problem)
    if not problem.jobs:
        empty = Schedule([], 0.0, "OPTIMAL", 0.0, 0.0, 0.0, 0, 0, second_pass_status=None)
        return empty, SolveReport("OPTIMAL", 0.0, 0, 0.0)
    serial = not problem.allow_parallel_s3
    tasks = _tasks(problem.jobs)
    # The hint is a feasible schedule: its makespan bounds every domain (a much smaller
    # horizon than the sum of durations makes presolve fast on long problems).
    candidates = [_list_hint(problem, tasks)]
    if not problem.ordered_setups and not any(j.holding_arm is not None for j in problem.jobs):
        candidates.append(_packing_hint(problem, tasks))

    def hint_makespan(h: list[int]) -> int:
        return max(s + t.dur for t, s in zip(tasks, h, strict=True))

    hint = min(candidates, key=hint_makespan)
    horizon = max(1, hint_makespan(hint))

    built = _build(problem, horizon, None)
    built.model.minimize(built.makespan)
    for var, v in zip(built.starts, hint, strict=True):
        built.model.add_hint(var, v)
    built.model.add_hint(built.makespan, horizon)
    solver = _solver(problem.time_limit_s, problem.workers)
    t0 = time.monotonic()
    status = solver.solve(built.model)
    first_time = time.monotonic() - t0
    capped = _wall_capped(first_time, problem.time_limit_s)
    first_status = solver.status_name(status)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        raise LevelFailure(
            "schedule",
            f"CP-SAT found no schedule within {problem.time_limit_s:g} s (status {first_status})",
            {"status": first_status, "solve_time_s": first_time},
        )
    values = [int(solver.value(s)) for s in built.starts]
    makespan_ms = int(solver.value(built.makespan))
    bound_ms = float(solver.best_objective_bound)
    report = SolveReport(first_status, first_time, makespan_ms, bound_ms, sum_starts_first_ms=sum(values))

    if problem.second_pass_time_limit_s > 0:
        windows = _windows(built, values, makespan_ms, serial)
        second = _build(problem, horizon, windows)
        second.model.add(second.makespan <= makespan_ms)
        second.model.minimize(sum(second.starts))
        for var, v in zip(second.starts, values, strict=True):
            second.model.add_hint(var, v)
        solver2 = _solver(problem.second_pass_time_limit_s, problem.workers)
        t1 = time.monotonic()
        status2 = solver2.solve(second.model)
        report.second_time_s = time.monotonic() - t1
        capped = _wall_capped(report.second_time_s, problem.second_pass_time_limit_s) or capped
        report.second_status = solver2.status_name(status2)
        if status2 in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            cand = [int(solver2.value(s)) for s in second.starts]
            if sum(cand) <= sum(values):
                values = cand
            report.sum_starts_second_ms = sum(cand)
        else:
            report.notes.append(f"second pass {report.second_status}: first-pass schedule kept")

    if capped:
        report.reproducible = False
        report.notes.append("stopped by the wall clock: another run may return another schedule")
    tasks_out: list[ScheduledTask] = []
    for t, s in zip(built.tasks, values, strict=True):
        j = problem.jobs[t.job]
        tasks_out.append(
            ScheduledTask(
                id=task_id(j.step, t.stage),
                job=j.step,
                part=j.part,
                name=j.name,
                stage=t.stage,  # type: ignore[arg-type]
                kind=KINDS[t.stage],
                resource=resource_name(t.stage, t.arm),
                start_s=s / 1000.0,
                end_s=(s + t.dur) / 1000.0,
            )
        )
    end_ms = max(s + t.dur for t, s in zip(built.tasks, values, strict=True))
    makespan_s = end_ms / 1000.0
    lower_s = bound_ms / 1000.0
    schedule = Schedule(
        tasks=tasks_out,
        makespan_s=makespan_s,
        solver_status=first_status,
        lower_bound_s=lower_s,
        gap=(makespan_s - lower_s) / makespan_s if makespan_s > 0 else 0.0,
        solve_time_s=first_time + report.second_time_s,
        tool_changes=sum(1 for t in built.tasks if t.stage in (1, 5)),
        pose_adjustments=sum(1 for t in built.tasks if t.stage == 2),
        second_pass_status=report.second_status,
    )
    log.info(
        "schedule: %d jobs, makespan %.3f s (%s, bound %.3f s), pass 2 %s, %.2f s",
        len(problem.jobs),
        makespan_s,
        first_status,
        lower_s,
        report.second_status,
        schedule.solve_time_s,
    )
    return schedule, report


def solve(problem: ScheduleProblem) -> Schedule:
    """Minimum-makespan, then earliest-start, schedule of ``problem`` (see module doc).

    ``solve_time_s`` is the wall time of both passes; ``solver_status`` and
    ``lower_bound_s`` are the first (makespan) pass's; ``second_pass_status`` the second's.
    Raises :class:`~planning_core.errors.LevelFailure` when the first pass finds no
    schedule within ``problem.time_limit_s``.
    """
    return solve_detailed(problem)[0]
