"""JSON documents a job stores: strict JSON text (no NaN), and the scheduling problem round trip."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict
from typing import Any

import numpy as np

from planning_core.schedule.model import Job, Schedule, ScheduledTask, ScheduleProblem


def _clean(value: Any) -> Any:
    """numpy -> Python; non-finite floats -> None (JSON has no NaN/Infinity)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.generic):
        return _clean(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(doc: Any) -> tuple[str, str]:
    """(JSON text, its sha256) — the text is what the API serves and the ETag hashes."""
    text = json.dumps(_clean(doc), allow_nan=False, separators=(",", ":"))
    return text, hashlib.sha256(text.encode()).hexdigest()


def problem_to_json(problem: ScheduleProblem) -> dict[str, Any]:
    d = asdict(problem)
    d["independent"] = sorted([list(p) for p in problem.independent])
    return d


def problem_from_json(d: dict[str, Any]) -> ScheduleProblem:
    return ScheduleProblem(
        jobs=[Job(**j) for j in d["jobs"]],
        n_arms=int(d["n_arms"]),
        allow_parallel_s3=bool(d["allow_parallel_s3"]),
        independent={(int(a), int(b)) for a, b in d.get("independent", [])},
        time_limit_s=float(d["time_limit_s"]),
        second_pass_time_limit_s=float(d["second_pass_time_limit_s"]),
        workers=int(d["workers"]),
    )


def schedule_from_json(d: dict[str, Any]) -> Schedule:
    return Schedule(
        # "manual" is derived from the kind (a re-fixture) when published
        tasks=[ScheduledTask(**{k: v for k, v in t.items() if k != "manual"}) for t in d["tasks"]],
        makespan_s=float(d["makespan_s"]),
        solver_status=str(d["solver_status"]),
        lower_bound_s=float(d["lower_bound_s"]),
        gap=float(d["gap"]),
        solve_time_s=float(d["solve_time_s"]),
        tool_changes=int(d["tool_changes"]),
        pose_adjustments=int(d["pose_adjustments"]),
        second_pass_status=d.get("second_pass_status"),
    )
