"""Fixtures of the service tests: a fresh PostgreSQL database, a private redis-server and
the API subprocess (workers are started by the tests). See ``service_support`` for the
process helpers. Missing PostgreSQL / redis-server is a failure with a message, never a skip.
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from service_support import API_KEY_A, REPO, RedisServer, Service, free_port
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

DEFAULT_PG = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


# ----------------------------------------------------------------------------- PostgreSQL
@pytest.fixture(scope="session")
def pg_url() -> Iterator[str]:
    base = make_url(os.environ.get("DISASM_TEST_DATABASE_URL", DEFAULT_PG))
    admin = create_engine(base.set(database="postgres"), isolation_level="AUTOCOMMIT")
    name = f"disasm_test_{os.getpid()}_{secrets.token_hex(4)}"
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as err:
        pytest.fail(
            f"PostgreSQL is required for the service tests and is not reachable at {base} "
            f"({type(err).__name__}: {err}). Start it (scripts/ensure-services.sh) or set "
            "DISASM_TEST_DATABASE_URL.",
            pytrace=False,
        )
    yield base.set(database=name).render_as_string(hide_password=False)
    with admin.connect() as conn:
        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


@pytest.fixture(scope="session")
def redis_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RedisServer]:
    binary = os.environ.get("DISASM_TEST_REDIS_SERVER") or shutil.which("redis-server")
    if not binary or not Path(binary).exists():
        pytest.fail(
            "redis-server is required for the service tests and was not found on PATH "
            "(apt-get install redis-server, or set DISASM_TEST_REDIS_SERVER).",
            pytrace=False,
        )
    server = RedisServer(binary=binary, port=free_port(), workdir=tmp_path_factory.mktemp("redis"))
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def service(
    pg_url: str, redis_server: RedisServer, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Service]:
    from app.db.migrate import upgrade

    workdir = tmp_path_factory.mktemp("service")
    upgrade(pg_url)  # Alembic from an empty PostgreSQL database
    env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
        "PYTHONPATH": str(REPO),
        "DISASM_DATA_DIR": str(workdir / "data"),
        "DISASM_DATABASE_URL": pg_url,
        "DISASM_BROKER_URL": redis_server.url,
        "DISASM_API_KEY": API_KEY_A,
        "DISASM_LOG_LEVEL": "INFO",
        # short timings so fault recovery shows within a test
        "DISASM_HEARTBEAT_INTERVAL_S": "1",
        "DISASM_HEARTBEAT_STALE_S": "4",
        "DISASM_REQUEUE_QUEUED_AFTER_S": "3",
        "DISASM_RECONCILE_INTERVAL_S": "1",
        "DISASM_WORKER_HEARTBEAT_INTERVAL_S": "1",
        "DISASM_WORKER_STALE_S": "5",  # a killed worker stops counting as alive within seconds
        "DISASM_JOB_SOFT_TIME_LIMIT_S": "300",
        "DISASM_JOB_HARD_TIME_LIMIT_S": "360",
        # the fault tests need jobs that run long enough to be killed or cancelled midway
        "DISASM_MAX_GENERATIONS": "20000",
        # webhooks (issue 14): the tests' receivers listen on loopback; retries and leases short
        "DISASM_WEBHOOK_ALLOWED_HOSTS": "127.0.0.1",
        "DISASM_WEBHOOK_RETRY_SCHEDULE_S": "0.5,0.5,1,1,2,2,2,3,3,3,5,5,5,5,5,5,5,5",
        "DISASM_WEBHOOK_LEASE_S": "3",
        "DISASM_WEBHOOK_SEND_INTERVAL_S": "0.2",
        "DISASM_WEBHOOK_DISABLE_AFTER": "50",
    }
    svc = Service(env=env, workdir=workdir)
    try:
        svc.start_api()
        yield svc
    finally:
        svc.stop_all()
