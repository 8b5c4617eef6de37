"""The plan document: the JSON a plan is published as, its schema, and text summaries.

The document is described by the pydantic models below; ``openapi/plan.schema.json``
is generated from :class:`PlanDocument` (``python -m planning_core.document``) and a test
fails when the two drift. Conventions: seconds, metres, radians; ``sequence`` is in
removal order (first removed first); arm indices are 0-based with the arm's name given.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from planning_core.options import PlanOptions

if TYPE_CHECKING:
    from planning_core.plan import Plan

SCHEMA_VERSION: Literal[1] = 1


class _Doc(BaseModel):
    # exact: a field the document gains must be described here (and so in the schema)
    model_config = ConfigDict(extra="forbid")


class SequenceStepDoc(_Doc):
    step: int = Field(description="0 = first part removed")
    part: int = Field(description="part id (index in the assembly)")
    name: str = Field(description="part name as in the CAD file")
    subassembly: str | None = Field(
        None,
        description="'/'-separated sub-assembly path ('' = top level); see assembly.subassemblies",
    )
    kind: str
    tool: str = Field(description="gripper | suction | driver")
    direction: list[float] = Field(description="unit removal direction, assembly frame (+z up)")


class LeftInPlaceDoc(_Doc):
    part: int
    name: str
    reason: str


class AllocationStepDoc(_Doc):
    step: int
    part: int
    name: str
    arm: int = Field(description="0-based arm index")
    arm_name: str
    tool: str


class TaskObjectivesDoc(_Doc):
    parallel: float = Field(description="f_parallel, in [0, 1]")
    change: float = Field(description="f_change (tool changes), in [0, 1]")
    distance: float = Field(description="f_distance (arm travel), in [0, 1]")


class AllocationFrontDoc(_Doc):
    arms: list[int] = Field(description="0-based arm per removal step")
    objectives: TaskObjectivesDoc


class AllocationDoc(_Doc):
    steps: list[AllocationStepDoc]
    objectives: TaskObjectivesDoc
    tool_changes: int
    stage_turns: int = Field(
        0,
        description="stage turns the assignment needs by the task level's estimate (the schedule's "
        "pose adjustments are the motion level's actual count)",
    )
    method: str
    front: list[AllocationFrontDoc] = Field(default_factory=list, description="non-dominated assignments")
    notes: list[str] = Field(default_factory=list)


class WaypointDoc(_Doc):
    t_s: float
    q: list[float] = Field(description="joint values, radians, URDF joint order")


class MotionDoc(_Doc):
    step: int
    part: int
    name: str
    arm: int
    tool: str
    stage_angle_rad: float
    stage_offset_m: list[float]
    grasp_pose: list[list[float]] | None = Field(description="4x4 TCP pose, cell frame")
    trajectory: list[WaypointDoc]
    duration_s: float
    camera: str | None = None
    reason: str | None = Field(None, description="why no motion could be planned (null: planned)")
    supported_by: int | None = Field(
        None, description="supported removal: the arm (0-based) holding another part during this step"
    )
    holds_during: int | None = Field(
        None, description="carry-off: the supported step during which this part was held"
    )
    held_s: float = Field(0.0, description="time of this task spent before the supported step ended")
    operation_s: float = Field(0.0, description="time at the part: grip / seal / unscrew")
    path_length_rad: float = Field(0.0, description="joint-space length of the trajectory")
    planning_time_s: float = Field(0.0, description="wall-clock time the motion level spent on this step")
    tool_detail: str | None = Field(
        None,
        description="a driver with a bit / socket library: the fitting used, e.g. "
        "'a_driver + PH2 bit + 75 mm extension' (null: the tool as configured)",
    )
    tool_name: str | None = Field(
        None,
        description="the cell's tool that did the step, e.g. 'a_angle_driver' (an arm may carry several "
        "tools of one kind and try them in turn); null when not planned",
    )


class ScheduleTaskDoc(_Doc):
    id: str
    job: int = Field(description="removal step of the job")
    part: int
    name: str
    stage: Literal[0, 1, 2, 3, 4, 5] = Field(
        description="0 re-fixture (manual or robot flip), 1 tool change, 2 pose adjustment, 3 disassembly, "
        "4 hold (the other arm holds a part during a supported removal), 5 the holding arm's tool change"
    )
    kind: Literal["tool_change", "pose_adjustment", "disassembly", "refixture", "hold"]
    resource: str = Field(
        description="Arm{k}_S1 | ExternalAxis_S2 | Arm{k}_S3 | Operator | Arm1+Arm2 (robot flip)"
    )
    start_s: float
    end_s: float
    manual: bool = Field(False, description="done by the operator (a manual re-fixture), not by a robot")


class ScheduleDoc(_Doc):
    makespan_s: float
    solver_status: str
    lower_bound_s: float
    gap: float
    solve_time_s: float
    tool_changes: int
    pose_adjustments: int
    tasks: list[ScheduleTaskDoc]
    second_pass_status: str | None = Field(
        None, description="status of the earliest-start pass at the minimum makespan (null: not run)"
    )


class SequenceObjectivesDoc(_Doc):
    difficulty: float
    efficiency: float
    priority: float
    allocation: float


class FrontMemberDoc(_Doc):
    order: list[int]
    objectives: SequenceObjectivesDoc


class GenerationDoc(_Doc):
    generation: int
    elapsed_s: float
    best: list[float] = Field(description="per objective (difficulty, efficiency, priority, allocation)")
    mean: list[float]
    hypervolume: float
    share_feasible: float


class SequenceSummaryDoc(_Doc):
    removed: int = Field(description="parts the chosen order removes")
    init_method: str
    evaluations: int
    choice_rule: str


class ToolChangeDoc(_Doc):
    step: int = Field(description="happens before this removal step")
    arm: int
    from_tool: str | None
    to_tool: str
    duration_s: float
    fitting_s: float = Field(description="part of duration_s spent changing bit / socket / extension")
    detail: str | None


class PoseAdjustmentDoc(_Doc):
    step: int
    from_angle_rad: float
    to_angle_rad: float
    duration_s: float
    from_offset_m: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="stage offset before the move, cell frame, m"
    )
    to_offset_m: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="stage offset after the move (a move with the same angle only shifts the product)",
    )


class AttemptsDoc(_Doc):
    attempts: int
    success: int


class PercentilesDoc(_Doc):
    median: float
    p95: float
    max: float


class ParallelDoc(_Doc):
    """Parallel disassembly (``options.schedule.allow_parallel_s3``): which step pairs run at
    the same time on two arms in the schedule (planning_core.motion.concurrency)."""

    candidates: int = Field(description="step pairs on two arms, within the window, parts not interacting")
    refused: int = Field(
        description="pairs made serial: their motions collided (or were undecided) as placed"
    )
    rounds: int = Field(description="solve-and-check rounds until every overlap was collision-free")
    narrow_phase_checks: int
    fell_back_to_serial: bool = Field(
        False, description="the rounds or the schedule level's time limit ran out: every disassembly in turn"
    )
    pairs: list[list[int]] = Field(
        description="step pairs (a < b) whose disassemblies overlap in the schedule"
    )


class MotionStatsDoc(_Doc):
    ik: AttemptsDoc
    grasps: AttemptsDoc
    paths: AttemptsDoc
    offsets_used: list[list[float]] = Field(description="stage offsets (m) used, one per use")
    planned: int
    failed: int
    tool_changes: int
    pose_adjustments: int
    planning_time_s: float
    planning_cpu_s: float
    planning_time_per_task_s: PercentilesDoc
    phases: list[dict[str, list[int]] | None] = Field(
        description="per task: waypoint index ranges of approach / insert / extract / retreat"
    )
    notes: list[str]
    seed: int
    collision_checks: int
    parallel: ParallelDoc | None = None


class PartRefDoc(_Doc):
    part: int
    name: str


class AssemblyDoc(_Doc):
    name: str
    source: str
    parts: int = Field(description="parts of this plan (a unit counts once; see imported_parts)")
    base: PartRefDoc
    targets: list[PartRefDoc]
    unit_scale: float = Field(description="metres per file unit applied on import")
    notes: list[str]
    subassemblies: SubAssemblyDoc
    imported_parts: list[str] = Field(description="names of the parts as imported")


class SubAssemblyDoc(_Doc):
    name: str
    path: str
    parts: list[int]
    children: list[SubAssemblyDoc]


class CellDoc(_Doc):
    name: str
    arms: list[str]
    rotary_stage: bool


class StuckDoc(_Doc):
    part: str
    reason: str


class StructureUnitDoc(_Doc):
    parts: list[str]
    reason: str


class StructureDoc(_Doc):
    parts: int
    parts_by_kind: dict[str, list[str]] = Field(description="kind (base | fastener | regular) -> part names")
    base: str
    directions: list[str]
    contacts: int
    connections: int
    constraint_edges: int
    removable_now: list[str]
    greedy_peel_removed: int
    stuck: list[StuckDoc]
    units: list[StructureUnitDoc]
    timings_s: dict[str, float] = Field(description="seconds per stage of the analysis")
    notes: list[str]


class FailureDoc(_Doc):
    level: str
    reason: str


class LearnedPrecedenceDoc(_Doc):
    first: int = Field(description="part id (imported product) to remove first")
    first_name: str
    then: int = Field(description="part id whose tool needed it gone")
    then_name: str
    reason: str


class FeedbackRoundDoc(_Doc):
    round: int = Field(description="0: no feedback yet")
    constraints: list[LearnedPrecedenceDoc] = Field(description="precedences in force in this round")
    planned: int = Field(description="removals with a collision-checked trajectory")
    steps: int = Field(description="removal steps of the round's sequence")
    task_time_s: float
    kept: bool = Field(description="the round the plan uses (most planned, then least task time)")


class FlipDoc(_Doc):
    feasible: bool
    reason: str | None = Field(description="why no flip was possible (null: planned)")
    stage_angle_rad: float = Field(description="stage angle at which the arms take the product")
    place_stage_angle_rad: float = Field(
        description="stage angle of the next pose when the product is set down"
    )
    axis: list[float] = Field(description="unit turn axis, cell frame, horizontal, from arm 0 towards arm 1")
    angle_rad: float
    lift_m: float = Field(description="lift before the turn (clears the fixture while turning)")
    mass_kg: float = Field(description="estimated mass of what is turned")
    tools: list[str] = Field(description="gripper per arm")
    grasp_poses: list[list[list[float]]] = Field(description="4x4 TCP pose per arm at the grasp, cell frame")
    trajectories: list[list[WaypointDoc]] = Field(
        description="per arm, home -> grasp -> turn -> release -> home"
    )
    tool_change_s: list[float] = Field(
        description="per arm: time to mount its gripper first (0: already held)"
    )
    duration_s: float
    held: list[int] = Field(description="[first, last] trajectory waypoint index with the product held")


class FixturePhaseDoc(_Doc):
    index: int = Field(description="1 = after the first re-fixture")
    orientation: str = Field(description="face of the imported product down on the fixture")
    rotation: list[list[float]] = Field(description="3x3, imported assembly frame -> this pose's frame")
    refixture_s: float = Field(
        description="duration of the re-fixture before this pose (a flip: incl. gripper mounts)"
    )
    method: Literal["operator", "robot"] = Field(
        "operator", description="operator: manual re-fixture; robot: both arms flip the product (see flip)"
    )
    flip: FlipDoc | None = Field(None, description="the planned two-arm flip (method robot)")
    reason: str = Field(description="why this orientation (removable parts per candidate)")
    parts: list[int] = Field(description="part ids (imported product) present when the pose starts")
    sequence: list[SequenceStepDoc] = Field(description="removal order; steps continue the plan's numbering")
    motions: list[MotionDoc]
    left_in_place: list[LeftInPlaceDoc]
    feedback: list[FeedbackRoundDoc]


class NotPlannedDoc(_Doc):
    part: int = Field(description="part id in the imported product")
    name: str
    reason: str = Field(description="why, in the last pose the part was in (blockers, tool hits, camera)")


class UnitDoc(_Doc):
    part: int = Field(
        description="part id of the unit in this plan (the plan's parts are the contracted product)"
    )
    name: str
    kind: Literal["interlocked", "subassembly"] = Field(
        description="interlocked: a group of parts each blocked by another member; subassembly: the "
        "smallest imported sub-assembly around such a group"
    )
    path: str | None = Field(None, description="sub-assembly path of a 'subassembly' unit")
    members: list[int] = Field(description="part ids in the imported product (assembly.imported_parts)")
    member_names: list[str]
    reason: str = Field(
        description="why the members cannot leave one by one; the unit is taken apart off the cell"
    )


class CoverageDoc(_Doc):
    parts: int = Field(description="non-base parts of the product as imported (a unit counts its members)")
    planned: int = Field(
        description="non-base imported parts removed with a collision-checked trajectory (alone or in a unit)"
    )
    fraction: float
    refixtures: int
    not_planned: list[NotPlannedDoc]


class PlanDocument(_Doc):
    """A disassembly plan as published by the CLI (plan.json) and the REST API."""

    schema_version: Literal[1] = SCHEMA_VERSION
    status: Literal["succeeded", "failed"]
    failure: FailureDoc | None
    levels_run: list[str]
    assembly: AssemblyDoc
    cell: CellDoc
    options: PlanOptions
    seed: int
    structure: StructureDoc | None = Field(description="structural analysis summary")
    sequence: list[SequenceStepDoc] | None
    left_in_place: list[LeftInPlaceDoc]
    unreachable_targets: list[PartRefDoc]
    pareto_front: list[FrontMemberDoc]
    history: list[GenerationDoc]
    objectives: SequenceObjectivesDoc | None
    allocation: AllocationDoc | None
    motions: list[MotionDoc] | None
    tool_changes: list[ToolChangeDoc] | None
    pose_adjustments: list[PoseAdjustmentDoc] | None
    schedule: ScheduleDoc | None
    timings: dict[str, float]
    versions: dict[str, str]
    orientation: str = Field("upright", description="fixture pose of the top-level levels' results")
    feedback: list[FeedbackRoundDoc] = Field(
        default_factory=list, description="motion -> sequence feedback rounds of the first pose"
    )
    fixture_phases: list[FixturePhaseDoc] = Field(
        default_factory=list, description="planning continued after each re-fixture (manual or robot flip)"
    )
    fixture_notes: list[str] = Field(default_factory=list)
    units: list[UnitDoc] = Field(
        default_factory=list,
        description="unit removals: groups of imported parts that leave as one body (part ids of this "
        "plan then index the contracted product; assembly.imported_parts names the imported ones)",
    )
    coverage: CoverageDoc | None = None
    sequence_summary: SequenceSummaryDoc | None = Field(None, description="how the chosen order was found")
    motion_stats: MotionStatsDoc | None = Field(None, description="motion level counts and timings")


def plan_document(plan: Plan) -> dict[str, Any]:
    """Build the JSON-ready plan document (validated against :class:`PlanDocument` in tests)."""
    from planning_core.structure.summary import summary

    a = plan.assembly
    s = plan.structure
    seq = plan.sequence
    names = [p.name for p in a.parts]
    doc: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "status": plan.status if plan.status in ("succeeded", "failed") else "failed",
        "failure": (
            {"level": plan.failed_level, "reason": plan.failure_reason} if plan.status == "failed" else None
        ),
        "levels_run": list(plan.levels_run),
        "assembly": {
            "name": a.name,
            "source": a.source,
            "parts": len(a.parts),
            "base": {"part": a.base, "name": names[a.base]},
            "targets": [{"part": t, "name": names[t]} for t in a.targets],
            "unit_scale": a.unit_scale,
            "notes": list(a.notes),
            "subassemblies": a.subassembly_tree().to_dict(),
            "imported_parts": [p.name for p in plan.imported_assembly.parts],
        },
        "cell": {
            "name": plan.cell.name,
            "arms": [arm.name for arm in plan.cell.arms],
            "rotary_stage": plan.cell.stage.enabled,
        },
        "options": plan.options.model_dump(mode="json"),
        "seed": plan.options.seed,
        "structure": summary(s) if s is not None else None,
        "sequence": None,
        "left_in_place": [],
        "unreachable_targets": [],
        "pareto_front": [],
        "history": [],
        "objectives": None,
        "allocation": None,
        "motions": None,
        "tool_changes": None,
        "pose_adjustments": None,
        "sequence_summary": None,
        "motion_stats": None,
        "schedule": None,
        "timings": {k: round(v, 4) for k, v in plan.timings.items()},
        "versions": dict(plan.versions),
    }
    if s is not None and seq is not None:
        sj = seq.to_json(s.part_names, s.directions)
        doc["sequence"] = [
            {
                "step": st["step"],
                "part": st["part"],
                "name": st["name"],
                "subassembly": a.parts[st["part"]].subassembly,
                "kind": s.kinds[st["part"]].value,
                "tool": s.tools[st["part"]].value,
                "direction": st["direction"],
            }
            for st in sj["sequence"]
        ]
        doc["left_in_place"] = sj["left_in_place"]
        doc["unreachable_targets"] = sj["unreachable_targets"]
        doc["pareto_front"] = [{"order": f["order"], "objectives": f["objectives"]} for f in sj["front"]]
        doc["history"] = sj["history"]
        doc["objectives"] = sj["objectives"]
        doc["sequence_summary"] = {
            "removed": sj["removed"],
            "init_method": sj["init_method"],
            "evaluations": sj["evaluations"],
            "choice_rule": sj["choice_rule"],
        }
    if plan.allocation is not None and seq is not None and s is not None:
        aj = plan.allocation.to_json(seq.chosen.order, s.part_names)
        for step in aj["steps"]:
            step["arm_name"] = plan.cell.arms[step["arm"]].name
        doc["allocation"] = aj
    if plan.motion is not None:
        mj = plan.motion.to_json()
        doc["motions"] = mj["motions"]
        doc["tool_changes"] = mj["tool_changes"]
        doc["pose_adjustments"] = mj["pose_adjustments"]
        doc["motion_stats"] = mj["stats"]
    if plan.schedule is not None:
        doc["schedule"] = plan.schedule.to_json()
    doc["orientation"] = plan.orientation
    doc["feedback"] = _feedback_docs(plan, list(range(len(a.parts))))
    doc["fixture_phases"] = _phase_docs(plan)
    doc["fixture_notes"] = list(plan.fixture_notes)
    doc["units"] = [
        {
            "part": u.part,
            "name": u.name,
            "kind": u.kind,
            "path": u.path,
            "members": list(u.members),
            "member_names": list(u.member_names),
            "reason": u.reason,
        }
        for u in plan.units
    ]
    doc["coverage"] = _coverage(plan) if plan.motion is not None else None
    return doc


def _feedback_docs(p: Plan, part_map: list[int]) -> list[dict[str, Any]]:
    """Feedback rounds of one pose, part ids mapped to the imported product's."""
    s = p.structure
    names = s.part_names if s is not None else []
    return [
        {
            "round": r.index,
            "constraints": [
                {
                    "first": part_map[c.first],
                    "first_name": names[c.first],
                    "then": part_map[c.then],
                    "then_name": names[c.then],
                    "reason": c.reason,
                }
                for c in r.constraints
            ],
            "planned": r.planned,
            "steps": r.steps,
            "task_time_s": r.task_time_s,
            "kept": r.kept,
        }
        for r in p.feedback
    ]


