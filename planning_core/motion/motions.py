"""The motion level: per removal step, stage angle, grasp, IK, RRT-Connect, timing.

For each step (in removal order, first removed first) with its assigned arm and tool:

1. stage angle (and removal direction among the part's currently free ones), see
   :mod:`planning_core.motion.stage`; the fastener-head camera rule is hard, the
   "turn toward the arm" rule orders the candidates;
2. grasp candidates of the tool, collision-free against the remaining parts and the cell;
3. IK at pre-grasp, grasp and lifted poses; straight approach (pre-grasp -> grasp) and
   extraction (grasp -> lifted, along the removal direction) by IK every
   ``cartesian_step_m`` and densely checked in joint space between samples; RRT-Connect
   from the arm's current configuration to the pre-grasp and from the lifted configuration
   to the drop-off, carrying the part (see :mod:`planning_core.motion.scene` for what is
   checked and the documented contact exceptions);
4. with no path at the nominal stage pose, ``offset_attempts`` random translational stage
   offsets (``|offset| <= stage.max_offset_m``, seeded) are tried and the shortest feasible
   candidate (joint-space path length) is kept;
5. the joint path is time-parameterised rest-to-rest per segment (joint speed and
   acceleration limits of the arm) with a dwell of the tool's operation time at the grasp.

Trajectory of a task (``TaskMotion.trajectory``): current configuration -> pre-grasp ->
grasp (dwell ``operation_s``) -> lifted -> drop-off; it ends at the drop-off, where the arm
stays until its next task. Tool changes are a documented estimate: a straight joint-space
round trip current configuration -> tool-station docking configuration -> back, time-
parameterised, plus the station's ``change_time_s``; they are recorded where the allocation
implies them (also before a step that then fails). A step that cannot be planned gets
``reason`` and no trajectory, and its part **stays in place** for the following steps:
they are planned against it (collisions, free directions), and a later step whose part
it still fastens, or blocks in every direction, is not planned either (``reason`` names
the unplanned step it depends on; no tool change is recorded for it). So every planned
task is physically possible given what the plan really removed.

A driver with a bit / socket library (``ToolConfig.library``) tries, at each stage pose, the
fittings of :func:`planning_core.cell.library.fitting_candidates` for the head (smallest bit or
socket, shortest extension first; the next one only after a collision): the first that plans
wins and is recorded (``TaskMotion.tool_detail`` / ``fitting``; an extension adds its
``extra_time_s`` to the operation). A change of bit, socket or extension between two steps of
a driver is a :class:`ToolChange` of ``ToolLibrary.change_time_s`` (``fitting_s``), merged into
the station change of the same step if any (:func:`_record_fitting_change`). The task level
still counts tool changes by kind only; bit changes are counted here and in the schedule.

``MotionPlan.stats`` holds counts (``ik``, ``grasps``, ``paths``: attempts / successes),
``offsets_used``, planning time per task and, per task, ``phases``: the waypoint index
ranges of ``approach`` (to the pre-grasp), ``insert``, ``extract`` and ``retreat``.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly, Tool
from planning_core.cell.config import ToolConfig
from planning_core.cell.library import Fitting
from planning_core.cell.runtime import OTHER_HAND
from planning_core.errors import InputError, PlanningCancelled
from planning_core.motion.context import MotionContext
from planning_core.motion.grasps import Grasp, GraspSampler
from planning_core.motion.model import (
    NO_OFFSET,
    JointWaypoint,
    MotionPlan,
    PoseAdjustment,
    TaskMotion,
    ToolChange,
)
from planning_core.motion.options import MotionOptions
from planning_core.motion.scene import TaskScene
from planning_core.motion.stage import ANGLE_EPS, allowed_angles, rank_stage_choices
from planning_core.motion.timing import path_length, time_path, travel_time

if TYPE_CHECKING:
    from planning_core.cell.runtime import Cell
    from planning_core.sequence.result import RemovalStep
    from planning_core.structure.model import StructureAnalysis
    from planning_core.task.model import Allocation

FloatArray = npt.NDArray[np.float64]
Progress = Callable[[float, dict[str, Any]], None]

log = logging.getLogger(__name__)


@dataclass
class Counters:
    ik_attempts: int = 0
    ik_success: int = 0
    grasp_attempts: int = 0  # sampler calls
    grasp_success: int = 0  # sampler calls returning >= 1 collision-free grasp
    path_attempts: int = 0
    path_success: int = 0
    offsets_used: list[list[float]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ik": {"attempts": self.ik_attempts, "success": self.ik_success},
            "grasps": {"attempts": self.grasp_attempts, "success": self.grasp_success},
            "paths": {"attempts": self.path_attempts, "success": self.path_success},
            "offsets_used": self.offsets_used,
        }


@dataclass
class Candidate:
    """A feasible motion for one step at one stage pose."""

    angle: float
    offset: FloatArray
    direction: int
    camera: str | None
    grasp: Grasp
    segments: list[FloatArray]  # approach (RRT edges...), insert, extract, retreat (RRT edges...)
    phase_segments: dict[str, tuple[int, int]]  # segment index ranges per phase
    length: float
    fitting: Fitting | None = None  # a library driver's bit / socket + extension


def _ik(
    ctx: MotionContext, arm: int, flange: FloatArray, seed: FloatArray, rng: np.random.Generator, c: Counters
) -> FloatArray | None:
    c.ik_attempts += 1
    q = ctx.cell.arms[arm].ik(flange, seed=seed, rng=rng, attempts=ctx.options.ik_attempts)
    if q is not None:
        c.ik_success += 1
    return q


@dataclass
class PhaseChecker:
    """A :class:`TaskScene` in one phase (free or carrying) as the planner's checker."""

    scene: TaskScene
    carrying: bool
    step: float

    @property
    def checks(self) -> int:
        return self.scene.checks

    def valid(self, q: FloatArray) -> bool:
        return self.scene.valid(q, carrying=self.carrying)

    def segment(self, a: FloatArray, b: FloatArray) -> bool:
        return self.scene.segment_valid(a, b, self.step, carrying=self.carrying)


