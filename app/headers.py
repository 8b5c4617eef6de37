"""Security headers on every response (pure ASGI).

``X-Content-Type-Options: nosniff`` (a browser never guesses a type: an uploaded file or a
Gantt SVG is shown only as what it is), a restrictive ``Content-Security-Policy`` (no script,
style or frame from anywhere: the API serves data; an SVG opened directly runs nothing) and
``Referrer-Policy: no-referrer``. The interactive API docs (``/docs``, ``/redoc``) load their
scripts and styles from a CDN and get a policy that allows just those.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

STRICT_CSP = b"default-src 'none'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
DOCS_CSP = (
    b"default-src 'none'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
    b"style-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
    b"img-src 'self' data: https://fastapi.tiangolo.com; "
    b"connect-src 'self'; frame-ancestors 'none'"
)
DOCS_PATHS = ("/docs", "/redoc")
# the browser UI (app.ui): its own scripts, styles and API calls, nothing from elsewhere
UI_CSP = (
    b"default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    b"connect-src 'self'; font-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
)


def security_headers(csp: bytes = STRICT_CSP) -> list[tuple[bytes, bytes]]:
    """The headers every response carries (one list for the middleware and the status fast path)."""
    return [
        (b"x-content-type-options", b"nosniff"),
        (b"content-security-policy", csp),
        (b"referrer-policy", b"no-referrer"),
    ]


class SecurityHeaders:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = str(scope.get("path", ""))
        if path.startswith(DOCS_PATHS):
            csp = DOCS_CSP
        elif path == "/ui" or path.startswith("/ui/"):
            csp = UI_CSP
        else:
            csp = STRICT_CSP

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = [
                    (k, v) for k, v in message.get("headers", []) if k.lower() != b"content-security-policy"
                ]
                headers += security_headers(csp)
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_headers)
