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
from dataclasses import dataclass, replace
from importlib import metadata
from typing import Any

from planning_core import __version__
from planning_core.assembly.model import Assembly
from planning_core.cell.config import CellConfig
from planning_core.errors import InputError, LevelFailure, PlanningCancelled
from planning_core.feedback import LearnedPrecedence
from planning_core.motion.flip import FlipMotion
from planning_core.motion.model import MotionPlan
from planning_core.options import PlanOptions
from planning_core.plan import CancelCheck, FeedbackRound, FixturePhase, Plan, ProgressCallback, ProgressEvent
from planning_core.schedule.model import RefixtureBy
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


def _with_targets(assembly: Assembly, targets: list[str] | None) -> Assembly:
    """The assembly with the options' targets (a shallow copy: the caller's stays as it is)."""
    if targets is None:
        return assembly
    return replace(assembly, targets=assembly.indices_of(targets, field="options.targets"))


def _refixture_enabled(cell: CellConfig, options: PlanOptions) -> bool:
    asked = options.fixture.refixture
    if asked and not cell.refixture.offered:
        raise InputError(
            "options.fixture.refixture is true but the cell offers no re-fixturing "
            "(cell.refixture.operator is false or it lists fewer than two orientations)",
            code="invalid-options",
            field="options.fixture.refixture",
        )
    if asked is None:
        return cell.refixture.offered and options.fixture.max_refixtures > 0
    return bool(asked) and options.fixture.max_refixtures > 0


_RunLevel = Callable[["Plan", Callable[..., None], Callable[[], bool]], None]


def _muted(cancel: CancelCheck | None) -> _Reporter:
    """A reporter that only polls ``cancel`` (re-runs: the progress bar does not go back)."""
    return _Reporter(None, cancel)


def _run_levels(result: Plan, names: list[str], rep: _Reporter, report: bool) -> bool:
    """Run ``names`` in order on ``result``; False (and the failure recorded) when one fails."""
    from planning_core import levels

    runs: dict[str, _RunLevel] = {
        "structure": levels.run_structure,
        "sequence": levels.run_sequence,
        "task": levels.run_task,
        "motion": levels.run_motion,
        "schedule": levels.run_schedule,
    }
    for name in names:
        lp, lc = rep.level(name)
        t0 = time.perf_counter()
        try:
            runs[name](result, lp, lc)
        except LevelFailure as failure:
            result.timings[name] = result.timings.get(name, 0.0) + time.perf_counter() - t0
            result.status = "failed"
            result.failed_level = failure.level
            result.failure_reason = failure.reason
            log.warning("plan failed at %s: %s", failure.level, failure.reason)
            return False
        result.timings[name] = result.timings.get(name, 0.0) + time.perf_counter() - t0
        if name not in result.levels_run:
            result.levels_run.append(name)
        if report:
            rep.finish(name)
        rep.check()
    return True


@dataclass
class _Snapshot:
    structure: StructureAnalysis | None
    sequence: SequenceResult | None
    reachable: Any
    angle_masks: Any
    reasons: dict[str, str]
    allocation: Allocation | None
    motion: MotionPlan | None

    @staticmethod
    def of(p: Plan) -> _Snapshot:
        return _Snapshot(
            p.structure,
            p.sequence,
            p.reachable,
            p.angle_masks,
            dict(p.reachability_reasons),
            p.allocation,
            p.motion,
        )

    def restore(self, p: Plan) -> None:
        p.structure, p.sequence, p.reachable = self.structure, self.sequence, self.reachable
        p.angle_masks = self.angle_masks
        p.reachability_reasons, p.allocation, p.motion = self.reasons, self.allocation, self.motion