def _cartesian(
    ctx: MotionContext,
    arm: int,
    scene: TaskScene,
    tcp_from: FloatArray,
    tcp_to: FloatArray,
    q_from: FloatArray,
    rng: np.random.Generator,
    c: Counters,
    carrying: bool,
    ignore_until_m: float = 0.0,
) -> tuple[FloatArray | None, str]:
    """Straight TCP line (fixed orientation) as a dense joint polyline, or None and why.

    IK every ``cartesian_step_m`` seeded by the previous sample; a jump larger than
    ``max_joint_step_rad`` (a branch flip) fails; the joint segments between samples are
    checked at the validity resolution. When ``carrying`` (the extraction), the carried part
    may slide along its non-blocking neighbours, and touch static objects for the first
    ``ignore_until_m`` (see :mod:`planning_core.motion.scene`).
    """
    o = ctx.options
    spec = scene.tool
    dist = float(np.linalg.norm(tcp_to[:3, 3] - tcp_from[:3, 3]))
    n = max(1, int(np.ceil(dist / o.cartesian_step_m)))
    qs = [np.asarray(q_from, dtype=float)]
    for i in range(1, n + 1):
        s = i / n
        T = tcp_from.copy()
        T[:3, 3] = tcp_from[:3, 3] + s * (tcp_to[:3, 3] - tcp_from[:3, 3])
        q = _ik(ctx, arm, spec.flange_from_tcp(T), qs[-1], rng, c)
        if q is None:
            return None, f"no IK {s * dist * 1000:.0f} mm along the straight segment"
        if float(np.max(np.abs(q - qs[-1]))) > o.max_joint_step_rad:
            return None, "joint jump (branch flip) along the straight segment"
        a = qs[-1]
        m = max(2, int(np.ceil(float(np.max(np.abs(q - a))) / o.validity_resolution_rad)))
        Q = a + np.linspace(0.0, 1.0, m + 1)[1:, None] * (q - a)
        near_start = carrying and s * dist <= ignore_until_m
        if not scene.valid_many(Q, carrying=carrying, ignore_neighbours=carrying, ignore_static=near_start):
            return None, f"collision {s * dist * 1000:.0f} mm along the straight segment"
        qs.append(q)
    return np.asarray(qs), "ok"


