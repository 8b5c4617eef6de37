"""``run_server``: the whole service on one machine (``disasm serve``).

Migrates the database, starts a worker *subprocess* (planning never runs in the API
process) and serves the API with uvicorn. With no ``DISASM_BROKER_URL`` the broker is the
embedded filesystem transport in the data directory: single machine only, and a message
being worked on when the worker crashes is not redelivered by it — the reconciler re-sends
such jobs once their heartbeat is stale, so they are delayed, not lost.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys

import uvicorn

from app.db.migrate import upgrade
from app.main import create_app
from app.settings import Settings

log = logging.getLogger(__name__)


def start_worker_process(settings: Settings, concurrency: int | None = None) -> subprocess.Popen[bytes]:
    env = dict(os.environ)
    env.setdefault("DISASM_DATA_DIR", str(settings.data_dir.resolve()))
    cmd = [sys.executable, "-c", "from worker.main import run_worker; run_worker()"]
    if concurrency:
        env["DISASM_WORKER_CONCURRENCY"] = str(concurrency)
    return subprocess.Popen(cmd, env=env, start_new_session=True)


def run_server(host: str = "127.0.0.1", port: int = 8000, with_worker: bool = True) -> None:
    """Serve the API on ``host:port`` until interrupted (and a worker, unless ``with_worker=False``)."""
    settings = Settings()
    logging.basicConfig(level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    settings.ensure_dirs()
    upgrade(settings.resolved_database_url)
    if settings.embedded_broker:
        log.warning(
            "embedded broker (filesystem) in %s: one machine only; set DISASM_BROKER_URL=redis://... "
            "for production",
            settings.data_dir,
        )
    worker = start_worker_process(settings) if with_worker else None

    def _exit_on_signal(signum: int, _frame: object) -> None:
        # uvicorn re-raises SIGTERM after its graceful shutdown; turning it into SystemExit
        # lets the ``finally`` below stop the worker instead of orphaning it.
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        uvicorn.run(create_app(settings), host=host, port=port, log_level=settings.log_level.lower())
    finally:
        if worker is not None:
            stop_worker_process(worker)


def stop_worker_process(worker: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    """Warm shutdown: SIGTERM to the worker's main process only (it stops its pool; signalling
    the pool processes directly can deadlock billiard's queues), SIGKILL to the group as a last resort."""
    if worker.poll() is not None:
        return
    worker.terminate()
    try:
        worker.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        log.warning("worker %d did not stop within %.0f s; killing it", worker.pid, timeout_s)
        os.killpg(worker.pid, signal.SIGKILL)
        worker.wait(timeout=10)
