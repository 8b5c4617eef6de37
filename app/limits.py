"""Request body cap (pure ASGI): a body larger than the cap is answered 413, whatever the route does.

Clients that send ``Content-Length`` are refused before anything is read; chunked bodies are
counted while they stream (Starlette spools multipart files to disk, never wholly to memory).
Routes may have a cap of their own (``routes``: (method, path) -> (bytes, field, setting)),
e.g. a cell configuration (``DISASM_MAX_CELL_BYTES``) far below the CAD upload cap.

A client that stops sending its body for ``idle_timeout_s`` (a slow-body client holding a
connection) is answered 408. Slow *headers* never reach the application: the server drops
them (``disasm api``: granian's header read timeout, ``DISASM_REQUEST_HEADER_TIMEOUT_S``;
behind ``disasm serve``'s uvicorn, a reverse proxy's ``client_header_timeout``).
"""

from __future__ import annotations

import asyncio

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.problems import ProblemError, ProblemItem, problem_response

RouteLimit = tuple[int, str, str]
"""(bytes, field named in the error, setting that sets it)."""


def too_large(limit: int, field: str = "file", setting: str = "DISASM_MAX_UPLOAD_BYTES") -> ProblemError:
    """413: an upload (``field`` "file") or another request body over its limit."""
    code = "upload-too-large" if field == "file" else "body-too-large"
    what = "upload" if field == "file" else "request body"
    return ProblemError(
        413,
        code,
        f"The {what} is larger than the limit of {limit} bytes ({setting}).",
        [ProblemItem(field=field, code=code, message=f"more than {limit} bytes")],
    )


def _stalled(timeout: float) -> ProblemError:
    return ProblemError(
        408,
        "body-timeout",
        f"The request body stalled: nothing arrived for {timeout:g} s (DISASM_REQUEST_BODY_TIMEOUT_S).",
        [ProblemItem(field="body", code="body-timeout", message=f"no data for {timeout:g} s")],
    )


class BodySizeLimit:
    def __init__(
        self,
        app: ASGIApp,
        max_bytes: int,
        routes: dict[tuple[str, str], RouteLimit] | None = None,
        idle_timeout_s: float | None = None,
    ) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.routes = routes or {}
        self.idle_timeout_s = idle_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        length = headers.get(b"content-length")
        if length is None and b"transfer-encoding" not in headers:
            await self.app(scope, receive, send)  # no body announced (a GET poll): nothing to bound
            return
        route = self.routes.get((scope.get("method", ""), scope.get("path", "").rstrip("/")))
        limit, field, setting = (
            route if route is not None else (self.max_bytes, "file", "DISASM_MAX_UPLOAD_BYTES")
        )
        if length is not None and length.isdigit() and int(length) > limit:
            await problem_response(None, too_large(limit, field, setting))(scope, receive, send)
            return
        seen = 0
        exceeded = False
        stalled = False
        started = False

        async def limited_receive() -> Message:
            nonlocal seen, exceeded, stalled
            try:
                message = await asyncio.wait_for(receive(), self.idle_timeout_s)
            except TimeoutError:
                stalled = True
                return {"type": "http.disconnect"}
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    exceeded = True
                    # Pretend the client went away: the app stops reading and answers something
                    # we replace below.
                    return {"type": "http.disconnect"}
            return message

        def refusal() -> ProblemError:
            return _stalled(self.idle_timeout_s or 0.0) if stalled else too_large(limit, field, setting)

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if exceeded or stalled:
                if not started and message["type"] == "http.response.start":
                    started = True
                    await problem_response(None, refusal())(scope, receive, send)
                return
            await send(message)

        await self.app(scope, limited_receive, guarded_send)
        if (exceeded or stalled) and not started:
            await problem_response(None, refusal())(scope, receive, send)