def _run_pose(
    result: Plan,
    rep: _Reporter,
    stop_after: str,
    *,
    derived: StructureAnalysis | None = None,
    report: bool = True,
) -> bool:
    """Levels structure .. motion in one fixture pose, with the motion feedback rounds.

    ``derived``: the pose's structural analysis, already known (a later pose); otherwise the
    structure level runs. Each round re-plans sequence, task and motion with the precedences
    learned so far; the round with the most planned removals (then the least total task
    time) is kept.
    """
    from planning_core.feedback import learn_precedences
    from planning_core.fixture import with_fixture_below, with_precedences

    replanning = result.replanning
    if derived is None:
        if not _run_levels(result, ["structure"], rep, report):
            return False
        if result.options.structure.unit_removal:
            _merge_units(result)
    else:
        result.structure = derived
        result.levels_run.append("structure")
        if report:
            rep.finish("structure")
    result.raw_structure = result.structure
    if result.options.fixture.fixture_below:
        result.structure = with_fixture_below(result.structure_done)
    if stop_after == "structure":
        return True
    upto = LEVELS.index(stop_after)
    names = [n for n in ("sequence", "task", "motion") if LEVELS.index(n) <= upto]
    base = result.structure_done
    learned: list[LearnedPrecedence] = []
    best: tuple[tuple[int, float], _Snapshot, int] | None = None
    rounds = result.options.feedback.rounds if "motion" in names else 0
    failure: tuple[str | None, str | None] | None = None
    for r in range(rounds + 1):
        result.structure = with_precedences(base, [(c.first, c.then) for c in learned])
        result.replanning = replanning or r > 0
        ok = _run_levels(result, names, rep if r == 0 else _muted(rep._cancel), report and r == 0)
        # a motion level that planned nothing still teaches which parts are in the tool's way
        nothing_planned = not ok and result.failed_level == "motion" and result.motion is not None
        if not ok:
            failure = (result.failed_level, result.failure_reason)
            result.status, result.failed_level, result.failure_reason = "running", None, None
            if not nothing_planned:
                result.feedback.append(FeedbackRound(r, list(learned), 0, 0, 0.0))
                break
        if result.motion is None:
            return True
        planned = [t for t in result.motion.tasks if t.planned]
        task_time = float(sum(t.duration_s for t in planned))
        result.feedback.append(
            FeedbackRound(r, list(learned), len(planned), len(result.motion.tasks), task_time)
        )
        key = (len(planned), -task_time)
        if ok and (best is None or key > best[0]):
            best = (key, _Snapshot.of(result), r)
        known = {(c.first, c.then) for c in learned}
        new = [
            c
            for c in learn_precedences(
                result.sequence_done.chosen.steps,
                result.motion,
                result.structure_done.part_names,
                result.structure_done.base,
            )
            if (c.first, c.then) not in known
        ]
        if not new or r == rounds:
            break
        log.info("feedback round %d: %d precedences learned from motion failures", r + 1, len(new))
        learned += new
    if best is None:
        assert failure is not None
        result.status, (result.failed_level, result.failure_reason) = "failed", failure
        return False
    best[1].restore(result)
    result.feedback[best[2]].kept = True
    return True


def _merge_units(result: Plan) -> None:
    """Contract the interlocked groups that can leave as one body (planning_core.units)."""
    from planning_core.units import contract_units

    s = result.structure
    if s is None or not s.units or result.imported is not None:
        return
    c = contract_units(result.assembly, s)
    if c is None:
        return
    log.info("unit removal: %s", "; ".join(f"{u.name} ({len(u.members)} parts)" for u in c.units))
    result.imported, result.assembly, result.structure = result.assembly, c.assembly, c.structure
    result.units, result.unit_members = c.units, c.members


