"""Units of worker supervision and liveness: the restart back-off, the supervisor on a
stand-in process (reap, log, restart), the heartbeat table and ``/readyz``'s worker check."""

from __future__ import annotations

import logging
import subprocess
import sys
import time
from datetime import timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.health import worker_check
from app.context import ServiceContext
from app.db.migrate import upgrade
from app.db.models import WorkerHeartbeat, utcnow
from app.liveness import WorkerBeat, WorkerSeen, mark_stopped, workers_seen
from app.main import create_app
from app.settings import Settings
from app.supervisor import Backoff, WorkerStatus, WorkerSupervisor, describe_exit

HOST = "host"


def test_backoff_doubles_to_the_cap_and_resets_after_a_stable_run() -> None:
    b = Backoff(initial_s=1.0, max_s=30.0, reset_after_s=60.0)
    assert [b.delay(n) for n in range(1, 8)] == [1.0, 2.0, 4.0, 8.0, 16.0, 30.0, 30.0]
    n = 0
    for _ in range(4):  # four quick deaths in a row
        n = b.next_count(n, uptime_s=2.0)
    assert n == 4 and b.delay(n) == 8.0
    assert b.next_count(n, uptime_s=61.0) == 1  # it ran stably: back to the initial delay
    settings = Settings()
    assert (settings.worker_restart_initial_s, settings.worker_restart_max_s) == (1.0, 30.0)


def test_describe_exit_names_the_signal_or_code() -> None:
    assert describe_exit(-9) == "killed by signal 9 (SIGKILL)"
    assert describe_exit(1) == "exited with code 1"


