"""Adapters between :class:`~planning_core.options.PlanOptions` and each level's own API.

Each ``run_<level>(plan, progress, cancel)`` reads what the earlier levels left on the
:class:`~planning_core.plan.Plan`, runs its level, stores the result and raises
:class:`~planning_core.errors.LevelFailure` when the level cannot produce anything usable.
Kept apart from ``pipeline`` so the chaining logic stays readable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from planning_core.errors import LevelFailure
from planning_core.options import level_options
from planning_core.structure.options import DriverCorridor

if TYPE_CHECKING:
    from planning_core.cell.config import CellConfig
    from planning_core.plan import Plan

Progress = Callable[..., None]
Cancel = Callable[[], bool]


def _cell_runtime(plan: Plan) -> Any:
    """The kinematic cell model, built once per plan (URDFs are cached per file)."""
    if plan.cell_runtime is None:
        from planning_core.cell import Cell

        plan.cell_runtime = Cell.build(plan.cell)
    return plan.cell_runtime


def run_structure(plan: Plan, progress: Progress, cancel: Cancel) -> None:
    from planning_core.structure import StructureOptions, analyze

    opts = StructureOptions()
    if plan.options.structure.driver_access:
        opts = StructureOptions(driver_corridor=driver_corridor_of(plan.cell))
    plan.structure = analyze(plan.assembly, opts, progress=progress, cancel=cancel, processes=plan.processes)


def driver_corridor_of(cell: CellConfig) -> tuple[DriverCorridor, ...]:
    """The room each driver of the cell needs in front of a head, one corridor per distinct
    driver (the structure level counts a part as blocking only when it stands in every one:
    a necessary condition, some driver may still fit), or the default corridor.

    A plain driver (no tool library) is its own envelope. With a tool library (ours, issue
    10) the envelope common to all its fittings is the shortest bit / socket near the head
    (sized per head up to the largest socket), then, up to the shortest fitting's body end,
    the slimmest of the extension bars and the body; for an angle head, the head's housing
    across the axis (as deep as its diameter, as wide as the narrower of its diameter and
    length). What only some fittings need (a wide body close to the head, a long bar) is
    left to the motion level, which tries the fittings and feeds collisions back to the
    sequence (planning_core.feedback).
    """
    from planning_core.assembly.model import Tool

    drivers = [t for t in cell.tools if t.kind is Tool.DRIVER]
    if not drivers:
        return (DriverCorridor(),)
    corridors: list[DriverCorridor] = []
    for t in drivers:
        g, lib = t.geometry, t.library
        if lib is None:
            c = DriverCorridor.of_tool(g.radius_m, g.length_m, g.tip_radius_m, g.tip_length_m)
        else:
            tips = [b.length_m for b in lib.bits] + [s.length_m for s in lib.sockets]
            widest = max([s.outer_radius_m for s in lib.sockets] + [b.tip_radius_m for b in lib.bits])
            bars = [e.radius_m for e in lib.extensions if e.length_m > 0]
            shortest = min([e.length_m for e in lib.extensions], default=0.0)
            if g.angle_head is None:
                body_r, body_len = min([g.radius_m, *bars]), shortest + g.length_m
            else:
                ah = g.angle_head
                body_r = min([ah.radius_m, ah.length_m / 2, *bars]) if shortest == 0 else min(bars)
                body_len = shortest + 2 * ah.radius_m
            c = DriverCorridor(
                tip_length_m=min(tips), max_tip_radius_m=widest, body_radius_m=body_r, body_length_m=body_len
            )
        if c not in corridors:
            corridors.append(c)
    return tuple(corridors)


def run_sequence(plan: Plan, progress: Progress, cancel: Cancel) -> None:
    from planning_core.motion import reachability
    from planning_core.motion.reach import ReachMemo
    from planning_core.sequence import SequenceOptions, plan_sequence
    from planning_core.task import make_allocation_evaluator

    structure = plan.structure_done
    cell = _cell_runtime(plan)
    if plan.reach_memo is None:
        plan.reach_memo = ReachMemo()
    reach = reachability(plan.assembly, structure, cell, memo=plan.reach_memo)
    plan.reachable = reach.matrix
    plan.angle_masks = reach.angle_masks
    plan.reachability_reasons = {
        f"{structure.part_names[p]}@{plan.cell.arms[a].name}": why for (p, a), why in reach.reasons.items()
    }
    setups = _setups(plan)
    evaluator = make_allocation_evaluator(
        part_tools=structure.tools,
        centroids=structure.centroids,
        reachable=reach.matrix,
        n_arms=len(plan.cell.arms),
        initial_tools=_initial_tools(plan),
        method="greedy",
        setups=setups,
        angle_masks=reach.angle_masks,
        costs=change_costs(plan.cell),
    )
    plan.sequence = plan_sequence(
        structure,
        level_options(
            plan.options.sequence,
            SequenceOptions,
            seed=plan.options.seed,
            generations=_generations(plan),  # a re-plan may run fewer
            stagnation_generations=_stagnation(plan),
            supported=plan.options.sequence.supported_removal,
        ),
        allocation=evaluator,
        reachable=reach.matrix,
        n_arms=len(plan.cell.arms),
        setups=setups,
        progress=progress,
        cancel=cancel,
    )
    if not plan.sequence_done.chosen.steps:
        raise LevelFailure("sequence", "no part can be removed: " + _left_reasons(plan))


def _generations(plan: Plan) -> int:
    """GA generations: a re-plan (feedback round, later pose) may run fewer."""
    own = plan.options.sequence.generations
    cap = plan.options.feedback.replan_generations
    return own if not plan.replanning or cap is None else min(own, cap)


def _stagnation(plan: Plan) -> int | None:
    """The GA's stagnation stop: a re-plan (feedback round, later pose) may stop sooner."""
    own = plan.options.sequence.stagnation_generations
    replan = plan.options.feedback.replan_stagnation_generations
    if not plan.replanning or replan is None:
        return own
    return replan if own is None else min(own, replan)