class MotionPlanner:
    """Plans the steps of one sequence; holds the caches and the running cell state."""

    def __init__(
        self, ctx: MotionContext, rng: np.random.Generator, cancel: Callable[[], bool] | None = None
    ) -> None:
        self.ctx = ctx
        self.rng = rng
        self.c = Counters()
        self.step_start_checks = 0
        self.cancel = cancel
        # per step: stage angle -> how many of the following steps (on their assigned arms)
        # accept it in a row (:func:`turn_lookahead`); empty: no lookahead
        self.ahead: list[dict[float, int]] = []

    def check_cancel(self) -> None:
        """Raise :class:`PlanningCancelled` when the caller asked to stop."""
        if self.cancel is not None and self.cancel():
            raise PlanningCancelled("motion planning cancelled by the caller")

    def budget_left(self) -> int:
        """Collision checks the current step may still spend (deterministic budget)."""
        return self.ctx.options.step_max_checks - (self.ctx.checks[0] - self.step_start_checks)

    def rrt_budget(self) -> int:
        return max(1, min(self.ctx.options.rrt_max_checks, self.budget_left()))

    # ------------------------------------------------------------------------------------
    def attempt(
        self,
        part: int,
        direction: int,
        angle: float,
        offset: FloatArray,
        camera: str | None,
        arm: int,
        tool: str,
        remaining: list[int],
        arm_q: list[FloatArray],
    ) -> tuple[Candidate | None, str]:
        """One stage pose; a driver with a library tries its fittings for the head in order
        (:func:`planning_core.cell.library.fitting_candidates`: smallest bit / socket, shortest
        extension first) and moves on to the next only when the last one collided: the first
        collision-free fitting that reaches wins."""
        args = (part, direction, angle, offset, camera, arm, tool, remaining, arm_q)
        choice = self.ctx.fittings(tool, part)
        if choice is None:
            return self._attempt(*args, None)
        if not choice.fittings:
            return None, "grasp: " + choice.reason
        failures: list[str] = []
        grasp_only = True
        for f in choice.fittings:
            cand, why = self._attempt(*args, f)
            if cand is not None:
                return cand, why
            grasp_only = grasp_only and why.startswith("grasp: ")
            failures.append(f"{f.label}: {why.removeprefix('grasp: ')}")
            if not ("collid" in why or "collision" in why) or self.budget_left() <= 0:
                break
        return None, ("grasp: " if grasp_only else "") + "; ".join(failures)

    def _attempt(
        self,
        part: int,
        direction: int,
        angle: float,
        offset: FloatArray,
        camera: str | None,
        arm: int,
        tool: str,
        remaining: list[int],
        arm_q: list[FloatArray],
        fitting: Fitting | None,
    ) -> tuple[Candidate | None, str]:
        ctx, o, rng, c = self.ctx, self.ctx.options, self.rng, self.c
        cell = ctx.cell
        T = cell.product_transform(angle, offset)
        neighbours = ctx.sliding_neighbours(part, direction, remaining)
        worlds = ctx.worlds(remaining, T, arm, arm_q, sliding=neighbours)
        cfg = ctx.grasp_config(tool, fitting)
        spec = ctx.tool(tool, part, fitting)
        c.grasp_attempts += 1
        grasps = ctx.sampler.sample(
            ctx.target(part, direction, T),
            ctx.part_mesh(part, T),
            [worlds.world],
            (cfg, spec),
            rng,
            o.grasp_candidates,
        )
        if not grasps:
            return None, "grasp: " + (getattr(ctx.sampler, "last_reason", "") or "no collision-free grasp")
        c.grasp_success += 1
        removal_c = T[:3, :3] @ ctx.structure.directions[direction]
        axis = ctx.structure.directions[direction]
        base_lift = min(o.max_extraction_m, ctx.extent_along(part, axis) + o.extraction_margin_m)
        # a part sliding along a support must go on until it is clear of it; a large part
        # (a shelf sliding out of its chassis) may need more than max_extraction_m for that,
        # but never more than the travel that takes it past every part it slides along
        limit = max(o.max_extraction_m, ctx.slide_clearance(part, axis, neighbours) + o.extraction_margin_m)
        lift = ctx.clearance_distance(part, direction, T, worlds.world, base_lift, limit, o.extraction_step_m)
        if lift is None:
            return None, f"extraction: the part is not clear of its neighbours within {limit:.2f} m"
        free_scene = ctx.scene(arm, tool, worlds, part=part, fitting=fitting)
        free = PhaseChecker(free_scene, False, o.validity_resolution_rad)
        q0 = arm_q[arm]
        drop = cell.dropoff_pose(arm)
        last = "IK: no solution at the grasp"
        for g in grasps[: o.grasp_tries]:
            self.check_cancel()
            if self.budget_left() <= 0:
                return None, f"{last} (step budget of {o.step_max_checks} collision checks used up)"
            q_g = _ik(ctx, arm, spec.flange_from_tcp(g.tcp), q0, rng, c)
            if q_g is None:
                last = cell.arms[arm].no_ik_reason(spec.flange_from_tcp(g.tcp), "grasp")
                continue
            pre = g.tcp.copy()
            pre[:3, 3] -= o.pregrasp_backoff_m * g.tcp[:3, 2]
            q_pre = _ik(ctx, arm, spec.flange_from_tcp(pre), q_g, rng, c)
            if q_pre is None:
                last = cell.arms[arm].no_ik_reason(spec.flange_from_tcp(pre), "pre-grasp")
                continue
            if not free_scene.valid(q_pre):
                last = "collision: arm at the pre-grasp"
                continue
            insert, why = _cartesian(ctx, arm, free_scene, pre, g.tcp, q_pre, rng, c, carrying=False)
            if insert is None:
                last = f"approach: {why}"
                continue
            q_g = insert[-1]
            in_flange = np.linalg.inv(cell.arms[arm].fk(q_g)) @ T
            carry_scene = ctx.scene(arm, tool, worlds, carried=(part, in_flange), fitting=fitting)
            lifted = g.tcp.copy()
            lifted[:3, 3] += lift * removal_c
            extract, why = _cartesian(
                ctx,
                arm,
                carry_scene,
                g.tcp,
                lifted,
                q_g,
                rng,
                c,
                carrying=True,
                ignore_until_m=o.contact_ignore_m,
            )
            if extract is None:
                last = f"extraction: {why}"
                continue
            q_drop = _ik(ctx, arm, drop, extract[-1], rng, c)
            if q_drop is None:
                last = "IK: no solution at the drop-off"
                continue
            c.path_attempts += 1
            to_pre, why = ctx.rrt[arm].plan(
                q0, q_pre, free, rng, self.rrt_budget(), o.rrt_time_s, self.cancel
            )
            self.check_cancel()
            if to_pre is None:
                last = f"path to the pre-grasp: {why}"
                continue
            c.path_success += 1
            c.path_attempts += 1
            carry = PhaseChecker(carry_scene, True, o.validity_resolution_rad)
            to_drop, why = ctx.rrt[arm].plan(
                extract[-1], q_drop, carry, rng, self.rrt_budget(), o.rrt_time_s, self.cancel
            )
            self.check_cancel()
            if to_drop is None:
                last = f"path to the drop-off: {why}"
                continue
            c.path_success += 1
            segments: list[FloatArray] = [to_pre[i : i + 2] for i in range(len(to_pre) - 1)]
            n_app = len(segments)
            segments += [insert, extract]
            segments += [to_drop[i : i + 2] for i in range(len(to_drop) - 1)]
            phases = {
                "approach": (0, n_app),
                "insert": (n_app, n_app + 1),
                "extract": (n_app + 1, n_app + 2),
                "retreat": (n_app + 2, len(segments)),
            }
            length = sum(path_length(s) for s in segments)
            return Candidate(angle, offset, direction, camera, g, segments, phases, length, fitting), "ok"
        return None, last

    # ------------------------------------------------------------------------------------
    def plan_step(
        self,
        k: int,
        step: RemovalStep,
        arm: int,
        tool: str,
        present: npt.NDArray[np.bool_],
        arm_q: list[FloatArray],
        current_angle: float,
        fixed: tuple[float, FloatArray] | None = None,
        current_offset: FloatArray | None = None,
    ) -> tuple[Candidate | None, str]:
        """``fixed`` = (stage angle, offset): plan at that stage pose only (the other arm holds
        a part on the product meanwhile, so the stage cannot move). ``current_offset``: the
        stage's offset now; at the current angle it is tried first (staying costs no move)."""
        ctx, o = self.ctx, self.ctx.options
        s = ctx.structure
        part = step.part
        free = s.free_directions(part, present)
        # the sequence's direction first, unless a part left in place now blocks it
        dirs = [step.direction] if step.direction in free or not free else []
        dirs += [d for d in free if d != step.direction]
        head = ctx.heads.get(part) if ctx.needs_camera(part) else None
        point = s.centroids[part] if head is None else head.point
        choices, stage_reasons = rank_stage_choices(
            ctx.cell,
            arm,
            s.directions,
            dirs,
            point,
            current_angle,
            o,
            head,
            ahead=self.ahead[k] if k < len(self.ahead) else None,
        )
        if fixed is not None:
            choices = [ch for ch in choices if abs(ch.angle - fixed[0]) <= ANGLE_EPS]
            if not choices:
                stage_reasons.append(
                    f"angle {np.rad2deg(fixed[0]):.0f} deg (the other arm holds a part there): no admissible "
                    "direction or camera"
                )
        if not choices:
            return None, "stage: " + "; ".join(stage_reasons)
        remaining = [int(j) for j in np.flatnonzero(present) if j != part]
        self.step_start_checks = ctx.checks[0]
        stage = ctx.cell.config.stage
        may_offset = (
            fixed is None and ctx.cell.stage_enabled and stage.max_offset_m > 0 and o.offset_attempts > 0
        )
        offset0 = np.zeros(3) if fixed is None else np.asarray(fixed[1], dtype=float)
        failures: list[str] = []
        tried: set[tuple[float, int]] = set()
        for ch in choices:
            if (ch.angle, ch.direction) in tried:
                continue
            tried.add((ch.angle, ch.direction))
            off0 = offset0
            stay = fixed is None and current_offset is not None and abs(ch.angle - current_angle) <= ANGLE_EPS
            if stay and float(np.abs(np.asarray(current_offset)).max()) > OFFSET_EPS_M:
                off0 = np.asarray(current_offset, dtype=float)
            cand, why = self.attempt(
                part, ch.direction, ch.angle, off0, ch.camera, arm, tool, remaining, arm_q
            )
            if cand is None and off0 is not offset0:  # the nominal pose, as without an offset
                cand, why = self.attempt(
                    part, ch.direction, ch.angle, offset0, ch.camera, arm, tool, remaining, arm_q
                )
            if cand is not None:
                return cand, "ok"
            failures.append(f"angle {np.rad2deg(ch.angle):.0f} deg, direction {ch.direction}: {why}")
            log.debug("step %d part %d: %s", k, part, failures[-1])
            # an offset moves the product against the cell only: it cannot fix a grasp failure
            if may_offset and not why.startswith("grasp"):
                feasible: list[Candidate] = []
                for _ in range(o.offset_attempts):
                    if self.budget_left() <= 0:
                        break
                    off = self._offset(stage.max_offset_m)
                    cand, why = self.attempt(
                        part, ch.direction, ch.angle, off, ch.camera, arm, tool, remaining, arm_q
                    )
                    if cand is not None:
                        feasible.append(cand)
                if feasible:
                    best = min(feasible, key=lambda c: c.length)
                    self.c.offsets_used.append([float(x) for x in best.offset])
                    return best, "ok"
                failures.append(f"  + {o.offset_attempts} stage offsets: {why}")
            if len(failures) >= 8 or self.budget_left() <= 0:
                break
        return None, "; ".join(stage_reasons + failures)

    def _offset(self, max_offset: float) -> FloatArray:
        """Random horizontal stage offset, uniform in a disc of radius ``max_offset``."""
        r = max_offset * float(np.sqrt(self.rng.random()))
        a = float(self.rng.random()) * 2 * np.pi
        return np.array([r * np.cos(a), r * np.sin(a), 0.0])