def test_supervisor_reaps_logs_and_restarts_a_killed_process(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    spawned: list[subprocess.Popen[bytes]] = []
    deaths: list[int] = []

    def spawn() -> subprocess.Popen[bytes]:
        p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"], start_new_session=True)
        spawned.append(p)
        return p

    sup = WorkerSupervisor(
        spawn,
        Backoff(initial_s=0.5, max_s=2.0),
        pidfile=tmp_path / "w.pid",
        poll_s=0.05,
        on_death=deaths.append,
    )
    caplog.set_level(logging.INFO, logger="app.supervisor")
    sup.start()
    try:
        first = spawned[0]
        assert int((tmp_path / "w.pid").read_text()) == first.pid and sup.status().alive
        first.kill()
        deadline = time.monotonic() + 10
        while sup.status().alive and time.monotonic() < deadline:
            time.sleep(0.02)
        st = sup.status()
        assert not st.alive and st.last_exit == "killed by signal 9 (SIGKILL)" and st.restart_at
        assert first.returncode == -9  # reaped: no zombie
        failure = st.failure(time.time(), last_beat_age_s=3.0)
        assert failure and failure.startswith("worker: no planning worker alive (")
        assert f"worker pid {first.pid} killed by signal 9 (SIGKILL)" in failure
        assert "last heartbeat 3.0 s ago" in failure
        while len(spawned) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(spawned) == 2 and deaths == [first.pid]
        while not sup.status().alive and time.monotonic() < deadline:
            time.sleep(0.02)
        st = sup.status()
        assert st.alive and st.pid == spawned[1].pid and st.restarts == 1
        assert int((tmp_path / "w.pid").read_text()) == spawned[1].pid
        # a second quick death doubles the delay
        spawned[1].kill()
        while len(spawned) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(spawned) == 3
    finally:
        sup.stop()
    assert all(p.returncode is not None for p in spawned)  # stopped and reaped, no orphan
    assert not (tmp_path / "w.pid").exists()
    errors = [r.getMessage() for r in caplog.records if r.levelno == logging.ERROR]
    assert errors[0] == (
        f"planning worker pid {spawned[0].pid} killed by signal 9 (SIGKILL) after "
        f"{errors[0].split(' after ')[1].split(' s;')[0]} s; restarting it in 0.5 s (death 1 in a row)"
    )
    assert "restarting it in 1.0 s (death 2 in a row)" in errors[1]


def _status(alive: bool, pid: int = 42, started_s_ago: float = 1.0) -> WorkerStatus:
    now = time.time()
    return WorkerStatus(
        alive=alive,
        pid=pid,
        restarts=0,
        started_at=now - started_s_ago,
        died_at=None if alive else now - 0.5,
        last_exit=None if alive else "killed by signal 9 (SIGKILL)",
        restart_at=None if alive else now + 1.0,
    )


def test_worker_check_external_and_supervised() -> None:
    now = utcnow()
    t = now.timestamp()
    kw = {"stale_s": 30.0, "required": True, "hostname": HOST, "now": t}
    # deployments: only the heartbeat table
    failure, details = worker_check(WorkerSeen([], None), None, **kw)  # type: ignore[arg-type]
    assert failure == "worker: no planning worker seen (none has recorded a heartbeat yet)"
    old = WorkerSeen([], now - timedelta(seconds=95))
    failure, details = worker_check(old, None, **kw)  # type: ignore[arg-type]
    assert failure and "no planning worker seen for 95 s" in failure
    assert details["last_heartbeat_s_ago"] == 95.0
    assert worker_check(WorkerSeen(["h:1"], now), None, **kw)[0] is None  # type: ignore[arg-type]
    assert worker_check(old, None, **{**kw, "required": False})[0] is None  # type: ignore[arg-type]
    # disasm serve: its own worker is dead -> 503 at once, even though its last beat is fresh
    fresh = WorkerSeen([f"{HOST}:42"], now - timedelta(seconds=2))
    failure, details = worker_check(fresh, _status(False), **kw)  # type: ignore[arg-type]
    assert failure and failure.startswith("worker: no planning worker alive (worker pid 42 killed by")
    assert "last heartbeat 2.0 s ago" in failure and details["supervised"]["alive"] is False
    # ... unless another worker is alive
    others = WorkerSeen([f"{HOST}:42", "other:7"], now)
    assert worker_check(others, _status(False), **kw)[0] is None  # type: ignore[arg-type]
    # alive and beating / starting / running but silent for too long
    assert worker_check(fresh, _status(True), **kw)[0] is None  # type: ignore[arg-type]
    assert worker_check(WorkerSeen([], None), _status(True), **kw)[0] is None  # type: ignore[arg-type]
    silent = worker_check(WorkerSeen([], old.last_beat_at), _status(True, started_s_ago=60), **kw)  # type: ignore[arg-type]
    assert silent[0] and "pid 42 runs for 60 s but is not beating" in silent[0]


def test_readyz_503_problem_without_a_worker_and_200_with_one(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, api_key="k", worker_stale_s=30)
    upgrade(settings.resolved_database_url)
    ctx = ServiceContext.build(settings)
    try:
        with TestClient(create_app(settings, ctx)) as c:
            t0 = time.perf_counter()
            r = c.get("/readyz")
            elapsed = time.perf_counter() - t0
            assert r.status_code == 503 and r.headers["content-type"].startswith("application/problem+json")
            body = r.json()
            assert body["status"] == 503 and body["type"].endswith("/not-ready")
            assert body["failures"] == ["worker: no planning worker seen (none has recorded a heartbeat yet)"]
            assert [e["code"] for e in body["errors"]] == ["worker-unavailable"]
            assert elapsed < 1.0  # typically a few ms; generous for loaded CI machines

            beat = WorkerBeat(ctx.sessions, interval_s=60, queues=["disasm.plan"])
            beat.beat()
            r = c.get("/readyz")
            assert r.status_code == 200, r.text
            assert r.json()["worker"]["alive"] == [beat.name]
            beat.beat()  # a second beat updates the same row
            assert workers_seen(ctx.sessions, 30).alive == [beat.name]

            mark_stopped(ctx.sessions, beat.name)  # a clean shutdown / a death seen by the supervisor
            assert c.get("/readyz").status_code == 503
            beat.beat()
            with ctx.sessions() as s, s.begin():  # a worker silent for 2 minutes
                row = s.get(WorkerHeartbeat, beat.name)
                assert row is not None
                row.beat_at = utcnow() - timedelta(seconds=120)
            r = c.get("/readyz")
            assert r.status_code == 503 and "no planning worker seen for 120 s" in r.json()["detail"]
    finally:
        ctx.close()
    relaxed = Settings(data_dir=tmp_path, api_key="k", readyz_require_worker=False)
    with TestClient(create_app(relaxed)) as c:
        assert c.get("/readyz").status_code == 200