def _setups(plan: Plan) -> list[int]:
    """Per part, what an arm must have mounted: tool kind and a driver's predicted fitting."""
    from planning_core.task.setups import setup_codes

    return setup_codes(plan.assembly, plan.structure_done, plan.cell)


TOOL_TRAVEL_ALLOWANCE_S = 2.5
"""Travel to and from the tool station added to its change time when the task level weighs a
tool change against a stage turn (measured on the condenser with the paper cell: station
changes took 10.6 s, 8.0 s of them the change itself)."""


def _station_change_s(cell: CellConfig) -> float:
    """A tool change at the station with the travel to it (s): the arms' mean change time plus
    ``TOOL_TRAVEL_ALLOWANCE_S`` (the cell has arms)."""
    return sum(a.tool_station.change_time_s for a in cell.arms) / len(cell.arms) + TOOL_TRAVEL_ALLOWANCE_S


def change_costs(cell: CellConfig) -> Any:
    """The task level's weight of a stage turn, in tool changes, from the cell's times
    (:class:`planning_core.task.objectives.ChangeCosts`)."""
    from planning_core.task.objectives import ChangeCosts

    if not cell.arms or not cell.stage.enabled:
        return ChangeCosts()
    tool_s = _station_change_s(cell)
    return ChangeCosts(turn=cell.stage.pose_adjust_time_s / tool_s, tool_change_s=tool_s)


MOTION_NOMINAL_S = 4.6
"""Approach, retreat and drop-off travel of one removal at rated speed (s), for the task
level's makespan estimate (measured on the condenser with the paper cell: S3 took 4.6 s
besides the tool's operation time, for drivers and grippers alike)."""