def _phase_docs(plan: Plan) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    offset = len(plan.sequence.chosen.steps) if plan.sequence is not None else 0
    for ph in plan.phases:
        sub, m = ph.plan, ph.part_map
        s, seq = sub.structure_done, sub.sequence_done  # a phase is a planned pose
        sj = seq.to_json(s.part_names, s.directions)
        motions = []
        if sub.motion is not None:
            for md in sub.motion.to_json()["motions"]:
                motions.append({**md, "step": md["step"] + offset, "part": m[md["part"]]})
        out.append(
            {
                "index": ph.index,
                "orientation": ph.orientation,
                "rotation": ph.rotation,
                "refixture_s": ph.refixture_s,
                "method": ph.method,
                "flip": None if ph.flip is None or not ph.flip.feasible else ph.flip.to_json(),
                "reason": ph.reason,
                "parts": list(m),
                "sequence": [
                    {
                        "step": st["step"] + offset,
                        "part": m[st["part"]],
                        "name": st["name"],
                        "kind": s.kinds[st["part"]].value,
                        "tool": s.tools[st["part"]].value,
                        "direction": st["direction"],
                    }
                    for st in sj["sequence"]
                ],
                "motions": motions,
                "left_in_place": [{**x, "part": m[x["part"]]} for x in sj["left_in_place"]],
                "feedback": _feedback_docs(sub, m),
            }
        )
        offset += len(seq.chosen.steps)
    return out