def _change_tool(
    ctx: MotionContext,
    changes: list[ToolChange],
    arm_tool: list[str | None],
    arm_q: list[FloatArray],
    k: int,
    arm: int,
    kind: Tool,
    tool: str,
) -> None:
    """Mount ``tool`` (of ``kind``) on ``arm`` before step ``k``: a station change is recorded
    when the arm holds another tool."""
    current = arm_tool[arm]
    if current == tool:
        return
    cfg = ctx.cell.config
    prev = cfg.tool(current).kind if current else None
    station = cfg.arms[arm].tool_station
    changes.append(
        ToolChange(k, arm, prev, kind, _tool_change_time(ctx, arm, arm_q[arm], station.change_time_s))
    )
    arm_tool[arm] = tool


def _tool_change_time(ctx: MotionContext, arm: int, q: FloatArray, station_change_s: float) -> float:
    return tool_change_time(ctx.cell, arm, q, station_change_s)


def tool_change_time(cell: Cell, arm: int, q: FloatArray, station_change_s: float) -> float:
    """Estimate (s): straight joint-space round trip from ``q`` to arm ``arm``'s docking
    configuration + the station's change time. Raises :class:`InputError` if unreachable."""
    a = cell.arms[arm]
    q_dock = a.ik(cell.tool_station_pose(arm), seed=q, rng=np.random.default_rng(0), attempts=8)
    if q_dock is None:  # validated cells have a reachable station; be explicit if not
        raise InputError(
            f"tool station of arm {a.name!r} is not reachable",
            code="unreachable-tool-station",
            field=f"arms[{arm}]",
        )
    return 2.0 * travel_time(q, q_dock, a.max_velocity, a.max_acceleration) + station_change_s


