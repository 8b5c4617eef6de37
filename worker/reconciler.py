"""The reconciler: jobs are never lost, whatever happens to the broker or a worker.

Runs in every worker's main process and in the ``disasm serve`` process (a daemon thread,
every ``reconcile_interval_s``; first pass at once, so a restarted worker reconciles on start):

* a ``running`` job whose heartbeat is older than ``heartbeat_stale_s`` (its worker died)
  goes back to ``queued`` and is re-sent — or ends ``cancelled`` / ``failed`` when a cancel
  was requested or it used up ``job_max_attempts``;
* a ``queued`` job last sent more than ``requeue_queued_after_s`` ago is re-sent (the broker
  lost the message, e.g. Redis restarted without persistence).

Every change is a compare-and-set UPDATE, so several reconcilers never send a job twice in
one period; a duplicate message is harmless anyway (the claim makes runs exclusive).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from datetime import timedelta

from sqlalchemy import select, update

from app.context import ServiceContext
from app.db.models import JobEvent, JobRow, utcnow
from app.webhooks import outbox

log = logging.getLogger(__name__)

Publish = Callable[[str], None]


def reconcile_once(ctx: ServiceContext, publish: Publish) -> dict[str, int]:
    """One pass; returns counts of what it did (``requeued_stale``, ``resent_queued``, ...)."""
    st = ctx.settings
    now = utcnow()
    stale = now - timedelta(seconds=st.heartbeat_stale_s)
    old = now - timedelta(seconds=st.requeue_queued_after_s)
    counts = {"requeued_stale": 0, "resent_queued": 0, "cancelled_stale": 0, "failed_stale": 0}
    to_send: list[str] = []
    with ctx.sessions() as s, s.begin():
        dead = s.execute(
            select(JobRow.id, JobRow.cancel_requested, JobRow.attempts).where(
                JobRow.status == "running", JobRow.heartbeat_at < stale
            )
        ).all()
        for job_id, cancel, attempts in dead:
            cas = update(JobRow).where(
                JobRow.id == job_id, JobRow.status == "running", JobRow.heartbeat_at < stale
            )
            if cancel or attempts >= st.job_max_attempts:
                status = "cancelled" if cancel else "failed"
                error = (
                    {"code": "cancelled", "message": "cancelled by the user (its worker had stopped)"}
                    if cancel
                    else {"code": "too-many-attempts", "message": f"its worker died {attempts} times"}
                )
                n = s.execute(
                    cas.values(status=status, error=error, claim_token=None, finished_at=now)
                ).rowcount  # type: ignore[attr-defined]
                if n:
                    s.add(JobEvent(job_id=job_id, at=now, kind=status, message=error["message"]))
                    outbox.record(s, job_id)
                    counts["cancelled_stale" if cancel else "failed_stale"] += 1
                continue
            n = s.execute(
                cas.values(
                    status="queued", claim_token=None, enqueued_at=now, message="worker lost; requeued"
                )
            ).rowcount  # type: ignore[attr-defined]
            if n:
                s.add(JobEvent(job_id=job_id, at=now, kind="requeued", message="heartbeat stale"))
                outbox.record(s, job_id)
                counts["requeued_stale"] += 1
                to_send.append(job_id)
        waiting = s.scalars(
            select(JobRow.id).where(JobRow.status == "queued", JobRow.enqueued_at < old).limit(1000)
        ).all()
        for job_id in waiting:
            n = s.execute(
                update(JobRow)
                .where(JobRow.id == job_id, JobRow.status == "queued", JobRow.enqueued_at < old)
                .values(enqueued_at=now)
            ).rowcount  # type: ignore[attr-defined]
            if n:
                counts["resent_queued"] += 1
                to_send.append(job_id)
    # Publish after the commit: a crash in between leaves the job queued, and the next pass resends it.
    for job_id in to_send:
        try:
            publish(job_id)
        except Exception:
            log.warning("reconciler could not send job %s; will retry", job_id, exc_info=True)
    if any(counts.values()):
        log.info("reconciler: %s", counts)
    return counts


class Reconciler:
    """Background thread calling :func:`reconcile_once` periodically (first pass at once)."""

    def __init__(self, ctx: ServiceContext, publish: Publish) -> None:
        self.ctx = ctx
        self.publish = publish
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="disasm-reconciler", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def _loop(self) -> None:
        while True:
            try:
                reconcile_once(self.ctx, self.publish)
            except Exception:
                log.warning("reconciler pass failed; retrying", exc_info=True)
            if self._stop.wait(self.ctx.settings.reconcile_interval_s):
                return
