"""``run_worker``: start a Celery worker (prefork: planning holds the GIL) for the planning queue."""

from __future__ import annotations

import logging
import os

from app.settings import Settings

log = logging.getLogger(__name__)


def worker_argv(
    settings: Settings, concurrency: int | None = None, queues: list[str] | None = None
) -> list[str]:
    n = concurrency or settings.worker_concurrency or os.cpu_count() or 1
    return [
        "worker",
        "--pool=prefork",
        f"--concurrency={n}",
        f"--queues={','.join(queues or [settings.queue])}",
        f"--loglevel={settings.log_level}",
        "--without-gossip",
        "--without-mingle",
        "--without-heartbeat",
    ]


def run_worker(concurrency: int | None = None, queues: list[str] | None = None) -> None:
    """Run a worker in this process until it is stopped (``disasm worker``)."""
    from worker.tasks import celery, settings

    logging.basicConfig(level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    settings.ensure_dirs()
    celery.worker_main(worker_argv(settings, concurrency, queues))


if __name__ == "__main__":
    run_worker()
