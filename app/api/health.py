"""``/healthz`` (the process is up), ``/readyz`` (database and broker reachable, a planning
worker alive), ``/metrics``."""

from __future__ import annotations

import logging
import socket
import time
from typing import Annotated, Any

from fastapi import APIRouter, Request, Response, Security
from fastapi.responses import JSONResponse
from kombu import Connection
from pydantic import BaseModel, Field
from sqlalchemy import text

from app.auth import Ctx, api_key_header, current_tenant
from app.context import ServiceContext
from app.liveness import WorkerSeen, external_worker_failure, workers_seen
from app.problems import PROBLEM_JSON, TYPE_BASE, Problem, ProblemItem
from app.supervisor import WorkerStatus, WorkerSupervisor

log = logging.getLogger(__name__)
router = APIRouter(tags=["health"])


class Readiness(BaseModel):
    status: str = Field(description="ready")
    failures: list[str] = Field(default_factory=list)
    worker: dict[str, Any] = Field(
        default_factory=dict,
        description="planning workers: alive (hostname:pid beating), last_heartbeat_s_ago; under "
        "`disasm serve` also the supervised worker's pid, alive, restarts, last_exit",
    )


class NotReady(Problem):
    """The 503 problem: ``errors`` and ``failures`` name each failed check."""

    failures: list[str] = Field(default_factory=list, description="'component: reason' per failed check")
    worker: dict[str, Any] = Field(default_factory=dict)


@router.get("/healthz", summary="Liveness: the API process is up")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


def _check_db(ctx: ServiceContext) -> str | None:
    try:
        with ctx.engine.connect() as conn:
            conn.execute(text("SELECT 1 FROM alembic_version"))
        return None
    except Exception as err:  # report, never raise: this is a probe
        return f"database: {type(err).__name__}"


def _check_broker(ctx: ServiceContext) -> str | None:
    st = ctx.settings
    try:
        with Connection(st.resolved_broker_url, transport_options=st.broker_transport_options) as conn:
            conn.ensure_connection(max_retries=1, interval_start=0, timeout=2)
            if not st.embedded_broker:
                conn.default_channel.client.ping()  # type: ignore[attr-defined]
        return None
    except Exception as err:
        return f"broker: {type(err).__name__}"


def worker_check(
    seen: WorkerSeen | None,
    supervised: WorkerStatus | None,
    *,
    stale_s: float,
    required: bool,
    hostname: str,
    now: float | None = None,
) -> tuple[str | None, dict[str, Any]]:
    """The worker part of ``/readyz``: (failure or ``None``, details). Pure, for unit tests.

    ``seen`` is the heartbeat table (``None``: unreadable, the database check reports it),
    ``supervised`` the state of the worker ``disasm serve`` runs (``None``: not supervised).
    """
    now = time.time() if now is None else now
    details: dict[str, Any] = {}
    last_age: float | None = None
    if seen is not None:
        if seen.last_beat_at is not None:
            last_age = max(0.0, now - seen.last_beat_at.timestamp())
        details["alive"] = seen.alive
        details["last_heartbeat_s_ago"] = None if last_age is None else round(last_age, 1)
    failure: str | None = None
    if supervised is not None:
        details["supervised"] = {
            "pid": supervised.pid,
            "alive": supervised.alive,
            "restarts": supervised.restarts,
            "last_exit": supervised.last_exit,
        }
        own = f"{hostname}:{supervised.pid}"
        others = [n for n in (seen.alive if seen else []) if n != own]
        if not others:
            failure = supervised.failure(now, last_age)
            running_for = now - (supervised.started_at or now)
            if failure is None and seen is not None and own not in seen.alive and running_for > stale_s:
                beat = "never" if last_age is None else f"{last_age:.1f} s ago"
                failure = (
                    f"worker: planning worker pid {supervised.pid} runs for {running_for:.0f} s "
                    f"but is not beating (last heartbeat {beat})"
                )
    elif seen is not None:
        failure = external_worker_failure(seen, stale_s, last_age)
    return (failure if required else None), details


@router.get(
    "/readyz",
    summary="Readiness: database (migrated) and broker reachable, a planning worker alive; 503 otherwise",
    response_model=Readiness,
    responses={503: {"description": "not ready", "model": NotReady, "content": {PROBLEM_JSON: {}}}},
)
def readyz(ctx: Ctx, request: Request) -> JSONResponse:
    st = ctx.settings
    failures = [f for f in (_check_db(ctx), _check_broker(ctx)) if f]
    seen: WorkerSeen | None = None
    if "database" not in " ".join(failures):
        try:
            seen = workers_seen(ctx.sessions, st.worker_stale_s)
        except Exception as err:  # e.g. not migrated to the heartbeat table yet
            failures.append(f"database: {type(err).__name__}")
    supervisor: WorkerSupervisor | None = getattr(request.app.state, "worker_supervisor", None)
    worker_failure, details = worker_check(
        seen,
        supervisor.status() if supervisor is not None else None,
        stale_s=st.worker_stale_s,
        required=st.readyz_require_worker,
        hostname=socket.gethostname(),
    )
    if worker_failure:
        failures.append(worker_failure)
    if not failures:
        return JSONResponse(Readiness(status="ready", worker=details).model_dump(mode="json"))
    body = NotReady(
        type=TYPE_BASE + "not-ready",
        title="Service Unavailable",
        status=503,
        detail="not ready: " + "; ".join(failures),
        instance=str(request.url.path),
        errors=[
            ProblemItem(code=f"{f.split(':', 1)[0]}-unavailable", message=f.split(":", 1)[-1].strip())
            for f in failures
        ],
        failures=failures,
        worker=details,
    )
    return JSONResponse(body.model_dump(mode="json"), status_code=503, media_type=PROBLEM_JSON)


@router.get(
    "/metrics",
    summary="Prometheus metrics (every tenant's job counts): needs an X-API-Key unless DISASM_METRICS_PUBLIC",
    response_class=Response,
)
def metrics(
    request: Request, ctx: Ctx, api_key: Annotated[str | None, Security(api_key_header)] = None
) -> Response:
    if not ctx.settings.metrics_public:
        current_tenant(ctx, api_key)  # 401 problem without a valid key
    return request.app.state.metrics.render()  # type: ignore[no-any-return]
