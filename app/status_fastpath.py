"""``GET /v1/jobs/{id}`` answered in front of FastAPI (pure ASGI), for polling MESs.

Measured on 2 cores with 200 status polls in flight at once: behind FastAPI's router the
route matching and dependency solving cost more than the read itself, and the middleware
stack (error and telemetry wrappers, security headers, body limit, metrics, each wrapping
``send``) about as much again; requests queue behind each other, so the last of the 200
waits for all that work. :class:`ServiceApp` hands exactly this path and method, when no
body is announced, to :class:`StatusFastPath`, which answers with
:func:`app.services.jobs.status_body` (the function the FastAPI route, kept for the OpenAPI
document, also uses) and does itself what the middlewares would: the security headers
(``app.headers.security_headers``), the metrics under the route template, problem documents
for 401 / 404 / 503 and a logged 500 for anything else. Every other request takes the usual
stack.
"""

from __future__ import annotations

import logging
import time

from fastapi import FastAPI
from starlette.requests import Request
from starlette.types import Receive, Scope, Send

from app.context import ServiceContext
from app.headers import security_headers
from app.metrics import Metrics
from app.problems import ProblemError, internal_error, problem_response
from app.services.jobs import status_body

log = logging.getLogger(__name__)

__all__ = ["ServiceApp", "StatusFastPath"]

PREFIX = "/v1/jobs/"
TEMPLATE = PREFIX + "{job_id}"
_JSON_HEADERS = [(b"content-type", b"application/json"), *security_headers()]


class StatusFastPath:
    def __init__(self, ctx: ServiceContext, metrics: Metrics) -> None:
        self.ctx = ctx
        self.metrics = metrics

    async def __call__(self, scope: Scope, job_id: str, send: Send) -> None:
        t0 = time.perf_counter()
        api_key = None
        for name, value in scope["headers"]:
            if name == b"x-api-key":
                api_key = value.decode("latin-1")
                break
        status = 200
        try:
            body = await status_body(self.ctx, api_key, job_id)
        except Exception as err:
            if not isinstance(err, ProblemError):
                log.exception("unhandled error on GET %s", scope["path"])
                err = internal_error()
            problem = problem_response(Request(scope), err)
            status, body = problem.status_code, bytes(problem.body)
            headers = [*problem.raw_headers, *security_headers()]
        else:
            headers = [*_JSON_HEADERS, (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})
        self.metrics.observe("GET", TEMPLATE, status, time.perf_counter() - t0)


class ServiceApp(FastAPI):
    """The service's FastAPI app, with the status poll taken before the middleware stack."""

    status_path: StatusFastPath | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.status_path is not None:
            job_id = _polled_job(scope)
            if job_id is not None:
                await self.status_path(scope, job_id, send)
                return
        await super().__call__(scope, receive, send)


def _polled_job(scope: Scope) -> str | None:
    """The job id when ``scope`` is ``GET /v1/jobs/{id}`` (one non-empty path segment) with
    no body announced; anything else (and any proxy prefix) takes the usual stack."""
    if scope["type"] != "http" or scope["method"] != "GET" or scope.get("root_path"):
        return None
    path: str = scope["path"]
    if not path.startswith(PREFIX):
        return None
    job_id = path[len(PREFIX) :]
    if not job_id or "/" in job_id:
        return None
    for name, _ in scope["headers"]:
        if name in (b"content-length", b"transfer-encoding"):
            return None
    return job_id
