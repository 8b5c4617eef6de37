"""The webhook outbox: job state changes become deliveries in the same transaction.

Every place that changes a job's status (the API's submission and cancellation, a worker's
claim, level change, release and end, the reconciler's take-over) calls :func:`record` inside
the transaction of that change, so the event exists exactly when the change is committed:
a crash before the commit loses both, one after it loses neither, and the senders
(:mod:`app.webhooks.sender`) read the deliveries from the database, never from the broker,
so a broker restart loses no event either.

Event types: ``job.queued`` (submitted, or queued again after a lost worker or a transient
error), ``job.running`` (claimed, then once per planning level: ``data.level``),
``job.succeeded``, ``job.failed``, ``job.cancelled``. The body is the Standard Webhooks
envelope ``{"type", "timestamp", "data"}``; ``data`` holds the job's id, ``external_id``,
status, level, progress, priority, attempts, error and links, and ``sequence``: the
position of this event among the job's events to this subscription (1, 2, ...), so a
receiver can order and spot gaps.
"""

from __future__ import annotations

from typing import Any

import orjson
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.models import JobRow, WebhookDelivery, WebhookSubscription, new_id, utcnow
from app.schemas.jobs import job_links

__all__ = ["EVENT_TYPES", "record"]

EVENT_TYPES = ("job.queued", "job.running", "job.succeeded", "job.failed", "job.cancelled")
_BY_STATUS = {s: f"job.{s}" for s in ("queued", "running", "succeeded", "failed", "cancelled")}


def _data(job: JobRow, sequence: int) -> dict[str, Any]:
    return {
        "job_id": job.id,
        "external_id": job.external_id,
        "status": job.status,
        "level": job.level,
        "percent": job.percent,
        "priority": job.priority,
        "assembly_id": job.assembly_id,
        "attempts": job.attempts,
        "error": job.error,
        "sequence": sequence,
        "links": job_links(job.id),
    }


def record(s: Session, job_id: str) -> int:
    """Add a delivery of the job's current status to each enabled subscription of its tenant
    that asked for that event; in the caller's transaction. Returns how many were added."""
    s.flush()  # the caller's UPDATE / ORM changes first: the event shows the committed state
    job = s.get(JobRow, job_id, populate_existing=True)
    if job is None:
        return 0
    event_type = _BY_STATUS.get(job.status)
    if event_type is None:
        return 0
    subs = [
        sub
        for sub in s.scalars(
            select(WebhookSubscription).where(
                WebhookSubscription.tenant_id == job.tenant_id, WebhookSubscription.enabled.is_(True)
            )
        )
        if event_type in (sub.events or [])
    ]
    now = utcnow()
    for sub in subs:
        before = s.scalar(
            select(func.count())
            .select_from(WebhookDelivery)
            .where(WebhookDelivery.job_id == job.id, WebhookDelivery.subscription_id == sub.id)
        )
        body = {
            "type": event_type,
            "timestamp": now,
            "data": _data(job, int(before or 0) + 1),
        }
        s.add(
            WebhookDelivery(
                id=new_id("msg"),
                subscription_id=sub.id,
                tenant_id=job.tenant_id,
                job_id=job.id,
                event_type=event_type,
                payload=orjson.dumps(body, option=orjson.OPT_UTC_Z).decode(),
                state="pending",
                attempts=0,
                created_at=now,
                next_attempt_at=now,
            )
        )
    return len(subs)
