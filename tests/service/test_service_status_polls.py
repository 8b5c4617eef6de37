"""``GET /v1/jobs/{id}``, the polling path (issue 13, item 7): concurrent polls share one
read, the document equals ``JobOut`` in every job state, keys and tenants are checked as on
every route, and the fast path keeps the headers, metrics and problem documents of the stack.
Run on SQLite and on PostgreSQL (the deployment's database), in process.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from service_support import zip_folder
from sqlalchemy import event, update

from app.auth import create_tenant, hash_key
from app.db.migrate import upgrade
from app.db.models import ApiKey, JobRow
from app.main import create_app
from app.services.jobs import to_out
from app.settings import Settings

KEY_A = "status-poll-key-a"
SECURITY = ("x-content-type-options", "content-security-policy", "referrer-policy")


class Env:
    def __init__(self, client: TestClient, key_b: str, jobs: dict[str, str]) -> None:
        self.client = client
        self.key_b = key_b
        self.jobs = jobs  # state -> job id (tenant A)

    @property
    def ctx(self) -> Any:
        return self.client.app.state.ctx  # type: ignore[attr-defined]


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def env(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, real_assemblies: Path
) -> Iterator[Env]:
    data = tmp_path_factory.mktemp(f"polls-{request.param}")
    db = None if request.param == "sqlite" else request.getfixturevalue("pg_url")
    settings = Settings(data_dir=data, api_key=KEY_A, database_url=db)
    upgrade(settings.resolved_database_url)
    zipped = zip_folder(real_assemblies / "cr10" / "Y_limit_components", data / "y.zip").read_bytes()
    with TestClient(create_app(settings), headers={"X-API-Key": KEY_A}) as client:
        sessions = client.app.state.ctx.sessions  # type: ignore[attr-defined]
        _, key_b = create_tenant(sessions, f"poll-tenant-b-{request.param}")
        asm = client.post(
            "/v1/assemblies",
            files={"file": ("y.zip", zipped)},
            data={"manifest": json.dumps({"units": "mm", "up_axis": "-y"})},
        ).json()
        jobs = {}
        for state in ("queued", "running", "failed", "succeeded"):
            r = client.post("/v1/jobs", json={"assembly_id": asm["id"], "options": {"seed": 3}})
            assert r.status_code == 202, r.text
            jobs[state] = r.json()["id"]
        now = datetime(2026, 12, 18, 9, 30, 15, 250000, tzinfo=UTC)
        with sessions() as s, s.begin():
            s.execute(
                update(JobRow)
                .where(JobRow.id == jobs["running"])
                .values(
                    status="running",
                    level="sequence",
                    percent=41.5,
                    level_percent=12.25,
                    message="generation 3 of 100",
                    attempts=1,
                    worker="host:1234",
                    started_at=now,
                    heartbeat_at=now,
                    error=None,
                    versions=None,
                )
            )  # fmt: skip  (None into a JSON column stores JSON null, as the worker does)
            s.execute(
                update(JobRow)
                .where(JobRow.id == jobs["failed"])
                .values(status="failed", attempts=2, finished_at=now,
                        error={"code": "invalid-input", "message": "part 'x' has no volume",
                               "part": "x", "stored_by_an_older_version": True})
            )  # fmt: skip
            s.execute(
                update(JobRow)
                .where(JobRow.id == jobs["succeeded"])
                .values(status="succeeded", percent=100.0, level_percent=100.0, attempts=1,
                        versions={"disasm": "0.1.0", "numpy": "2.4.6", "nested": {"a": [1, 2.5, None]}},
                        started_at=now, finished_at=now)
            )  # fmt: skip
        yield Env(client, key_b, jobs)


def test_the_poll_is_the_job_out_document_in_every_state(env: Env) -> None:
    for state, job_id in env.jobs.items():
        r = env.client.get(f"/v1/jobs/{job_id}")
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "application/json"
        assert all(h in r.headers for h in SECURITY)
        with env.ctx.sessions() as s:
            expected = to_out(s.get(JobRow, job_id)).model_dump(mode="json")
        assert r.json() == expected, state
        assert list(r.json()) == list(expected)  # same fields in the same order
    error = env.client.get(f"/v1/jobs/{env.jobs['failed']}").json()["error"]
    assert error["part"] == "x" and error["level"] is None and "stored_by_an_older_version" not in error


def test_keys_and_tenants_are_checked_on_the_poll(env: Env) -> None:
    job = env.jobs["queued"]
    other = env.client.get(f"/v1/jobs/{job}", headers={"X-API-Key": env.key_b})
    assert other.status_code == 404 and other.json()["errors"][0]["code"] == "not-found"
    assert env.client.get(f"/v1/jobs/{job}", headers={"X-API-Key": "nope"}).status_code == 401
    missing = env.client.get(f"/v1/jobs/{job}", headers={"X-API-Key": ""})
    assert missing.status_code == 401 and missing.json()["detail"] == "An X-API-Key header is required."
    assert missing.headers["www-authenticate"] == "ApiKey"
    assert all(h in missing.headers for h in SECURITY)
    unknown = env.client.get("/v1/jobs/job_nope")
    assert unknown.status_code == 404
    assert unknown.headers["content-type"].startswith("application/problem+json")
    assert unknown.json()["instance"] == "/v1/jobs/job_nope"


def test_a_revoked_key_is_refused_on_the_next_poll(env: Env) -> None:
    _, key = create_tenant(env.ctx.sessions, f"poll-revoked-{id(env)}")
    tenant_job = env.client.get("/v1/jobs/job_nope", headers={"X-API-Key": key})
    assert tenant_job.status_code == 404  # valid key, no such job
    with env.ctx.sessions() as s, s.begin():
        s.execute(update(ApiKey).where(ApiKey.key_hash == hash_key(key)).values(revoked_at=datetime.now(UTC)))
    assert env.client.get("/v1/jobs/job_nope", headers={"X-API-Key": key}).status_code == 401


def test_concurrent_polls_are_answered_by_few_queries(env: Env) -> None:
    """60 polls in flight at once (three keys, four jobs, one unknown id): every answer is
    the one a poll alone gets, and they take a handful of statements, not 60."""
    statements: list[str] = []
    engine = env.ctx.status_reader._engine

    def count(_conn: Any, _cursor: Any, statement: str, *_args: Any) -> None:
        statements.append(statement)

    cases = [
        (key, job_id)
        for key in (KEY_A, env.key_b, "not-a-key")
        for job_id in [*env.jobs.values(), "job_unknown"]
    ] * 4
    alone = {case: _poll_alone(env, *case) for case in set(cases)}

    async def burst() -> list[tuple[int, Any]]:
        transport = httpx.ASGITransport(app=env.client.app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as client:
            replies = await asyncio.gather(
                *(client.get(f"/v1/jobs/{j}", headers={"X-API-Key": k}) for k, j in cases)
            )
        return [(r.status_code, r.json()) for r in replies]

    event.listen(engine, "before_cursor_execute", count)
    try:
        got = asyncio.run(burst())
    finally:
        event.remove(engine, "before_cursor_execute", count)
    assert len(cases) == 60
    for case, reply in zip(cases, got, strict=True):
        assert reply == alone[case], case
    assert sum(1 for status, _ in got if status == 200) == 16  # tenant A's own jobs only
    assert 1 <= len(statements) <= 6, statements


def _poll_alone(env: Env, key: str, job_id: str) -> tuple[int, Any]:
    r = env.client.get(f"/v1/jobs/{job_id}", headers={"X-API-Key": key})
    return r.status_code, r.json()


def test_other_shapes_of_the_path_take_the_router(env: Env) -> None:
    job = env.jobs["queued"]
    assert env.client.get(f"/v1/jobs/{job}/events").status_code == 200
    listed = env.client.get("/v1/jobs/")
    assert listed.status_code in (200, 307), listed.text
    # a GET that announces a body is left to the full stack (body limits): same document
    with_body = env.client.request("GET", f"/v1/jobs/{job}", content=b"{}")
    assert with_body.status_code == 200 and with_body.json() == env.client.get(f"/v1/jobs/{job}").json()
    assert env.client.post(f"/v1/jobs/{job}").status_code == 405


def test_polls_are_counted_under_the_route_template(env: Env) -> None:
    env.client.get(f"/v1/jobs/{env.jobs['queued']}")
    env.client.get("/v1/jobs/job_nope")
    text = env.client.get("/metrics").text
    ok = [line for line in text.splitlines() if 'route="/v1/jobs/{job_id}",status="200"' in line]
    missing = [line for line in text.splitlines() if 'route="/v1/jobs/{job_id}",status="404"' in line]
    assert ok and missing and float(ok[0].split()[-1]) >= 1


def test_a_failing_read_is_a_logged_500_problem(
    env: Env, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def broken(_batch: Any) -> Any:
        raise RuntimeError("database went away")

    monkeypatch.setattr(env.ctx.status_reader, "_query", broken)
    with caplog.at_level(logging.ERROR, logger="app.status_fastpath"):
        r = env.client.get(f"/v1/jobs/{env.jobs['queued']}")
    assert r.status_code == 500 and r.headers["content-type"].startswith("application/problem+json")
    assert r.json()["errors"] == [] and "database went away" not in r.text
    assert all(h in r.headers for h in SECURITY)
    assert any("database went away" in (rec.exc_text or "") for rec in caplog.records)
    monkeypatch.undo()
    assert env.client.get(f"/v1/jobs/{env.jobs['queued']}").status_code == 200  # the reader recovers


def test_with_authentication_disabled_the_poll_reads_the_default_tenant(
    tmp_path: Path, real_assemblies: Path
) -> None:
    settings = Settings(data_dir=tmp_path, auth_disabled=True)
    upgrade(settings.resolved_database_url)
    zipped = zip_folder(real_assemblies / "cr10" / "Y_limit_components", tmp_path / "y.zip").read_bytes()
    with TestClient(create_app(settings)) as client:
        asm = client.post(
            "/v1/assemblies",
            files={"file": ("y.zip", zipped)},
            data={"manifest": json.dumps({"units": "mm", "up_axis": "-y"})},
        ).json()
        job = client.post("/v1/jobs", json={"assembly_id": asm["id"]}).json()
        polled = client.get(f"/v1/jobs/{job['id']}")  # no key at all
        assert polled.status_code == 200 and polled.json()["id"] == job["id"]
        assert client.get("/v1/jobs/job_nope").status_code == 404
