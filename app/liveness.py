"""Is any planning worker alive? The signal every worker writes and ``/readyz`` reads.

Every worker's main process keeps one row of ``worker_heartbeats`` fresh (a daemon thread,
every ``worker_heartbeat_interval_s``) and marks it stopped on a clean shutdown; a worker
killed with ``kill -9`` just stops beating. ``/readyz`` then answers "no planning worker
seen for N s" once the newest beat is older than ``worker_stale_s`` — for deployments whose
workers run elsewhere. Under ``disasm serve`` the server also knows its own worker process
(:mod:`app.supervisor`) and reports its death at once.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import WorkerHeartbeat, utcnow

log = logging.getLogger(__name__)

PRUNE_AFTER = timedelta(days=1)  # rows of workers gone this long are deleted


@dataclass(frozen=True)
class WorkerSeen:
    """What the heartbeat table says: workers beating within the stale window, newest beat."""

    alive: list[str]  # names (hostname:pid) of the workers beating within the stale window
    last_beat_at: datetime | None


def workers_seen(sessions: sessionmaker[Session], stale_s: float, now: datetime | None = None) -> WorkerSeen:
    """Two indexed queries: running workers beating within ``stale_s``, and the newest beat."""
    now = now or utcnow()
    fresh = now - timedelta(seconds=stale_s)
    with sessions() as s:
        alive = s.scalars(
            select(WorkerHeartbeat.name)
            .where(WorkerHeartbeat.beat_at >= fresh, WorkerHeartbeat.stopped_at.is_(None))
            .order_by(WorkerHeartbeat.name)
            .limit(1000)
        ).all()
        last = s.scalar(select(func.max(WorkerHeartbeat.beat_at)))
    return WorkerSeen(alive=list(alive), last_beat_at=last)


def external_worker_failure(seen: WorkerSeen, stale_s: float, last_age_s: float | None) -> str | None:
    """``/readyz`` failure for workers the API does not supervise, or ``None`` when one is alive."""
    if seen.alive:
        return None
    if seen.last_beat_at is None or last_age_s is None:
        return "worker: no planning worker seen (none has recorded a heartbeat yet)"
    return f"worker: no planning worker seen for {last_age_s:.0f} s (none beat within {stale_s:g} s)"


def mark_stopped(sessions: sessionmaker[Session], name: str) -> None:
    """Record that worker ``name`` (hostname:pid) is gone: it no longer counts as alive."""
    try:
        with sessions() as s, s.begin():
            s.execute(
                update(WorkerHeartbeat)
                .where(WorkerHeartbeat.name == name, WorkerHeartbeat.stopped_at.is_(None))
                .values(stopped_at=utcnow())
            )
    except Exception:
        log.warning("could not mark worker %s stopped", name, exc_info=True)


class WorkerBeat:
    """The heartbeat thread of one worker main process (first beat at once)."""

    def __init__(self, sessions: sessionmaker[Session], interval_s: float, queues: list[str]) -> None:
        self.sessions = sessions
        self.interval_s = interval_s
        self.hostname = socket.gethostname()
        self.pid = os.getpid()
        self.name = f"{self.hostname}:{self.pid}"
        self.queues = ",".join(queues)[:500]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="disasm-worker-heartbeat", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop beating and mark this worker stopped (a clean shutdown is not a death)."""
        self._stop.set()
        self._thread.join(timeout=5)
        mark_stopped(self.sessions, self.name)

    def beat(self) -> None:
        now = utcnow()
        with self.sessions() as s, s.begin():
            n = s.execute(
                update(WorkerHeartbeat)
                .where(WorkerHeartbeat.name == self.name)
                .values(beat_at=now, stopped_at=None)
            ).rowcount  # type: ignore[attr-defined]
            if not n:
                s.add(
                    WorkerHeartbeat(
                        name=self.name,
                        hostname=self.hostname,
                        pid=self.pid,
                        queues=self.queues,
                        started_at=now,
                        beat_at=now,
                    )
                )
                s.execute(delete(WorkerHeartbeat).where(WorkerHeartbeat.beat_at < now - PRUNE_AFTER))

    def _loop(self) -> None:
        while True:
            try:
                self.beat()
            except Exception:  # a DB hiccup must not stop the worker; the next beat retries
                log.warning("worker heartbeat failed", exc_info=True)
            if self._stop.wait(self.interval_s):
                return