def step_times(cell: CellConfig) -> Any:
    """Nominal times of the task level's makespan estimate from the cell
    (:class:`planning_core.task.makespan.StepTimes`): the first tool of each kind's operation
    time, the motion scaled by the arms' mean speed, station and fitting changes with the
    travel allowance, the stage's pose adjustment."""
    from planning_core.assembly.model import Tool
    from planning_core.task.makespan import DEFAULT_TIMES, StepTimes

    if not cell.arms:
        return DEFAULT_TIMES
    ops = []
    for kind, default in zip(
        (Tool.GRIPPER, Tool.SUCTION, Tool.DRIVER), DEFAULT_TIMES.operation_s, strict=True
    ):
        found = [t.operation_time_s for t in cell.tools if t.kind is kind]
        ops.append(found[0] if found else default)
    speed = sum(a.speed_scale for a in cell.arms) / len(cell.arms)
    station_s = _station_change_s(cell)
    fittings = [t.library.change_time_s for t in cell.tools if t.library is not None]
    return StepTimes(
        operation_s=(ops[0], ops[1], ops[2]),
        motion_s=MOTION_NOMINAL_S / max(speed, 1e-3),
        station_s=station_s,
        fitting_s=fittings[0] + TOOL_TRAVEL_ALLOWANCE_S if fittings else station_s,
        turn_s=cell.stage.pose_adjust_time_s if cell.stage.enabled else 0.0,
    )


def start_angle_mask(cell: CellConfig) -> int:
    """The bit of the stage angle before the first step (angle 0, or the allowed angle nearest it)."""
    if not cell.stage.enabled or not cell.stage.allowed_angles_rad:
        return 1
    angles = [abs(math.remainder(a, 2 * math.pi)) for a in cell.stage.allowed_angles_rad]
    return 1 << angles.index(min(angles))


def _initial_tools(plan: Plan) -> list[Any]:
    out: list[Any] = []
    for arm in plan.cell.arms:
        out.append(plan.cell.tool(arm.initial_tool).kind if arm.initial_tool else None)
    return out


def _left_reasons(plan: Plan) -> str:
    names = plan.structure_done.part_names
    return "; ".join(f"{names[p.part]}: {p.reason}" for p in plan.sequence_done.left_in_place[:5])


def run_task(plan: Plan, progress: Progress, cancel: Cancel) -> None:
    from planning_core.task import TaskOptions, optimise_allocation
    from planning_core.task.objectives import TaskContext

    structure = plan.structure_done
    order = plan.sequence_done.chosen.order
    ctx = TaskContext.build(
        order,
        structure.tools,
        structure.centroids,
        reachable=_assignable(plan),
        n_arms=len(plan.cell.arms),
        initial_tools=_initial_tools(plan),
        setups=_setups(plan),
        angle_masks=plan.angle_masks,
        costs=change_costs(plan.cell),
        start_mask=start_angle_mask(plan.cell),
        times=step_times(plan.cell),
    )
    plan.allocation = optimise_allocation(
        ctx,
        level_options(plan.options.task, TaskOptions, seed=plan.options.seed),
        tools_by_step=[structure.tools[p] for p in order],
        progress=progress,
        cancel=cancel,
    )
    _separate_supported(plan, ctx)


def _assignable(plan: Plan) -> Any:
    """Which arm may take which part in the arm assignment: the reachability matrix, except
    that a part it finds no arm for goes to the arms that have its tool (ours, issue 11).

    The pre-check is conservative: it plans against every part still present but the part's
    blockers, while at the part's turn in the sequence many have left. Such a step used to go
    to any arm, and an arm without the tool cannot even try (measured: the condenser's
    M5X20_bolt_001 with the paper's cell, seed 1, given to the suction arm, kept the motor and
    five other parts in place; the driver arm plans it once the parts around it are out).
    """
    if plan.reachable is None:
        return None
    reach = np.array(plan.reachable, dtype=bool, copy=True)
    cell = _cell_runtime(plan)
    kinds = plan.structure_done.tools
    for p in np.flatnonzero(~reach.any(axis=1)):
        reach[p] = [bool(cell.hand_tools_for(a, kinds[p])[1]) for a in range(reach.shape[1])]
    return reach


