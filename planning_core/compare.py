"""With and without the rotary stage, side by side, and like for like (``disasm compare``).

The stage may let more parts be planned; a cut in makespan computed over different sets of
removals says little. So besides the full figures, both schedules are solved again over the
removals **both** runs plan (the others marked as not planned, so their tool changes and pose
adjustments move to the next job that still needs them, as for any unplanned step; same
schedule level, parallel disassembly included), and the cuts are those of these two
like-for-like schedules. Cuts are fractions: ``1 - with / without`` (positive: the stage
shortens / saves).

Times in seconds.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planning_core.motion.model import MotionPlan
    from planning_core.plan import Plan
    from planning_core.schedule.model import Schedule

__all__ = ["CaseFigures", "Comparison", "compare_plans"]

LIKE_FOR_LIKE = "not planned in the other run (like-for-like comparison)"


@dataclass(frozen=True)
class CaseFigures:
    makespan_s: float | None
    tool_changes: int | None  # as the schedule counts them: a bit / socket change counts one
    pose_adjustments: int | None
    planned: int  # removals with a collision-checked trajectory (imported parts)
    time_per_removal_s: float | None
    status: str
    # of ``tool_changes``, those at the tool station (another tool mounted; the paper's tool
    # changes, which have no bits); the rest change only a driver's bit, socket or extension
    station_changes: int | None = None


@dataclass(frozen=True)
class Comparison:
    with_stage: CaseFigures
    without_stage: CaseFigures
    common: int  # removals both runs plan
    like_for_like: dict[str, CaseFigures]  # "with_stage" / "without_stage" over the common removals
    cut: dict[str, float | None]  # like for like: "makespan", "tool_changes"
    cut_full: dict[str, float | None]  # the full figures

    def to_json(self) -> dict[str, Any]:
        return {
            "with_stage": asdict(self.with_stage),
            "without_stage": asdict(self.without_stage),
            "common_removals": self.common,
            "like_for_like": {k: asdict(v) for k, v in self.like_for_like.items()},
            "cut": dict(self.cut),
            "cut_full": dict(self.cut_full),
        }


def station_changes(plan: Plan) -> int:
    """Tool changes at the station: per arm, planned removals (in step order, each fixture
    phase on its own) whose tool differs from the one the arm held before (its initial tool
    first), as the motion level records them. Steps marked not planned do not count, as in the
    schedule."""
    count = 0
    motions = [plan.motion] + [ph.plan.motion for ph in plan.phases]
    for motion in motions:
        if motion is None:
            continue
        held: dict[int, str | None] = {a: arm.initial_tool for a, arm in enumerate(plan.cell.arms)}
        for t in sorted(motion.tasks, key=lambda t: t.step):
            if not t.planned or t.tool_name is None:
                continue
            if held.get(t.arm) != t.tool_name:  # a first mount with no initial tool counts too
                count += 1
                held[t.arm] = t.tool_name
    return count


def _figures(plan: Plan, schedule: Schedule | None, planned: int) -> CaseFigures:
    if schedule is None:
        return CaseFigures(None, None, None, planned, None, plan.status)
    return CaseFigures(
        makespan_s=schedule.makespan_s,
        tool_changes=schedule.tool_changes,
        pose_adjustments=schedule.pose_adjustments,
        planned=planned,
        time_per_removal_s=schedule.makespan_s / planned if planned else None,
        status=plan.status,
        station_changes=station_changes(plan),
    )


def _cut(with_value: float | None, without_value: float | None) -> float | None:
    if with_value is None or without_value is None or without_value <= 0:
        return None
    return 1.0 - with_value / without_value


def _keep_only(motion: MotionPlan, keep: set[int], members: Any) -> MotionPlan:
    """The motion plan with every planned task whose imported parts are not all in ``keep``
    marked as not planned."""
    tasks = [
        t
        if not t.planned or set(members(t.part)) <= keep
        else replace(t, reason=LIKE_FOR_LIKE, trajectory=[])
        for t in motion.tasks
    ]
    return replace(motion, tasks=tasks, stats=dict(motion.stats))  # the original's stats stay as they are


def _restricted(plan: Plan, keep: set[int]) -> Plan:
    """A view of ``plan`` with only the removals of imported parts in ``keep`` planned, and its
    schedule over them (``plan`` itself when it has no schedule)."""
    from planning_core.levels import run_schedule

    if plan.motion is None or plan.schedule is None:
        return plan
    view = copy.copy(plan)
    view.motion = _keep_only(plan.motion, keep, plan.members_of)
    view.phases = []
    for ph in plan.phases:
        sub = copy.copy(ph.plan)
        if sub.motion is not None:
            sub.motion = _keep_only(sub.motion, keep, lambda p, ph=ph: [ph.part_map[p]])
        view.phases.append(replace(ph, plan=sub))
    run_schedule(view, lambda *_a, **_k: None, lambda: False)
    return view


def compare_plans(with_stage: Plan, without_stage: Plan) -> Comparison:
    """Full and like-for-like figures of the two runs (see the module doc)."""
    planned_w = set(with_stage.planned_imported_parts())
    planned_wo = set(without_stage.planned_imported_parts())
    common = planned_w & planned_wo
    full_w = _figures(with_stage, with_stage.schedule, len(planned_w))
    full_wo = _figures(without_stage, without_stage.schedule, len(planned_wo))
    same_w = with_stage if planned_w == common else _restricted(with_stage, common)
    same_wo = without_stage if planned_wo == common else _restricted(without_stage, common)
    lfl = {
        "with_stage": _figures(same_w, same_w.schedule, len(common)),
        "without_stage": _figures(same_wo, same_wo.schedule, len(common)),
    }

    def cuts(a: CaseFigures, b: CaseFigures) -> dict[str, float | None]:
        return {
            "makespan": _cut(a.makespan_s, b.makespan_s),
            "tool_changes": _cut(
                None if a.tool_changes is None else float(a.tool_changes),
                None if b.tool_changes is None else float(b.tool_changes),
            ),
            "station_changes": _cut(
                None if a.station_changes is None else float(a.station_changes),
                None if b.station_changes is None else float(b.station_changes),
            ),
        }

    return Comparison(
        with_stage=full_w,
        without_stage=full_wo,
        common=len(common),
        like_for_like=lfl,
        cut=cuts(lfl["with_stage"], lfl["without_stage"]),
        cut_full=cuts(full_w, full_wo),
    )


def comparison_text(c: Comparison) -> str:
    """The side-by-side table ``disasm compare`` prints."""
    head = (
        f"{'':<34}{'makespan [s]':>13}{'tool changes':>14}{'at station':>12}{'pose adj.':>11}"
        f"{'removed':>9}{'s / removal':>13}{'status':>12}"
    )
    rows = [head]

    def row(label: str, f: CaseFigures) -> str:
        def num(x: float | None, fmt: str) -> str:
            return "-" if x is None else format(x, fmt)

        return (
            f"{label:<34}{num(f.makespan_s, '.1f'):>13}{num(f.tool_changes, 'd'):>14}"
            f"{num(f.station_changes, 'd'):>12}{num(f.pose_adjustments, 'd'):>11}{f.planned:>9}"
            f"{num(f.time_per_removal_s, '.2f'):>13}{f.status:>12}"
        )

    rows.append(row("without rotary stage", c.without_stage))
    rows.append(row("with rotary stage", c.with_stage))
    rows.append(row(f"without, the {c.common} common removals", c.like_for_like["without_stage"]))
    rows.append(row(f"with, the {c.common} common removals", c.like_for_like["with_stage"]))

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:.1f} %"

    rows.append(
        f"cut by the stage, like for like: makespan {pct(c.cut['makespan'])}, tool changes "
        f"{pct(c.cut['tool_changes'])}, at the station {pct(c.cut['station_changes'])} (all removals: "
        f"{pct(c.cut_full['makespan'])}, {pct(c.cut_full['tool_changes'])})"
    )
    return "\n".join(rows)
