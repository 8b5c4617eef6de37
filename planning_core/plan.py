"""The plan: everything one planning run produced, level by level, with its documents.

:class:`Plan` is filled by :func:`planning_core.pipeline.plan` (one level at a time, see
:mod:`planning_core.levels`); ``to_json`` gives the published plan document
(:mod:`planning_core.document`). Part indices are those of ``Plan.assembly`` (the contracted
product when units were merged, :mod:`planning_core.units`); frames and units are the
levels' (assembly / cell frame, metres, radians, seconds, +z up).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly
from planning_core.cell.config import CellConfig
from planning_core.feedback import LearnedPrecedence
from planning_core.motion.flip import FlipMotion
from planning_core.motion.model import MotionPlan
from planning_core.options import PlanOptions
from planning_core.schedule.model import RefixtureBy, Schedule, ScheduleProblem
from planning_core.sequence.result import SequenceResult
from planning_core.structure.model import StructureAnalysis
from planning_core.task.model import Allocation
from planning_core.units import RemovalUnit

if TYPE_CHECKING:
    from planning_core.cell.runtime import Cell
    from planning_core.motion.reach import ReachMemo

T = TypeVar("T")


class LevelNotRun(RuntimeError):
    """A level's result was asked for before that level ran (a programming error)."""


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
class FeedbackRound:
    """One round of sequence -> task -> motion in one fixture pose (motion feedback, issue 10).

    ``constraints`` are the precedences in force in this round (learned in earlier rounds,
    part indices of the pose's sub-assembly); ``planned`` / ``steps`` count its removals with
    a collision-checked trajectory / in its sequence; ``task_time_s`` sums their durations.
    """

    index: int
    constraints: list[LearnedPrecedence]
    planned: int
    steps: int
    task_time_s: float
    kept: bool = False


@dataclass
class FixturePhase:
    """Planning after a re-fixture (manual, or a robot flip): what was left, turned onto another face.

    ``plan`` holds the levels structure .. motion of that pose; its part indices are those of
    ``plan.assembly`` (the posed sub-assembly): ``part_map[i]`` is part i's index in the
    imported product. ``rotation`` maps the imported assembly frame to the pose's frame.
    """

    index: int  # 1 = after the first re-fixture
    orientation: str
    rotation: list[list[float]]
    part_map: list[int]
    plan: Plan
    refixture_s: float
    reason: str
    # who turned the product: the operator, or both arms (``flip``: the planned motion)
    method: RefixtureBy = "operator"
    flip: FlipMotion | None = None

    def planned_parts(self) -> list[int]:
        """Imported-product indices of the parts this phase removes with a trajectory."""
        m = self.plan.motion
        return [] if m is None else [self.part_map[t.part] for t in m.tasks if t.planned]


@dataclass
class Plan:
    """Everything one planning run produced. ``to_json`` gives the documented plan document.

    The levels' results (``structure`` .. ``motion``) are those of the first fixture pose (the
    product as imported); ``phases`` continue after each manual re-fixture and ``schedule``
    covers all of them.
    """

    assembly: Assembly
    cell: CellConfig
    options: PlanOptions
    status: str = "running"  # succeeded | failed
    failed_level: str | None = None
    failure_reason: str | None = None
    structure: StructureAnalysis | None = None
    # the structure level's own result, before the fixture rule and learned precedences
    raw_structure: StructureAnalysis | None = None
    sequence: SequenceResult | None = None
    cell_runtime: Cell | None = None  # built from ``cell`` (kinematics, collision)
    reachable: npt.NDArray[np.bool_] | None = None  # (n_parts, n_arms) from the motion level
    # (n_parts, n_arms) bits over the allowed stage angles (motion.reach.Reachability.angle_masks)
    angle_masks: npt.NDArray[np.int64] | None = None
    reachability_reasons: dict[str, str] = field(default_factory=dict)
    allocation: Allocation | None = None
    motion: MotionPlan | None = None
    schedule_problem: ScheduleProblem | None = None
    schedule: Schedule | None = None
    timings: dict[str, float] = field(default_factory=dict)
    levels_run: list[str] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)
    orientation: str = "upright"
    replanning: bool = False  # a feedback round or a later pose (levels may stop their search sooner)
    feedback: list[FeedbackRound] = field(default_factory=list)
    phases: list[FixturePhase] = field(default_factory=list)
    fixture_notes: list[str] = field(default_factory=list)
    # unit removal (planning_core.units): ``assembly`` is then the contracted product, where
    # each unit is one part; ``imported`` is the product as imported and ``unit_members[i]``
    # the imported indices part i stands for. Empty / None: no unit (indices are the imported).
    units: list[RemovalUnit] = field(default_factory=list)
    imported: Assembly | None = None
    unit_members: list[list[int]] = field(default_factory=list)
    # how the run is executed, not what it plans (the plan is the same for any value):
    # worker processes for the levels' independent questions (planning_core.parallel), and
    # the reachability rows kept across the feedback rounds of this pose
    processes: int = 1
    reach_memo: ReachMemo | None = field(default=None, repr=False)

    # -- what each level has produced (typed: a level that needs an earlier one's result
    # asks for it here and gets a clear error when that level has not run) ---------------
    def _ran(self, level: str, value: T | None) -> T:
        if value is None:
            raise LevelNotRun(f"the {level} level has not produced its result in this plan")
        return value

    @property
    def structure_done(self) -> StructureAnalysis:
        return self._ran("structure", self.structure)

    @property
    def sequence_done(self) -> SequenceResult:
        return self._ran("sequence", self.sequence)

    @property
    def allocation_done(self) -> Allocation:
        return self._ran("task", self.allocation)

    @property
    def motion_done(self) -> MotionPlan:
        return self._ran("motion", self.motion)

    # -- documents -------------------------------------------------------------------
    def schedule_json(self) -> dict[str, Any] | None:
        return None if self.schedule is None else self.schedule.to_json()

    def to_json(self) -> dict[str, Any]:
        from planning_core.document import plan_document

        return plan_document(self)

    def planned_parts(self) -> list[int]:
        """Part indices (of ``assembly``) removed with a collision-checked trajectory, in order."""
        out = [] if self.motion is None else [t.part for t in self.motion.tasks if t.planned]
        for ph in self.phases:
            out += ph.planned_parts()
        return out

    @property
    def imported_assembly(self) -> Assembly:
        """The product as imported (``assembly`` unless units were merged)."""
        return self.imported if self.imported is not None else self.assembly

    def members_of(self, part: int) -> list[int]:
        """Imported part indices that part ``part`` of ``assembly`` stands for."""
        return list(self.unit_members[part]) if self.unit_members else [part]

    def planned_imported_parts(self) -> list[int]:
        """Imported part indices removed with a trajectory (a unit's members with it), in order."""
        return [i for p in self.planned_parts() for i in self.members_of(p)]
