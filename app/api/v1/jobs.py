"""``/v1/jobs``: submit, list, poll, cancel planning jobs and download their documents."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request, Response
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from app import idempotency
from app.api.v1.common import check_page_limit, document_response, problems
from app.auth import ApiKeyHeader, Ctx, TenantId
from app.db.models import JobEvent
from app.problems import ProblemError
from app.schemas.jobs import JobCreate, JobEventOut, JobEvents, JobOut, JobPage, JobStatus
from app.services import caps, work_orders
from app.services import jobs as service

router = APIRouter(prefix="/jobs", tags=["jobs"])
ENDPOINT = "POST /v1/jobs"
JSON = "application/json"


@router.post(
    "",
    status_code=202,
    response_model=JobOut,
    responses=problems(404, 409, 429),
    description="Queue a planning job. A job carrying the external_id of an open (queued or running) "
    "job of the tenant is refused with 409 naming that job; priority (higher first) orders the queue "
    "after the fairness between tenants. Options that scale work are capped server-wide (settings "
    "DISASM_MAX_POPULATION, DISASM_MAX_GENERATIONS, DISASM_MAX_TIME_BUDGET_S, DISASM_MAX_RRT_TIME_S, "
    "DISASM_MAX_GRASP_CANDIDATES, DISASM_MAX_SCHEDULE_TIME_S, DISASM_MAX_FEEDBACK_ROUNDS): a job above "
    "a cap is refused with 422 naming each option. A tenant may have DISASM_MAX_OPEN_JOBS_PER_TENANT "
    "queued or running jobs; more are refused with 429 and Retry-After. Infinity / NaN are refused "
    "with 422 everywhere.",
)
def create_job(
    ctx: Ctx,
    tenant: TenantId,
    response: Response,
    body: JobCreate,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key")] = None,
) -> JobOut:
    key = idempotency.check_key(idempotency_key)
    caps.check_job_cost(ctx.settings, body.options)
    digest = idempotency.body_hash(body.model_dump(mode="json"))
    replay_id: str | None = None
    status = 202
    try:
        with ctx.sessions() as s, s.begin():
            rec = idempotency.lookup(s, tenant, ENDPOINT, key, digest) if key else None
            if rec is not None:
                replay_id, status = rec.resource_id, rec.status_code
            else:
                caps.check_open_jobs(s, ctx.settings, tenant)
                row = service.new_job(s, tenant, body)
                if key is not None:
                    idempotency.remember(s, tenant, ENDPOINT, key, digest, 202, row.id)
                s.flush()
                out = service.to_out(row)
    except IntegrityError:
        with ctx.sessions() as s:
            rec = idempotency.lookup(s, tenant, ENDPOINT, key or "", digest)
            if rec is None:  # not a replay race: the open job of the same work order won it
                work_orders.check_job_free(s, tenant, body.external_id)
        if rec is None:
            raise
        replay_id, status = rec.resource_id, rec.status_code
    if replay_id is not None:
        with ctx.sessions() as s:
            out = service.to_out(service.get_owned(s, tenant, replay_id))
    else:
        service.publish(ctx, out.id)
    response.status_code = status
    response.headers["Location"] = f"/v1/jobs/{out.id}"
    return out


@router.get("", response_model=JobPage, responses=problems())
def list_jobs(
    ctx: Ctx,
    tenant: TenantId,
    status: Annotated[JobStatus | None, Query(description="only jobs with this status")] = None,
    external_id: Annotated[
        str | None, Query(min_length=1, max_length=200, description="only jobs of this work order")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> JobPage:
    check_page_limit(limit, ctx.settings.page_size_max)
    with ctx.sessions() as s:
        rows, total = service.list_jobs(s, tenant, status, limit, offset, external_id)
        return JobPage(items=[service.to_out(r) for r in rows], total=total, limit=limit, offset=offset)


@router.get("/{job_id}", response_model=JobOut, responses=problems(404))
async def get_job(ctx: Ctx, job_id: str, api_key: ApiKeyHeader = None) -> Response:
    # The MES's polling path: async, the key and the job read in one query shared with the
    # other polls in flight, serialised once. In the served app app.status_fastpath answers
    # this path before the router, with the same function.
    return Response(await service.status_body(ctx, api_key, job_id), media_type=JSON)


@router.delete(
    "/{job_id}",
    status_code=202,
    response_model=JobOut,
    responses=problems(404, 409),
    summary="Cancel a job (queued: at once; running: within seconds)",
)
def cancel_job(ctx: Ctx, tenant: TenantId, job_id: str) -> JobOut:
    with ctx.sessions() as s, s.begin():
        return service.to_out(service.cancel(s, tenant, job_id))


@router.get("/{job_id}/events", response_model=JobEvents, responses=problems(404))
def job_events(
    ctx: Ctx, tenant: TenantId, job_id: str, limit: Annotated[int, Query(ge=1, le=1000)] = 200
) -> JobEvents:
    with ctx.sessions() as s:
        service.get_owned(s, tenant, job_id)
        rows = s.scalars(
            select(JobEvent).where(JobEvent.job_id == job_id).order_by(JobEvent.id.desc()).limit(limit)
        )
        items = [JobEventOut.model_validate(r, from_attributes=True) for r in rows]
    return JobEvents(items=items[::-1])


_DOC: dict[int | str, dict[str, Any]] = {
    200: {"content": {JSON: {}}, "description": "the document; ETag set"},
    304: {"description": "not modified (If-None-Match)"},
}


@router.get("/{job_id}/plan", responses={**_DOC, **problems(404, 409)}, response_class=Response)
def job_plan(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    """The whole plan document (also for failed jobs that got as far as a partial plan)."""
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "plan")
        return document_response(request, res.plan, res.plan_sha256, JSON)


@router.get("/{job_id}/schedule", responses={**_DOC, **problems(404, 409)}, response_class=Response)
def job_schedule(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "schedule")
        assert res.schedule is not None and res.schedule_sha256 is not None
        return document_response(request, res.schedule, res.schedule_sha256, JSON)


@router.get("/{job_id}/schedule/problem", responses={**_DOC, **problems(404, 409)}, response_class=Response)
def job_schedule_problem(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    """The scheduling problem (jobs, stage durations) the schedule solves, for independent checks."""
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "schedule")
        if res.schedule_problem is None:
            raise ProblemError(409, "not-ready", "This job stored no scheduling problem.")
        return document_response(request, res.schedule_problem, f"{res.schedule_sha256}-problem", JSON)


@router.get(
    "/{job_id}/gantt.svg",
    responses={200: {"content": {"image/svg+xml": {}}}, 304: {}, **problems(404, 409)},
    response_class=Response,
)
def job_gantt_svg(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "schedule")
        if res.gantt_svg is None:
            raise ProblemError(409, "not-ready", "This job has no Gantt chart.")
        return document_response(request, res.gantt_svg, f"{res.schedule_sha256}-svg", "image/svg+xml")


@router.get(
    "/{job_id}/gantt.png",
    responses={200: {"content": {"image/png": {}}}, 304: {}, **problems(404, 409)},
    response_class=Response,
)
def job_gantt_png(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "schedule")
        if res.gantt_png is None:
            raise ProblemError(409, "not-ready", "This job has no Gantt chart.")
        return document_response(request, res.gantt_png, f"{res.schedule_sha256}-png", "image/png")
