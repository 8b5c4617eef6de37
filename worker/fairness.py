"""Fair ordering between tenants: which queued job a worker runs next.

The broker carries one message per job, but a message is a unit of capacity, not an order:
the worker that takes a message runs the queued job of the tenant with the fewest running
jobs (oldest first among equals), which is the message's own job unless another tenant waits.
Every message still runs one queued job, so every job runs; one tenant's fifty queued jobs
no longer make another tenant's single job wait behind all of them. A job that is not queued
(a stale running job being taken over) is always run by its own message.
"""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import JobRow

CANDIDATES = 1000
"""Queued jobs looked at per pick (oldest first): bounds the query on a long queue."""


def fair_pick(sessions: sessionmaker[Session], job_id: str, max_attempts: int) -> str:
    """The job to run for the message of ``job_id`` (see module docstring)."""
    with sessions() as s:
        own = s.get(JobRow, job_id)
        if own is None or own.status != "queued":
            return job_id
        running = dict(
            s.execute(
                select(JobRow.tenant_id, func.count())
                .where(JobRow.status == "running")
                .group_by(JobRow.tenant_id)
            ).all()
        )
        queued = s.execute(
            select(JobRow.id, JobRow.tenant_id, JobRow.created_at)
            .where(
                JobRow.status == "queued",
                JobRow.cancel_requested.is_(False),
                JobRow.attempts < max_attempts,
            )
            .order_by(JobRow.created_at, JobRow.id)
            .limit(CANDIDATES)
        ).all()
        if not queued:
            return job_id
        best = min(queued, key=lambda r: (running.get(r.tenant_id, 0), r.created_at, r.id))
        own_key = (running.get(own.tenant_id, 0), own.created_at, own.id)
        return (
            str(best.id) if (running.get(best.tenant_id, 0), best.created_at, best.id) < own_key else job_id
        )
