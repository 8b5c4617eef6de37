"""``run_server``: the whole service on one machine (``disasm serve``).

Migrates the database, starts a worker *subprocess* (planning never runs in the API
process) under a :class:`~app.supervisor.WorkerSupervisor` (a dead worker is reaped, logged
and restarted with back-off; ``/readyz`` answers 503 while none runs), runs a reconciler in
this process too (so a job whose worker died is re-sent once its heartbeat is stale even
when that worker was the only one) and serves the API with uvicorn. With no
``DISASM_BROKER_URL`` the broker is the embedded filesystem transport in the data
directory: single machine only, and a message being worked on when the worker crashes is
not redelivered by it — the reconciler re-sends such jobs once their heartbeat is stale,
so they are delayed, not lost.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import uvicorn

from app.context import ServiceContext
from app.db.migrate import upgrade
from app.liveness import mark_stopped
from app.main import create_app
from app.settings import Settings
from app.supervisor import Backoff, WorkerSupervisor, stop_worker_process

log = logging.getLogger(__name__)

__all__ = ["WORKER_PIDFILE", "run_server", "start_worker_process", "stop_worker_process"]

WORKER_PIDFILE = "worker.pid"  # in the data directory: the pid of the supervised worker


def start_worker_process(settings: Settings, concurrency: int | None = None) -> subprocess.Popen[bytes]:
    env = dict(os.environ)
    env.setdefault("DISASM_DATA_DIR", str(settings.data_dir.resolve()))
    cmd = [sys.executable, "-c", "from worker.main import run_worker; run_worker()"]
    if concurrency:
        env["DISASM_WORKER_CONCURRENCY"] = str(concurrency)
    # own session / process group: a dead worker's pool processes are killed with it
    return subprocess.Popen(cmd, env=env, start_new_session=True)


def backoff_of(settings: Settings) -> Backoff:
    return Backoff(
        initial_s=settings.worker_restart_initial_s,
        max_s=settings.worker_restart_max_s,
        reset_after_s=settings.worker_restart_reset_s,
    )


def run_server(host: str = "127.0.0.1", port: int = 8000, with_worker: bool = True) -> None:
    """Serve the API on ``host:port`` until interrupted (and a worker, unless ``with_worker=False``)."""
    from app.publish import make_celery, publish_job
    from app.webhooks.sender import WebhookSender
    from worker.reconciler import Reconciler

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
    ctx = ServiceContext.build(settings)
    app = create_app(settings, ctx)
    supervisor: WorkerSupervisor | None = None
    if with_worker:
        supervisor = WorkerSupervisor(
            lambda: start_worker_process(settings),
            backoff_of(settings),
            pidfile=Path(settings.data_dir) / WORKER_PIDFILE,
            # a killed worker cannot say so itself: its heartbeat row stops counting at once
            on_death=lambda pid: mark_stopped(ctx.sessions, f"{socket.gethostname()}:{pid}"),
        )
        app.state.worker_supervisor = supervisor
    # Its own Celery app: publishing never shares a producer with the request threads.
    reconciler_celery = make_celery(settings)
    reconciler = Reconciler(ctx, lambda job_id: publish_job(reconciler_celery, settings, job_id))
    webhooks = WebhookSender(ctx.sessions, settings)  # also in its worker: they share by lease

    def _exit_on_signal(signum: int, _frame: object) -> None:
        # uvicorn re-raises SIGTERM after its graceful shutdown; turning it into SystemExit
        # lets the ``finally`` below stop the worker instead of orphaning it.
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, _exit_on_signal)
    try:
        if supervisor is not None:
            supervisor.start()
        reconciler.start()
        webhooks.start()
        log.info("reconciler started in the server process (every %.1f s)", settings.reconcile_interval_s)
        uvicorn.run(
            app, host=host, port=port, log_level=settings.log_level.lower(), access_log=settings.access_log
        )
    finally:
        webhooks.stop()
        reconciler.stop()
        if supervisor is not None:
            supervisor.stop()
        ctx.close()