LOOKAHEAD_STEPS = 8
OFFSET_EPS_M = 1e-6


def _offset_differs(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) > OFFSET_EPS_M


def turn_lookahead(
    angle_masks: npt.NDArray[np.int64], steps: list[RemovalStep], arms: list[int], angles: list[float]
) -> list[dict[float, int]]:
    """Per step k, for each allowed angle: how many of steps k+1.. (up to ``LOOKAHEAD_STEPS``)
    accept it in a row on their assigned arms (steps no arm may do are skipped). Turning to the
    angle with the longest run is the fewest turns for the assignment (the task level counts
    them so, :func:`planning_core.task.objectives.stage_turns`)."""
    masks = [int(angle_masks[st.part, a]) for st, a in zip(steps, arms, strict=True)]
    out: list[dict[float, int]] = []
    for k in range(len(steps)):
        runs: dict[float, int] = {}
        for i, angle in enumerate(angles):
            run = 0
            for mk in masks[k + 1 : k + 1 + LOOKAHEAD_STEPS]:
                if mk and not mk >> i & 1:
                    break
                run += 1 if mk else 0
            runs[angle] = run
        out.append(runs)
    return out


def plan_motions(
    assembly: Assembly,
    structure: StructureAnalysis,
    steps: list[RemovalStep],
    allocation: Allocation,
    cell: Cell,
    options: MotionOptions | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    sampler: GraspSampler | None = None,
    angle_masks: npt.NDArray[np.int64] | None = None,
) -> MotionPlan:
    """Motions of every removal step (see the module docstring).

    ``steps`` are in removal order (first removed first) and ``allocation.arms[k]`` /
    ``allocation.tools[k]`` give step ``k``'s arm and tool kind. Frames: cell frame (see
    :mod:`planning_core.motion.model`). Deterministic for a given ``options.seed``.
    ``angle_masks`` (per part and arm, :class:`planning_core.motion.reach.Reachability`):
    when the stage must turn, prefer the angle the following steps accept longest (fewer
    turns; see :func:`turn_lookahead`).
    """
    options = options or MotionOptions()
    if len(allocation.arms) != len(steps) or len(allocation.tools) != len(steps):
        raise InputError(
            "allocation and steps differ in length", code="allocation-mismatch", field="allocation"
        )
    n_arms = len(cell.arms)
    for k, a in enumerate(allocation.arms):
        if not 0 <= a < n_arms:
            raise InputError(f"step {k}: arm {a} does not exist (cell has {n_arms})", code="unknown-arm")
    t_start, cpu_start = time.perf_counter(), time.process_time()
    ctx = MotionContext.build(assembly, structure, cell, options, sampler)
    note = ctx.placement_note()
    if note:
        log.warning("%s", note)
    planner = MotionPlanner(ctx, np.random.default_rng(options.seed), cancel)
    if angle_masks is not None and cell.stage_enabled:
        planner.ahead = turn_lookahead(angle_masks, steps, allocation.arms, allowed_angles(cell))
    present = np.ones(structure.n, dtype=bool)
    arm_q = [np.asarray(a.home_q, dtype=float) for a in cell.arms]
    arm_tool: list[str | None] = [a.initial_tool for a in cell.config.arms]
    angle = 0.0
    offset: tuple[float, float, float] = NO_OFFSET  # the stage's translational offset, cell frame, m
    tasks: list[TaskMotion] = []
    changes: list[ToolChange] = []
    adjustments: list[PoseAdjustment] = []
    phases: list[dict[str, tuple[int, int]] | None] = []
    unplanned: dict[int, int] = {}  # part left in place -> its step
    fitted: dict[str, Fitting] = {}  # library driver -> the bit / socket + extension it carries
    held: dict[int, _Held] = {}  # carry-off step -> its motion, planned with the supported step

    def snapshot() -> _RunState:
        return _RunState(
            list(arm_tool),
            list(arm_q),
            list(changes),
            list(adjustments),
            dict(fitted),
            dict(held),
            angle,
            offset,
        )

    def rollback(state: _RunState) -> None:
        nonlocal angle, offset
        arm_tool[:], arm_q[:] = state.arm_tool, state.arm_q
        changes[:], adjustments[:] = state.changes, state.adjustments
        fitted.clear()
        fitted.update(state.fitted)
        held.clear()
        held.update(state.held)
        angle, offset = state.angle, state.offset

    def attempt(
        k: int, step: RemovalStep, arm: int, pre: _Held | None, why_held: str | None
    ) -> tuple[TaskMotion, dict[str, tuple[int, int]] | None]:
        """Plan step ``k`` on ``arm``; updates the run's state (tools held, joint values,
        changes, stage pose) as the step needs it."""
        nonlocal angle, offset
        part = step.part
        kind, names = cell.hand_tools_for(arm, allocation.tools[k])
        cfg_tool = cell.config.tool(names[0]) if names else None
        task = TaskMotion(
            step=k,
            part=part,
            name=assembly.parts[part].name,
            arm=arm,
            tool=kind,
            stage_angle_rad=angle,
            stage_offset_m=(0.0, 0.0, 0.0),
            grasp_pose=None,
            trajectory=[],
            duration_s=0.0,
            operation_s=cfg_tool.operation_time_s if cfg_tool else 0.0,
        )
        phase: dict[str, tuple[int, int]] | None = None
        cand: Candidate | None = None
        hold = -1
        if pre is not None and why_held is None:
            # the carry-off of a part held during the previous (supported) step: planned with it
            cand, tool = pre.cand, pre.tool
            cfg_tool = cell.config.tool(tool)
            _change_tool(ctx, changes, arm_tool, arm_q, k, arm, kind, tool)
            task.holds_during = k - 1
        elif why_held is not None:
            task.reason = why_held
        elif not names:
            task.reason = f"tool: arm {cell.arms[arm].name!r} has no {kind.value} tool"
        else:
            current = arm_tool[arm]
            tool = current if current in names else names[0]
            cfg_tool = cell.config.tool(tool)
            _change_tool(ctx, changes, arm_tool, arm_q, k, arm, kind, tool)
            if step.holds >= 0 and k + 1 < len(steps) and steps[k + 1].part == step.holds:
                hold = step.holds
                cand, why = _plan_supported(
                    planner,
                    ctx,
                    (k, step, steps[k + 1]),
                    arm,
                    tool,
                    allocation,
                    present,
                    arm_q,
                    arm_tool,
                    (angle, np.asarray(offset)),
                    held,
                )
            else:
                cand, why = planner.plan_step(
                    k, step, arm, tool, present, arm_q, angle, current_offset=np.asarray(offset)
                )
                # no motion with the tool in hand: a cell changes to another tool that does the
                # same job (another driver, the other hand tool when no grasp was found)
                alternatives = [(kind, t) for t in names if t != tool]
                # when the labelled hand tool finds no grasp, the other one is tried (ours)
                alt_kind = OTHER_HAND.get(kind)
                if alt_kind is not None and "grasp:" in why:
                    alternatives += [(alt_kind, t) for t in cell.tools_for(arm, alt_kind)]
                for alt, alt_tool in alternatives:
                    if cand is not None:
                        break
                    cand, why_alt = planner.plan_step(
                        k, step, arm, alt_tool, present, arm_q, angle, current_offset=np.asarray(offset)
                    )
                    if cand is None:
                        why = f"{why}; with {alt_tool} instead: {why_alt}"
                        continue
                    # the change recorded for the first tool is replaced by one to this tool
                    changes[:] = [c for c in changes if not (c.step == k and c.arm == arm)]
                    arm_tool[arm] = current
                    _change_tool(ctx, changes, arm_tool, arm_q, k, arm, alt, alt_tool)
                    tool, kind = alt_tool, alt
                    cfg_tool = cell.config.tool(alt_tool)
                    task.tool = alt
            if cand is None:
                task.reason = why
        if cand is not None and task.reason is None:
            assert cfg_tool is not None
            task.tool_name = cfg_tool.name
            model = cell.arms[arm]
            op = cfg_tool.operation_time_s
            if cand.fitting is not None:
                op += cand.fitting.extra_time_s
                task.fitting, task.tool_detail = cand.fitting, cand.fitting.describe()
                _record_fitting_change(changes, fitted, k, arm, cand.fitting, cfg_tool)
            insert_seg = cand.phase_segments["insert"][0]
            ts, qs = time_path(cand.segments, model.max_velocity, model.max_acceleration, {insert_seg: op})
            task.trajectory = [
                JointWaypoint(float(t), tuple(float(x) for x in q)) for t, q in zip(ts, qs, strict=True)
            ]
            task.duration_s = float(ts[-1]) if len(ts) else op
            task.operation_s = op
            task.path_length_rad = cand.length
            task.stage_offset_m = (float(cand.offset[0]), float(cand.offset[1]), float(cand.offset[2]))
            task.grasp_pose = [[float(x) for x in row] for row in cand.grasp.tcp]
            task.camera = cand.camera
            if abs(cand.angle - angle) > ANGLE_EPS or _offset_differs(task.stage_offset_m, offset):
                adjustments.append(
                    PoseAdjustment(
                        k,
                        angle,
                        cand.angle,
                        cell.config.stage.pose_adjust_time_s,
                        from_offset_m=offset,
                        to_offset_m=task.stage_offset_m,
                    )
                )
                angle, offset = cand.angle, task.stage_offset_m
            task.stage_angle_rad = cand.angle
            arm_q[arm] = qs[-1]
            phase = _waypoint_phases(cand)
            if task.holds_during is not None:
                # the part was grasped before the supported step: that much of the task ran then
                task.held_s = float(ts[phase["extract"][0]])
            if hold >= 0:
                task.supported_by = allocation.arms[k + 1]
        return task, phase

    for k, step in enumerate(steps):
        planner.check_cancel()
        t0 = time.perf_counter()
        part = step.part
        pre = held.pop(k, None)
        why_held = held_by_unplanned(assembly, structure, part, present, unplanned)
        arm = allocation.arms[k]
        # a plain step (no held part, nothing unplanned holding it) may go to another arm
        may_fail_over = options.arm_failover and pre is None and why_held is None and step.holds < 0
        before = snapshot() if may_fail_over else None
        task, phase = attempt(k, step, arm, pre, why_held)
        if before is not None and not task.planned:
            # the other arms try it too (ours): the allocation assumed the assigned arm can
            # do it, and the pre-check is conservative in both directions
            first = snapshot()
            tried = []
            for other in range(n_arms):
                if other == arm or not cell.hand_tools_for(other, allocation.tools[k])[1]:
                    continue
                if angle_masks is not None and not angle_masks[part, other]:
                    continue  # the pre-check found no stage angle for it: not worth a search
                rollback(before)
                alt_task, alt_phase = attempt(k, step, other, None, None)
                if alt_task.planned:
                    allocation.notes.append(
                        f"step {k} ({task.name}): planned on {cell.arms[other].name} instead of "
                        f"{cell.arms[arm].name} (motion level: {_short(task.reason)})"
                    )
                    allocation.arms[k] = other
                    task, phase = alt_task, alt_phase
                    break
                tried.append(f"on {cell.arms[other].name} instead: {_short(alt_task.reason)}")
            else:
                rollback(first)
                if tried:
                    task.reason = f"{task.reason}; " + "; ".join(tried)
        if task.planned:
            present[part] = False
        else:
            unplanned[part] = k
        task.planning_time_s = time.perf_counter() - t0
        tasks.append(task)
        phases.append(phase)
        if progress is not None:
            progress(
                (k + 1) / max(len(steps), 1),
                {
                    "step": k,
                    "planned": sum(t.planned for t in tasks),
                    "failed": sum(not t.planned for t in tasks),
                },
            )
    times = np.array([t.planning_time_s for t in tasks]) if tasks else np.zeros(1)
    stats: dict[str, Any] = planner.c.to_dict()
    stats.update(
        {
            "planned": sum(t.planned for t in tasks),
            "failed": sum(not t.planned for t in tasks),
            "tool_changes": len(changes),
            "pose_adjustments": len(adjustments),
            "planning_time_s": time.perf_counter() - t_start,
            "planning_cpu_s": time.process_time() - cpu_start,  # wall time is inflated on a busy machine
            "planning_time_per_task_s": {
                "median": float(np.median(times)),
                "p95": float(np.percentile(times, 95)),
                "max": float(times.max()),
            },
            "phases": [None if p is None else {k: list(v) for k, v in p.items()} for p in phases],
            "notes": [n for n in [ctx.placement_note()] if n],
            "seed": options.seed,
            "collision_checks": ctx.checks[0],
        }
    )
    return MotionPlan(tasks=tasks, tool_changes=changes, pose_adjustments=adjustments, stats=stats)