def not_planned_reasons(plan: Plan) -> dict[int, str]:
    """Why each non-base part the plan does not remove stays, in the last pose it was in."""
    last = plan.phases[-1].plan if plan.phases else plan
    part_map = plan.phases[-1].part_map if plan.phases else list(range(len(plan.assembly.parts)))
    done = set(plan.planned_parts())
    out: dict[int, str] = {}
    pose = f" (pose {last.orientation})" if plan.phases else ""
    if last.motion is not None:
        for t in last.motion.tasks:
            if not t.planned and part_map[t.part] not in done:
                out[part_map[t.part]] = f"motion{pose}: {t.reason}"
    if last.sequence is not None:
        for lp in last.sequence.left_in_place:
            orig = part_map[lp.part]
            if orig not in done and orig != plan.assembly.base:
                out.setdefault(orig, f"sequence{pose}: {lp.reason}")
    for i in range(len(plan.assembly.parts)):
        if i != plan.assembly.base and i not in done:
            out.setdefault(i, "not reached by the plan" + pose)
    return dict(sorted(out.items()))


def _coverage(plan: Plan) -> dict[str, Any]:
    """Coverage over the imported product: a unit's members count as planned with it."""
    a = plan.imported_assembly
    movers = len(a.parts) - 1
    planned = len(set(plan.planned_imported_parts()))
    return {
        "parts": movers,
        "planned": planned,
        "fraction": planned / movers if movers else 1.0,
        "refixtures": len(plan.phases),
        "not_planned": [
            {"part": m, "name": a.parts[m].name, "reason": why}
            for i, why in not_planned_reasons(plan).items()
            for m in plan.members_of(i)
        ],
    }


