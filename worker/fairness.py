"""Fair ordering between tenants: which queued job a worker runs next.

The broker carries one message per job, but a message is a unit of capacity, not an order:
the worker that takes a message runs the queued job of the tenant with the fewest running
jobs (among equals the highest ``priority``, then the oldest), which is the message's own job
unless another tenant's or a higher-priority job waits.
Every message still runs one queued job, so every job runs; one tenant's fifty queued jobs
no longer make another tenant's single job wait behind all of them. A job that is not queued
(a stale running job being taken over) is always run by its own message; a message whose own
job another message already ran (it was swapped) runs the fairest queued job instead
(:func:`fairest_queued`), so no queued job waits for the reconciler to send it again.

Priority (issue 14, the ISA-95 job order's): since a message is capacity and the job it runs is
picked here, this pick *is* the queue's order, whatever order the broker hands messages out
in; no broker priorities or extra queues are needed (and none could overtake the pick).
Fairness between tenants comes first, so one tenant's high priorities never starve another
tenant's jobs; within a tenant (and between tenants running as many jobs) higher runs first.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import JobRow

CANDIDATES = 1000
"""Queued jobs looked at per pick (highest priority, then oldest first): bounds the query on a
long queue (each tenant has at most ``max_open_jobs_per_tenant`` of them)."""

FairKey = tuple[int, int, datetime, str]
"""(running jobs of the tenant, -priority, created at, job id): the smallest runs first."""


def _running_by_tenant(s: Session) -> dict[str, int]:
    rows = s.execute(
        select(JobRow.tenant_id, func.count()).where(JobRow.status == "running").group_by(JobRow.tenant_id)
    ).all()
    return {str(t): int(n) for t, n in rows}


def _best_queued(s: Session, max_attempts: int, running: dict[str, int]) -> tuple[str, FairKey] | None:
    """The fairest queued job and its key (None: nothing is queued)."""
    queued = s.execute(
        select(JobRow.id, JobRow.tenant_id, JobRow.created_at, JobRow.priority)
        .where(JobRow.status == "queued", JobRow.cancel_requested.is_(False), JobRow.attempts < max_attempts)
        .order_by(JobRow.priority.desc(), JobRow.created_at, JobRow.id)
        .limit(CANDIDATES)
    ).all()
    if not queued:
        return None
    keyed = [
        ((running.get(str(r.tenant_id), 0), -int(r.priority), r.created_at, str(r.id)), str(r.id))
        for r in queued
    ]
    key, best = min(keyed)
    return best, key


def fair_pick(sessions: sessionmaker[Session], job_id: str, max_attempts: int) -> str:
    """The job to run for the message of ``job_id`` (see module docstring)."""
    with sessions() as s:
        own = s.get(JobRow, job_id)
        if own is None or own.status != "queued":
            return job_id
        running = _running_by_tenant(s)
        found = _best_queued(s, max_attempts, running)
        if found is None:
            return job_id
        best, key = found
        own_key: FairKey = (running.get(own.tenant_id, 0), -own.priority, own.created_at, own.id)
        return best if key < own_key else job_id


def fairest_queued(sessions: sessionmaker[Session], max_attempts: int) -> str | None:
    """The queued job a message runs when its own job needs no run any more (None: none waits)."""
    with sessions() as s:
        found = _best_queued(s, max_attempts, _running_by_tenant(s))
        return None if found is None else found[0]