def plan(
    assembly: Assembly,
    cell: CellConfig,
    options: PlanOptions | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelCheck | None = None,
    stop_after: str = "schedule",
    processes: int = 1,
) -> Plan:
    """Run the whole hierarchy; see the module docstring for the contract.

    ``stop_after`` names the last level to run (the CLI's ``sequence`` and ``motion``
    commands stop early); the plan's ``levels_run`` lists what ran. Re-fixturing (later
    fixture poses) runs only in a whole plan (``stop_after="schedule"``). ``processes``:
    worker processes for the levels' independent questions (:mod:`planning_core.parallel`);
    the plan is the same for any value.
    """
    if stop_after not in LEVELS:
        raise InputError(f"unknown level {stop_after!r}", code="invalid-options", field="stop_after")
    options = options or PlanOptions()
    assembly = _with_targets(assembly, options.targets)
    if options.rotary_stage is False and cell.stage.enabled:
        cell = cell.model_copy(deep=True)
        cell.stage.enabled = False
    refixture = _refixture_enabled(cell, options) and stop_after == "schedule"
    unplaced = cell
    if cell.product_pose is None:
        # CAD coordinates are kept on import: centre the product on the stage axis with its
        # lowest point on the stage top, unless the cell says where the product sits.
        from planning_core.cell import product_on_stage

        cell = product_on_stage(cell, assembly.bounds)
    result = Plan(
        assembly=assembly,
        cell=cell,
        options=options,
        versions=library_versions(),
        processes=max(1, processes),
    )
    rep = _Reporter(progress, cancel)
    rep.check()
    upto = "motion" if stop_after == "schedule" else stop_after
    if not _run_pose(result, rep, upto):
        return result
    if stop_after != "schedule":
        result.timings["total"] = sum(result.timings[n] for n in LEVELS if n in result.timings)
        result.status = "succeeded"
        return result
    if refixture:
        t0 = time.perf_counter()
        if unplaced.product_pose is None:
            levels_before = sum(result.timings.get(n, 0.0) for n in LEVELS)
            _refixture_phases(result, unplaced, _muted(cancel))
            # the later poses' levels are counted under their level; this is the rest (choosing poses)
            levels_after = sum(result.timings.get(n, 0.0) for n in LEVELS)
            result.timings["refixture"] = time.perf_counter() - t0 - (levels_after - levels_before)
        else:
            result.fixture_notes.append(
                "the cell fixes the product's pose (product_pose): re-fixturing is not planned"
            )
            result.timings["refixture"] = time.perf_counter() - t0
    elif result.motion is not None and len(result.planned_parts()) < len(assembly.parts) - 1:
        result.fixture_notes.append("re-fixturing off (options.fixture / cell.refixture): one pose only")
    if not _run_levels(result, ["schedule"], rep, True):
        return result
    result.timings["total"] = sum(v for k, v in result.timings.items() if k != "total")
    result.status = "succeeded"
    return result


_POSE_TRIES = 3
"""Poses planned per re-fixture at most (best ranked first) before giving up."""


def _last_tools(p: Plan) -> dict[int, str]:
    """Tool name each arm holds at the end of ``p``'s motion (its last planned task)."""
    out: dict[int, str] = {}
    if p.motion is None or p.cell_runtime is None:
        return out
    for t in p.motion.tasks:
        if t.planned:
            names = p.cell_runtime.tools_for(t.arm, t.tool)
            if names:
                out[t.arm] = names[0]
    return out


