"""Key management from the command line (issue 13): ``disasm tenants`` / ``disasm keys`` against
the configured database (SQLite and the real PostgreSQL), keys stored hashed, a revocation
refused by the API from the next request on, every action in the audit log."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, select
from sqlalchemy.orm import Session

from app.db.migrate import upgrade
from app.db.models import ApiKey, AuditEntry
from app.main import create_app
from app.settings import Settings

REPO = Path(__file__).resolve().parents[2]


def _disasm(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "disasm_cli.main", *args],
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture(params=["sqlite", "postgresql"])
def database(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'keys.db'}"
    else:
        yield request.getfixturevalue("pg_url")


def test_tenants_and_keys_from_the_command_line(database: str, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
        "PYTHONPATH": str(REPO),
        "DISASM_DATA_DIR": str(tmp_path / "data"),
        "DISASM_DATABASE_URL": database,
    }
    name = f"plant-{tmp_path.name[-12:]}"
    made = _disasm(env, "tenants", "create", name)
    assert made.returncode == 0, made.stderr
    first_key = made.stdout.strip().splitlines()[-1]
    assert first_key.startswith("dsm_")
    again = _disasm(env, "tenants", "create", name)
    assert again.returncode == 2 and "exists already" in again.stderr
    listed = _disasm(env, "tenants", "list")
    assert name in listed.stdout
    second = _disasm(env, "keys", "create", "--tenant", name)
    assert second.returncode == 0, second.stderr
    second_key = second.stdout.strip().splitlines()[-1]
    key_id = second.stdout.split()[1]
    keys = _disasm(env, "keys", "list", "--tenant", name)
    assert key_id in keys.stdout and second_key not in keys.stdout  # never shown again

    engine = create_engine(database)
    with Session(engine) as s:
        hashes = set(s.scalars(select(ApiKey.key_hash)))
        assert first_key not in hashes and second_key not in hashes  # stored hashed only

    upgrade(database)
    settings = Settings(data_dir=tmp_path / "api", database_url=database, api_key="x" * 24)
    with TestClient(create_app(settings)) as c:
        assert c.get("/v1/jobs", headers={"X-API-Key": second_key}).status_code == 200
        revoked = _disasm(env, "keys", "revoke", key_id)
        assert revoked.returncode == 0, revoked.stderr
        # refused at once (no cache keeps it), the other key of the tenant still works
        assert c.get("/v1/jobs", headers={"X-API-Key": second_key}).status_code == 401
        assert c.get("/v1/jobs", headers={"X-API-Key": first_key}).status_code == 200
    twice = _disasm(env, "keys", "revoke", key_id)
    assert twice.returncode == 2 and "was revoked" in twice.stderr
    unknown = _disasm(env, "keys", "revoke", "key_nope")
    assert unknown.returncode == 2 and "no API key" in unknown.stderr

    with Session(engine) as s:
        actions = [
            (a.action, a.key_id)
            for a in s.scalars(select(AuditEntry).order_by(AuditEntry.id))
            if a.actor.startswith("cli:")
        ]
    assert ("tenant.create", None) in actions
    assert ("key.create", key_id) in actions and ("key.revoke", key_id) in actions
    engine.dispose()
