"""Scheduling problem and result (paper §IV-E).

A *job* is one removal step. It has up to three stages: S1 tool change on its arm
(optional), S2 pose adjustment of the rotary stage (optional), S3 disassembly on its
arm. Resources are named ``Arm{k}_S1``, ``ExternalAxis_S2``, ``Arm{k}_S3`` with
``k`` 1-based. Times are seconds in the API and integer milliseconds in the CP model.

A job may also start with a **re-fixture** (stage 0, ours): the product is turned onto another
face, by the operator (resource ``Operator``, manual) or by both arms (a planned flip, resource
``Arm1+Arm2``); nothing else runs meanwhile. A plan with re-fixtures is
solved per fixture pose and the parts are concatenated (:mod:`planning_core.schedule.phased`):
with such barriers that is exactly the minimum makespan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

TaskKind = Literal["tool_change", "pose_adjustment", "disassembly", "refixture", "hold"]

OPERATOR = "Operator"
"""Resource of the manual re-fixture (stage 0) tasks: the operator turning the product over."""
ROBOT_FLIP = "Arm1+Arm2"
"""Resource of a robot re-fixture (stage 0): both arms turn the product over together."""

RefixtureBy = Literal["operator", "robot"]


def refixture_resource(by: RefixtureBy) -> str:
    """Resource of a stage-0 task: the operator, or both arms for a robot flip."""
    return ROBOT_FLIP if by == "robot" else OPERATOR


def resource_name(stage: int, arm: int | None) -> str:
    """Resource of a stage: arm is 0-based; stages 0 (re-fixture, see refixture_resource) and 2
    have no arm; 4 (hold) and 5 (the holding arm's tool change) use the holding arm's S3 / S1."""
    if stage == 0:
        return OPERATOR
    if stage == 2:
        return "ExternalAxis_S2"
    if stage == 4:
        stage = 3
    if stage == 5:
        stage = 1
    assert arm is not None
    return f"Arm{arm + 1}_S{stage}"


@dataclass(frozen=True)
class Job:
    step: int  # position in the removal order (0 = first removed)
    part: int
    name: str
    arm: int  # 0-based
    disassembly_s: float
    tool_change_s: float | None = None  # None: no tool change before this job
    pose_adjust_s: float | None = None  # None: stage angle unchanged
    # (ours, issue 10) a re-fixture before this job (``refixture_by``): what is left of the
    # product is turned onto another face. A barrier: every task of an earlier job ends before it
    # starts, every task of this and later jobs starts after it ends. None: no re-fixture.
    refixture_s: float | None = None
    # who re-fixtures: the operator (manual) or both arms (a planned flip, ours: issue 10)
    refixture_by: RefixtureBy = "operator"
    # (ours, issue 10) a supported removal: another arm holds a part during this job's S3 (a
    # "hold" task on that arm's S3 resource, same start and end), after its own tool change
    # (``holding_tool_change_s`` on that arm's S1 resource, None: none). The held part leaves in
    # the next job.
    holding_arm: int | None = None
    holding_tool_change_s: float | None = None


@dataclass
class ScheduleProblem:
    jobs: list[Job]
    n_arms: int = 2
    # Paper's future work: let S3 tasks of different arms overlap when their parts do
    # not interact. ``independent`` lists step pairs (a, b) with a < b allowed to overlap.
    allow_parallel_s3: bool = False
    independent: set[tuple[int, int]] = field(default_factory=set)
    time_limit_s: float = 10.0
    second_pass_time_limit_s: float = 5.0
    workers: int = 2
    # Added by H7 (optional, defaults keep the paper's model exactly):
    # ``ordered_setups`` (ours, off by default): S1 of a job starts only after the previous
    # S3 on its arm ended and S2 of a job only after every earlier S3 ended, so a tool is
    # not swapped / the stage not turned before an earlier job used the old tool / angle.
    # The paper's list alone allows the earliest-start pass to move setups earlier.
    ordered_setups: bool = False
    # Removal steps left out of the problem (motion failed), with the reason, and notes
    # on setups carried over from them to the next planned job.
    excluded: list[tuple[int, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class ScheduledTask:
    id: str
    job: int  # step index
    part: int
    name: str
    # 0 manual re-fixture, 1 tool change, 2 pose adjustment, 3 disassembly, 4 hold (the other arm
    # holds a part during the disassembly), 5 the holding arm's tool change
    stage: Literal[0, 1, 2, 3, 4, 5]
    kind: TaskKind
    resource: str
    start_s: float
    end_s: float


@dataclass
class Schedule:
    tasks: list[ScheduledTask]
    makespan_s: float
    solver_status: str  # OPTIMAL | FEASIBLE | INFEASIBLE | UNKNOWN | MODEL_INVALID
    lower_bound_s: float
    gap: float
    solve_time_s: float
    tool_changes: int
    pose_adjustments: int
    second_pass_status: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "makespan_s": self.makespan_s,
            "solver_status": self.solver_status,
            "lower_bound_s": self.lower_bound_s,
            "gap": self.gap,
            "solve_time_s": self.solve_time_s,
            "tool_changes": self.tool_changes,
            "pose_adjustments": self.pose_adjustments,
            "second_pass_status": self.second_pass_status,
            "tasks": [
                {
                    "id": t.id,
                    "job": t.job,
                    "part": t.part,
                    "name": t.name,
                    "stage": t.stage,
                    "kind": t.kind,
                    "resource": t.resource,
                    "start_s": t.start_s,
                    "end_s": t.end_s,
                    "manual": t.kind == "refixture" and t.resource == OPERATOR,
                }
                for t in self.tasks
            ],
        }


def parallel_spans(schedule: Schedule) -> list[tuple[float, float]]:
    """Time spans (s) during which two or more arms disassemble at once (parallel S3), merged,
    in time order. A hold (the other arm holding a part during one removal) is not counted."""
    events: list[tuple[float, int]] = []
    for t in schedule.tasks:
        if t.stage == 3 and t.end_s > t.start_s:
            events += [(t.start_s, 1), (t.end_s, -1)]
    spans: list[tuple[float, float]] = []
    busy, since = 0, 0.0
    for time_s, delta in sorted(events, key=lambda e: (e[0], e[1])):  # ends before starts
        if busy >= 2 and busy + delta < 2 and time_s > since:
            if spans and abs(spans[-1][1] - since) < 1e-9:
                spans[-1] = (spans[-1][0], time_s)
            else:
                spans.append((since, time_s))
        if busy < 2 <= busy + delta:
            since = time_s
        busy += delta
    return spans
