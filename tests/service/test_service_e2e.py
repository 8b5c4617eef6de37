"""End to end through real HTTP (a `disasm api` subprocess, as deployed), real Celery worker processes on a
private Redis, and a fresh PostgreSQL database — nothing mocked.

* e2e: upload step_as1 and cr10/Controller_Box (ZIP + manifest), plan both, download the
  schedule + its problem and validate them with the independent checker; ETag/304; Gantt.
* fault: kill -9 a worker mid-job, a second worker finishes it: succeeded once, one result.
* fault: restart Redis while a job is queued (no worker yet): the job is not lost.
* cancellation of a running job; tenant isolation over HTTP.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import redis
from service_support import (
    API_KEY_A,
    AS1_OPTIONS,
    CR10_MANIFEST,
    FAST_OPTIONS,
    SLOW_OPTIONS,
    YLIMIT_OPTIONS,
    RedisServer,
    Service,
    poll_job,
    zip_folder,
)
from sqlalchemy import create_engine, func, select
from sqlalchemy.orm import Session

from app.auth import create_tenant
from app.db.models import JobEvent, ResultRow
from app.db.session import make_sessionmaker
from planning_core.schedule import check_schedule
from worker.documents import problem_from_json, schedule_from_json

pytestmark = pytest.mark.integration
JOB_TIMEOUT = 150.0


@pytest.fixture(scope="module")
def client(service: Service) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=service.base_url, headers={"X-API-Key": API_KEY_A}, timeout=120) as c:
        yield c


@pytest.fixture(scope="module")
def db(pg_url: str) -> Iterator[Session]:
    engine = create_engine(pg_url)
    with make_sessionmaker(engine)() as s:
        yield s
    engine.dispose()


@pytest.fixture(scope="module")
def as1(client: httpx.Client, real_assemblies: Path) -> dict[str, Any]:
    path = real_assemblies / "step_as1" / "as1-oc-214.stp"
    with path.open("rb") as fh:
        r = client.post("/v1/assemblies", files={"file": (path.name, fh)})
    assert r.status_code == 201, r.text
    assert r.headers["location"] == f"/v1/assemblies/{r.json()['id']}"
    return r.json()  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def controller_box(
    client: httpx.Client, real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    z = zip_folder(
        real_assemblies / "cr10" / "Controller_Box", tmp_path_factory.mktemp("cb") / "Controller_Box.zip"
    )
    with z.open("rb") as fh:
        r = client.post(
            "/v1/assemblies", files={"file": (z.name, fh)}, data={"manifest": json.dumps(CR10_MANIFEST)}
        )
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def ylimit(
    client: httpx.Client, real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    """cr10/Y_limit_components (6 parts): jobs of a few seconds for the fault tests."""
    z = zip_folder(real_assemblies / "cr10" / "Y_limit_components", tmp_path_factory.mktemp("yl") / "yl.zip")
    with z.open("rb") as fh:
        r = client.post(
            "/v1/assemblies", files={"file": (z.name, fh)}, data={"manifest": json.dumps(CR10_MANIFEST)}
        )
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


def submit(client: httpx.Client, assembly_id: str, options: dict[str, Any], cell: str = "default") -> str:
    r = client.post("/v1/jobs", json={"assembly_id": assembly_id, "cell_id": cell, "options": options})
    assert r.status_code == 202, r.text
    assert r.headers["location"] == f"/v1/jobs/{r.json()['id']}"
    return str(r.json()["id"])


def results_count(db: Session, job_id: str) -> int:
    db.expire_all()
    return int(db.scalar(select(func.count()).select_from(ResultRow).where(ResultRow.job_id == job_id)) or 0)


def claims(db: Session, job_id: str) -> int:
    db.expire_all()
    q = (
        select(func.count())
        .select_from(JobEvent)
        .where(JobEvent.job_id == job_id, JobEvent.kind == "claimed")
    )
    return int(db.scalar(q) or 0)


def validate_schedule(client: httpx.Client, job_id: str) -> dict[str, Any]:
    """Download schedule + problem, rebuild them and run the independent checker."""
    sched = client.get(f"/v1/jobs/{job_id}/schedule")
    assert sched.status_code == 200 and sched.headers["content-type"].startswith("application/json")
    problem = client.get(f"/v1/jobs/{job_id}/schedule/problem")
    assert problem.status_code == 200
    s, p = schedule_from_json(sched.json()), problem_from_json(problem.json())
    assert s.tasks, "an empty schedule"
    assert check_schedule(p, s) == []
    assert {t.job for t in s.tasks} == {j.step for j in p.jobs}
    return sched.json()  # type: ignore[no-any-return]


def test_e2e_two_real_assemblies(
    service: Service, client: httpx.Client, db: Session, as1: dict[str, Any], controller_box: dict[str, Any]
) -> None:
    assert len(as1["parts"]) == 18 and len(controller_box["parts"]) == 49
    worker = service.start_worker(concurrency=2)
    try:
        selective = {
            **FAST_OPTIONS,
            "targets": ["Power_Supply"],
            "sequence": {**FAST_OPTIONS["sequence"], "targets_only": True},
        }
        jobs = [submit(client, as1["id"], AS1_OPTIONS), submit(client, controller_box["id"], selective)]
        seen_running = False
        done = []
        for jid in jobs:
            body = poll_job(client, jid, {"succeeded", "failed", "cancelled"}, JOB_TIMEOUT, service)
            assert body["status"] == "succeeded", f"{body['status']}: {body['error']}"
            done.append(body)
            seen_running = seen_running or body["started_at"] is not None
        assert seen_running
        for jid, body in zip(jobs, done, strict=True):
            assert body["percent"] == 100.0 and body["error"] is None and body["attempts"] == 1
            assert body["seed"] == FAST_OPTIONS["seed"] and body["versions"]["ortools"]
            sched = validate_schedule(client, jid)
            plan = client.get(f"/v1/jobs/{jid}/plan")
            assert plan.status_code == 200
            doc = plan.json()
            assert doc["status"] == "succeeded" and doc["seed"] == FAST_OPTIONS["seed"]
            assert doc["sequence"], "no removal step planned"
            assert doc["schedule"]["makespan_s"] == pytest.approx(sched["makespan_s"])
            # ETag / If-None-Match on every download
            for path in ("plan", "schedule", "gantt.svg", "gantt.png"):
                first = client.get(f"/v1/jobs/{jid}/{path}")
                assert first.status_code == 200 and first.headers["etag"], path
                again = client.get(f"/v1/jobs/{jid}/{path}", headers={"If-None-Match": first.headers["etag"]})
                assert again.status_code == 304 and again.content == b""
            assert client.get(f"/v1/jobs/{jid}/gantt.svg").text.lstrip().startswith(("<?xml", "<svg"))
            assert client.get(f"/v1/jobs/{jid}/gantt.png").content[:8] == b"\x89PNG\r\n\x1a\n"
            levels = {e["level"] for e in client.get(f"/v1/jobs/{jid}/events").json()["items"]}
            assert {"structure", "sequence", "task", "motion", "schedule"} <= levels
            assert results_count(db, jid) == 1
        listed = client.get("/v1/jobs", params={"status": "succeeded"}).json()
        assert set(jobs) <= {j["id"] for j in listed["items"]}
        assert httpx.get(service.base_url + "/metrics").status_code == 401  # every tenant's counts
        metrics = client.get("/metrics").text
        assert 'disasm_jobs{status="succeeded"}' in metrics
    finally:
        service.stop_worker(worker)


def test_tenant_b_gets_404(service: Service, client: httpx.Client, pg_url: str, as1: dict[str, Any]) -> None:
    engine = create_engine(pg_url)
    _, key_b = create_tenant(make_sessionmaker(engine), "tenant-b-e2e")
    engine.dispose()
    jid = submit(client, as1["id"], FAST_OPTIONS)
    b = {"X-API-Key": key_b}
    for path in (f"/v1/jobs/{jid}", f"/v1/jobs/{jid}/schedule", f"/v1/assemblies/{as1['id']}"):
        r = httpx.get(service.base_url + path, headers=b)
        assert r.status_code == 404 and r.headers["content-type"].startswith("application/problem+json")
    assert httpx.delete(service.base_url + f"/v1/jobs/{jid}", headers=b).status_code == 404
    assert client.delete(f"/v1/jobs/{jid}").json()["status"] == "cancelled"  # A's own cancel works


def test_kill_9_worker_mid_job_second_worker_finishes(
    service: Service, client: httpx.Client, db: Session, ylimit: dict[str, Any]
) -> None:
    pair = [service.start_worker(concurrency=1), service.start_worker(concurrency=1)]
    try:
        jid = submit(client, ylimit["id"], {**SLOW_OPTIONS, "seed": 21})
        body = poll_job(client, jid, {"running"}, 90, service)
        # let it get into planning (progress written) before the kill
        deadline = time.monotonic() + 60
        while body["level"] is None and time.monotonic() < deadline:
            time.sleep(0.2)
            body = client.get(f"/v1/jobs/{jid}").json()
        assert body["status"] == "running" and body["level"] is not None, body
        # "host:pid" of the pool process running it; its process group is its worker's
        group = os.getpgid(int(body["worker"].rsplit(":", 1)[1]))
        victim = next(w for w in pair if w.pid == group)
        service.kill_worker(victim)  # SIGKILL the whole worker: main process and pool children
        body = poll_job(client, jid, {"succeeded", "failed", "cancelled"}, JOB_TIMEOUT, service)
        finisher = os.getpgid(int(body["worker"].rsplit(":", 1)[1])) if body["worker"] else None
    finally:
        for w in pair:
            service.stop_worker(w)
    assert body["status"] == "succeeded", f"{body['status']}: {body['error']}"
    assert body["attempts"] == 2 and claims(db, jid) == 2
    assert finisher is not None and finisher != group  # the other worker finished it
    assert results_count(db, jid) == 1
    validate_schedule(client, jid)


def test_redis_restart_while_queued_loses_no_job(
    service: Service, client: httpx.Client, redis_server: RedisServer, ylimit: dict[str, Any]
) -> None:
    assert all(w.poll() is not None for w in service.workers), "no worker may run during this test"
    jid = submit(client, ylimit["id"], {**YLIMIT_OPTIONS, "seed": 33})
    r = redis.Redis(port=redis_server.port)
    assert r.llen("disasm.plan") >= 1  # the message is in Redis ...
    r.close()
    redis_server.restart()  # ... and gone with the restart (no persistence)
    r = redis.Redis(port=redis_server.port)
    assert r.llen("disasm.plan") == 0
    r.close()
    assert client.get(f"/v1/jobs/{jid}").json()["status"] == "queued"
    worker = service.start_worker(concurrency=1)
    try:
        body = poll_job(client, jid, {"succeeded", "failed", "cancelled"}, JOB_TIMEOUT, service)
        ready = httpx.get(service.base_url + "/readyz")  # broker back, a worker alive
        assert ready.status_code == 200, ready.text
    finally:
        service.stop_worker(worker)
    assert body["status"] == "succeeded", f"{body['status']}: {body['error']}"
    # stopped cleanly: it no longer counts as alive
    ready = httpx.get(service.base_url + "/readyz")
    assert ready.status_code == 503 and "no planning worker seen" in ready.json()["detail"], ready.text


def test_cancel_running_job_within_seconds(
    service: Service, client: httpx.Client, as1: dict[str, Any]
) -> None:
    slow = {**FAST_OPTIONS, "seed": 44, "sequence": {"population": 200, "generations": 5000}}
    worker = service.start_worker(concurrency=1)
    try:
        jid = submit(client, as1["id"], slow)
        body = poll_job(client, jid, {"running"}, 60, service)
        deadline = time.monotonic() + 60
        while body["level"] in (None, "structure") and time.monotonic() < deadline:
            time.sleep(0.2)
            body = client.get(f"/v1/jobs/{jid}").json()
        r = client.delete(f"/v1/jobs/{jid}")
        assert r.status_code == 202 and r.json()["cancel_requested"] is True
        # the worker re-reads the cancel flag every 0.5 s; 30 s is only the give-up bound
        body = poll_job(client, jid, {"cancelled", "succeeded", "failed"}, 30, service)
        assert body["status"] == "cancelled", f"{body['status']}: {body['error']}"
        assert client.get(f"/v1/jobs/{jid}/plan").status_code == 409
    finally:
        service.stop_worker(worker)
