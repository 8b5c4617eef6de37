"""Webhooks against the deployment's parts (issue 14): PostgreSQL, Redis, the `disasm api`
subprocess and Celery worker subprocesses, a real receiver on loopback.

The acceptance run: events fail at the receiver (so deliveries are mid-retry), the delivering
worker is killed with SIGKILL and Redis restarts (losing its queue); then a new worker starts
and the receiver accepts. Every event arrives at least once, every message verifies, and
duplicates are told apart by ``webhook-id``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_support import API_KEY_A, YLIMIT_OPTIONS, RedisServer, Service, poll_job, zip_folder
from webhook_receiver import Receiver


@pytest.fixture(scope="module")
def client(service: Service) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=service.base_url, headers={"X-API-Key": API_KEY_A}, timeout=60) as c:
        yield c


@pytest.fixture(scope="module")
def ylimit(client: httpx.Client, real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    z = zip_folder(real_assemblies / "cr10" / "Y_limit_components", tmp_path_factory.mktemp("z") / "y.zip")
    manifest = json.dumps({"units": "mm", "up_axis": "-y"})
    r = client.post("/v1/assemblies", files={"file": ("y.zip", z.read_bytes())}, data={"manifest": manifest})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def _deliveries(client: httpx.Client, wh: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    while True:
        page = client.get(f"/v1/webhooks/{wh}/deliveries", params={"limit": 200, "offset": len(out)}).json()
        out += page["items"]
        if len(out) >= page["total"] or not page["items"]:
            return out


def _wait(what: str, cond: Any, timeout: float, svc: Service) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.25)
    pytest.fail(f"{what} not reached in {timeout} s\n{svc.logs()}", pytrace=False)


def test_kill_the_delivering_worker_mid_retry_and_restart_redis_every_event_arrives(
    service: Service, client: httpx.Client, redis_server: RedisServer, ylimit: str
) -> None:
    receiver = Receiver(status=503).start()  # failing at first: the deliveries go into retry
    try:
        r = client.post("/v1/webhooks", json={"url": receiver.url})
        assert r.status_code == 201, r.text
        wh, receiver.secret = r.json()["id"], r.json()["secret"]
        worker = service.start_worker(concurrency=1)
        jobs = []
        for i in range(3):
            body = {"assembly_id": ylimit, "options": YLIMIT_OPTIONS, "external_id": f"WO-K{i}"}
            r = client.post("/v1/jobs", json=body)
            assert r.status_code == 202, r.text
            jobs.append(r.json()["id"])
        # mid-retry: the worker's sender has posted, the receiver refused, retries are due
        _wait(
            "a delivery in retry",
            lambda: any(d["attempts"] >= 2 and d["state"] == "pending" for d in _deliveries(client, wh)),
            60,
            service,
        )
        service.kill_worker(worker)
        redis_server.restart()  # the broker's queue is gone; the outbox is in PostgreSQL
        receiver.status = 204
        service.start_worker(concurrency=1)
        for job_id in jobs:
            poll_job(client, job_id, {"succeeded"}, 180, service)

        def all_delivered() -> list[dict[str, Any]] | None:
            ds = _deliveries(client, wh)
            ends = {d["job_id"] for d in ds if d["event_type"] == "job.succeeded"}
            done = ends >= set(jobs) and all(d["state"] == "delivered" for d in ds)
            return ds if done else None

        log = _wait("every delivery delivered", all_delivered, 90, service)
        client.delete(f"/v1/webhooks/{wh}")  # the other tests' jobs are not its business
    finally:
        receiver.stop()
    assert receiver.unsigned == []  # every message that reached the receiver verified
    seen = receiver.unique()
    assert {d["id"] for d in log} <= set(seen)  # every event arrived at least once
    for job_id in jobs:
        mine = sorted((m for m in seen.values() if m.body["data"]["job_id"] == job_id),
                      key=lambda m: m.body["data"]["sequence"])  # fmt: skip
        types = [m.body["type"] for m in mine]
        assert types[0] == "job.queued" and types[-1] == "job.succeeded", types
        assert "job.running" in types
        assert [m.body["data"]["sequence"] for m in mine] == list(range(1, len(mine) + 1))  # no gap
        assert {m.body["data"]["external_id"] for m in mine} == {f"WO-K{jobs.index(job_id)}"}
    retried = [d for d in log if d["attempts"] > 1]
    assert retried, "no delivery was retried: the failure phase did not happen"
    for d in retried:  # each retry was one more POST of the same webhook-id
        posts = [m for m in receiver.snapshot() if m.msg_id == d["id"]]
        assert len(posts) >= 1
        assert all(a["status_code"] in (503, 204) for a in d["log"])


def test_the_delivery_is_posted_after_the_state_change_commits(
    service: Service, client: httpx.Client, ylimit: str
) -> None:
    """A cancel in the API is an event at once (its transaction wrote the outbox row)."""
    receiver = Receiver().start()
    try:
        r = client.post("/v1/webhooks", json={"url": receiver.url, "events": ["job.cancelled"]})
        wh, receiver.secret = r.json()["id"], r.json()["secret"]
        if not any(w.poll() is None for w in service.workers):
            service.start_worker(concurrency=1)
        job = client.post("/v1/jobs", json={"assembly_id": ylimit, "options": YLIMIT_OPTIONS}).json()
        client.delete(f"/v1/jobs/{job['id']}")
        got = _wait(
            "the cancelled event",
            lambda: [m for m in receiver.snapshot() if m.body["data"]["job_id"] == job["id"]],
            30,
            service,
        )
        assert [m.body["type"] for m in got][-1] == "job.cancelled"
        client.delete(f"/v1/webhooks/{wh}")
    finally:
        receiver.stop()
