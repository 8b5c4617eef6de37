"""The FastAPI application: ``create_app(settings)``.

The app only stores and serves: CAD import runs in a small process pool, planning runs in
Celery workers (``worker``). Every error is an RFC 9457 problem (``app.problems``).
"""

from __future__ import annotations

import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from app import metrics as metrics_mod
from app import problems, ui
from app.api import health
from app.api.v1 import router as v1_router
from app.auth import ensure_first_tenant
from app.context import ServiceContext
from app.headers import SecurityHeaders
from app.limits import BodySizeLimit
from app.settings import Settings
from app.status_fastpath import ServiceApp, StatusFastPath
from planning_core import __version__

log = logging.getLogger(__name__)

DESCRIPTION = """Plans the disassembly of a CAD assembly in a two-arm cell with a rotary stage:
post an assembly, start a job, poll it, download the plan, schedule and Gantt chart.
Units: metres, seconds, radians. Authenticate with `X-API-Key`. Errors are RFC 9457
`application/problem+json` documents naming the offending field, part or file."""


def bootstrap(ctx: ServiceContext) -> None:
    """First tenant and key; a generated key is logged exactly once (when it is created)."""
    if ctx.settings.auth_disabled:
        log.warning("AUTHENTICATION DISABLED (DISASM_AUTH_DISABLED=true): development mode only")
    try:
        key = ensure_first_tenant(ctx.sessions, ctx.settings)
    except Exception:
        log.exception("could not initialise the first tenant (has 'alembic upgrade head' run?)")
        return
    if key is not None:
        log.warning("generated the API key of tenant 'default' (shown once, store it): %s", key)


_heap_frozen = False


def freeze_startup_heap() -> None:
    """Move what is alive after start-up (modules, the app, SQLAlchemy's and pydantic's tables)
    out of the cyclic collector's reach, once per process. Measured: a full collection of
    that heap took 90 ms and stalled every request in flight (200 status polls: p99 160 ms
    in the round it hit, 60 ms in the others); afterwards collections scan only what the
    requests allocate."""
    global _heap_frozen
    if not _heap_frozen:
        _heap_frozen = True
        gc.collect()
        gc.freeze()


def create_app(settings: Settings | None = None, context: ServiceContext | None = None) -> FastAPI:
    """Build the API. ``context`` lets tests share one; otherwise it is built from ``settings``."""
    settings = settings or Settings()
    ctx = context or ServiceContext.build(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        bootstrap(ctx)
        freeze_startup_heap()
        yield
        if context is None:
            ctx.close()

    app = ServiceApp(
        title="disasm planning service",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        # FastAPI's OpenTelemetry bridge asks the global providers (and the environment) on
        # every request whether anyone listens: 15 % of a status poll. The service exports
        # Prometheus metrics at /metrics instead.
        telemetry={"tracing": False, "metrics": False, "logs": False},
    )
    app.state.ctx = ctx
    app.state.metrics = metrics_mod.Metrics(ctx.sessions)
    app.status_path = StatusFastPath(ctx, app.state.metrics)
    problems.install(app)
    metrics_mod.install(app, app.state.metrics)
    # multipart overhead on top of the file cap (manifest, boundaries)
    app.add_middleware(
        BodySizeLimit,
        max_bytes=settings.max_upload_bytes + settings.max_manifest_bytes + 64 * 1024,
        routes={("POST", "/v1/cells"): (settings.max_cell_bytes, "body", "DISASM_MAX_CELL_BYTES")},
        idle_timeout_s=settings.request_body_timeout_s,
    )
    app.add_middleware(SecurityHeaders)  # added last: outermost, so the 413s above get the headers too
    app.include_router(health.router)
    app.include_router(v1_router)
    ui.install(app)
    return app
