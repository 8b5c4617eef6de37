"""The whole hierarchy in one call: structure -> sequence -> task -> motion -> schedule.

``plan(assembly, cell, options, progress=None, cancel=None) -> Plan``

* ``progress`` receives :class:`ProgressEvent` (level, overall percent, level figures);
* ``cancel`` is polled by every level (at least every few hundred milliseconds of work);
  when it returns True the run raises :class:`~planning_core.errors.PlanningCancelled`;
* when a level cannot produce its result (no removable part, no motion at all, no
  feasible schedule) the returned plan has ``status == "failed"``, names the level and
  the reason, and keeps everything the earlier levels produced;
* bad input raises :class:`~planning_core.errors.InputError` before any work starts.

The plan records the seed, the options and the versions of every library that can
change a result, so a plan can be reproduced.
"""

from __future__ import annotations

import logging
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

from planning_core import __version__
from planning_core.assembly.model import Assembly
from planning_core.cell.config import CellConfig
from planning_core.errors import InputError, LevelFailure, PlanningCancelled
from planning_core.motion.model import MotionPlan
from planning_core.options import PlanOptions
from planning_core.schedule.model import Schedule, ScheduleProblem
from planning_core.sequence.result import SequenceResult
from planning_core.structure.model import StructureAnalysis
from planning_core.task.model import Allocation

log = logging.getLogger(__name__)

LEVELS: tuple[str, ...] = ("structure", "sequence", "task", "motion", "schedule")
# Share of the overall progress bar per level (rough wall-time shares on typical products).
_LEVEL_WEIGHT: dict[str, float] = {
    "structure": 0.10,
    "sequence": 0.35,
    "task": 0.10,
    "motion": 0.35,
    "schedule": 0.10,
}
_VERSIONED_PACKAGES = (
    "numpy",
    "scipy",
    "trimesh",
    "embreex",
    "cascadio",
    "python-fcl",
    "ompl",
    "deap",
    "ortools",
    "pytracik",
    "yourdfpy",
    "rtb-data",
)


@dataclass(frozen=True)
class ProgressEvent:
    level: str
    percent: float  # overall, 0..100
    level_percent: float  # within the level, 0..100
    message: str
    figures: dict[str, Any] = field(default_factory=dict)


ProgressCallback = Callable[[ProgressEvent], None]
CancelCheck = Callable[[], bool]


@dataclass
class Plan:
    """Everything one planning run produced. ``to_json`` gives the documented plan document."""

    assembly: Assembly
    cell: CellConfig
    options: PlanOptions
    status: str = "running"  # succeeded | failed
    failed_level: str | None = None
    failure_reason: str | None = None
    structure: StructureAnalysis | None = None
    sequence: SequenceResult | None = None
    cell_runtime: Any = None  # planning_core.cell.Cell built from ``cell`` (kinematics, collision)
    reachable: Any = None  # (n_parts, n_arms) bool array from the motion level
    reachability_reasons: dict[str, str] = field(default_factory=dict)
    allocation: Allocation | None = None
    motion: MotionPlan | None = None
    schedule_problem: ScheduleProblem | None = None
    schedule: Schedule | None = None
    timings: dict[str, float] = field(default_factory=dict)
    levels_run: list[str] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)

    # -- documents -------------------------------------------------------------------
    def schedule_json(self) -> dict[str, Any] | None:
        return None if self.schedule is None else self.schedule.to_json()

    def to_json(self) -> dict[str, Any]:
        from planning_core.document import plan_document

        return plan_document(self)


def library_versions() -> dict[str, str]:
    versions = {"disasm": __version__, "python": platform.python_version()}
    for pkg in _VERSIONED_PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = "missing"
    return versions


class _Reporter:
    """Turns per-level fractions into overall :class:`ProgressEvent` s and polls cancel."""

    def __init__(self, progress: ProgressCallback | None, cancel: CancelCheck | None) -> None:
        self._progress = progress
        self._cancel = cancel
        self._done = 0.0

    def check(self) -> None:
        if self._cancel is not None and self._cancel():
            raise PlanningCancelled("planning cancelled by the caller")

    def level(self, name: str) -> tuple[Callable[[float, dict[str, Any]], None], Callable[[], bool]]:
        start = self._done
        weight = _LEVEL_WEIGHT[name]

        def progress(fraction: float, figures: dict[str, Any] | None = None) -> None:
            fraction = min(max(float(fraction), 0.0), 1.0)
            if self._progress is not None:
                self._progress(
                    ProgressEvent(
                        level=name,
                        percent=round(100.0 * (start + weight * fraction), 2),
                        level_percent=round(100.0 * fraction, 2),
                        message=f"{name}: {100 * fraction:.0f}%",
                        figures=dict(figures or {}),
                    )
                )

        def cancel() -> bool:
            return self._cancel is not None and self._cancel()

        return progress, cancel

    def finish(self, name: str) -> None:
        self._done += _LEVEL_WEIGHT[name]
        if self._progress is not None:
            self._progress(
                ProgressEvent(
                    level=name,
                    percent=round(100.0 * self._done, 2),
                    level_percent=100.0,
                    message=f"{name} done",
                )
            )


def _apply_targets(assembly: Assembly, targets: list[str] | None) -> None:
    if targets is not None:
        assembly.targets = assembly.indices_of(targets, field="options.targets")


def plan(
    assembly: Assembly,
    cell: CellConfig,
    options: PlanOptions | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelCheck | None = None,
    stop_after: str = "schedule",
) -> Plan:
    """Run the whole hierarchy; see the module docstring for the contract.

    ``stop_after`` names the last level to run (the CLI's ``sequence`` and ``motion``
    commands stop early); the plan's ``levels_run`` lists what ran.
    """
    if stop_after not in LEVELS:
        raise InputError(f"unknown level {stop_after!r}", code="invalid-options", field="stop_after")
    from planning_core import levels

    options = options or PlanOptions()
    _apply_targets(assembly, options.targets)
    if options.rotary_stage is False and cell.stage.enabled:
        cell = cell.model_copy(deep=True)
        cell.stage.enabled = False
    if cell.product_pose is None:
        # CAD coordinates are kept on import: centre the product on the stage axis with its
        # lowest point on the stage top, unless the cell says where the product sits.
        from planning_core.cell import product_on_stage

        cell = product_on_stage(cell, assembly.bounds)
    result = Plan(assembly=assembly, cell=cell, options=options, versions=library_versions())
    rep = _Reporter(progress, cancel)
    rep.check()

    steps: list[tuple[str, Callable[[Plan, Callable[..., None], Callable[[], bool]], None]]] = [
        ("structure", levels.run_structure),
        ("sequence", levels.run_sequence),
        ("task", levels.run_task),
        ("motion", levels.run_motion),
        ("schedule", levels.run_schedule),
    ]
    for name, run in steps:
        lp, lc = rep.level(name)
        t0 = time.perf_counter()
        try:
            run(result, lp, lc)
        except LevelFailure as failure:
            result.timings[name] = time.perf_counter() - t0
            result.status = "failed"
            result.failed_level = failure.level
            result.failure_reason = failure.reason
            log.warning("plan failed at %s: %s", failure.level, failure.reason)
            return result
        result.timings[name] = time.perf_counter() - t0
        result.levels_run.append(name)
        rep.finish(name)
        if name == stop_after:
            break
        rep.check()
    result.timings["total"] = sum(result.timings[n] for n in LEVELS if n in result.timings)
    result.status = "succeeded"
    return result
