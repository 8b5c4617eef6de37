"""Helpers of the service tests (processes, archives, polling); fixtures are in conftest.py.

Real infrastructure for the service tests: a fresh PostgreSQL database, a private
redis-server, a `disasm api` (granian) subprocess and Celery worker subprocesses.

Nothing is mocked. PostgreSQL and redis-server missing is a test *failure* with a message
(CI installs them): ``DISASM_TEST_DATABASE_URL`` (default
``postgresql+psycopg://postgres@127.0.0.1:5432/test``; a fresh uniquely named database is
created next to it and dropped afterwards) and ``DISASM_TEST_REDIS_SERVER`` (path of
redis-server; default: found on PATH).
"""

from __future__ import annotations

import io
import os
import signal
import socket
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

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
# cr10/Y_limit_components (6 parts) plans in seconds; its motion needs a little more budget.
YLIMIT_OPTIONS: dict[str, Any] = {
    **FAST_OPTIONS,
    "motion": {"rrt_time_s": 0.5, "offset_attempts": 2, "grasp_candidates": 4},
}
# step_as1: its only removals a top-side cell can plan are the rod's end nuts and the rod
# (the bracket bolts' nuts sit under the plate, facing no camera): they need that budget too.
AS1_OPTIONS: dict[str, Any] = YLIMIT_OPTIONS
# ... and stays a few seconds in the sequence level (fault and cancellation tests).
SLOW_OPTIONS: dict[str, Any] = {
    **YLIMIT_OPTIONS,
    "sequence": {"population": 40, "generations": 10000, "time_budget_s": 4},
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


# ----------------------------------------------------------------------------- processes
@dataclass
class Service:
    """The API subprocess plus any worker subprocesses, sharing one environment."""

    env: dict[str, str]
    workdir: Path
    base_url: str = ""
    api: subprocess.Popen[bytes] | None = None
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)
    stopped: set[int] = field(default_factory=set)  # pids we stopped or killed on purpose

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
        # the deployment's command (Dockerfile, docker-compose): what is tested is what runs
        self.api = self._spawn(
            ["-c", "from disasm_cli.main import main; main()", "api", "--port", str(port)],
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
        self.stopped.add(proc.pid)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)

    def stop_worker(self, proc: subprocess.Popen[bytes]) -> None:
        """Warm shutdown (SIGTERM to the main process only), SIGKILL after 20 s."""
        self.stopped.add(proc.pid)
        if proc.poll() is None:
            proc.terminate()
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


def poll_job(
    client: httpx.Client, job_id: str, until: set[str], timeout: float, svc: Service | None = None
) -> dict[str, Any]:
    """Poll GET /v1/jobs/{id} until its status is in ``until``; fail with the logs otherwise."""
    deadline = time.monotonic() + timeout
    body: dict[str, Any] = {}
    while time.monotonic() < deadline:
        if svc is not None:
            died = [w.pid for w in svc.workers if w.poll() is not None and w.pid not in svc.stopped]
            if died:
                pytest.fail(f"worker process(es) {died} exited on their own:\n{svc.logs()}", pytrace=False)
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
