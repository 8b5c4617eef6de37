"""Job resources: submission, status, events."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, StringConstraints

from planning_core.options import PlanOptions

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]

ExternalId = Annotated[
    str,
    StringConstraints(min_length=1, max_length=200, pattern=r"^[!-~]([ -~]*[!-~])?$"),
]
"""The MES's reference (work order, job order): printable ASCII, no leading/trailing blanks."""

PRIORITY_MIN, PRIORITY_MAX = -1000, 1000


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    assembly_id: str = Field(min_length=1, max_length=40)
    cell_id: str = Field("default", min_length=1, max_length=40, description="a cell id or a built-in")
    options: PlanOptions = Field(default_factory=PlanOptions)
    external_id: ExternalId | None = Field(
        None,
        description="the MES's work-order reference: unique among the tenant's open (queued or "
        "running) jobs (a second one answers 409 naming the open job), filterable "
        "(GET /v1/jobs?external_id=...), echoed in every webhook event",
    )
    priority: int = Field(
        0,
        ge=PRIORITY_MIN,
        le=PRIORITY_MAX,
        description="ISA-95 job-order priority: higher runs first, among the queued jobs of the "
        "tenants with the fewest running jobs (fairness between tenants comes first)",
    )
    planned_start: AwareDatetime | None = Field(
        None,
        description="ISO 8601 time with a zone at which the MES starts the schedule: the zero of "
        "the times in schedule.xml / schedule.csv (default: the job's finish time)",
    )


class JobError(BaseModel):
    code: str = Field(description="e.g. level-failed, invalid-input, time-limit, cancelled")
    message: str
    level: str | None = None
    field: str | None = None
    part: str | None = None
    file: str | None = None


def job_links(job_id: str) -> dict[str, str]:
    """The ``JobLinks`` of a job (the model and the status fast path build them from this)."""
    base = f"/v1/jobs/{job_id}"
    return {
        "self": base,
        "plan": f"{base}/plan",
        "schedule": f"{base}/schedule",
        "gantt_svg": f"{base}/gantt.svg",
        "gantt_png": f"{base}/gantt.png",
        "events": f"{base}/events",
        "schedule_xml": f"{base}/schedule.xml",
        "schedule_csv": f"{base}/schedule.csv",
    }


class JobLinks(BaseModel):
    self: str
    plan: str
    schedule: str
    gantt_svg: str
    gantt_png: str
    events: str
    schedule_xml: str
    schedule_csv: str


class JobOut(BaseModel):
    id: str
    status: JobStatus
    assembly_id: str
    cell_id: str
    level: str | None = Field(description="planning level running (or last run)")
    percent: float = Field(description="overall progress, 0..100")
    level_percent: float = Field(description="progress within the level, 0..100")
    message: str | None
    error: JobError | None
    cancel_requested: bool
    attempts: int = Field(description="times a worker started this job")
    worker: str | None = Field(description="host:pid of the planning process that ran it last")
    seed: int
    options: dict[str, Any]
    versions: dict[str, Any] | None = Field(description="library versions the plan was made with")
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None
    external_id: str | None = Field(description="the MES's work-order reference, if given")
    priority: int = Field(description="higher runs first")
    planned_start: datetime | None = Field(description="zero of the exported schedule times (None: finish)")
    links: JobLinks


class JobPage(BaseModel):
    items: list[JobOut]
    total: int
    limit: int
    offset: int


class JobEventOut(BaseModel):
    at: datetime
    kind: str
    level: str | None
    percent: float | None
    message: str | None
    figures: dict[str, Any] | None


class JobEvents(BaseModel):
    items: list[JobEventOut]
