"""Job logic: submission (row first, then the broker message), status, cancellation, results."""

from __future__ import annotations

import logging
from datetime import UTC

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.auth import INVALID_KEY, key_digest, not_initialised, unauthorized
from app.context import ServiceContext
from app.db.models import JobEvent, JobRow, ResultRow, new_id, utcnow
from app.problems import ProblemError, ProblemItem, not_found
from app.schemas.jobs import JobCreate, JobLinks, JobOut, job_links
from app.services import assemblies, cells, work_orders
from app.services.status_reads import status_document
from app.webhooks import outbox

log = logging.getLogger(__name__)


def get_owned(s: Session, tenant_id: str, job_id: str) -> JobRow:
    row = s.get(JobRow, job_id)
    if row is None or row.tenant_id != tenant_id:
        raise not_found("job", job_id)
    return row


async def status_body(ctx: ServiceContext, api_key: str | None, job_id: str) -> bytes:
    """The JSON of ``GET /v1/jobs/{id}`` for the request's key (401 / 404 / 503 problems as
    everywhere), read together with the other polls in flight (``JobStatusReader``).
    The FastAPI route and :class:`app.status_fastpath.StatusFastPath` both answer with this."""
    digest = key_digest(ctx.settings, api_key)
    answer = await ctx.status_reader.read(digest, job_id)
    if answer.tenant_id is None:
        raise unauthorized(INVALID_KEY) if digest is not None else not_initialised()
    if answer.job is None:
        raise not_found("job", job_id)
    return status_document(answer.job)


def to_out(row: JobRow) -> JobOut:
    return JobOut(
        id=row.id,
        status=row.status,  # type: ignore[arg-type]
        assembly_id=row.assembly_id,
        cell_id=row.cell_id,
        level=row.level,
        percent=row.percent,
        level_percent=row.level_percent,
        message=row.message,
        error=row.error,  # type: ignore[arg-type]
        cancel_requested=row.cancel_requested,
        attempts=row.attempts,
        worker=row.worker,
        seed=row.seed,
        options=row.options,
        versions=row.versions,
        created_at=row.created_at,
        started_at=row.started_at,
        heartbeat_at=row.heartbeat_at,
        finished_at=row.finished_at,
        external_id=row.external_id,
        priority=row.priority,
        planned_start=row.planned_start,
        links=JobLinks(**job_links(row.id)),
    )


def new_job(s: Session, tenant_id: str, body: JobCreate) -> JobRow:
    """Validate the references and options against the stored assembly; add the job row."""
    work_orders.check_job_free(s, tenant_id, body.external_id)
    asm = assemblies.get_owned(s, tenant_id, body.assembly_id, field="assembly_id")
    cell_id, cell_config = cells.resolve(s, tenant_id, body.cell_id, field="cell_id")
    names = {p["name"] for p in asm.summary["parts"]}
    for i, target in enumerate(body.options.targets or []):
        if target not in names:
            raise ProblemError(
                422,
                "unknown-part",
                f"Target part {target!r} is not in assembly {asm.id}.",
                [
                    ProblemItem(
                        field=f"options.targets.{i}", part=target, code="unknown-part", message="no such part"
                    )
                ],
            )
    now = utcnow()
    row = JobRow(
        id=new_id("job"),
        tenant_id=tenant_id,
        assembly_id=asm.id,
        cell_id=cell_id,
        cell_config=cell_config,
        options=body.options.model_dump(mode="json"),
        seed=body.options.seed,
        status="queued",
        percent=0.0,
        level_percent=0.0,
        cancel_requested=False,
        attempts=0,
        created_at=now,
        enqueued_at=now,
        external_id=body.external_id,
        priority=body.priority,
        planned_start=None if body.planned_start is None else body.planned_start.astimezone(UTC),
    )
    s.add(row)
    s.flush()  # the event references the job: insert the job first
    s.add(JobEvent(job_id=row.id, at=now, kind="queued"))
    outbox.record(s, row.id)  # the webhook event commits with the job, or neither does
    return row


def publish(ctx: ServiceContext, job_id: str) -> None:
    """Send the job to the broker. A failure is logged, not raised: the job row is committed and
    the reconciler re-sends jobs that stay queued (the database is the source of truth)."""
    from app.publish import publish_job

    try:
        publish_job(ctx.celery, ctx.settings, job_id)
    except Exception:
        log.warning("could not publish job %s now; the reconciler will send it", job_id, exc_info=True)


def list_jobs(
    s: Session,
    tenant_id: str,
    status: str | None,
    limit: int,
    offset: int,
    external_id: str | None = None,
) -> tuple[list[JobRow], int]:
    q = select(JobRow).where(JobRow.tenant_id == tenant_id)
    c = select(func.count()).select_from(JobRow).where(JobRow.tenant_id == tenant_id)
    if status is not None:
        q = q.where(JobRow.status == status)
        c = c.where(JobRow.status == status)
    if external_id is not None:
        q = q.where(JobRow.external_id == external_id)
        c = c.where(JobRow.external_id == external_id)
    rows = list(s.scalars(q.order_by(JobRow.created_at.desc(), JobRow.id).limit(limit).offset(offset)))
    return rows, int(s.scalar(c) or 0)


def cancel(s: Session, tenant_id: str, job_id: str) -> JobRow:
    """Queued -> cancelled at once; running -> cancel requested (the worker stops within seconds)."""
    row = get_owned(s, tenant_id, job_id)
    now = utcnow()
    done = s.execute(
        update(JobRow)
        .where(JobRow.id == job_id, JobRow.status == "queued")
        .values(
            status="cancelled",
            cancel_requested=True,
            finished_at=now,
            error={"code": "cancelled", "message": "cancelled by the user before it started"},
        )
    ).rowcount  # type: ignore[attr-defined]
    if done:
        outbox.record(s, job_id)
    else:
        done = s.execute(
            update(JobRow)
            .where(JobRow.id == job_id, JobRow.status == "running")
            .values(cancel_requested=True)
        ).rowcount  # type: ignore[attr-defined]
    if done:
        s.add(JobEvent(job_id=job_id, at=now, kind="cancel-requested"))
    s.flush()
    s.refresh(row)
    if not done and row.status in ("succeeded", "failed"):
        raise ProblemError(
            409,
            "job-finished",
            f"Job {job_id} already ended {row.status}; there is nothing to cancel.",
            [ProblemItem(field="job_id", code="job-finished", message=row.status)],
        )
    return row


def result_of(s: Session, tenant_id: str, job_id: str, what: str) -> ResultRow:
    """The stored result row; 409 when the job has no such document (yet)."""
    row = get_owned(s, tenant_id, job_id)
    res = s.scalars(select(ResultRow).where(ResultRow.job_id == job_id)).first()
    missing = res is None or (what != "plan" and res.schedule is None)
    if missing:
        if row.status in ("queued", "running"):
            detail = f"Job {job_id} is {row.status}; its {what} is not ready yet."
        else:
            detail = f"Job {job_id} ended {row.status} and has no {what}."
        raise ProblemError(409, "not-ready", detail, [ProblemItem(code="not-ready", message=row.status)])
    assert res is not None
    return res
