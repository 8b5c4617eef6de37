"""Job resources: submission, status, events."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from planning_core.options import PlanOptions

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    assembly_id: str = Field(min_length=1, max_length=40)
    cell_id: str = Field("default", min_length=1, max_length=40, description="a cell id or a built-in")
    options: PlanOptions = Field(default_factory=PlanOptions)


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
    }


class JobLinks(BaseModel):
    self: str
    plan: str
    schedule: str
    gantt_svg: str
    gantt_png: str
    events: str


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
