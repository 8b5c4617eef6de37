"""``disasm serve`` recovers from ``kill -9`` of its worker without a restart (issue 13.1).

The real server runs as a subprocess (embedded mode: SQLite + filesystem broker in a temp
``DISASM_DATA_DIR``). Its worker is killed mid-job; the supervisor must reap it (no zombie),
log the death, answer 503 on ``/readyz`` until a new worker runs (restart back-off of 3 s
here, so the window is observable), restart it, and the server's reconciler must re-send
the job once its heartbeat is stale: the job ends ``succeeded`` on attempt 2 with exactly
one result, and a job submitted while the worker was dead runs too.
"""

from __future__ import annotations

import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_support import REPO, free_port

from planning_core.samples import export_zip, fig3_example

pytestmark = pytest.mark.integration
KEY = "serve-recovery-key"
STALE_S = 6.0
RESTART_S = 3.0
# After the stale heartbeat: a reconcile pass (1 s), the new worker's start (3 s back-off +
# 5-16 s of imports on a loaded 2-core machine) and the re-run itself (~7-11 s).
MARGIN_S = 45.0
FAST = {
    "seed": 1,
    "sequence": {"population": 8, "generations": 2},
    "task": {"population": 6, "generations": 2},
    "motion": {"rrt_time_s": 0.3, "offset_attempts": 2, "grasp_candidates": 4},
    "schedule": {"time_limit_s": 2, "second_pass_time_limit_s": 0.5},
}
# stays ~3 s in the sequence level: killed there
SLOW = {**FAST, "seed": 2, "sequence": {"population": 40, "generations": 10000, "time_budget_s": 3}}
TERMINAL = {"succeeded", "failed", "cancelled"}


def _proc_status(pid: int) -> dict[str, str]:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return {}
    return dict(line.split(":\t", 1) for line in text.splitlines() if ":\t" in line)


def _job(c: httpx.Client, jid: str) -> dict[str, Any]:
    r = c.get(f"/v1/jobs/{jid}")
    assert r.status_code == 200, r.text
    return r.json()  # type: ignore[no-any-return]