@dataclass
class _RunState:
    """What one step's planning changes in the run (tools held, joint values, recorded
    changes and pose adjustments, fittings, held parts, stage pose), to undo an attempt
    on one arm before another arm tries the step (``plan_motions``' snapshot / rollback)."""

    arm_tool: list[str | None]
    arm_q: list[FloatArray]
    changes: list[ToolChange]
    adjustments: list[PoseAdjustment]
    fitted: dict[str, Fitting]
    held: dict[int, _Held]
    angle: float
    offset: tuple[float, float, float]


def _short(reason: str | None, limit: int = 200) -> str:
    """A failure reason cut to ``limit`` characters for a note."""
    text = reason or "no reason recorded"
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass
class _Held:
    """The carry-off of a held part, planned together with the supported step before it."""

    cand: Candidate
    tool: str


def _plan_supported(
    planner: MotionPlanner,
    ctx: MotionContext,
    pair: tuple[int, RemovalStep, RemovalStep],
    arm: int,
    tool: str,
    allocation: Allocation,
    present: npt.NDArray[np.bool_],
    arm_q: list[FloatArray],
    arm_tool: list[str | None],
    stage_pose: tuple[float, FloatArray],
    held: dict[int, _Held],
) -> tuple[Candidate | None, str]:
    """A supported removal (ours, issue 10): step ``k`` takes ``step.part`` out while the other
    arm holds ``carry.part``, which it carries off as step ``k + 1``.

    The holder's whole motion is planned first, as if the supported part were already gone
    (its extraction happens after); its approach and grasp are then re-checked with that part
    still present. The supported step is planned at the holder's stage pose (the stage cannot
    turn while a part is held) with the holder frozen at its grasp. On success the holder's
    motion is stored in ``held`` for step ``k + 1``.
    """
    k, step, carry = pair
    cell = ctx.cell
    names = ctx.structure.part_names
    q = carry.part
    holder = allocation.arms[k + 1]
    if holder == arm:
        return (
            None,
            f"supported removal: {names[q]} needs another arm than the one removing {names[step.part]}",
        )
    choices = cell.tools_for(holder, allocation.tools[k + 1])
    if not choices:
        return (
            None,
            f"supported removal: arm {cell.arms[holder].name!r} has no {allocation.tools[k + 1].value} tool",
        )
    current = arm_tool[holder]
    tool_q = current if current in choices else choices[0]
    without = present.copy()
    without[step.part] = False
    angle, offset = stage_pose
    cand_q, why = planner.plan_step(
        k + 1, carry, holder, tool_q, without, arm_q, angle, current_offset=offset
    )
    if cand_q is None:
        return None, f"supported removal: the other arm cannot hold and carry off {names[q]}: {why}"
    # the approach and the grasp happen while the supported part is still there
    T = cell.product_transform(cand_q.angle, cand_q.offset)
    remaining = [int(j) for j in np.flatnonzero(present) if j != q]
    scene = ctx.scene(holder, tool_q, ctx.worlds(remaining, T, holder, arm_q), part=q, fitting=cand_q.fitting)
    upto = cand_q.phase_segments["insert"][1]
    res = ctx.options.validity_resolution_rad
    for seg in cand_q.segments[:upto]:
        if not scene.valid(seg[0]) or any(
            not scene.segment_valid(a, b, res) for a, b in itertools.pairwise(seg)
        ):
            return (
                None,
                f"supported removal: reaching {names[q]}, the holding arm hits {names[step.part]} "
                "or the product",
            )
    grasp_q = cand_q.segments[upto - 1][-1]
    frozen = [np.asarray(x) for x in arm_q]
    frozen[holder] = np.asarray(grasp_q, dtype=float)
    cand, why = planner.plan_step(
        k, step, arm, tool, present, frozen, angle, fixed=(cand_q.angle, cand_q.offset)
    )
    if cand is None:
        return None, f"supported removal (arm {cell.arms[holder].name!r} holding {names[q]}): {why}"
    held[k + 1] = _Held(cand_q, tool_q)
    return cand, "ok"


