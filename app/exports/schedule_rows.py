"""The schedule of one job as rows with absolute times and the equipment each task needs.

Both exports (:mod:`app.exports.b2mml`, :mod:`app.exports.csv_table`) are built from
:func:`export_rows`, so the XML and the CSV carry the same tasks, times and equipment.

The schedule JSON (``planning_core.schedule.Schedule.to_json``) gives times in seconds from the
schedule's zero; the MES places that zero at the job's ``planned_start`` (ISO 8601, default:
the job's finish time). Resources are ``Arm{k}_S1`` (tool change), ``Arm{k}_S3`` (disassembly,
hold), ``ExternalAxis_S2`` (the rotary stage), ``Operator`` (a manual re-fixture) and
``Arm1+Arm2`` (a robot flip); the plan JSON names the arms (``cell.arms``) and the tool of each
step (``motions[].tool_name``, also in ``fixture_phases[].motions``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

__all__ = ["EquipmentNeed", "ExportJob", "ExportRow", "export_rows", "iso_utc", "xs_duration"]

_ARM_RESOURCE = re.compile(r"^Arm(\d+)_S(\d)$")
STAGE_ID = "rotary_stage"
"""EquipmentID of the rotary stage (resource ``ExternalAxis_S2``)."""


@dataclass(frozen=True)
class EquipmentNeed:
    """One piece of equipment (or the operator) a task occupies."""

    class_id: str  # RobotArm | RotaryStage | Tool | Operator (personnel)
    equipment_id: str
    description: str

    @property
    def personnel(self) -> bool:
        return self.class_id == "Operator"


@dataclass(frozen=True)
class ExportJob:
    """What the exports say about the job itself."""

    job_id: str
    external_id: str | None
    priority: int
    planned_start: datetime  # timezone-aware; the schedule's time zero
    assembly: str
    cell: str


@dataclass(frozen=True)
class ExportRow:
    """One scheduled task with absolute times (UTC)."""

    task_id: str
    step: int  # position in the removal order (0 = first removed)
    part: int
    part_name: str
    stage: int  # 0 re-fixture, 1 tool change, 2 pose adjustment, 3 disassembly, 4 hold, 5 holding tool change
    kind: str
    resource: str
    start_s: float  # seconds after planned_start
    end_s: float
    start: datetime
    end: datetime
    manual: bool
    equipment: tuple[EquipmentNeed, ...]

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def iso_utc(t: datetime) -> str:
    """ISO 8601 in UTC with a ``Z`` and milliseconds (schedule times are millisecond-exact)."""
    return t.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def xs_duration(seconds: float) -> str:
    """An ``xs:duration`` / ISO 8601 duration of ``seconds`` (``PT12.345S``), milliseconds kept."""
    ms = round(seconds * 1000)
    whole, frac = divmod(ms, 1000)
    return f"PT{whole}.{frac:03d}S" if frac else f"PT{whole}S"


def _step_tools(plan: dict[str, Any] | None) -> dict[int, tuple[str, str | None]]:
    """step -> (tool name, fitting detail) from the plan's motions (every fixture pose)."""
    if plan is None:
        return {}
    motions = list(plan.get("motions") or [])
    for phase in plan.get("fixture_phases") or []:
        motions += phase.get("motions") or []
    out: dict[int, tuple[str, str | None]] = {}
    for m in motions:
        name = m.get("tool_name") or m.get("tool")
        if name:
            out[int(m["step"])] = (str(name), m.get("tool_detail"))
    return out


def _arm(names: list[str], k: int) -> EquipmentNeed:
    """Arm ``k`` (1-based, as in the resource names) by its cell name when the plan has it."""
    name = names[k - 1] if 0 < k <= len(names) else f"Arm{k}"
    return EquipmentNeed("RobotArm", name, f"arm {k} of the cell")


def _equipment(
    task: dict[str, Any], arms: list[str], tools: dict[int, tuple[str, str | None]]
) -> tuple[EquipmentNeed, ...]:
    resource = str(task["resource"])
    if resource == "ExternalAxis_S2":
        return (EquipmentNeed("RotaryStage", STAGE_ID, "rotary stage (external axis)"),)
    if resource == "Operator":
        return (EquipmentNeed("Operator", "operator", "manual re-fixture"),)
    if resource == "Arm1+Arm2":
        return tuple(_arm(arms, k) for k in range(1, max(2, len(arms)) + 1))
    match = _ARM_RESOURCE.match(resource)
    if match is None:  # a resource this exporter does not know: still carried, as equipment
        return (EquipmentNeed("RobotArm", resource, "resource " + resource),)
    need = [_arm(arms, int(match.group(1)))]
    tool = tools.get(int(task["job"]))
    # the step's own tool: the one a tool change (stage 1) mounts and disassembly (3) uses;
    # a hold (4, 5) is the other arm's gripper, which the plan does not name per step
    if tool is not None and int(task["stage"]) in (1, 3):
        name, detail = tool
        need.append(EquipmentNeed("Tool", name, detail or name))
    return tuple(need)


def export_rows(job: ExportJob, schedule: dict[str, Any], plan: dict[str, Any] | None) -> list[ExportRow]:
    """Every task of ``schedule`` in start order (then task id), with absolute times."""
    if job.planned_start.tzinfo is None:
        raise ValueError("planned_start must be timezone-aware")
    arms = [str(a) for a in ((plan or {}).get("cell") or {}).get("arms") or []]
    tools = _step_tools(plan)
    rows = []
    for t in schedule.get("tasks") or []:
        start_s, end_s = float(t["start_s"]), float(t["end_s"])
        rows.append(
            ExportRow(
                task_id=str(t["id"]),
                step=int(t["job"]),
                part=int(t["part"]),
                part_name=str(t["name"]),
                stage=int(t["stage"]),
                kind=str(t["kind"]),
                resource=str(t["resource"]),
                start_s=start_s,
                end_s=end_s,
                start=job.planned_start + timedelta(seconds=start_s),
                end=job.planned_start + timedelta(seconds=end_s),
                manual=bool(t.get("manual", False)),
                equipment=_equipment(t, arms, tools),
            )
        )
    rows.sort(key=lambda r: (r.start_s, r.step, r.stage, r.task_id))
    return rows