def _refixture_phases(result: Plan, unplaced: CellConfig, rep: _Reporter) -> None:
    """Later fixture poses: while parts are left, turn them onto the face where the most can be
    removed (a greedy peel of the sequence model in that pose) and plan that pose."""
    from planning_core.cell import product_on_stage
    from planning_core.fixture import (
        ORIENTATIONS,
        flip_drops,
        posed_structure,
        posed_subassembly,
        unheld_parts,
        with_fixture_below,
    )
    from planning_core.sequence.state import SequenceModel

    product = result.assembly
    full = result.structure_done
    # the analysis of the imported product before this plan's own additions (fixture, feedback)
    raw = result.raw_structure or full
    exempt = {raw.part_names[i] for i in unheld_parts(raw)}
    planned = set(result.planned_parts())
    current: str = "upright"
    previous = result
    opts = result.options
    for k in range(1, opts.fixture.max_refixtures + 1):
        rep.check()
        remaining = [i for i in range(len(product.parts)) if i not in planned]
        if len(remaining) <= 1:
            break
        ranked: list[tuple[int, int, str, Any, StructureAnalysis]] = []
        why: list[str] = []
        for order, name in enumerate(unplaced.refixture.orientations):
            if name == current:
                continue
            posed = posed_subassembly(product, remaining, name)
            derived = posed_structure(raw, posed)
            if derived is None:
                why.append(f"{name}: the direction set has no axis along the new vertical")
                continue
            drops = flip_drops(derived, exempt)
            if drops:
                why.append(f"{name}: turning the product would drop " + ", ".join(drops[:4]))
                continue
            model = SequenceModel.build(with_fixture_below(derived), stability=opts.sequence.stability)
            count = _greedy_removable(model)
            why.append(f"{name}: {count} parts removable")
            if count > 0:
                ranked.append((-count, order, name, posed, derived))
        if not ranked:
            result.fixture_notes.append(
                f"after {k - 1} re-fixture(s), no orientation lets a part out: " + "; ".join(why)
            )
            break
        # the most removable parts first; the motion level has the last word, so the next
        # candidates are tried when a pose plans nothing
        ranked.sort(key=lambda c: (c[0], c[1]))
        phase = None
        for neg, _, chosen, posed, derived in ranked[:_POSE_TRIES]:
            cell = unplaced.model_copy(deep=True)
            for arm, tool in _last_tools(previous).items():
                cell.arms[arm].initial_tool = tool
            cell = product_on_stage(cell, posed.assembly.bounds)
            method: RefixtureBy = "operator"
            flip: FlipMotion | None = None
            refixture_s = unplaced.refixture.operator_time_s
            if unplaced.refixture.robot:
                flip = _robot_flip(previous, product, remaining, current, chosen, cell)
                if flip.feasible:
                    method, refixture_s = "robot", flip.duration_s
                    for arm, tool in enumerate(flip.tools):
                        cell.arms[arm].initial_tool = tool
                elif not unplaced.refixture.operator:
                    result.fixture_notes.append(f"re-fixture {k}: {chosen}: no robot flip ({flip.reason})")
                    continue
                else:
                    result.fixture_notes.append(
                        f"re-fixture {k}: {chosen}: no robot flip ({flip.reason}); the operator turns it"
                    )
            sub = Plan(
                assembly=posed.assembly,
                cell=cell,
                options=opts,
                versions=result.versions,
                orientation=chosen,
                replanning=True,
                processes=result.processes,
            )
            ok = _run_pose(sub, rep, "motion", derived=derived, report=False)
            for level, secs in sub.timings.items():
                result.timings[level] = result.timings.get(level, 0.0) + secs
            candidate = FixturePhase(
                index=k,
                orientation=chosen,
                rotation=[[float(x) for x in row] for row in ORIENTATIONS[chosen]],
                part_map=list(posed.part_map),
                plan=sub,
                refixture_s=refixture_s,
                reason=f"{-neg} parts removable in this pose ({'; '.join(why)})",
                method=method,
                flip=flip,
            )
            if ok and candidate.planned_parts():
                phase = candidate
                break
            result.fixture_notes.append(
                f"re-fixture {k}: {chosen} planned nothing"
                + (f" ({sub.failed_level}: {sub.failure_reason})" if not ok else "")
            )
        if phase is None:
            result.fixture_notes.append(f"re-fixture {k}: no pose tried planned a removal; stopped")
            break
        got = phase.planned_parts()
        result.phases.append(phase)
        planned |= set(got)
        current = phase.orientation
        previous = phase.plan


def _robot_flip(
    previous: Plan, product: Assembly, remaining: list[int], current: str, chosen: str, after_cfg: CellConfig
) -> FlipMotion:
    """Plan the two arms' flip of the ``remaining`` parts from pose ``current`` (``previous``'s
    cell) to ``chosen`` (the cell ``after_cfg``)."""
    import numpy as np
    import trimesh

    from planning_core.assembly.labels import LabelOptions
    from planning_core.cell.runtime import Cell
    from planning_core.fixture import ORIENTATIONS
    from planning_core.motion.flip import plan_flip

    before = previous.cell_runtime if previous.cell_runtime is not None else Cell.build(previous.cell, False)
    after = Cell.build(after_cfg, check_reachability=False)
    R_cur, R_next = ORIENTATIONS[current], ORIENTATIONS[chosen]
    mesh = trimesh.util.concatenate([product.parts[i].mesh for i in remaining])
    assert isinstance(mesh, trimesh.Trimesh)  # a list of meshes concatenates to one
    T = np.eye(4)
    T[:3, :3] = R_cur
    mesh.apply_transform(T)
    last = _last_tools(previous)
    mass = sum(product.parts[i].volume for i in remaining) * LabelOptions().nominal_density
    return plan_flip(before, after, mesh, R_next @ R_cur.T, [last.get(k) for k in range(2)], mass)


def _greedy_removable(model: Any) -> int:
    """Parts a greedy peel removes (feasible and stable steps in index order, repeated)."""
    present = model.all_bits
    count = 0
    changed = True
    while changed:
        changed = False
        for p in model.movers:
            p = int(p)
            if (present >> p) & 1 and model.removable(p, present)[0]:
                present &= ~(1 << p)
                count += 1
                changed = True
    return count