def write_outputs(plan: Plan, out: Path) -> list[Path]:
    """Write plan.json, schedule.json and the Gantt chart (SVG + PNG) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "plan.json"]
    files[0].write_text(json.dumps(plan.to_json(), indent=1))
    if plan.schedule is not None:
        from planning_core.schedule import render_gantt

        files.append(out / "schedule.json")
        files[-1].write_text(json.dumps(plan.schedule_json(), indent=1))
        render_gantt(
            plan.schedule,
            svg_path=out / "gantt.svg",
            png_path=out / "gantt.png",
            title=f"{plan.assembly.name} — {plan.cell.name}"
            + ("" if plan.cell.stage.enabled else " (no rotary stage)"),
        )
        files += [out / "gantt.svg", out / "gantt.png"]
    return files


# ----------------------------------------------------------------------------- text
def _failure_line(plan: Plan) -> str:
    if plan.status == "failed":
        return f"FAILED at {plan.failed_level}: {plan.failure_reason}"
    return "status: succeeded (" + ", ".join(plan.levels_run) + ")"


def sequence_text(plan: Plan) -> str:
    lines = [_failure_line(plan)]
    s, seq = plan.structure, plan.sequence
    if s is None or seq is None:
        return "\n".join(lines)
    n = s.n
    lines.append(
        f"removes {len(seq.chosen.steps)} of {n} parts (init {seq.init_method}, "
        f"{seq.evaluations} evaluations, {seq.elapsed_s:.1f} s); objectives "
        + ", ".join(f"{k} {v:.3f}" for k, v in seq.chosen.objectives.to_dict().items())
    )
    axis = ["+x", "-x", "+y", "-y", "+z", "-z"]
    for k, st in enumerate(seq.chosen.steps):
        d = s.directions[st.direction]
        dname = next(
            (
                axis[i]
                for i, v in enumerate([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)])
                if abs(d[0] - v[0]) + abs(d[1] - v[1]) + abs(d[2] - v[2]) < 1e-6
            ),
            "[" + ", ".join(f"{x:.2f}" for x in d) + "]",
        )
        lines.append(f"{k + 1:4d}. {s.part_names[st.part]:<40} {s.kinds[st.part].value:<9} {dname}")
    for p in seq.left_in_place:
        lines.append(f"  left in place: {s.part_names[p.part]}: {p.reason}")
    for t in seq.unreachable_targets:
        lines.append(f"  target not reachable: {s.part_names[t]}")
    return "\n".join(lines)


def motion_text(plan: Plan) -> str:
    lines = [sequence_text(plan)]
    if plan.motion is None:
        return "\n".join(lines)
    m = plan.motion
    planned = [t for t in m.tasks if t.planned]
    lines.append(
        f"motion: {len(planned)}/{len(m.tasks)} removals planned, {len(m.tool_changes)} tool changes, "
        f"{len(m.pose_adjustments)} pose adjustments"
    )
    for t in m.tasks:
        arm = plan.cell.arms[t.arm].name
        if t.planned:
            lines.append(
                f"  {t.step + 1:4d}. {t.name:<36} {arm:<10} {t.tool.value:<8} "
                f"stage {t.stage_angle_rad * 57.29578:5.0f} deg  {t.duration_s:6.2f} s"
                + (f"  ({t.tool_detail})" if t.tool_detail else "")
                + _support_note(t, plan.cell, 0)
            )
        else:
            lines.append(f"  {t.step + 1:4d}. {t.name:<36} {arm:<10} NOT PLANNED: {t.reason}")
    return "\n".join(lines)


def _support_note(t: Any, cell: Any, offset: int) -> str:
    """' [supported: ... holds the next part]' / ' [held since step k]' for supported removals."""
    if t.supported_by is not None:
        return f"  [supported: {cell.arms[t.supported_by].name} holds the next part meanwhile]"
    if t.holds_during is not None:
        return f"  [held during step {t.holds_during + offset + 1}, then carried off]"
    return ""


def _round_text(p: Plan, indent: str) -> list[str]:
    if len(p.feedback) <= 1:
        return []
    return [
        indent
        + "feedback: "
        + "; ".join(
            f"round {r.index}: {len(r.constraints)} precedences, {r.planned}/{r.steps} planned"
            + (" (kept)" if r.kept else "")
            for r in p.feedback
        )
    ]


def phases_text(plan: Plan) -> str:
    """Feedback rounds, the poses after each re-fixture and the coverage, as text."""
    lines = _round_text(plan, "")
    for u in plan.units:
        lines.append(
            f"unit removal: {u.name} leaves as one body ({len(u.members)} parts: {', '.join(u.member_names)})"
        )
    offset = len(plan.sequence.chosen.steps) if plan.sequence is not None else 0
    for ph in plan.phases:
        sub = ph.plan
        m = sub.motion_done
        planned = [t for t in m.tasks if t.planned]
        lines.append(
            f"re-fixture {ph.index} ({'robot flip' if ph.method == 'robot' else 'manual'}, "
            f"{ph.refixture_s:.0f} s): product turned {ph.orientation}; "
            f"{len(planned)}/{len(m.tasks)} removals planned"
        )
        lines += _round_text(sub, "  ")
        for t in m.tasks:
            arm = sub.cell.arms[t.arm].name
            k = t.step + offset + 1
            if t.planned:
                lines.append(
                    f"  {k:4d}. {t.name:<36} {arm:<10} {t.tool.value:<8} "
                    f"stage {t.stage_angle_rad * 57.29578:5.0f} deg  {t.duration_s:6.2f} s"
                    + (f"  ({t.tool_detail})" if t.tool_detail else "")
                    + _support_note(t, sub.cell, offset)
                )
            else:
                lines.append(f"  {k:4d}. {t.name:<36} {arm:<10} NOT PLANNED: {t.reason}")
        offset += len(sub.sequence_done.chosen.steps)
    for note in plan.fixture_notes:
        lines.append(f"fixture: {note}")
    if plan.motion is not None:
        cov = _coverage(plan)
        lines.append(
            f"coverage: {cov['planned']}/{cov['parts']} non-base parts removed with a collision-checked "
            f"trajectory ({100 * cov['fraction']:.0f} %), {cov['refixtures']} re-fixtures"
        )
        for x in cov["not_planned"]:
            lines.append(f"  not planned: {x['name']}: {x['reason']}")
    return "\n".join(lines)


def plan_text(plan: Plan) -> str:
    lines = [motion_text(plan)]
    extra = phases_text(plan)
    if extra:
        lines.append(extra)
    if plan.schedule is not None:
        sc = plan.schedule
        lines.append(
            f"schedule: makespan {sc.makespan_s:.1f} s ({sc.solver_status}, lower bound "
            f"{sc.lower_bound_s:.1f} s, gap {100 * sc.gap:.1f} %), {sc.tool_changes} tool changes, "
            f"{sc.pose_adjustments} pose adjustments, solved in {sc.solve_time_s:.2f} s"
        )
    lines.append("timings: " + ", ".join(f"{k} {v:.1f} s" for k, v in plan.timings.items()))
    return "\n".join(lines)


def export_schema(path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(PlanDocument.model_json_schema(), indent=2) + "\n")


if __name__ == "__main__":
    export_schema(Path("openapi/plan.schema.json"))
