"""Webhook resources (issue 14): subscriptions, deliveries (the outbox) and their attempts."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

EventType = Literal["job.queued", "job.running", "job.succeeded", "job.failed", "job.cancelled"]
ALL_EVENTS: list[EventType] = ["job.queued", "job.running", "job.succeeded", "job.failed", "job.cancelled"]
DeliveryState = Literal["pending", "delivered", "failed"]


class WebhookCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    url: str = Field(
        min_length=1,
        max_length=2000,
        description="http(s) URL the events are POSTed to; its host must be allowed by the "
        "deployment (DISASM_WEBHOOK_ALLOWED_HOSTS)",
    )
    events: list[EventType] = Field(
        default_factory=lambda: list(ALL_EVENTS),
        min_length=1,
        description="event types to send (default: all)",
    )
    description: str = Field("", max_length=500)


class WebhookPatch(BaseModel):
    model_config = ConfigDict(extra="forbid")

    enabled: bool = Field(
        description="true re-enables a disabled subscription (its failure count restarts at 0)"
    )


class WebhookOut(BaseModel):
    id: str
    url: str
    events: list[str]
    description: str
    enabled: bool
    disabled_reason: str | None = Field(description="why it was disabled (repeated failures)")
    disabled_at: datetime | None
    consecutive_failures: int = Field(description="deliveries in a row that failed every attempt")
    created_at: datetime


class WebhookCreated(WebhookOut):
    secret: str = Field(
        description="Standard Webhooks signing secret (whsec_ + base64); shown only in this answer"
    )


class WebhookList(BaseModel):
    items: list[WebhookOut]


class AttemptOut(BaseModel):
    at: datetime
    status_code: int | None = Field(description="the receiver's HTTP status (None: no answer)")
    error: str | None
    duration_ms: float
    sender: str = Field(description="host:pid of the worker that posted it")


class DeliveryOut(BaseModel):
    id: str = Field(description="the webhook-id header: the same on every retry")
    event_type: str
    job_id: str | None
    state: DeliveryState
    attempts: int
    created_at: datetime
    next_attempt_at: datetime | None = Field(description="when it is tried next (pending only)")
    delivered_at: datetime | None
    last_status: int | None
    last_error: str | None
    payload: dict[str, Any] = Field(description="the body as sent")
    log: list[AttemptOut] = Field(description="every attempt, oldest first")


class DeliveryPage(BaseModel):
    items: list[DeliveryOut]
    total: int
    limit: int
    offset: int
