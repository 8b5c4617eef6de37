"""User-facing planning options (the ``options`` object of a job), as pydantic models.

These are what the CLI flags and the REST API's ``POST /v1/jobs`` body map to. Each
level's own options dataclass is built from its section by :func:`level_options` (fields
shared by name), so the levels stay independent of this schema without copying it by hand.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class StructureSection(_Section):
    driver_access: bool = Field(
        True,
        description="parts in the cell's nut-runner corridor in front of a fastener head block it "
        "until they are removed (planning_core.structure.access); false: only the fastener's own "
        "path out counts, and the motion level reports what the driver cannot reach",
    )
    unit_removal: bool = Field(
        True,
        description="(ours) an interlocked group of parts that cannot be separated in place (or the "
        "smallest imported sub-assembly around it) leaves as one body when nothing else holds it "
        "(planning_core.units); the plan lists each unit and its members; false: such parts stay",
    )


class FixtureSection(_Section):
    fixture_below: bool = Field(
        True,
        description="(ours) nothing leaves downwards into the fixture: directions more than 45 deg below "
        "the horizontal count as blocked by the base; false: the structure level's directions as they are",
    )
    refixture: bool | None = Field(
        None,
        description="turn what is left of the product onto another face when the current pose can go "
        "no further (heads facing down, parts reachable only from below); None: when the cell offers "
        "it (cell.refixture); true on a cell without re-fixturing is an error",
    )
    max_refixtures: int = Field(4, ge=0, le=10, description="re-fixtures per plan at most")


class FeedbackSection(_Section):
    rounds: int = Field(
        3,
        ge=0,
        le=10,
        description="motion -> sequence feedback rounds per fixture pose: a step whose tool hits parts "
        "still present teaches 'those parts first' and sequence, task and motion are planned again; the "
        "best round by planned removals, then total task time, is kept; 0: no feedback",
    )
    replan_generations: int | None = Field(
        30,
        ge=0,
        le=10000,
        description="at most this many sequence GA generations in a feedback round or a pose after a "
        "re-fixture (a re-plan of a product already planned once); null: the sequence section's",
    )
    replan_stagnation_generations: int | None = Field(
        20,
        ge=1,
        le=10000,
        description="the sequence GA of a feedback round or of a pose after a re-fixture stops after this "
        "many generations without hypervolume gain (re-plans start from a known product); null: the "
        "sequence section's own rule",
    )


class SequenceSection(_Section):
    init: Literal["ccc", "cc", "random"] = "ccc"
    population: int = Field(100, ge=4, le=2000)
    generations: int = Field(100, ge=0, le=10000)
    time_budget_s: float | None = Field(None, gt=0)
    stagnation_generations: int | None = Field(None, ge=1)
    targets_only: bool = Field(False, description="stop once every target part is out")
    stability: bool = Field(
        True,
        description=(
            "check X^S (no part left floating or unsupported after a step); false for cells that "
            "can hold loose parts or turn the product over"
        ),
    )
    supported_removal: bool = Field(
        True,
        description=(
            "(ours) with two arms, a regular part that would lose its last hold when a part is removed "
            "may be held by the other arm meanwhile and carried off as the next step (both arms work "
            "on that step; it costs like a change in f_efficiency); false: strict X^S"
        ),
    )


class TaskSection(_Section):
    population: int = Field(60, ge=4, le=2000)
    generations: int = Field(60, ge=0, le=10000)
    time_budget_s: float | None = Field(None, gt=0)
    choice: Literal["min_total", "min_makespan", "ideal", "fewest_changes"] = Field(
        "min_total",
        description=(
            "which allocation of the front is used: smallest objective sum; shortest estimated "
            "schedule (nominal times, disassembly in removal order, every tool change and stage "
            "turn on the chain: favours one tool per arm); closest to the ideal point; or fewest "
            "tool changes"
        ),
    )


class MotionSection(_Section):
    rrt_time_s: float = Field(
        5.0,
        gt=0,
        le=60,
        description="wall-clock safety net per RRT-Connect query (s); a query ends after a fixed "
        "number of validity checks, so a plan depends on machine speed only when this is hit",
    )
    offset_attempts: int = Field(4, ge=0, le=50, description="stage offsets tried when no path")
    grasp_candidates: int = Field(16, ge=1, le=500)
    arm_failover: bool = Field(
        True,
        description="a step its assigned arm cannot do is tried on the other arms before it is "
        "left in place (the allocation is updated and its notes say so)",
    )


class ScheduleSection(_Section):
    time_limit_s: float = Field(10.0, gt=0, le=600)
    second_pass_time_limit_s: float = Field(5.0, ge=0, le=600)
    allow_parallel_s3: bool = Field(
        True,
        description="paper's future work: two arms disassemble at once when the parts do not "
        "interact and the two motions, placed in time as scheduled, do not collide "
        "(planning_core.motion.concurrency); false: every disassembly in turn",
    )
    parallel_window: int = Field(
        4,
        ge=1,
        le=50,
        description="with allow_parallel_s3: steps at most this far apart in the removal order "
        "are examined for overlapping (each pair costs a sweep-against-sweep collision check)",
    )
    ordered_setups: bool = Field(
        True,
        description=(
            "(ours) a tool change starts after the previous disassembly on its arm and a pose "
            "adjustment after every earlier disassembly, so no job runs with a tool or stage angle "
            "meant for a later one; false: the paper's constraint list only"
        ),
    )


class PlanOptions(_Section):
    """Options of one planning run. Defaults reproduce the paper's setting."""

    seed: int = Field(0, ge=0, le=2**32 - 1)
    rotary_stage: bool | None = Field(
        None, description="None: as the cell says; false: plan as if the cell had no rotary stage"
    )
    targets: list[str] | None = Field(None, description="part names to recover; None: the assembly's")
    structure: StructureSection = Field(default_factory=lambda: StructureSection())
    fixture: FixtureSection = Field(default_factory=lambda: FixtureSection())
    feedback: FeedbackSection = Field(default_factory=lambda: FeedbackSection())
    sequence: SequenceSection = Field(default_factory=lambda: SequenceSection())
    task: TaskSection = Field(default_factory=lambda: TaskSection())
    motion: MotionSection = Field(default_factory=lambda: MotionSection())
    schedule: ScheduleSection = Field(default_factory=lambda: ScheduleSection())


L = TypeVar("L")


def level_options(section: BaseModel, cls: type[L], **overrides: Any) -> L:
    """The level's own options (a dataclass ``cls``) from a job-options section: every field
    the two share by name is taken from the section (one source of truth: a section field
    reaches its level without a hand-written copy), ``overrides`` set the rest (the seed, a
    re-plan's generation cap, a renamed field). Bounds are the section's (pydantic); the
    level's own ``validate`` / ``__post_init__`` still guards callers that use the level
    directly."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    shared = {k: getattr(section, k) for k in type(section).model_fields if k in names}
    return cls(**{**shared, **overrides})