def _separate_supported(plan: Plan, ctx: Any) -> None:
    """A supported step and the carry-off after it run on different arms (ours, issue 10).

    The arm that carries the held part off is the one holding it: when the optimiser put both
    steps on one arm, the carry-off moves to another arm that reaches it, else the supported
    step does; the allocation's figures are recomputed.
    """
    from planning_core.task.objectives import allocation_from_arms

    steps = plan.sequence_done.chosen.steps
    arms = list(plan.allocation_done.arms)
    n_arms = len(plan.cell.arms)
    moved = []
    for k, st in enumerate(steps[:-1]):
        if st.holds < 0 or arms[k] != arms[k + 1]:
            continue
        others = [a for a in range(n_arms) if a != arms[k]]
        reach = plan.reachable
        carry = [a for a in others if reach is None or reach[steps[k + 1].part, a]]
        work = [a for a in others if reach is None or reach[st.part, a]]
        if carry:
            arms[k + 1] = carry[0]
        elif work:
            arms[k] = work[0]
        moved.append(k)
    if moved:
        old = plan.allocation_done
        new = allocation_from_arms(ctx, np.asarray(arms), old.tools, method=old.method)
        new.front, new.notes = (
            old.front,
            [
                *old.notes,
                "supported steps " + ", ".join(str(k) for k in moved) + ": the held part's carry-off moved "
                "to the other arm",
            ],
        )
        plan.allocation = new


def run_motion(plan: Plan, progress: Progress, cancel: Cancel) -> None:
    from planning_core.motion import MotionOptions, plan_motions

    plan.motion = plan_motions(
        plan.assembly,
        plan.structure_done,
        plan.sequence_done.chosen.steps,
        plan.allocation_done,
        _cell_runtime(plan),
        level_options(plan.options.motion, MotionOptions, seed=plan.options.seed),
        progress=progress,
        cancel=cancel,
        angle_masks=plan.angle_masks,
    )
    _explain_unreachable(plan)
    if plan.motion_done.tasks and all(not t.planned for t in plan.motion_done.tasks):
        first = plan.motion_done.tasks[0]
        raise LevelFailure("motion", f"no removal could be planned; first: {first.name}: {first.reason}")


NO_TOOL = "tool: arm "


def _explain_unreachable(plan: Plan) -> None:
    """A step the allocation had to give to an arm without its tool because **no** arm can do
    it (the reachability check found none): its reason says why each arm cannot, not only
    that the arm it landed on lacks the tool (e.g. the paper's cell without the stage)."""
    reach = plan.reachable
    if reach is None:
        return
    names = plan.structure_done.part_names
    reasons = plan.reachability_reasons
    for task in plan.motion_done.tasks:
        if task.planned or not (task.reason or "").startswith(NO_TOOL) or reach[task.part].any():
            continue
        whys = [
            f"{arm.name}: {reasons.get(f'{names[task.part]}@{arm.name}', 'cannot reach it')}"
            for arm in plan.cell.arms
        ]
        task.reason = "no arm can do it: " + "; ".join(whys)


def run_schedule(plan: Plan, progress: Progress, cancel: Cancel) -> None:
    """CP-SAT over every planned removal: those of the first fixture pose and, after each manual
    re-fixture, those of the later poses (global step numbers continue across poses; part
    indices are the imported product's)."""
    from dataclasses import replace

    from planning_core.schedule.phased import solve_phased

    problem = _pose_problem(plan)
    offset = len(plan.sequence.chosen.steps) if plan.sequence is not None else 0
    for phase in plan.phases:
        sub = _pose_problem(phase.plan)
        jobs = [replace(j, step=j.step + offset, part=phase.part_map[j.part]) for j in sub.jobs]
        if jobs:
            jobs[0] = replace(jobs[0], refixture_s=phase.refixture_s, refixture_by=phase.method)
        problem.jobs += jobs
        problem.independent |= {(a + offset, b + offset) for a, b in sub.independent}
        problem.excluded += [(k + offset, why) for k, why in sub.excluded]
        problem.notes += sub.notes
        problem.n_arms = max(problem.n_arms, sub.n_arms)
        offset += len(phase.plan.sequence_done.chosen.steps)
    plan.schedule_problem = problem
    progress(0.1, {"jobs": len(problem.jobs)})
    if problem.allow_parallel_s3:
        schedule = _verify_parallel(plan, problem, solve_phased)
    else:
        schedule = solve_phased(problem)
    plan.schedule = schedule
    if schedule.solver_status not in ("OPTIMAL", "FEASIBLE"):
        raise LevelFailure("schedule", f"CP-SAT found no schedule (status {schedule.solver_status})")


