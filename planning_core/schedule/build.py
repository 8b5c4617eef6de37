"""Build scheduling problems: from a motion plan, or synthetic ones for tests and benchmarks.

A job is one *planned* removal step (``Job.step`` is its position in the removal order,
first removed first). Stage durations are seconds: S1 from the step's
:class:`~planning_core.motion.model.ToolChange`, S2 from its
:class:`~planning_core.motion.model.PoseAdjustment`, S3 from
``TaskMotion.duration_s``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from planning_core.assembly.model import Tool
from planning_core.errors import InputError
from planning_core.motion.model import MotionPlan, PoseAdjustment, TaskMotion, ToolChange
from planning_core.schedule.model import Job, ScheduleProblem
from planning_core.sequence.result import RemovalStep
from planning_core.task.model import Allocation

log = logging.getLogger(__name__)

_ANGLE_TOL = 1e-9
_OFFSET_TOL_M = 1e-6


@dataclass(frozen=True)
class _PendingToolChange:
    """Tool changes of excluded steps on one arm, composed: the arm held ``from_tool``."""

    from_tool: Tool | None
    duration_s: float


@dataclass(frozen=True)
class _PendingPose:
    """Pose adjustments of excluded steps, composed: the stage was at ``from_angle`` and
    ``from_offset`` (cell frame, m)."""

    from_angle_rad: float
    duration_s: float
    from_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _angle_differs(a: float, b: float) -> bool:
    d = math.remainder(a - b, 2 * math.pi)
    return abs(d) > _ANGLE_TOL


def _effective_tool_change(
    pending: _PendingToolChange | None, own: ToolChange | None, tool: Tool
) -> float | None:
    """S1 duration of a planned job once the setups of excluded steps before it are merged.

    Without a pending change the job's own record stands. With one, the arm really holds
    ``pending.from_tool``: a change is needed iff that differs from the job's tool.
    """
    if pending is None:
        return own.duration_s if own is not None else None
    # a driver's bit / socket / extension change (``fitting_s``) is needed whatever the
    # excluded steps did at the station; a fitting-only record adds to the pending change
    fit = own.fitting_s if own is not None else 0.0
    if pending.from_tool == tool:
        return fit if fit > 0 else None
    if own is not None and own.from_tool == own.to_tool:
        return pending.duration_s + fit
    return own.duration_s if own is not None else pending.duration_s


def _effective_pose(
    pending: _PendingPose | None,
    own: PoseAdjustment | None,
    angle: float,
    offset: tuple[float, float, float],
) -> float | None:
    if pending is None:
        return own.duration_s if own is not None else None
    moved = max(abs(a - b) for a, b in zip(pending.from_offset_m, offset, strict=True)) > _OFFSET_TOL_M
    if not _angle_differs(pending.from_angle_rad, angle) and not moved:
        return None
    return own.duration_s if own is not None else pending.duration_s


def problem_from_motion(
    steps: Sequence[RemovalStep],
    allocation: Allocation,
    motion: MotionPlan,
    names: Sequence[str],
    *,
    allow_parallel_s3: bool = False,
    independent: Iterable[tuple[int, int]] | None = None,
    time_limit_s: float = 10.0,
    ordered_setups: bool = False,
) -> ScheduleProblem:
    """Scheduling problem of a motion plan.

    ``names`` is indexed by part. Steps whose motion failed (or is missing) are not jobs;
    they are listed in ``ScheduleProblem.excluded`` with the reason. A tool change or
    pose adjustment recorded for an excluded step is carried to the next planned job of
    the same arm (tool) / the next planned job (stage) when it is still needed there, so
    the schedule stays physically consistent. ``independent`` holds removal-step pairs
    whose S3 may overlap on different arms when ``allow_parallel_s3`` is set; pairs that
    name an excluded step are dropped. ``ordered_setups`` (ours, off: the paper's model)
    keeps each setup after the work that still needs the old tool / stage angle.
    """
    if len(allocation.arms) != len(steps):
        raise InputError(
            f"The allocation has {len(allocation.arms)} arms for {len(steps)} removal steps.",
            code="allocation-mismatch",
            field="allocation",
        )
    if time_limit_s <= 0:
        raise InputError("The scheduling time limit must be positive.", field="time_limit_s")
    by_step: dict[int, TaskMotion] = {t.step: t for t in motion.tasks}
    tool_changes: dict[tuple[int, int], ToolChange] = {(c.step, c.arm): c for c in motion.tool_changes}
    poses: dict[int, PoseAdjustment] = {a.step: a for a in motion.pose_adjustments}
    n_arms = max([2, *(a + 1 for a in allocation.arms), *(t.arm + 1 for t in motion.tasks)])

    jobs: list[Job] = []
    excluded: list[tuple[int, str]] = []
    notes: list[str] = []
    pending_tc: dict[int, _PendingToolChange] = {}
    pending_pose: _PendingPose | None = None
    for k, step in enumerate(steps):
        tm = by_step.get(k)
        arm = tm.arm if tm is not None else allocation.arms[k]
        own_tc = tool_changes.get((k, arm))
        own_pose = poses.get(k)
        if tm is None or not tm.planned:
            reason = "no motion planned for this step" if tm is None else str(tm.reason)
            excluded.append((k, reason))
            if own_tc is not None:
                prev = pending_tc.get(arm)
                pending_tc[arm] = _PendingToolChange(
                    prev.from_tool if prev else own_tc.from_tool, own_tc.duration_s
                )
            if own_pose is not None:
                pending_pose = _PendingPose(
                    pending_pose.from_angle_rad if pending_pose else own_pose.from_angle_rad,
                    own_pose.duration_s,
                    pending_pose.from_offset_m if pending_pose else own_pose.from_offset_m,
                )
            continue
        if tm.part != step.part:
            raise InputError(
                f"Motion of step {k} removes part {tm.part}, the sequence says part {step.part}.",
                code="motion-mismatch",
                field="motion",
            )
        if arm != allocation.arms[k]:
            notes.append(
                f"step {k}: motion planned on arm {arm + 1}, allocation said {allocation.arms[k] + 1}"
            )
        pend_tc = pending_tc.pop(arm, None)
        tc_s = _effective_tool_change(pend_tc, own_tc, tm.tool)
        pose_s = _effective_pose(pending_pose, own_pose, tm.stage_angle_rad, tm.stage_offset_m)
        if pend_tc is not None:
            notes.append(f"step {k}: tool change merged with those of excluded steps -> {tc_s}")
        if pending_pose is not None:
            notes.append(f"step {k}: pose adjustment merged with those of excluded steps -> {pose_s}")
        pending_pose = None
        job = Job(
            step=k,
            part=step.part,
            name=names[step.part],
            arm=arm,
            disassembly_s=tm.duration_s,
            tool_change_s=tc_s,
            pose_adjust_s=pose_s,
        )
        if tm.holds_during is not None and jobs and jobs[-1].step == tm.holds_during:
            # the carry-off of a supported removal: its arm grasped the part before the supported
            # job and held it meanwhile; its tool change comes before that
            supported = jobs[-1]
            jobs[-1] = replace(
                supported,
                disassembly_s=supported.disassembly_s + tm.held_s,
                holding_arm=arm,
                holding_tool_change_s=tc_s,
            )
            job = replace(job, disassembly_s=max(0.0, tm.duration_s - tm.held_s), tool_change_s=None)
        jobs.append(job)
    planned = {j.step for j in jobs}
    pairs = {(min(a, b), max(a, b)) for a, b in (independent or ()) if a != b}
    pairs = {p for p in pairs if p[0] in planned and p[1] in planned}
    for k, reason in excluded:
        log.info("step %d left out of the schedule: %s", k, reason)
    return ScheduleProblem(
        jobs=jobs,
        n_arms=n_arms,
        allow_parallel_s3=allow_parallel_s3,
        independent=pairs,
        time_limit_s=time_limit_s,
        ordered_setups=ordered_setups,
        excluded=excluded,
        notes=notes,
    )


def synthetic_problem(
    n_jobs: int,
    rng: np.random.Generator,
    *,
    n_arms: int = 2,
    s3_range_s: tuple[float, float] = (3.0, 15.0),
    s1_range_s: tuple[float, float] = (6.0, 10.0),
    s1_share: float = 0.15,
    s2_s: float = 2.0,
    s2_share: float = 0.2,
    independent_share: float = 0.0,
    time_limit_s: float = 10.0,
) -> ScheduleProblem:
    """A random problem with realistic durations (seconds), for tests and benchmarks.

    Arms come in short runs (as an allocation that limits tool changes produces);
    ``s1_share`` / ``s2_share`` of the jobs get a tool change / pose adjustment. With
    ``independent_share`` > 0, that share of the job pairs less than four steps apart
    and on different arms is declared independent (for ``allow_parallel_s3``).
    Durations are drawn with millisecond-irregular values on purpose.
    """
    jobs: list[Job] = []
    arm = 0
    for k in range(n_jobs):
        if k > 0 and rng.random() < 0.5:
            arm = int((arm + rng.integers(1, n_arms)) % n_arms) if n_arms > 1 else 0
        tc = float(rng.uniform(*s1_range_s)) if rng.random() < s1_share else None
        pose = s2_s if rng.random() < s2_share else None
        jobs.append(
            Job(
                step=k,
                part=k,
                name=f"part_{k:03d}",
                arm=arm,
                disassembly_s=float(rng.uniform(*s3_range_s)),
                tool_change_s=tc,
                pose_adjust_s=pose,
            )
        )
    independent: set[tuple[int, int]] = set()
    if independent_share > 0:
        for i in range(n_jobs):
            for j in range(i + 1, min(i + 4, n_jobs)):
                if jobs[i].arm != jobs[j].arm and rng.random() < independent_share:
                    independent.add((i, j))
    return ScheduleProblem(
        jobs=jobs,
        n_arms=n_arms,
        allow_parallel_s3=False,
        independent=independent,
        time_limit_s=time_limit_s,
    )
