"""``/healthz`` (the process is up), ``/readyz`` (database and broker reachable), ``/metrics``."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from kombu import Connection
from sqlalchemy import text

from app.auth import Ctx

log = logging.getLogger(__name__)
router = APIRouter(tags=["health"])


@router.get("/healthz", summary="Liveness: the API process is up")
def healthz() -> dict[str, str]:
    return {"status": "ok"}


def _check_db(ctx: Ctx) -> str | None:
    try:
        with ctx.engine.connect() as conn:
            conn.execute(text("SELECT 1 FROM alembic_version"))
        return None
    except Exception as err:  # report, never raise: this is a probe
        return f"database: {type(err).__name__}"


def _check_broker(ctx: Ctx) -> str | None:
    st = ctx.settings
    try:
        with Connection(st.resolved_broker_url, transport_options=st.broker_transport_options) as conn:
            conn.ensure_connection(max_retries=1, interval_start=0, timeout=2)
            if not st.embedded_broker:
                conn.default_channel.client.ping()  # type: ignore[attr-defined]
        return None
    except Exception as err:
        return f"broker: {type(err).__name__}"


@router.get(
    "/readyz",
    summary="Readiness: database (migrated) and broker reachable; 503 otherwise",
    responses={503: {"description": "not ready"}},
)
def readyz(ctx: Ctx) -> JSONResponse:
    failures = [f for f in (_check_db(ctx), _check_broker(ctx)) if f]
    body: dict[str, Any] = {"status": "ready" if not failures else "not-ready", "failures": failures}
    return JSONResponse(body, status_code=503 if failures else 200)


@router.get("/metrics", summary="Prometheus metrics", response_class=Response)
def metrics(request: Request) -> Response:
    return request.app.state.metrics.render()  # type: ignore[no-any-return]
