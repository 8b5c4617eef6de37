"""Real infrastructure for the service tests: a fresh PostgreSQL database, a private
redis-server, a uvicorn API subprocess and Celery worker subprocesses.

Nothing is mocked. PostgreSQL and redis-server missing is a test *failure* with a message
(CI installs them): ``DISASM_TEST_DATABASE_URL`` (default
``postgresql+psycopg://postgres@127.0.0.1:5432/test``; a fresh uniquely named database is
created next to it and dropped afterwards) and ``DISASM_TEST_REDIS_SERVER`` (path of
redis-server; default: found on PATH).
"""

from __future__ import annotations

import io
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

REPO = Path(__file__).resolve().parents[2]
DEFAULT_PG = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
# Deterministic per test process: this module is imported both as a conftest and by the tests.
API_KEY_A = f"test-key-tenant-a-{os.getpid()}"

# Small GA / motion budgets so a job on a real shared assembly takes seconds, not minutes.
FAST_OPTIONS: dict[str, Any] = {
    "seed": 7,
    "sequence": {"population": 12, "generations": 3},
    "task": {"population": 8, "generations": 3},
    "motion": {"rrt_time_s": 0.05, "offset_attempts": 0, "grasp_candidates": 2},
    "schedule": {"time_limit_s": 3, "second_pass_time_limit_s": 1},
}
CR10_MANIFEST = {"units": "mm", "up_axis": "-y"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def zip_folder(folder: Path, dest: Path) -> Path:
    """ZIP the per-part files of ``folder`` (flat) into ``dest``."""
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(folder.iterdir()):
            if f.is_file():
                zf.write(f, f.name)
    return dest


def zip_bytes(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return buf.getvalue()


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


# ----------------------------------------------------------------------------- Redis
@dataclass
class RedisServer:
    binary: str
    port: int
    workdir: Path
    proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        log = open(self.workdir / "redis.log", "ab")  # noqa: SIM115 - kept open for the process
        self.proc = subprocess.Popen(
            [
                self.binary,
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--save",
                "",
                "--appendonly",
                "no",
            ],
            cwd=self.workdir,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.5) as s:
                    s.sendall(b"PING\r\n")
                    if s.recv(16).startswith(b"+PONG"):
                        return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"redis-server did not start on port {self.port}")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def restart(self) -> None:
        """Stop and start again: nothing is persisted (--save '' --appendonly no), so queued
        messages are gone — as after a real Redis restart without persistence."""
        self.stop()
        self.start()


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


# ----------------------------------------------------------------------------- processes
@dataclass
class Service:
    """The API subprocess plus any worker subprocesses, sharing one environment."""

    env: dict[str, str]
    workdir: Path
    base_url: str = ""
    api: subprocess.Popen[bytes] | None = None
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def _spawn(self, args: list[str], log_name: str) -> subprocess.Popen[bytes]:
        log = open(self.workdir / log_name, "ab")  # noqa: SIM115 - kept open for the process
        return subprocess.Popen(
            [sys.executable, *args],
            cwd=REPO,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # own process group: kill -9 reaches the pool children too
        )

    def start_api(self) -> None:
        port = free_port()
        self.base_url = f"http://127.0.0.1:{port}"
        self.api = self._spawn(
            [
                "-m",
                "uvicorn",
                "--factory",
                "app.main:create_app",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--log-level",
                "warning",
            ],
            "api.log",
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.api.poll() is not None:
                raise RuntimeError("API exited:\n" + (self.workdir / "api.log").read_text()[-3000:])
            try:
                if httpx.get(self.base_url + "/healthz", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.1)
        raise RuntimeError("API did not come up")

    def start_worker(self, concurrency: int = 1) -> subprocess.Popen[bytes]:
        n = len(self.workers)
        proc = self._spawn(
            ["-c", f"from worker.main import run_worker; run_worker(concurrency={concurrency})"],
            f"worker{n}.log",
        )
        self.workers.append(proc)
        return proc

    def kill_worker(self, proc: subprocess.Popen[bytes]) -> None:
        """SIGKILL the worker's whole process group (main process and pool children)."""
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)

    def stop_worker(self, proc: subprocess.Popen[bytes]) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)

    def stop_all(self) -> None:
        for w in self.workers:
            self.stop_worker(w)
        if self.api is not None and self.api.poll() is None:
            os.killpg(self.api.pid, signal.SIGTERM)
            try:
                self.api.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.api.pid, signal.SIGKILL)

    def logs(self) -> str:
        out = []
        for f in sorted(self.workdir.glob("*.log")):
            out.append(f"==== {f.name}\n{f.read_text(errors='replace')[-4000:]}")
        return "\n".join(out)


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
        "DISASM_HEARTBEAT_STALE_S": "6",
        "DISASM_REQUEUE_QUEUED_AFTER_S": "4",
        "DISASM_RECONCILE_INTERVAL_S": "1",
        "DISASM_JOB_SOFT_TIME_LIMIT_S": "300",
        "DISASM_JOB_HARD_TIME_LIMIT_S": "360",
    }
    svc = Service(env=env, workdir=workdir)
    try:
        svc.start_api()
        yield svc
    finally:
        svc.stop_all()


def poll_job(
    client: httpx.Client, job_id: str, until: set[str], timeout: float, svc: Service | None = None
) -> dict[str, Any]:
    """Poll GET /v1/jobs/{id} until its status is in ``until``; fail with the logs otherwise."""
    deadline = time.monotonic() + timeout
    body: dict[str, Any] = {}
    while time.monotonic() < deadline:
        r = client.get(f"/v1/jobs/{job_id}")
        assert r.status_code == 200, r.text
        body = r.json()
        if body["status"] in until:
            return body
        time.sleep(0.25)
    pytest.fail(
        f"job {job_id} still {body.get('status')} after {timeout} s: {body}\n" + (svc.logs() if svc else ""),
        pytrace=False,
    )
