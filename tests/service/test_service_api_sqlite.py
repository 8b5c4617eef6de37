"""API behaviour on SQLite (the single-machine default), in process, without a worker.

Covers migrations from an empty database, authentication, tenant isolation, every class of
bad input (each answered with its 4xx problem naming the field / part / file),
Idempotency-Key, cells, label overrides and cancellation of a queued job.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from service_support import zip_bytes, zip_folder
from sqlalchemy import create_engine, inspect

from app.auth import create_tenant
from app.db.migrate import downgrade, upgrade
from app.main import create_app
from app.settings import Settings

KEY = "sqlite-test-key-a"
PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def app_env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, str]]:
    data = tmp_path_factory.mktemp("sqlite-service")
    settings = Settings(data_dir=data, api_key=KEY, max_upload_bytes=20 * 1024 * 1024)
    upgrade(settings.resolved_database_url)
    app = create_app(settings)
    with TestClient(app, headers={"X-API-Key": KEY}) as client:
        _, key_b = create_tenant(app.state.ctx.sessions, "tenant-b")
        yield client, key_b


@pytest.fixture(scope="module")
def client(app_env: tuple[TestClient, str]) -> TestClient:
    return app_env[0]


@pytest.fixture(scope="module")
def ylimit_zip(real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory) -> bytes:
    dest = tmp_path_factory.mktemp("zips") / "Y_limit_components.zip"
    return zip_folder(real_assemblies / "cr10" / "Y_limit_components", dest).read_bytes()


def upload(client: TestClient, data: bytes, name: str, manifest: Any = None, **headers: str) -> Any:
    form = (
        {"manifest": json.dumps(manifest) if not isinstance(manifest, str) else manifest} if manifest else {}
    )
    return client.post("/v1/assemblies", files={"file": (name, data)}, data=form, headers=headers)


def assert_problem(r: Any, status: int, **where: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith(PROBLEM)
    body = r.json()
    assert (
        body["status"] == status and body["type"].startswith("https://") and body["title"] and body["detail"]
    )
    for key, value in where.items():
        assert any(e.get(key) == value for e in body["errors"]), (key, value, body["errors"])
    return body


@pytest.fixture(scope="module")
def ylimit(client: TestClient, ylimit_zip: bytes) -> dict[str, Any]:
    r = upload(client, ylimit_zip, "Y_limit_components.zip", {"units": "mm", "up_axis": "-y"})
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


def test_migrations_up_and_down_on_empty_sqlite(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'm.db'}"
    upgrade(url)
    tables = set(inspect(create_engine(url)).get_table_names())
    assert {"tenants", "api_keys", "assemblies", "cells", "jobs", "job_events", "results"} <= tables
    downgrade(url, "base")
    assert set(inspect(create_engine(url)).get_table_names()) <= {"alembic_version"}


def test_health_ready_and_metrics(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")  # database and broker fine, but no worker runs in this test
    assert ready.status_code == 503 and ready.json()["failures"] == [
        "worker: no planning worker seen (none has recorded a heartbeat yet)"
    ]
    text = client.get("/metrics").text
    assert "disasm_http_requests_total" in text and 'disasm_jobs{status="queued"}' in text
    # every tenant's job counts: not without a key (DISASM_METRICS_PUBLIC opens it)
    assert_problem(client.get("/metrics", headers={"X-API-Key": ""}), 401, field="X-API-Key")


def test_auth_required_and_wrong_key(client: TestClient) -> None:
    assert_problem(client.get("/v1/jobs", headers={"X-API-Key": ""}), 401, field="X-API-Key")
    assert_problem(client.get("/v1/jobs", headers={"X-API-Key": "nope"}), 401, field="X-API-Key")


def test_upload_lists_parts_with_inferred_labels(ylimit: dict[str, Any]) -> None:
    names = {p["name"]: p for p in ylimit["parts"]}
    assert len(names) == 6
    assert names["M4X10_Pan_Head_Screw"]["label"]["kind"] == "fastener"
    assert names["M4X10_Pan_Head_Screw"]["label"]["tool"] == "driver"
    assert ylimit["unit_scale"] == pytest.approx(1e-3)
    lo, hi = names["limit_switch"]["bounds_m"]
    assert 0 < max(h - lo_ for h, lo_ in zip(hi, lo, strict=True)) < 0.2  # metres, not millimetres


def test_get_assembly_and_tenant_isolation(app_env: tuple[TestClient, str], ylimit: dict[str, Any]) -> None:
    client, key_b = app_env
    assert client.get(f"/v1/assemblies/{ylimit['id']}").json()["id"] == ylimit["id"]
    assert_problem(client.get(f"/v1/assemblies/{ylimit['id']}", headers={"X-API-Key": key_b}), 404)
    job = client.post("/v1/jobs", json={"assembly_id": ylimit["id"]})
    assert job.status_code == 202
    job_id = job.json()["id"]
    assert_problem(client.get(f"/v1/jobs/{job_id}", headers={"X-API-Key": key_b}), 404)
    assert_problem(client.delete(f"/v1/jobs/{job_id}", headers={"X-API-Key": key_b}), 404)
    assert_problem(client.get(f"/v1/jobs/{job_id}/plan", headers={"X-API-Key": key_b}), 404)
    # B cannot start a job on A's assembly either, and B's job list does not show A's job
    r = client.post("/v1/jobs", json={"assembly_id": ylimit["id"]}, headers={"X-API-Key": key_b})
    assert_problem(r, 404, field="assembly_id")
    listed = client.get("/v1/jobs", headers={"X-API-Key": key_b}).json()
    assert listed["total"] == 0 and listed["items"] == []


def test_corrupt_and_unsupported_files(client: TestClient) -> None:
    assert_problem(upload(client, b"ISO-10303-21;\nthis is not STEP", "broken.step"), 422, field="file")
    assert_problem(upload(client, b"\x00\x01binary", "model.xyz"), 422, field="file")
    assert_problem(upload(client, b"PK\x03\x04 truncated zip", "parts.zip"), 422, field="file")


def test_manifest_errors_name_field_and_part(client: TestClient, ylimit_zip: bytes) -> None:
    r = upload(client, ylimit_zip, "y.zip", {"units": "mm", "targets": ["No_Such_Part"]})
    body = assert_problem(r, 422, part="No_Such_Part")
    assert any(e["field"] and e["field"].startswith("manifest") for e in body["errors"])
    assert_problem(upload(client, ylimit_zip, "y.zip", "{not json"), 422, field="manifest")
    assert_problem(upload(client, ylimit_zip, "y.zip", {"units": "furlong"}), 422, field="manifest.units")
    assert_problem(upload(client, ylimit_zip, "y.zip", {"colour": "red"}), 422, field="manifest.colour")


def test_oversize_upload_is_413(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, api_key=KEY, max_upload_bytes=1000, max_manifest_bytes=100)
    upgrade(settings.resolved_database_url)
    with TestClient(create_app(settings), headers={"X-API-Key": KEY}) as c:
        assert_problem(upload(c, b"x" * 5000, "big.stl"), 413, field="file")

        # chunked body without Content-Length is counted while it streams
        def body() -> Iterator[bytes]:
            for _ in range(200):  # 200 kB: over the cap plus the multipart allowance
                yield b"y" * 1000

        r = c.post(
            "/v1/assemblies", content=body(), headers={"content-type": "multipart/form-data; boundary=x"}
        )
        assert_problem(r, 413)
        # nothing of the refused uploads stays in the store
        store = settings.resolved_storage_dir
        assert [p for p in store.rglob("*") if p.is_file()] == []


def test_rejected_uploads_leave_nothing_in_the_store(client: TestClient, ylimit_zip: bytes) -> None:
    """Ten uploads refused after they were read (422: a manifest naming no part, an unreadable
    file) add no byte to the file store; an accepted upload adds its file once."""
    store = client.app.state.ctx.store  # type: ignore[attr-defined]
    before = store.usage_bytes()
    for i in range(5):
        r = upload(client, ylimit_zip + bytes([i]), f"y{i}.zip", {"base": "no-such-part"})
        assert_problem(r, 422)
        r = upload(client, b"solid x\n" + bytes([i]) * 3000, f"broken{i}.stl")
        assert r.status_code == 422, r.text
    assert store.usage_bytes() == before
    extra = ylimit_zip + b"\0"  # a new file (different bytes), accepted
    r = upload(client, extra, "y-extra.zip", {"units": "mm", "up_axis": "-y"})
    assert r.status_code == 201, r.text
    assert store.usage_bytes() == before + len(extra)


def test_cell_body_over_max_cell_bytes_is_413(tmp_path: Path) -> None:
    """DISASM_MAX_CELL_BYTES caps POST /v1/cells (far below the CAD upload cap), with and
    without Content-Length; a cell just under the cap is accepted."""
    from planning_core.cell import default_cell

    cell = default_cell().model_dump(mode="json")
    size = len(json.dumps(cell))
    settings = Settings(data_dir=tmp_path, api_key=KEY, max_cell_bytes=size + 200)
    upgrade(settings.resolved_database_url)
    with TestClient(create_app(settings), headers={"X-API-Key": KEY}) as c:
        assert c.post("/v1/cells", json=cell).status_code == 201
        big = {**cell, "name": "x" * (size + 500)}
        body = assert_problem(c.post("/v1/cells", json=big), 413, field="body")
        assert "DISASM_MAX_CELL_BYTES" in body["detail"]

        def chunks() -> Iterator[bytes]:
            text = json.dumps(big).encode()
            for i in range(0, len(text), 1000):
                yield text[i : i + 1000]

        r = c.post("/v1/cells", content=chunks(), headers={"content-type": "application/json"})
        assert_problem(r, 413, field="body")
        # the upload cap still applies to the other routes
        assert c.get("/v1/cells/default").status_code == 200


def test_job_cost_is_capped_and_non_finite_numbers_are_refused(
    client: TestClient, ylimit: dict[str, Any]
) -> None:
    """Every option that scales work has a server-wide cap (422 naming the option and the
    setting); Infinity / NaN are refused wherever a number is read."""
    huge = {
        "assembly_id": ylimit["id"],
        "options": {
            "sequence": {"population": 2000, "generations": 10000, "time_budget_s": 1e6},
            "task": {"population": 1000},
            "motion": {"rrt_time_s": 60, "grasp_candidates": 500},
            "schedule": {"time_limit_s": 600, "second_pass_time_limit_s": 600},
        },
    }
    body = assert_problem(client.post("/v1/jobs", json=huge), 422, code="over-server-cap")
    fields = {e["field"] for e in body["errors"]}
    assert fields == {
        "options.sequence.population",
        "options.sequence.generations",
        "options.sequence.time_budget_s",
        "options.task.population",
        "options.motion.rrt_time_s",
        "options.motion.grasp_candidates",
        "options.schedule.time_limit_s",
    }
    assert all("DISASM_MAX_" in e["message"] for e in body["errors"])
    # JSON allows no Infinity / NaN, Python's parser does: refused as numbers
    for bad in ("Infinity", "NaN", "-Infinity"):
        text = json.dumps({"assembly_id": ylimit["id"], "options": {"sequence": {"time_budget_s": 1.5}}})
        text = text.replace("1.5", bad)
        r = client.post("/v1/jobs", content=text, headers={"content-type": "application/json"})
        assert_problem(r, 422, field="options.sequence.time_budget_s")
    cell_text = json.dumps(default_cell_json()).replace(
        '"pose_adjust_time_s": 2.0', '"pose_adjust_time_s": NaN'
    )
    assert "NaN" in cell_text
    r = client.post("/v1/cells", content=cell_text, headers={"content-type": "application/json"})
    assert_problem(r, 422, field="stage.pose_adjust_time_s")


def default_cell_json() -> dict[str, Any]:
    from planning_core.cell import default_cell

    return default_cell().model_dump(mode="json")


def test_open_jobs_per_tenant_are_limited(tmp_path: Path, real_assemblies: Path) -> None:
    settings = Settings(data_dir=tmp_path, api_key=KEY, max_open_jobs_per_tenant=2)
    upgrade(settings.resolved_database_url)
    zipped = zip_folder(real_assemblies / "cr10" / "Y_limit_components", tmp_path / "y.zip").read_bytes()
    with TestClient(create_app(settings), headers={"X-API-Key": KEY}) as c:
        asm = upload(c, zipped, "y.zip", {"units": "mm", "up_axis": "-y"}).json()
        jobs = [c.post("/v1/jobs", json={"assembly_id": asm["id"]}) for _ in range(2)]
        assert [r.status_code for r in jobs] == [202, 202]  # queued (no worker here)
        r = c.post("/v1/jobs", json={"assembly_id": asm["id"]})
        assert_problem(r, 429, code="too-many-open-jobs")
        assert r.headers["retry-after"] == "30"
        # a cancelled job no longer counts
        assert c.delete(f"/v1/jobs/{jobs[0].json()['id']}").status_code in (200, 202)
        assert c.post("/v1/jobs", json={"assembly_id": asm["id"]}).status_code == 202


def test_deep_or_huge_bodies_are_problems_not_500(client: TestClient, ylimit_zip: bytes) -> None:
    deep = '{"units": "mm", "x": ' + "[" * 10000 + "]" * 10000 + "}"
    assert_problem(upload(client, ylimit_zip, "y.zip", deep), 422, field="manifest", code="too-deep")
    job = '{"assembly_id": "asm_x", "options": ' + "[" * 10000 + "]" * 10000 + "}"
    r = client.post("/v1/jobs", content=job, headers={"content-type": "application/json"})
    assert_problem(r, 422, field="body", code="invalid-body")
    # a manifest over the multipart field limit (1 MiB): 413 naming the manifest
    huge = json.dumps({"units": "mm", "labels": {f"p{i}": {"kind": "regular"} for i in range(60000)}})
    assert_problem(upload(client, ylimit_zip, "y.zip", huge), 413, field="manifest")


def test_unknown_builtin_robot_is_refused_when_the_cell_is_stored(client: TestClient) -> None:
    from planning_core.cell import default_cell

    cell = default_cell().model_dump(mode="json")
    cell["arms"][1]["urdf"] = "builtin:kuka_kr61"
    body = assert_problem(client.post("/v1/cells", json=cell), 422, field="arms.1.urdf")
    assert "builtin:kuka_kr16" in body["errors"][0]["message"]


def test_a_stalled_body_is_408(tmp_path: Path) -> None:
    """A client that stops sending its body does not hold the request for ever."""
    import asyncio

    import httpx

    settings = Settings(data_dir=tmp_path, api_key=KEY, request_body_timeout_s=0.5)
    upgrade(settings.resolved_database_url)
    app = create_app(settings)

    async def stalling() -> Any:
        yield b'{"assembly_id": '
        await asyncio.sleep(3)
        yield b'"asm_x"}'

    async def go() -> httpx.Response:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
            return await c.post(
                "/v1/jobs", content=stalling(), headers={"X-API-Key": KEY, "content-type": "application/json"}
            )

    with TestClient(app):  # runs the lifespan (database, first tenant)
        r = asyncio.run(go())
    assert r.status_code == 408, r.text
    assert r.json()["errors"][0]["field"] == "body"


def test_security_headers_on_every_response(client: TestClient, ylimit: dict[str, Any]) -> None:
    for r in (client.get("/v1/cells/default"), client.get("/v1/jobs/job_nope"), client.get("/healthz")):
        assert r.headers["x-content-type-options"] == "nosniff"
        assert "default-src 'none'" in r.headers["content-security-policy"]
    r = client.post(
        "/v1/cells", content=b"x" * (2 * 1024 * 1024), headers={"content-type": "application/json"}
    )
    assert r.status_code == 413 and r.headers["x-content-type-options"] == "nosniff"


def test_job_body_validation(client: TestClient, ylimit: dict[str, Any]) -> None:
    bad_type = {"assembly_id": ylimit["id"], "options": {"sequence": {"population": "many"}}}
    assert_problem(client.post("/v1/jobs", json=bad_type), 422, field="options.sequence.population")
    unknown_option = {"assembly_id": ylimit["id"], "options": {"speed": "fast"}}
    assert_problem(client.post("/v1/jobs", json=unknown_option), 422, field="options.speed")
    assert_problem(client.post("/v1/jobs", json={"assembly_id": "asm_nope"}), 404, field="assembly_id")
    r = client.post("/v1/jobs", json={"assembly_id": ylimit["id"], "cell_id": "cell_nope"})
    assert_problem(r, 404, field="cell_id")
    r = client.post("/v1/jobs", json={"assembly_id": ylimit["id"], "options": {"targets": ["Ghost"]}})
    assert_problem(r, 422, part="Ghost", field="options.targets.0")
    assert_problem(
        client.post("/v1/jobs", content=b"[1,2", headers={"content-type": "application/json"}), 422
    )
    assert_problem(client.get("/v1/jobs/job_unknown"), 404)
    assert_problem(client.get("/v1/jobs", params={"status": "sleeping"}), 422, field="status")


def test_idempotency_key(client: TestClient, ylimit: dict[str, Any]) -> None:
    body = {"assembly_id": ylimit["id"], "options": {"seed": 11}}
    first = client.post("/v1/jobs", json=body, headers={"Idempotency-Key": "job-k1"})
    again = client.post("/v1/jobs", json=body, headers={"Idempotency-Key": "job-k1"})
    assert first.status_code == again.status_code == 202
    assert first.json()["id"] == again.json()["id"]
    assert again.headers["location"] == f"/v1/jobs/{first.json()['id']}"
    other = client.post(
        "/v1/jobs", json={**body, "options": {"seed": 12}}, headers={"Idempotency-Key": "job-k1"}
    )
    assert_problem(other, 422, field="Idempotency-Key")
    fresh = client.post("/v1/jobs", json=body, headers={"Idempotency-Key": "job-k2"})
    assert fresh.json()["id"] != first.json()["id"]


def test_idempotent_upload_replays_201(client: TestClient, ylimit_zip: bytes) -> None:
    m = {"units": "mm", "up_axis": "-y"}
    a = upload(client, ylimit_zip, "y.zip", m, **{"Idempotency-Key": "asm-k"})
    b = upload(client, ylimit_zip, "y.zip", m, **{"Idempotency-Key": "asm-k"})
    assert a.status_code == b.status_code == 201 and a.json()["id"] == b.json()["id"]
    c = upload(client, ylimit_zip, "y.zip", {"units": "cm"}, **{"Idempotency-Key": "asm-k"})
    assert_problem(c, 422, field="Idempotency-Key")


def test_patch_labels_base_targets(client: TestClient, ylimit: dict[str, Any]) -> None:
    aid = ylimit["id"]
    r = client.patch(
        f"/v1/assemblies/{aid}",
        json={"labels": {"limit_switch": {"tool": "gripper"}}, "targets": ["limit_switch"]},
    )
    assert r.status_code == 200, r.text
    parts = {p["name"]: p for p in r.json()["parts"]}
    assert parts["limit_switch"]["label"]["tool"] == "gripper"
    assert parts["limit_switch"]["label"]["source"] == "override"
    assert r.json()["targets"] == ["limit_switch"]
    r = client.patch(f"/v1/assemblies/{aid}", json={"base": "Y_limit_switch_bracket___Y"})
    assert r.status_code == 200 and r.json()["base"] == "Y_limit_switch_bracket___Y"
    assert client.get(f"/v1/assemblies/{aid}").json()["base"] == "Y_limit_switch_bracket___Y"
    assert_problem(client.patch(f"/v1/assemblies/{aid}", json={"targets": ["Nope"]}), 422, part="Nope")
    assert_problem(
        client.patch(f"/v1/assemblies/{aid}", json={"labels": {"Nope": {"tool": "gripper"}}}),
        422,
        part="Nope",
    )
    assert_problem(
        client.patch(f"/v1/assemblies/{aid}", json={"labels": {"limit_switch": {"tool": "laser"}}}), 422
    )
    # a refused patch changed nothing
    assert client.get(f"/v1/assemblies/{aid}").json()["targets"] == ["limit_switch"]


def test_cells_builtin_and_custom(app_env: tuple[TestClient, str]) -> None:
    client, key_b = app_env
    d = client.get("/v1/cells/default").json()
    assert d["builtin"] and d["config"]["stage"]["enabled"] is True
    assert client.get("/v1/cells/default-no-stage").json()["config"]["stage"]["enabled"] is False
    paper = client.get("/v1/cells/paper").json()
    assert paper["builtin"] and [a["own_side_m"] for a in paper["config"]["arms"]] == [0.02, 0.02]
    assert client.get("/v1/cells/paper-no-stage").json()["config"]["stage"]["enabled"] is False
    cfg = dict(d["config"], name="my cell")
    r = client.post("/v1/cells", json=cfg)
    assert r.status_code == 201 and r.headers["location"] == f"/v1/cells/{r.json()['id']}"
    assert client.get(r.headers["location"]).json()["name"] == "my cell"
    assert_problem(client.get(r.headers["location"], headers={"X-API-Key": key_b}), 404)
    bad = dict(cfg, arms=[dict(cfg["arms"][0], tools=["no-such-tool"])])
    assert_problem(client.post("/v1/cells", json=bad), 422)
    path_urdf = dict(cfg, arms=[dict(a, urdf="/etc/passwd") for a in cfg["arms"]])
    assert_problem(client.post("/v1/cells", json=path_urdf), 422, field="arms.0.urdf")
    assert_problem(client.post("/v1/cells", json={"name": 3}), 422)


def test_cancel_queued_job_and_documents_conflict(client: TestClient, ylimit: dict[str, Any]) -> None:
    job = client.post("/v1/jobs", json={"assembly_id": ylimit["id"], "cell_id": "default-no-stage"})
    assert job.status_code == 202 and job.headers["location"].endswith(job.json()["id"])
    jid = job.json()["id"]
    assert job.json()["status"] == "queued" and job.json()["seed"] == 0
    assert_problem(client.get(f"/v1/jobs/{jid}/plan"), 409)
    assert_problem(client.get(f"/v1/jobs/{jid}/schedule"), 409)
    r = client.delete(f"/v1/jobs/{jid}")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"
    assert client.get(f"/v1/jobs/{jid}").json()["status"] == "cancelled"
    listed = client.get("/v1/jobs", params={"status": "cancelled"}).json()
    assert jid in [j["id"] for j in listed["items"]]
    events = [e["kind"] for e in client.get(f"/v1/jobs/{jid}/events").json()["items"]]
    assert events[0] == "queued" and "cancel-requested" in events


def test_pagination(client: TestClient, ylimit: dict[str, Any]) -> None:
    for seed in range(3):
        client.post("/v1/jobs", json={"assembly_id": ylimit["id"], "options": {"seed": 100 + seed}})
    total = client.get("/v1/jobs").json()["total"]
    pages = [client.get("/v1/jobs", params={"limit": 2, "offset": o}).json() for o in range(0, total, 2)]
    ids = [j["id"] for p in pages for j in p["items"]]
    assert len(ids) == total == len(set(ids))
    assert_problem(client.get("/v1/jobs", params={"limit": 0}), 422, field="limit")


def test_zip_with_path_traversal_is_refused(client: TestClient) -> None:
    data = zip_bytes({"../evil.stl": b"solid x\nendsolid x\n", "ok.stl": b"solid y\nendsolid y\n"})
    assert_problem(upload(client, data, "evil.zip"), 422)


def test_readyz_is_503_when_the_broker_is_unreachable(tmp_path: Path) -> None:
    port_with_nothing = 1  # privileged port nobody listens on
    settings = Settings(
        data_dir=tmp_path,
        api_key=KEY,
        broker_url=f"redis://127.0.0.1:{port_with_nothing}/0",
        readyz_require_worker=False,  # the broker alone: no worker runs here
    )
    upgrade(settings.resolved_database_url)
    with TestClient(create_app(settings)) as c:
        r = c.get("/readyz")
        assert r.status_code == 503
        assert [f.split(":")[0] for f in r.json()["failures"]] == ["broker"]
        assert c.get("/healthz").status_code == 200  # the process itself is fine


@pytest.fixture(scope="module")
def nested_ylimit_zip(real_assemblies: Path) -> bytes:
    """Y-limit parts with the switch in ``Switch/`` and one screw in ``Switch/Screws/``."""
    where = {"limit_switch.stl": "Switch/", "M3X6Pan_Head_Screw005.stl": "Switch/Screws/"}
    files = {
        where.get(f.name, "") + f.name: f.read_bytes()
        for f in sorted((real_assemblies / "cr10" / "Y_limit_components").glob("*.stl"))
    }
    return zip_bytes(files)


def test_upload_nested_zip_lists_sub_assemblies_and_flat_field(
    client: TestClient, nested_ylimit_zip: bytes
) -> None:
    man = json.dumps({"units": "mm", "up_axis": "-y"})
    r = client.post("/v1/assemblies", files={"file": ("y.zip", nested_ylimit_zip)}, data={"manifest": man})
    assert r.status_code == 201, r.text
    body = r.json()
    parts = {p["name"]: p for p in body["parts"]}
    assert len(parts) == 6
    assert parts["Switch/limit_switch"]["subassembly"] == "Switch"
    assert parts["Switch/Screws/M3X6Pan_Head_Screw005"]["subassembly"] == "Switch/Screws"
    assert parts["M4_T-Slot_Nut"]["subassembly"] == ""
    tree = body["subassemblies"]
    assert tree["path"] == "" and [c["path"] for c in tree["children"]] == ["Switch"]
    assert tree["children"][0]["children"][0]["parts"] == [
        parts["Switch/Screws/M3X6Pan_Head_Screw005"]["index"]
    ]
    assert body["overrides"] == {}

    r = client.post(
        "/v1/assemblies", files={"file": ("y.zip", nested_ylimit_zip)}, data={"manifest": man, "flat": "true"}
    )
    assert r.status_code == 201, r.text
    flat = r.json()
    assert sorted(p["name"] for p in flat["parts"]) == sorted(n for n in parts if "/" not in n)
    assert all(p["subassembly"] == "" for p in flat["parts"])
    assert "skipped sub-folder 'Switch': flat import reads only top-level files" in flat["notes"]
    assert flat["overrides"] == {"flat": True}
    # A later patch re-imports flat as well.
    r = client.patch(f"/v1/assemblies/{flat['id']}", json={"targets": ["M4_T-Slot_Nut"]})
    assert r.status_code == 200, r.text
    assert len(r.json()["parts"]) == 4 and r.json()["overrides"]["flat"] is True
