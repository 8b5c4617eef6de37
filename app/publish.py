"""The Celery application: the API publishes "run job X" with it, the workers consume with it.

It lives in ``app`` (configuration only, no task code) so that the API never imports the
worker package; ``worker.tasks`` registers the task on the same configuration.

The broker only carries "run job X"; the database is the source of truth. Results are
never read from a result backend (``task_ignore_result``).
"""

from __future__ import annotations

from celery import Celery

from app.settings import Settings

TASK_NAME = "disasm.run_job"


def make_celery(settings: Settings) -> Celery:
    app = Celery("disasm", broker=settings.resolved_broker_url, set_as_current=False)
    transport = dict(settings.broker_transport_options)
    if not settings.embedded_broker:
        transport.update({"socket_connect_timeout": 3, "socket_timeout": 10})
    app.conf.update(
        broker_transport_options=transport,
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=3,
        task_default_queue=settings.queue,
        task_ignore_result=True,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        task_acks_on_failure_or_timeout=True,
        worker_prefetch_multiplier=1,
        task_soft_time_limit=settings.job_soft_time_limit_s,
        task_time_limit=settings.job_hard_time_limit_s,
        task_serializer="json",
        accept_content=["json"],
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        # A lost publish is recovered by the reconciler: keep the API's publish attempt short.
        task_publish_retry=True,
        task_publish_retry_policy={"max_retries": 2, "interval_start": 0.1, "interval_step": 0.2},
    )
    return app


def publish_job(app: Celery, settings: Settings, job_id: str) -> None:
    """Send "run job ``job_id``" to the planning queue (raises when the broker is unreachable)."""
    app.send_task(TASK_NAME, args=[job_id], queue=settings.queue)
