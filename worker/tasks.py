"""The Celery app of the workers and its one task, ``disasm.run_job``.

``celery -A worker.tasks worker`` (or :func:`worker.main.run_worker`). Each planning process
builds its own database engine after the fork. Retries happen only for transient errors
(database or broker connection); bad input ends the job ``failed`` at once.
"""

from __future__ import annotations

import logging
import os
from typing import Any

from celery import Task
from celery.signals import worker_process_init, worker_ready, worker_shutdown
from kombu.exceptions import OperationalError as BrokerError
from sqlalchemy.exc import DBAPIError, InterfaceError
from sqlalchemy.exc import OperationalError as DBOperationalError

from app.context import ServiceContext
from app.liveness import WorkerBeat
from app.publish import TASK_NAME, make_celery, publish_job
from app.settings import Settings
from app.webhooks.sender import WebhookSender
from worker.fairness import fair_pick, fairest_queued
from worker.reconciler import Reconciler
from worker.runner import JobRunner

log = logging.getLogger(__name__)

settings = Settings()
celery = make_celery(settings)
TRANSIENT: tuple[type[BaseException], ...] = (
    DBOperationalError,
    InterfaceError,
    BrokerError,
    ConnectionError,
)

_contexts: dict[int, ServiceContext] = {}
_reconciler: Reconciler | None = None
_beat: WorkerBeat | None = None
_webhooks: WebhookSender | None = None


def context() -> ServiceContext:
    """This process' context (one per pid: engines must never cross a fork)."""
    pid = os.getpid()
    if pid not in _contexts:
        _contexts.clear()
        _contexts[pid] = ServiceContext.build(settings)
    return _contexts[pid]


@worker_process_init.connect
def _child_started(**_: Any) -> None:
    _contexts.clear()  # forget the parent's engine without touching its sockets
    if settings.worker_nice:
        os.nice(settings.worker_nice)  # planning yields the CPU to the API on shared machines


@worker_ready.connect
def _start_reconciler(**_: Any) -> None:
    global _reconciler, _beat, _webhooks
    ctx = context()
    # liveness first: /readyz reads it (table worker_heartbeats)
    _beat = WorkerBeat(ctx.sessions, settings.worker_heartbeat_interval_s, [settings.queue])
    _beat.start()
    _reconciler = Reconciler(ctx, lambda job_id: publish_job(celery, settings, job_id))
    _reconciler.start()
    log.info("reconciler started (every %.1f s)", settings.reconcile_interval_s)
    _webhooks = WebhookSender(ctx.sessions, settings)  # the outbox: job events to the MES
    _webhooks.start()


@worker_shutdown.connect
def _stop_reconciler(**_: Any) -> None:
    if _reconciler is not None:
        _reconciler.stop()
    if _beat is not None:
        _beat.stop()
    if _webhooks is not None:
        _webhooks.stop()


def _is_transient(err: BaseException) -> bool:
    if isinstance(err, DBAPIError) and err.connection_invalidated:
        return True
    return isinstance(err, TRANSIENT)


@celery.task(name=TASK_NAME, bind=True, max_retries=5, acks_late=True, reject_on_worker_lost=True)
def run_job(self: Task, job_id: str) -> str:
    """Run job ``job_id`` if it still needs running; idempotent (returns the outcome)."""
    ctx = context()
    try:
        picked = fair_pick(ctx.sessions, job_id, ctx.settings.job_max_attempts)
        if picked != job_id:
            log.info("message of job %s runs job %s (fair ordering between tenants)", job_id, picked)
        runner = JobRunner(ctx, picked)
        claimed = runner.claim()
        if not claimed and picked != job_id:  # taken meanwhile: fall back to the message's own job
            runner = JobRunner(ctx, job_id)
            claimed = runner.claim()
        if not claimed:
            # the own job was run by a swapped message (or ended): this message's capacity goes
            # to the fairest queued job, so nothing waits for the reconciler's re-send
            other = fairest_queued(ctx.sessions, ctx.settings.job_max_attempts)
            if other is not None and other not in (picked, job_id):
                log.info("message of job %s runs queued job %s (its own needs no run)", job_id, other)
                runner = JobRunner(ctx, other)
                claimed = runner.claim()
        if not claimed:
            return "skipped"
    except Exception as err:
        if _is_transient(err):
            raise self.retry(exc=err, countdown=min(60, 2 ** (self.request.retries + 1))) from err
        raise
    try:
        return runner.run()
    except Exception as err:
        if _is_transient(err):
            log.warning("job %s: transient error, retrying: %s", job_id, err)
            try:
                runner.release()
            except Exception:
                log.warning("job %s: could not release; the reconciler will", job_id, exc_info=True)
            raise self.retry(exc=err, countdown=min(60, 2 ** (self.request.retries + 1))) from err
        log.exception("job %s failed with an internal error", job_id)
        return runner.finish(
            "failed", {"code": "internal-error", "message": f"{type(err).__name__}: {err}"[:2000]}
        )