def _verify_parallel(plan: Plan, problem: Any, solve: Any) -> Any:
    """Parallel S3 as scheduled, checked (ours, issue 11): every pair of disassemblies that
    overlap is tested with both motions placed at their scheduled starts
    (:func:`planning_core.motion.concurrency.sweeps_collide`), colliding pairs made serial and
    the problem solved again (:func:`planning_core.schedule.parallel.verified_parallel`).
    What was checked goes to ``motion_stats.parallel``."""
    from planning_core.motion import MotionOptions
    from planning_core.motion.concurrency import SweepCache, sweeps_collide
    from planning_core.schedule.parallel import verified_parallel

    motion_options = level_options(plan.options.motion, MotionOptions, seed=plan.options.seed)
    owners: dict[int, tuple[SweepCache, int]] = {}
    start = 0
    for p in [plan, *(ph.plan for ph in plan.phases)]:
        cache = SweepCache(p.assembly, p.structure_done, p.motion_done, _cell_runtime(p), motion_options)
        for k in range(len(p.sequence_done.chosen.steps)):
            owners[start + k] = (cache, k)
        start += len(p.sequence_done.chosen.steps)
    checks = [0]

    def collides(a: int, b: int, offset_s: float) -> bool | None:
        (ca, ka), (cb, kb) = owners[a], owners[b]
        hit, calls = sweeps_collide(ca[ka], cb[kb], offset_s)
        checks[0] += calls
        return hit

    o = plan.options.schedule
    problem, schedule, report = verified_parallel(
        problem, solve, collides, time_budget_s=o.time_limit_s + o.second_pass_time_limit_s
    )
    plan.schedule_problem = problem
    plan.motion_done.stats["parallel"] = {
        "candidates": report.candidates,
        "refused": len(report.refused),
        "rounds": report.rounds,
        "narrow_phase_checks": checks[0],
        "fell_back_to_serial": report.fell_back,
        "pairs": [list(p) for p in report.overlapping],
    }
    return schedule


def _pose_problem(plan: Plan) -> Any:
    """Scheduling problem of one fixture pose's motion plan (its own step and part indices)."""
    from planning_core.schedule import problem_from_motion

    o = plan.options.schedule
    problem = problem_from_motion(
        plan.sequence_done.chosen.steps,
        plan.allocation_done,
        plan.motion_done,
        plan.structure_done.part_names,
        allow_parallel_s3=o.allow_parallel_s3,
        independent=_independent_steps(plan) if o.allow_parallel_s3 else None,
        time_limit_s=o.time_limit_s,
        ordered_setups=o.ordered_setups,
    )
    problem.second_pass_time_limit_s = o.second_pass_time_limit_s
    return problem


def _independent_steps(plan: Plan) -> set[tuple[int, int]]:
    """Step pairs (a < b) whose parts do not interact, candidates for parallel S3 (ours).

    No contact, connection or blocking relation between the parts, not the same sub-assembly,
    neither step a supported removal or its carry-off (those use both arms), planned on two
    arms at the same stage pose, at most ``parallel_window`` steps apart. Whether their motions
    collide as scheduled is checked after the solve (:func:`_verify_parallel`)."""
    s = plan.structure_done
    motion = plan.motion_done
    steps = plan.sequence_done.chosen.steps
    rel = s.contact | s.connection | s.connection.T | s.blocking.any(axis=0) | s.blocking.any(axis=0).T
    parts = plan.assembly.parts
    two_arm = {k for k, st in enumerate(steps) if st.holds >= 0}
    two_arm |= {k + 1 for k in two_arm}
    window = plan.options.schedule.parallel_window
    out: set[tuple[int, int]] = set()
    for a, ta in enumerate(motion.tasks):
        for b in range(a + 1, min(len(motion.tasks), a + window + 1)):
            tb = motion.tasks[b]
            pa, pb = steps[a].part, steps[b].part
            if not (
                ta.arm == tb.arm
                or not (ta.planned and tb.planned)
                or rel[pa, pb]
                or a in two_arm
                or b in two_arm
                or (parts[pa].group and parts[pa].group == parts[pb].group)
                or abs(ta.stage_angle_rad - tb.stage_angle_rad) > 1e-9
                or ta.stage_offset_m != tb.stage_offset_m
            ):
                out.add((a, b))
    return out