def _record_fitting_change(
    changes: list[ToolChange],
    fitted: dict[str, Fitting],
    k: int,
    arm: int,
    fitting: Fitting,
    tool: ToolConfig,
) -> None:
    """A change of bit, socket or extension before step ``k``: ``ToolLibrary.change_time_s`` on
    the arm's tool-change (S1) resource, merged into the station tool change of the same step
    if there is one (one S1 per job). A driver's first fitting is taken as mounted when the
    cell is set up (like an arm's initial tool); it keeps its fitting while docked."""
    prev = fitted.get(tool.name)
    fitted[tool.name] = fitting
    if prev is None or prev == fitting or tool.library is None:
        return
    dt = tool.library.change_time_s
    detail = f"{tool.name}: {prev.label} -> {fitting.label}"
    for i, c in enumerate(changes):
        if c.step == k and c.arm == arm:
            changes[i] = replace(c, duration_s=c.duration_s + dt, fitting_s=c.fitting_s + dt, detail=detail)
            return
    changes.append(ToolChange(k, arm, tool.kind, tool.kind, dt, fitting_s=dt, detail=detail))


def held_by_unplanned(
    assembly: Assembly,
    structure: StructureAnalysis,
    part: int,
    present: npt.NDArray[np.bool_],
    unplanned: dict[int, int],
) -> str | None:
    """Why ``part`` cannot come out while the parts of unplanned steps stay, or None.

    Judged like the sequence level's feasibility: a fastener still in place holds it, or
    every direction is blocked by parts still in place. Only parts of unplanned steps
    are named: the sequence was feasible when every step was assumed done."""

    def label(parts: list[int]) -> str:
        return ", ".join(f"{assembly.parts[j].name} (step {unplanned[j] + 1}, not planned)" for j in parts)

    fasteners = [f for f in structure.fastened_by(part, present) if f in unplanned]
    if fasteners:
        return "depends on an unplanned step: still fastened by " + label(fasteners)
    if not structure.free_directions(part, present):
        others = present.copy()
        others[part] = False
        near = np.flatnonzero(structure.blocking[:, part, :].any(axis=0) & others)
        blockers = sorted({int(j) for j in near} & set(unplanned))
        if blockers:
            why = "depends on an unplanned step: blocked in every direction while "
            return why + label(blockers) + " stay"
    return None


def _waypoint_phases(cand: Candidate) -> dict[str, tuple[int, int]]:
    """Waypoint index ranges [first, last] per phase, matching :func:`time_path` output.

    The dwell at the grasp adds one waypoint right after the ``insert`` segment.
    """
    out: dict[str, tuple[int, int]] = {}
    idx = 0  # index of the first vertex of the current segment
    dwell_after = cand.phase_segments["insert"][0]
    seg_phase = {}
    for name, (a, b) in cand.phase_segments.items():
        for s in range(a, b):
            seg_phase[s] = name
    for s, seg in enumerate(cand.segments):
        end = idx + len(seg) - 1
        name = seg_phase[s]
        lo, _ = out.get(name, (idx, end))
        out[name] = (lo, end)
        idx = end
        if s == dwell_after:
            idx += 1
    return out


__all__ = ["Candidate", "MotionPlanner", "plan_motions"]
