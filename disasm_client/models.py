"""The API's resources as the client reads them (pydantic; unknown fields are ignored, so a
newer server does not break an older client). Each model lists exactly the properties of
the OpenAPI component named in ``COMPONENT`` (the drift test checks it)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict


class _Model(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True)
    COMPONENT: ClassVar[str]


class JobLinks(_Model):
    COMPONENT = "JobLinks"
    self: str
    plan: str
    schedule: str
    gantt_svg: str
    gantt_png: str
    events: str
    schedule_xml: str
    schedule_csv: str


class JobError(_Model):
    COMPONENT = "JobError"
    code: str
    message: str
    level: str | None = None
    field: str | None = None
    part: str | None = None
    file: str | None = None


class Job(_Model):
    COMPONENT = "JobOut"
    id: str
    status: str  # queued | running | succeeded | failed | cancelled
    assembly_id: str
    cell_id: str
    level: str | None
    percent: float
    level_percent: float
    message: str | None
    error: JobError | None
    cancel_requested: bool
    attempts: int
    worker: str | None
    seed: int
    options: dict[str, Any]
    versions: dict[str, Any] | None
    created_at: datetime
    started_at: datetime | None
    heartbeat_at: datetime | None
    finished_at: datetime | None
    external_id: str | None
    priority: int
    planned_start: datetime | None
    links: JobLinks

    @property
    def done(self) -> bool:
        return self.status in ("succeeded", "failed", "cancelled")


class JobPage(_Model):
    COMPONENT = "JobPage"
    items: list[Job]
    total: int
    limit: int
    offset: int


class Assembly(_Model):
    COMPONENT = "AssemblyOut"
    id: str
    name: str
    file_name: str
    file_sha256: str
    file_bytes: int
    base: str
    targets: list[str]
    unit_scale: float
    up_axis: str
    notes: list[str]
    parts: list[dict[str, Any]]
    subassemblies: dict[str, Any] | None = None
    manifest: dict[str, Any] | None
    overrides: dict[str, Any]
    created_at: datetime
    updated_at: datetime
    external_id: str | None = None


class AssemblyPage(_Model):
    COMPONENT = "AssemblyPage"
    items: list[Assembly]
    total: int
    limit: int
    offset: int


class Webhook(_Model):
    COMPONENT = "WebhookOut"
    id: str
    url: str
    events: list[str]
    description: str
    enabled: bool
    disabled_reason: str | None
    disabled_at: datetime | None
    consecutive_failures: int
    created_at: datetime


class WebhookCreated(Webhook):
    COMPONENT = "WebhookCreated"
    secret: str  # shown once: keep it, the receiver verifies signatures with it


class Attempt(_Model):
    COMPONENT = "AttemptOut"
    at: datetime
    status_code: int | None
    error: str | None
    duration_ms: float
    sender: str


class Delivery(_Model):
    COMPONENT = "DeliveryOut"
    id: str
    event_type: str
    job_id: str | None
    state: str  # pending | delivered | failed
    attempts: int
    created_at: datetime
    next_attempt_at: datetime | None
    delivered_at: datetime | None
    last_status: int | None
    last_error: str | None
    payload: dict[str, Any]
    log: list[Attempt]


MODELS: tuple[type[_Model], ...] = (
    JobLinks,
    JobError,
    Job,
    JobPage,
    Assembly,
    AssemblyPage,
    Webhook,
    WebhookCreated,
    Attempt,
    Delivery,
)