def test_kill_9_of_the_serve_worker_is_recovered_without_a_restart(tmp_path: Path) -> None:
    data = tmp_path / "data"
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
        "PYTHONPATH": str(REPO),
        "DISASM_DATA_DIR": str(data),
        "DISASM_API_KEY": KEY,
        "DISASM_WORKER_CONCURRENCY": "2",  # the later job runs beside the re-run
        "DISASM_HEARTBEAT_INTERVAL_S": "1",
        "DISASM_HEARTBEAT_STALE_S": str(STALE_S),
        "DISASM_RECONCILE_INTERVAL_S": "1",
        "DISASM_WORKER_HEARTBEAT_INTERVAL_S": "1",
        "DISASM_WORKER_RESTART_INITIAL_S": str(RESTART_S),
        "DISASM_MAX_GENERATIONS": "20000",  # a job long enough to be killed midway
    }
    log_path = tmp_path / "serve.log"
    log = log_path.open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-c", f"from app.serve import run_server; run_server('127.0.0.1', {port})"],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"

    def logs() -> str:
        return log_path.read_text(errors="replace")[-5000:]

    try:
        deadline = time.monotonic() + 90
        while True:
            assert proc.poll() is None, logs()
            assert time.monotonic() < deadline, f"never ready\n{logs()}"
            try:
                if httpx.get(base + "/readyz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        z = export_zip(fig3_example(), tmp_path / "fig3.zip")
        with httpx.Client(base_url=base, headers={"X-API-Key": KEY}, timeout=60) as c:
            with z.open("rb") as fh:
                asm = c.post("/v1/assemblies", files={"file": (z.name, fh)})
            assert asm.status_code == 201, asm.text
            asm_id = asm.json()["id"]
            r = c.post("/v1/jobs", json={"assembly_id": asm_id, "options": SLOW})
            assert r.status_code == 202, r.text
            jid = r.json()["id"]

            # wait until it plans (sequence level), then kill -9 the worker's main process only
            deadline = time.monotonic() + 60
            body = _job(c, jid)
            while body["level"] != "sequence":
                assert body["status"] in {"queued", "running"}, body
                assert time.monotonic() < deadline, f"job never reached the sequence level: {body}\n{logs()}"
                time.sleep(0.1)
                body = _job(c, jid)
            assert body["attempts"] == 1
            ready = httpx.get(base + "/readyz", timeout=5).json()
            old_pid = int((data / "worker.pid").read_text())
            assert ready["worker"]["supervised"]["pid"] == old_pid
            assert _proc_status(old_pid)["PPid"].strip() == str(proc.pid)
            os.kill(old_pid, signal.SIGKILL)
            killed_at = time.monotonic()

            # while no worker runs: /readyz 503, a problem naming the reason
            deadline = killed_at + 10
            r = httpx.get(base + "/readyz", timeout=5)
            while r.status_code == 200 and time.monotonic() < deadline:
                time.sleep(0.1)
                r = httpx.get(base + "/readyz", timeout=5)
            assert r.status_code == 503, r.text
            assert r.headers["content-type"].startswith("application/problem+json")
            problem = r.json()
            assert problem["status"] == 503 and "no planning worker alive" in problem["detail"], problem
            assert f"worker pid {old_pid} killed by signal 9 (SIGKILL)" in problem["detail"], problem
            assert [e["code"] for e in problem["errors"]] == ["worker-unavailable"]

            # a job submitted while the worker is dead
            r = c.post("/v1/jobs", json={"assembly_id": asm_id, "options": FAST})
            assert r.status_code == 202, r.text
            later = r.json()["id"]

            # reaped at once: no zombie of the old worker
            zombie_deadline = time.monotonic() + 5
            while (st := _proc_status(old_pid)) and st["State"].startswith("Z"):
                assert time.monotonic() < zombie_deadline, f"worker {old_pid} left a zombie: {st}"
                time.sleep(0.1)
            st = _proc_status(old_pid)
            assert not st or st["PPid"].strip() != str(proc.pid), st

            # restarted after the back-off (a new pid, ready again)
            deadline = killed_at + RESTART_S + 60
            while True:
                r = httpx.get(base + "/readyz", timeout=5)
                if r.status_code == 200 and r.json()["worker"]["supervised"]["pid"] != old_pid:
                    break
                assert time.monotonic() < deadline, f"worker not restarted: {r.text}\n{logs()}"
                time.sleep(0.2)
            restarted = r.json()["worker"]["supervised"]
            assert restarted["restarts"] == 1 and restarted["last_exit"] == "killed by signal 9 (SIGKILL)"
            new_pid = int((data / "worker.pid").read_text())
            assert new_pid == restarted["pid"] != old_pid

            # the killed job is re-sent once stale and succeeds on attempt 2
            deadline = killed_at + STALE_S + MARGIN_S
            while (body := _job(c, jid))["status"] not in TERMINAL:
                assert time.monotonic() < deadline, (
                    f"job not recovered within {STALE_S} + {MARGIN_S} s: {body}\n{logs()}"
                )
                time.sleep(0.2)
            recovered_after = time.monotonic() - killed_at
            assert body["status"] == "succeeded", f"{body}\n{logs()}"
            assert body["attempts"] == 2, body
            assert c.get(f"/v1/jobs/{jid}/schedule").json()["tasks"]
            kinds = [e["kind"] for e in c.get(f"/v1/jobs/{jid}/events").json()["items"]]
            assert kinds.count("claimed") == 2 and kinds.count("requeued") == 1, kinds

            deadline = time.monotonic() + 60
            while (other := _job(c, later))["status"] not in TERMINAL:
                assert time.monotonic() < deadline, f"the later job never ran: {other}\n{logs()}"
                time.sleep(0.2)
            assert other["status"] == "succeeded" and other["attempts"] == 1, other
    finally:
        proc.terminate()  # like ^C / a service manager: the supervisor stops the worker
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()
    print(f"kill -9 -> job succeeded (attempt 2) in {recovered_after:.1f} s")

    db = sqlite3.connect(data / "disasm.db")
    try:
        (n,) = db.execute("SELECT count(*) FROM results WHERE job_id = ?", (jid,)).fetchone()
        assert n == 1  # the re-run's result, not a second row
    finally:
        db.close()
    text = log_path.read_text(errors="replace")
    death = rf"ERROR app\.supervisor: planning worker pid {old_pid} killed by signal 9 \(SIGKILL\)"
    assert re.search(death, text), text[-5000:]
    assert "restarting it in 3.0 s" in text
    assert proc.returncode is not None
    # the server stopped its worker on the way out: no orphan
    deadline = time.monotonic() + 30
    while (st := _proc_status(new_pid)) and not st["State"].startswith("Z") and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _proc_status(new_pid) or _proc_status(new_pid)["State"].startswith("Z")
