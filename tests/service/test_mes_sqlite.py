"""MES integration (issue 14) in process on SQLite: work-order references, priorities, the
schedule exports of a really planned job, and webhooks to a real loopback receiver.

Jobs are planned by the real :class:`worker.runner.JobRunner` in this process (cr10
Y_limit_components, seconds); webhooks are posted by the real sender pass
(:func:`app.webhooks.sender.send_due`) over HTTP to a ``http.server`` thread that checks
every signature.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterator
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from lxml import etree
from service_support import YLIMIT_OPTIONS, zip_folder
from webhook_receiver import Receiver

from app.auth import create_tenant
from app.context import ServiceContext
from app.db.migrate import upgrade
from app.exports.b2mml import B2MML_NS, XSD_PATH
from app.exports.schedule_rows import iso_utc
from app.main import create_app
from app.settings import Settings
from app.webhooks.sender import send_due
from worker.fairness import fair_pick
from worker.runner import JobRunner

KEY = "mes-sqlite-key-a"
NS = {"b": B2MML_NS}
PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, ServiceContext, str]]:
    data = tmp_path_factory.mktemp("mes-sqlite")
    settings = Settings(
        data_dir=data,
        api_key=KEY,
        webhook_allowed_hosts="127.0.0.1",
        webhook_retry_schedule_s="0.2,0.2",  # 3 attempts, then failed
        webhook_disable_after=2,
        webhook_timeout_s=5,
    )
    upgrade(settings.resolved_database_url)
    app = create_app(settings)
    with TestClient(app, headers={"X-API-Key": KEY}) as client:
        _, key_b = create_tenant(app.state.ctx.sessions, "tenant-b")
        yield client, app.state.ctx, key_b


@pytest.fixture(scope="module")
def ylimit_zip(real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory) -> bytes:
    dest = tmp_path_factory.mktemp("zips") / "y.zip"
    return zip_folder(real_assemblies / "cr10" / "Y_limit_components", dest).read_bytes()


def _upload(client: TestClient, data: bytes, **form: str) -> httpx.Response:
    fields = {"manifest": json.dumps({"units": "mm", "up_axis": "-y"}), **form}
    return client.post("/v1/assemblies", files={"file": ("y.zip", data)}, data=fields)


@pytest.fixture(scope="module")
def asm_id(env: tuple[TestClient, ServiceContext, str], ylimit_zip: bytes) -> str:
    r = _upload(env[0], ylimit_zip)
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def _problem(r: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith(PROBLEM)
    body = r.json()
    assert any(e["code"] == code for e in body["errors"]), body
    return dict(body)


def _run(ctx: ServiceContext, job_id: str) -> str:
    runner = JobRunner(ctx, job_id)
    assert runner.claim()
    return runner.run()


def _drain(ctx: ServiceContext, client: httpx.Client, rounds: int = 50) -> None:
    """Sender passes until nothing is due now (retries wait their delay)."""
    for _ in range(rounds):
        if not send_due(ctx.sessions, ctx.settings, client):
            return


# ---------------------------------------------------------------------------- work orders
def test_external_id_is_unique_among_open_jobs_and_filterable(
    env: tuple[TestClient, ServiceContext, str], asm_id: str
) -> None:
    client, _, key_b = env
    first = client.post("/v1/jobs", json={"assembly_id": asm_id, "external_id": "WO-100", "priority": 3})
    assert first.status_code == 202, first.text
    job = first.json()
    assert (job["external_id"], job["priority"]) == ("WO-100", 3)
    # the status poll (its own fast path) shows the same fields
    polled = client.get(f"/v1/jobs/{job['id']}").json()
    assert (polled["external_id"], polled["priority"], polled["planned_start"]) == ("WO-100", 3, None)
    again = client.post("/v1/jobs", json={"assembly_id": asm_id, "external_id": "WO-100"})
    body = _problem(again, 409, "external-id-open")
    assert job["id"] in body["detail"] and body["errors"][0]["field"] == "external_id"
    listed = client.get("/v1/jobs", params={"external_id": "WO-100"}).json()
    assert [j["id"] for j in listed["items"]] == [job["id"]] and listed["total"] == 1
    assert client.get("/v1/jobs", params={"external_id": "WO-none"}).json()["total"] == 0
    # another tenant's work orders are its own
    other = client.post(
        "/v1/jobs", json={"assembly_id": asm_id, "external_id": "WO-100"}, headers={"X-API-Key": key_b}
    )
    assert other.status_code == 404  # not its assembly, and not a 409 about tenant A's job
    # once the job ended, the work order may be planned again
    assert client.delete(f"/v1/jobs/{job['id']}").json()["status"] == "cancelled"
    replan = client.post("/v1/jobs", json={"assembly_id": asm_id, "external_id": "WO-100"})
    assert replan.status_code == 202, replan.text
    assert client.get("/v1/jobs", params={"external_id": "WO-100"}).json()["total"] == 2
    client.delete(f"/v1/jobs/{replan.json()['id']}")
    for bad in ("", " WO", "WO\n1", "x" * 201):
        r = client.post("/v1/jobs", json={"assembly_id": asm_id, "external_id": bad})
        assert r.status_code == 422 and r.json()["errors"][0]["field"] == "external_id", r.text
    r = client.post("/v1/jobs", json={"assembly_id": asm_id, "priority": 10**6})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "priority"


def test_assembly_external_id_is_unique_per_tenant(
    env: tuple[TestClient, ServiceContext, str], ylimit_zip: bytes
) -> None:
    client, _, key_b = env
    r = _upload(client, ylimit_zip, external_id="PRODUCT-7")
    assert r.status_code == 201 and r.json()["external_id"] == "PRODUCT-7", r.text
    body = _problem(_upload(client, ylimit_zip, external_id="PRODUCT-7"), 409, "external-id-taken")
    assert r.json()["id"] in body["detail"]
    fields = {"manifest": json.dumps({"units": "mm", "up_axis": "-y"}), "external_id": "PRODUCT-7"}
    b = client.post(
        "/v1/assemblies", files={"file": ("y.zip", ylimit_zip)}, data=fields, headers={"X-API-Key": key_b}
    )
    assert b.status_code == 201, b.text  # unique per tenant, not globally
    page = client.get("/v1/assemblies", params={"external_id": "PRODUCT-7"}).json()
    assert [a["id"] for a in page["items"]] == [r.json()["id"]] and page["total"] == 1
    assert client.get("/v1/assemblies", params={"external_id": "PRODUCT-8"}).json()["total"] == 0
    assert client.get("/v1/assemblies").json()["total"] >= 2


def test_priority_orders_the_queue_after_fairness(
    env: tuple[TestClient, ServiceContext, str], asm_id: str
) -> None:
    client, ctx, _ = env
    ids = []
    for p in (0, 5, 1):
        r = client.post("/v1/jobs", json={"assembly_id": asm_id, "priority": p})
        assert r.status_code == 202, r.text
        ids.append(r.json()["id"])
    try:
        # the message of the oldest job runs the highest-priority one
        assert fair_pick(ctx.sessions, ids[0], 3) == ids[1]
        client.delete(f"/v1/jobs/{ids[1]}")
        assert fair_pick(ctx.sessions, ids[0], 3) == ids[2]
    finally:
        for j in ids:
            client.delete(f"/v1/jobs/{j}")


# ---------------------------------------------------------------------------- a planned job
@pytest.fixture(scope="module")
def receiver() -> Iterator[Receiver]:
    r = Receiver().start()
    yield r
    r.stop()


@pytest.fixture(scope="module")
def planned(env: tuple[TestClient, ServiceContext, str], asm_id: str, receiver: Receiver) -> dict[str, Any]:
    """A webhook subscription, then a job with a work order and a planned start, planned."""
    client, ctx, _ = env
    sub = client.post("/v1/webhooks", json={"url": receiver.url, "description": "MES"})
    assert sub.status_code == 201, sub.text
    receiver.secret = sub.json()["secret"]
    start = "2026-03-02T07:30:00+01:00"
    body = {"assembly_id": asm_id, "options": YLIMIT_OPTIONS, "external_id": "WO-200", "planned_start": start}
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    assert _run(ctx, job_id) == "succeeded"
    return {"job_id": job_id, "webhook": sub.json(), "planned_start": datetime.fromisoformat(start)}


def test_schedule_xml_of_a_planned_job_validates_and_carries_every_task(
    env: tuple[TestClient, ServiceContext, str], planned: dict[str, Any]
) -> None:
    client, _, _ = env
    job_id = planned["job_id"]
    r = client.get(f"/v1/jobs/{job_id}/schedule.xml")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/xml")
    root = etree.fromstring(r.content)
    schema = etree.XMLSchema(etree.parse(str(XSD_PATH)))
    assert schema.validate(root), schema.error_log
    schedule = client.get(f"/v1/jobs/{job_id}/schedule").json()
    segs = root.findall("b:OperationsRequest/b:SegmentRequirement", NS)
    assert len(segs) == len(schedule["tasks"]) > 0
    assert root.findtext("b:OperationsRequest/b:ID", namespaces=NS) == "WO-200"
    start = planned["planned_start"]
    assert root.findtext("b:StartTime", namespaces=NS) == iso_utc(start) == "2026-03-02T06:30:00.000Z"
    first = min(schedule["tasks"], key=lambda t: (t["start_s"], t["id"]))
    seg = {s.findtext("b:ID", namespaces=NS): s for s in segs}[first["id"]]
    assert seg.findtext("b:EarliestStartTime", namespaces=NS) == iso_utc(
        start + timedelta(seconds=first["start_s"])
    )
    # ETag: the same document again is 304
    again = client.get(f"/v1/jobs/{job_id}/schedule.xml", headers={"If-None-Match": r.headers["etag"]})
    assert again.status_code == 304
    csv_r = client.get(f"/v1/jobs/{job_id}/schedule.csv")
    assert csv_r.status_code == 200 and csv_r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(csv_r.text)))
    assert len(rows) == len(schedule["tasks"]) and {r["external_id"] for r in rows} == {"WO-200"}
    assert {r["task_id"] for r in rows} == {t["id"] for t in schedule["tasks"]}


def test_exports_default_to_the_finish_time_and_refuse_unfinished_jobs(
    env: tuple[TestClient, ServiceContext, str], asm_id: str
) -> None:
    client, ctx, _ = env
    r = client.post("/v1/jobs", json={"assembly_id": asm_id, "options": YLIMIT_OPTIONS})
    job_id = r.json()["id"]
    _problem(client.get(f"/v1/jobs/{job_id}/schedule.xml"), 409, "not-ready")
    _problem(client.get(f"/v1/jobs/{job_id}/schedule.csv"), 409, "not-ready")
    assert _run(ctx, job_id) == "succeeded"
    finished = datetime.fromisoformat(client.get(f"/v1/jobs/{job_id}").json()["finished_at"])
    root = etree.fromstring(client.get(f"/v1/jobs/{job_id}/schedule.xml").content)
    assert root.findtext("b:StartTime", namespaces=NS) == iso_utc(finished)
    assert root.findtext("b:OperationsRequest/b:ID", namespaces=NS) == job_id  # no work order
    _problem(client.get("/v1/jobs/job_nope/schedule.csv"), 404, "not-found")


# ---------------------------------------------------------------------------- webhooks
def test_every_state_change_arrives_signed_in_order(
    env: tuple[TestClient, ServiceContext, str], planned: dict[str, Any], receiver: Receiver
) -> None:
    client, ctx, _ = env
    with httpx.Client(timeout=5) as http:
        _drain(ctx, http)
    job_id = planned["job_id"]
    assert receiver.unsigned == []
    mine = [m for m in receiver.snapshot() if m.body["data"]["job_id"] == job_id]
    types = [m.body["type"] for m in mine]
    assert types[0] == "job.queued" and types[-1] == "job.succeeded", types
    running = [m.body["data"]["level"] for m in mine if m.body["type"] == "job.running"]
    assert running[0] is None and {"structure", "sequence", "schedule"} <= set(running), running
    assert [m.body["data"]["sequence"] for m in mine] == list(range(1, len(mine) + 1))
    assert all(m.body["data"]["external_id"] == "WO-200" for m in mine)
    assert len({m.msg_id for m in mine}) == len(mine)
    # the delivery log has each of them, delivered on the first attempt
    wh = planned["webhook"]["id"]
    log = client.get(f"/v1/webhooks/{wh}/deliveries", params={"job_id": job_id}).json()
    assert log["total"] == len(mine)
    assert all(d["state"] == "delivered" and d["attempts"] == 1 for d in log["items"])
    assert {d["id"] for d in log["items"]} == {m.msg_id for m in mine}
    assert all(d["log"][0]["status_code"] == 204 for d in log["items"])


def test_subscriptions_show_the_secret_once_and_refuse_urls(
    env: tuple[TestClient, ServiceContext, str], planned: dict[str, Any]
) -> None:
    client, _, key_b = env
    wh = planned["webhook"]
    assert wh["secret"].startswith("whsec_") and len(wh["secret"]) > 30
    got = client.get(f"/v1/webhooks/{wh['id']}").json()
    assert "secret" not in got and got["enabled"] is True
    assert [w["id"] for w in client.get("/v1/webhooks").json()["items"]] == [wh["id"]]
    assert client.get(f"/v1/webhooks/{wh['id']}", headers={"X-API-Key": key_b}).status_code == 404
    for url, why in [
        ("ftp://127.0.0.1/x", "only http and https"),
        ("http://10.0.0.5/hook", "not in DISASM_WEBHOOK_ALLOWED_HOSTS"),
        ("http://user:pw@127.0.0.1/x", "credentials"),
        ("not a url", "only http and https"),
    ]:
        body = _problem(client.post("/v1/webhooks", json={"url": url}), 422, "url-refused")
        assert why in body["detail"] and body["errors"][0]["field"] == "url", body
    bad = client.post("/v1/webhooks", json={"url": "http://127.0.0.1/x", "events": ["job.exploded"]})
    assert bad.status_code == 422


def test_failures_retry_then_fail_then_disable_and_redelivery_keeps_the_id(
    env: tuple[TestClient, ServiceContext, str], asm_id: str, planned: dict[str, Any], receiver: Receiver
) -> None:
    client, ctx, _ = env
    wh = planned["webhook"]["id"]
    receiver.status = 500
    try:
        ids = []
        for _ in range(2):  # two submissions and cancellations: 4 events, all failing
            r = client.post("/v1/jobs", json={"assembly_id": asm_id})
            ids.append(r.json()["id"])
            client.delete(f"/v1/jobs/{ids[-1]}")
        before = len(receiver.snapshot())
        with httpx.Client(timeout=5) as http:
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline:
                send_due(ctx.sessions, ctx.settings, http)
                sub = client.get(f"/v1/webhooks/{wh}").json()
                if not sub["enabled"]:
                    break
                time.sleep(0.1)
        assert sub["enabled"] is False, sub
        assert "2 deliveries in a row failed every attempt" in sub["disabled_reason"]
        assert "HTTP 500" in sub["disabled_reason"]
        failed = client.get(f"/v1/webhooks/{wh}/deliveries", params={"state": "failed"}).json()
        assert failed["total"] >= 2
        one = failed["items"][0]
        assert one["attempts"] == 3 and [a["status_code"] for a in one["log"]] == [500, 500, 500]
        gaps = [
            (datetime.fromisoformat(b["at"]) - datetime.fromisoformat(a["at"])).total_seconds()
            for a, b in zip(one["log"], one["log"][1:], strict=False)
        ]
        assert all(g >= 0.19 for g in gaps), gaps  # the retry schedule's 0.2 s
        assert len(receiver.snapshot()) > before  # the attempts did reach the receiver
        # disabled: redelivery is refused until it is enabled again
        _problem(client.post(f"/v1/webhooks/{wh}/deliveries/{one['id']}/redeliver"), 409, "webhook-disabled")
        receiver.status = 204
        enabled = client.patch(f"/v1/webhooks/{wh}", json={"enabled": True}).json()
        assert (
            enabled["enabled"] and enabled["consecutive_failures"] == 0 and enabled["disabled_reason"] is None
        )
        r = client.post(f"/v1/webhooks/{wh}/deliveries/{one['id']}/redeliver")
        assert r.status_code == 202 and r.json()["state"] == "pending", r.text
        with httpx.Client(timeout=5) as http:
            _drain(ctx, http)
        after = client.get(f"/v1/webhooks/{wh}/deliveries", params={"job_id": one["job_id"]}).json()
        redone = next(d for d in after["items"] if d["id"] == one["id"])
        assert redone["state"] == "delivered" and redone["attempts"] == 4
        # the receiver saw the same webhook-id several times: a duplicate it can drop
        assert sum(1 for m in receiver.snapshot() if m.msg_id == one["id"]) == 4
        assert receiver.unsigned == []
    finally:
        receiver.status = 204


def test_deleting_a_subscription_stops_its_events(
    env: tuple[TestClient, ServiceContext, str], receiver: Receiver, asm_id: str
) -> None:
    client, _, _ = env
    sub = client.post("/v1/webhooks", json={"url": receiver.url, "events": ["job.cancelled"]}).json()
    r = client.post("/v1/jobs", json={"assembly_id": asm_id})
    client.delete(f"/v1/jobs/{r.json()['id']}")
    log = client.get(f"/v1/webhooks/{sub['id']}/deliveries").json()
    assert [d["event_type"] for d in log["items"]] == ["job.cancelled"]  # only what it asked for
    assert client.delete(f"/v1/webhooks/{sub['id']}").status_code == 204
    assert client.get(f"/v1/webhooks/{sub['id']}").status_code == 404
    assert client.get(f"/v1/webhooks/{sub['id']}/deliveries").status_code == 404


def test_planned_start_needs_a_zone(env: tuple[TestClient, ServiceContext, str], asm_id: str) -> None:
    client, _, _ = env
    r = client.post("/v1/jobs", json={"assembly_id": asm_id, "planned_start": "2026-03-02T07:30:00"})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "planned_start", r.text
    ok = client.post("/v1/jobs", json={"assembly_id": asm_id, "planned_start": "2026-03-02T07:30:00Z"})
    assert ok.status_code == 202 and ok.json()["planned_start"].startswith("2026-03-02T07:30:00")
    client.delete(f"/v1/jobs/{ok.json()['id']}")
    assert datetime.fromisoformat(ok.json()["planned_start"]).utcoffset() == timedelta(0)


def test_a_sender_that_dies_after_taking_a_delivery_leaves_it_to_another(
    env: tuple[TestClient, ServiceContext, str], receiver: Receiver, planned: dict[str, Any], asm_id: str
) -> None:
    """At least once: a sender killed between taking a delivery (its lease) and recording the
    attempt does not lose it; once the lease ran out, another sender posts it, same webhook-id."""
    from app.webhooks.sender import _take

    client, ctx, _ = env
    settings = ctx.settings.model_copy(update={"webhook_lease_s": 0.5})
    r = client.post("/v1/jobs", json={"assembly_id": asm_id})
    client.delete(f"/v1/jobs/{r.json()['id']}")
    taken = _take(ctx.sessions, settings)  # ... and this sender dies here
    ids = {t.id for t in taken}
    assert ids, "nothing was due"
    with httpx.Client(timeout=5) as http:
        assert not send_due(ctx.sessions, settings, http)  # leased: no other sender posts it yet
        time.sleep(0.6)
        _drain(ctx, http)
    wh = planned["webhook"]["id"]
    log = client.get(f"/v1/webhooks/{wh}/deliveries", params={"job_id": r.json()["id"]}).json()["items"]
    mine = [d for d in log if d["id"] in ids]
    assert mine and all(d["state"] == "delivered" and d["attempts"] == 1 for d in mine)
    assert ids <= set(receiver.unique())
