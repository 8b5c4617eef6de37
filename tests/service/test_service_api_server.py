"""`disasm api` (app/api_server.py): the deployment's API server process, run for real."""

from __future__ import annotations

import itertools
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import httpx
import pytest
import yaml

from app.api_server import api_server_argv
from app.db.migrate import upgrade
from app.settings import Settings
from tests.service.service_support import REPO, Service

DEPLOYED = ["disasm", "api", "--host", "0.0.0.0", "--port", "8000"]


def test_dockerfile_and_compose_run_disasm_api() -> None:
    """The server's flags live in one place (``api_server_argv``); the images only name it."""
    cmd_line = next(
        line for line in (REPO / "Dockerfile").read_text().splitlines() if line.startswith("CMD ")
    )
    assert json.loads(cmd_line.removeprefix("CMD ")) == DEPLOYED
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    assert compose["services"]["api"]["command"] == DEPLOYED


def test_argv_follows_the_settings() -> None:
    argv = api_server_argv(
        Settings(api_processes=3, request_header_timeout_s=2.5, access_log=True, log_level="DEBUG"),
        "0.0.0.0",
        9000,
    )
    assert argv[:3] == [sys.executable, "-m", "granian"]
    pairs = dict(itertools.pairwise(argv[3:]))
    assert pairs["--workers"] == "3"
    assert pairs["--http1-header-read-timeout"] == "2500"
    assert pairs["--factory"] == "app.main:create_app"
    assert (pairs["--host"], pairs["--port"]) == ("0.0.0.0", "9000")
    assert pairs["--log-level"] == "debug"
    assert "--access-log" in argv and "--no-access-log" not in argv
    assert "--no-access-log" in api_server_argv(Settings(access_log=False), "127.0.0.1", 1)


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    tmp = tmp_path_factory.mktemp("api")
    db_url = f"sqlite:///{tmp / 'disasm.db'}"
    upgrade(db_url)
    env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
        "PYTHONPATH": str(REPO),
        "DISASM_DATA_DIR": str(tmp / "data"),
        "DISASM_DATABASE_URL": db_url,
        "DISASM_REQUEST_HEADER_TIMEOUT_S": "1",
        "DISASM_LOG_LEVEL": "WARNING",
    }
    service = Service(env, tmp)
    service.start_api()  # `disasm api`, waited for until /healthz answers
    assert service.api is not None
    try:
        yield service.base_url, service.api
    finally:
        service.stop_all()


def test_a_slow_header_client_is_dropped(api: tuple[str, subprocess.Popen[bytes]]) -> None:
    """Headers trickled past DISASM_REQUEST_HEADER_TIMEOUT_S (1 s here): the server closes the
    connection; meanwhile a complete request on another connection is answered."""
    url, _ = api
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=10) as slow:
        slow.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")  # never the blank line
        t0 = time.monotonic()
        assert httpx.get(url + "/healthz", timeout=5).status_code == 200
        try:
            while slow.recv(4096):  # whatever the server says before closing (a 408 at most)
                pass
            closed = True
        except TimeoutError:
            closed = False
        waited = time.monotonic() - t0
    assert closed, "the slow-header connection was still open after 10 s"
    assert 0.5 <= waited < 5.0, waited


def test_sigterm_stops_the_server(api: tuple[str, subprocess.Popen[bytes]]) -> None:
    """What `docker compose stop` sends: the server (and its worker process) exits."""
    url, proc = api
    assert httpx.get(url + "/healthz", timeout=5).status_code == 200
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) is not None
    with pytest.raises(httpx.HTTPError):
        httpx.get(url + "/healthz", timeout=2)
