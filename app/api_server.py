"""The API server process of a deployment (``disasm api``): granian serving ``app.main:create_app``.

Why granian and not uvicorn for the deployed API: an MES polls hundreds of jobs at once, and
the per-request cost of the HTTP layer decides the tail. Measured with ``bench/service.py
--status-only --server uvicorn|granian`` on this project's 2-core machine (200 status polls in
flight, API, PostgreSQL and client on the same cores, one run, 2026-12-19): p99 59–68 ms under
uvicorn (httptools, uvloop), 38–42 ms under granian, whose HTTP/1.1 parsing and writing is
compiled Rust. The application is the same ASGI app either way.

``disasm serve`` (one machine, a supervised worker and the reconciler in the server's own
process) keeps uvicorn, which runs an app *object* in process; granian runs the app in worker
processes of its own, which suits the deployment's stateless API service.

The argument list is built here once: the Dockerfile, docker-compose and the integration tests
run ``disasm api``, so what is tested is what is deployed.
"""

from __future__ import annotations

import os
import sys

from app.settings import Settings

__all__ = ["api_server_argv", "exec_api_server"]

APP_FACTORY = "app.main:create_app"


def api_server_argv(settings: Settings, host: str, port: int) -> list[str]:
    """The granian command line for the API on ``host:port`` (HTTP/1.1, no websockets)."""
    return [
        sys.executable,
        "-m",
        "granian",
        "--interface",
        "asgi",
        "--factory",
        APP_FACTORY,
        "--host",
        host,
        "--port",
        str(port),
        "--workers",
        str(settings.api_processes),
        # a crashed worker process is started again instead of leaving the port unanswered
        "--respawn-failed-workers",
        "--loop",
        "auto",  # uvloop where it is installed (Linux, pinned), asyncio elsewhere
        "--http",
        "1",
        "--no-ws",
        # a client that opens a connection and trickles its headers is dropped (slow-header
        # attack); a stalled *body* is the app's business (DISASM_REQUEST_BODY_TIMEOUT_S, 408)
        "--http1-header-read-timeout",
        str(max(1, round(settings.request_header_timeout_s * 1000))),
        "--log-level",
        settings.log_level.lower(),
        "--access-log" if settings.access_log else "--no-access-log",
    ]


def exec_api_server(host: str, port: int) -> None:
    """Replace this process by the API server (signals then reach granian directly)."""
    argv = api_server_argv(Settings(), host, port)
    os.execv(argv[0], argv)
