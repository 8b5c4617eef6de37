"""``disasm serve`` on one machine with no external services: SQLite in the data directory,
the embedded filesystem broker and a worker subprocess started by ``run_server``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from service_support import REPO, free_port, poll_job
from webhook_receiver import Receiver

from planning_core.samples import export_zip, fig3_example

pytestmark = pytest.mark.integration
KEY = "serve-test-key"
FIG3_OPTIONS = {
    "seed": 1,
    "sequence": {"population": 8, "generations": 2},
    "task": {"population": 6, "generations": 2},
    "motion": {"rrt_time_s": 0.3, "offset_attempts": 2, "grasp_candidates": 4},
    "schedule": {"time_limit_s": 2, "second_pass_time_limit_s": 0.5},
}


def test_serve_runs_api_and_worker_without_external_services(tmp_path: Path) -> None:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
        "PYTHONPATH": str(REPO),
        "DISASM_DATA_DIR": str(tmp_path / "data"),
        "DISASM_API_KEY": KEY,
        "DISASM_WEBHOOK_ALLOWED_HOSTS": "127.0.0.1",
    }
    receiver = Receiver().start()  # webhooks in the embedded mode too (issue 14)
    log = (tmp_path / "serve.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-c", f"from app.serve import run_server; run_server('127.0.0.1', {port})"],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()[-3000:]
            try:
                if httpx.get(base + "/readyz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        z = export_zip(fig3_example(), tmp_path / "fig3.zip")
        with httpx.Client(base_url=base, headers={"X-API-Key": KEY}, timeout=120) as c:
            with z.open("rb") as fh:
                asm = c.post("/v1/assemblies", files={"file": (z.name, fh)})
            assert asm.status_code == 201, asm.text
            hook = c.post("/v1/webhooks", json={"url": receiver.url}).json()
            receiver.secret = hook["secret"]
            job = c.post("/v1/jobs", json={"assembly_id": asm.json()["id"], "options": FIG3_OPTIONS})
            assert job.status_code == 202
            body = poll_job(c, job.json()["id"], {"succeeded", "failed", "cancelled"}, 120)
            assert body["status"] == "succeeded", (
                f"{body['error']}\n{(tmp_path / 'serve.log').read_text()[-3000:]}"
            )
            assert c.get(f"/v1/jobs/{body['id']}/schedule").json()["tasks"]
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and "job.succeeded" not in [
                m.body["type"] for m in receiver.snapshot()
            ]:
                time.sleep(0.2)
            types = [
                m.body["type"]
                for m in sorted(receiver.unique().values(), key=lambda m: m.body["data"]["sequence"])
            ]
            assert types[0] == "job.queued" and types[-1] == "job.succeeded", types
            assert receiver.unsigned == []
        assert (tmp_path / "data" / "disasm.db").is_file()  # SQLite in the data directory
        children = subprocess.run(
            ["pgrep", "-P", str(proc.pid)], capture_output=True, text=True
        ).stdout.split()
        assert children, "run_server started no worker subprocess"
    finally:
        receiver.stop()
        proc.terminate()  # like ^C / a service manager stopping the main process
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()
    # the worker subprocess went down with the server
    deadline = time.monotonic() + 30
    alive = [int(c) for c in children]
    while alive and time.monotonic() < deadline:
        alive = [c for c in alive if _alive(c)]
        time.sleep(0.2)
    assert alive == []


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
