"""Service benchmark: N concurrent job submissions plus polling against a running server
with two workers (loopback only, bounded in count and time).

    python bench/service.py                   # starts redis-server, a fresh PostgreSQL DB,
                                              # the API (`disasm api`) and 2 workers itself
    python bench/service.py --jobs 50         # fewer jobs
    python bench/service.py --url http://127.0.0.1:8000 --api-key KEY   # existing server

Prints p50/p99 latency of submit and status calls, jobs per minute, and the integrity
checks: no failed request, no lost job (every submission ends succeeded), no duplicate
(distinct ids; with the self-started stack, one result row and one claim per job).
Then, with the service idle, the status target: 200 ``GET /v1/jobs/{id}`` in flight at
once (200 keep-alive connections, all sent together, 10 rounds after one warm-up round),
p50 / p99 from send to the whole answer read. That client writes HTTP/1.1 on raw asyncio streams: httpx spends
about 1 ms of CPU a request, more than the server, and would measure itself.

    python bench/service.py --status-only     # that burst alone (200 queued jobs, no workers)
    python bench/service.py --api-processes 2 # two API server processes
    python bench/service.py --status-only --server uvicorn   # the same app under uvicorn

Webhooks (issue 14): unless ``--no-webhooks``, a subscription of every event to a receiver in
this process (loopback; each message's signature verified) is made before the jobs are
submitted; after the run the benchmark waits for the outbox to drain and prints the events
received, lost (in the outbox but never received; sequence gaps), unsigned, duplicated, and
p50 / p99 of the delivery delay: receipt minus the event's timestamp (set in the transaction
of the state change).
Needs PostgreSQL (``DISASM_TEST_DATABASE_URL``, default postgres@127.0.0.1:5432) and
redis-server on PATH when it starts the stack itself.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import uvloop
from sqlalchemy import create_engine, func, select, text
from sqlalchemy.engine import make_url

REPO = Path(__file__).resolve().parents[1]
OPTIONS: dict[str, Any] = {
    "sequence": {"population": 8, "generations": 2},
    "task": {"population": 6, "generations": 2},
    "motion": {"rrt_time_s": 0.05, "offset_attempts": 0, "grasp_candidates": 2},
    "schedule": {"time_limit_s": 2, "second_pass_time_limit_s": 0.5},
}
TERMINAL = {"succeeded", "failed", "cancelled"}
POLL_PERIOD_S = 2.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_http(url: str, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(url, timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise RuntimeError(f"{url} did not answer")


class Stack:
    """redis-server + fresh PostgreSQL database + API + two workers, all on loopback."""

    def __init__(self, workdir: Path, workers: int, api_processes: int = 1, server: str = "uvicorn") -> None:
        self.workdir = workdir
        self.procs: list[subprocess.Popen[bytes]] = []
        base = make_url(
            os.environ.get("DISASM_TEST_DATABASE_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
        )
        self.admin = create_engine(base.set(database="postgres"), isolation_level="AUTOCOMMIT")
        self.db_name = f"disasm_bench_{secrets.token_hex(4)}"
        with self.admin.connect() as c:
            c.execute(text(f'CREATE DATABASE "{self.db_name}"'))
        self.db_url = base.set(database=self.db_name).render_as_string(hide_password=False)
        from app.db.migrate import upgrade

        upgrade(self.db_url)
        redis_bin = shutil.which("redis-server")
        if redis_bin is None:
            raise SystemExit("redis-server not found on PATH")
        rport = free_port()
        self._spawn(
            [redis_bin, "--port", str(rport), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"],
            "redis",
        )
        self.api_key = "bench-" + secrets.token_hex(8)
        port = free_port()
        self.url = f"http://127.0.0.1:{port}"
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("DISASM_")} | {
            "PYTHONPATH": str(REPO),
            "DISASM_DATA_DIR": str(workdir / "data"),
            "DISASM_DATABASE_URL": self.db_url,
            "DISASM_BROKER_URL": f"redis://127.0.0.1:{rport}/0",
            "DISASM_API_KEY": self.api_key,
            "DISASM_LOG_LEVEL": "WARNING",
            # a load test of one tenant: lift the per-tenant quota of open jobs (default 20)
            "DISASM_MAX_OPEN_JOBS_PER_TENANT": "100000",
            "DISASM_WEBHOOK_ALLOWED_HOSTS": "127.0.0.1",  # the benchmark's receiver
        }
        if server == "granian":  # the deployment's command (Dockerfile, docker-compose)
            self.env["DISASM_API_PROCESSES"] = str(api_processes)
            api_cmd = [
                sys.executable,
                "-c",
                "from disasm_cli.main import main; main()",
                "api",
                "--port",
                str(port),
            ]
        else:
            api_cmd = [
                sys.executable,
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
                "--no-access-log",  # as docker-compose runs it
                "--workers",
                str(api_processes),
            ]
        self._spawn(api_cmd, "api")
        wait_http(self.url + "/healthz")
        for i in range(workers):
            self._spawn(
                [sys.executable, "-c", "from worker.main import run_worker; run_worker(concurrency=1)"],
                f"worker{i}",
            )
        if workers:  # a worker is up (its heartbeat counts, its webhook sender runs) before timing
            wait_http(self.url + "/readyz")

    def _spawn(self, cmd: list[str], name: str) -> None:
        log = open(self.workdir / f"{name}.log", "ab")  # noqa: SIM115 - lives as long as the process
        env = getattr(self, "env", None)
        self.procs.append(
            subprocess.Popen(
                cmd, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        )

    def integrity(self, job_ids: list[str]) -> dict[str, int]:
        from app.db.models import JobEvent, ResultRow

        eng = create_engine(self.db_url)
        with eng.connect() as c:
            results = c.execute(
                select(ResultRow.job_id, func.count())
                .where(ResultRow.job_id.in_(job_ids))
                .group_by(ResultRow.job_id)
            ).all()
            claims = c.execute(
                select(JobEvent.job_id, func.count())
                .where(JobEvent.job_id.in_(job_ids), JobEvent.kind == "claimed")
                .group_by(JobEvent.job_id)
            ).all()
        eng.dispose()
        return {
            "jobs with a result row": len(results),
            "jobs with >1 result row": sum(1 for _, n in results if n > 1),
            "jobs run more than once": sum(1 for _, n in claims if n > 1),
        }

    def outbox_ids(self) -> dict[str, str]:
        """webhook-id -> state of every delivery in the outbox."""
        from app.db.models import WebhookDelivery

        eng = create_engine(self.db_url)
        with eng.connect() as c:
            rows = c.execute(select(WebhookDelivery.id, WebhookDelivery.state)).all()
        eng.dispose()
        return {str(i): str(s) for i, s in rows}

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()  # warm shutdown of the main process only
        for p in self.procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        with self.admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{self.db_name}" WITH (FORCE)'))
        self.admin.dispose()


def job_body(assembly_id: str, seed: int) -> dict[str, Any]:
    return {"assembly_id": assembly_id, "cell_id": "default", "options": {**OPTIONS, "seed": seed}}


def upload_fig3(url: str, key: str, workdir: Path) -> str:
    from planning_core.samples import export_zip, fig3_example

    z = export_zip(fig3_example(), workdir / "fig3.zip")
    with z.open("rb") as fh:
        r = httpx.post(
            url + "/v1/assemblies", files={"file": (z.name, fh)}, headers={"X-API-Key": key}, timeout=120
        )
    r.raise_for_status()
    return str(r.json()["id"])


async def run(url: str, key: str, assembly_id: str, n_jobs: int, timeout_s: float) -> dict[str, Any]:
    submit_lat: list[float] = []
    status_lat: list[float] = []
    errors: list[str] = []
    limits = httpx.Limits(max_connections=64, max_keepalive_connections=64)
    async with httpx.AsyncClient(
        base_url=url, headers={"X-API-Key": key}, timeout=60, limits=limits
    ) as client:

        async def submit(i: int) -> str | None:
            body = job_body(assembly_id, i)
            t0 = time.perf_counter()
            try:
                r = await client.post("/v1/jobs", json=body, headers={"Idempotency-Key": f"bench-{i}"})
            except httpx.HTTPError as err:
                errors.append(f"submit {i}: {type(err).__name__}")
                return None
            submit_lat.append(time.perf_counter() - t0)
            if r.status_code != 202:
                errors.append(f"submit {i}: HTTP {r.status_code}")
                return None
            return str(r.json()["id"])

        t_start = time.perf_counter()
        ids = await asyncio.gather(*(submit(i) for i in range(n_jobs)))
        job_ids = [j for j in ids if j is not None]
        t_submitted = time.perf_counter()
        pending = set(job_ids)
        final: dict[str, str] = {}
        sem = asyncio.Semaphore(32)

        async def status(jid: str) -> None:
            async with sem:
                t0 = time.perf_counter()
                try:
                    r = await client.get(f"/v1/jobs/{jid}")
                except httpx.HTTPError as err:
                    errors.append(f"status {jid}: {type(err).__name__}")
                    return
                status_lat.append(time.perf_counter() - t0)
                if r.status_code != 200:
                    errors.append(f"status {jid}: HTTP {r.status_code}")
                    return
                s = r.json()["status"]
                if s in TERMINAL:
                    final[jid] = s
                    pending.discard(jid)

        # One client polling one job at a time while the workers plan: the service time of a
        # status call without client-side queueing.
        seq_lat: list[float] = []
        for jid in (job_ids * 2)[:200]:
            t0 = time.perf_counter()
            r = await client.get(f"/v1/jobs/{jid}")
            seq_lat.append(time.perf_counter() - t0)
            if r.status_code != 200:
                errors.append(f"sequential status {jid}: HTTP {r.status_code}")
        # Then every pending job is polled each POLL_PERIOD_S (32 requests in flight at most).
        deadline = time.monotonic() + timeout_s
        while pending and time.monotonic() < deadline:
            t_round = time.monotonic()
            await asyncio.gather(*(status(j) for j in list(pending)))
            await asyncio.sleep(max(0.0, POLL_PERIOD_S - (time.monotonic() - t_round)))
        t_end = time.perf_counter()
    return {
        "submit_lat": submit_lat,
        "status_lat": status_lat,
        "seq_lat": seq_lat,
        "errors": errors,
        "job_ids": job_ids,
        "final": final,
        "pending": sorted(pending),
        "submit_s": t_submitted - t_start,
        "total_s": t_end - t_start,
    }


async def status_burst(url: str, key: str, job_ids: list[str], rounds: int = 10) -> dict[str, Any]:
    """``len(job_ids)`` status requests in flight at once, ``rounds`` times (see the module doc)."""
    host, port = url.split("//", 1)[1].rsplit(":", 1)
    conns = [await asyncio.open_connection(host, int(port)) for _ in job_ids]
    lat: list[float] = []
    round_max: list[float] = []
    errors: list[str] = []

    async def one(i: int, t0: float) -> None:
        reader, writer = conns[i]
        request = f"GET /v1/jobs/{job_ids[i]} HTTP/1.1\r\nHost: {host}\r\nX-API-Key: {key}\r\n\r\n"
        writer.write(request.encode())
        head = await reader.readuntil(b"\r\n\r\n")
        length = 0
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value)
        await reader.readexactly(length)
        lat.append(time.perf_counter() - t0)
        status = int(head.split(b" ", 2)[1])
        if status != 200:
            errors.append(f"burst status {job_ids[i]}: HTTP {status}")

    for k in range(rounds + 1):
        t0 = time.perf_counter()
        await asyncio.gather(*(one(i, t0) for i in range(len(job_ids))))
        if k:
            round_max.append(max(lat[-len(job_ids) :]))
        if k == 0:  # a warm-up round, not counted: the server's first use of each connection
            lat.clear()
        await asyncio.sleep(0.2)
    for _, writer in conns:
        writer.close()
    return {"lat": lat, "errors": errors, "round_max": round_max}


def submit_queued(url: str, key: str, assembly_id: str, n: int) -> list[str]:
    """``n`` jobs left queued (no worker runs): the status burst's subjects."""
    ids = []
    with httpx.Client(base_url=url, headers={"X-API-Key": key}, timeout=60) as client:
        for i in range(n):
            body = job_body(assembly_id, i)
            r = client.post("/v1/jobs", json=body)
            r.raise_for_status()
            ids.append(str(r.json()["id"]))
    return ids


class BenchReceiver:
    """Webhook receiver on loopback: verifies each signature, records first arrivals."""

    def __init__(self) -> None:
        import threading
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

        from app.webhooks.signing import SignatureError, verify

        self.secret = ""
        self.first: dict[str, tuple[float, dict[str, Any]]] = {}
        self.posts = 0
        self.unsigned = 0
        lock = threading.Lock()
        me = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("content-length", "0")))
                at = time.time()
                headers = {k.lower(): v for k, v in self.headers.items()}
                try:
                    msg_id = verify(me.secret, headers, body)
                    ok = True
                except SignatureError:
                    ok = False
                with lock:
                    me.posts += 1
                    if not ok:
                        me.unsigned += 1
                    elif msg_id not in me.first:
                        me.first[msg_id] = (at, json.loads(body))
                self.send_response(204 if ok else 400)
                self.send_header("content-length", "0")
                self.end_headers()

            def log_message(self, *args: Any) -> None:
                return

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/hook"

    def subscribe(self, url: str, key: str) -> str:
        r = httpx.post(url + "/v1/webhooks", json={"url": self.url}, headers={"X-API-Key": key}, timeout=30)
        r.raise_for_status()
        self.secret = r.json()["secret"]
        return str(r.json()["id"])

    def delays(self) -> list[float]:
        from datetime import datetime

        return [at - datetime.fromisoformat(b["timestamp"]).timestamp() for at, b in self.first.values()]

    def gaps(self) -> int:
        """Events missing by sequence (per job, 1..n without a hole, ending in a final state)."""
        seqs: dict[str, list[int]] = {}
        ends: set[str] = set()
        for _, b in self.first.values():
            seqs.setdefault(b["data"]["job_id"], []).append(int(b["data"]["sequence"]))
            if b["type"] in ("job.succeeded", "job.failed", "job.cancelled"):
                ends.add(b["data"]["job_id"])
        holes = sum(max(s) - len(set(s)) for s in seqs.values())
        return holes + sum(1 for j in seqs if j not in ends)

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def wait_outbox(stack: Stack | None, receiver: BenchReceiver, timeout: float = 120) -> dict[str, str]:
    """Wait until every outbox delivery is received (or ``timeout``); returns the outbox."""
    deadline = time.monotonic() + timeout
    outbox: dict[str, str] = {}
    while time.monotonic() < deadline:
        if stack is None:
            time.sleep(5)  # no database to read: a short grace period
            return {}
        outbox = stack.outbox_ids()
        if outbox and set(outbox) <= set(receiver.first):
            return outbox
        time.sleep(0.5)
    return outbox


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values) * 1000.0, q)) if values else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=900.0, help="give up polling after this many seconds")
    ap.add_argument("--url", help="use this running server instead of starting one")
    ap.add_argument("--api-key", help="API key for --url")
    ap.add_argument("--api-processes", type=int, default=1, help="server processes of the started API")
    ap.add_argument("--burst", type=int, default=200, help="status requests in flight at once")
    ap.add_argument(
        "--server",
        choices=["granian", "uvicorn"],
        default="granian",
        help="granian: `disasm api` as deployed; uvicorn: the same app under uvicorn, for comparison",
    )
    ap.add_argument("--status-only", action="store_true", help="only the idle status burst")
    ap.add_argument("--no-webhooks", action="store_true", help="no webhook subscription and row")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="disasm-bench-") as tmp:
        workdir = Path(tmp)
        workers = 0 if args.status_only else args.workers
        stack = None if args.url else Stack(workdir, workers, args.api_processes, args.server)
        try:
            url = args.url or stack.url  # type: ignore[union-attr]
            key = args.api_key or stack.api_key  # type: ignore[union-attr]
            assembly_id = upload_fig3(url, key, workdir)
            receiver = None if args.status_only or args.no_webhooks else BenchReceiver()
            if receiver is not None:
                receiver.subscribe(url, key)
            outbox: dict[str, str] = {}
            if args.status_only:
                burst_ids = submit_queued(url, key, assembly_id, args.burst)
                res = None
            else:
                res = asyncio.run(run(url, key, assembly_id, args.jobs, args.timeout))
                burst_ids = (res["job_ids"] * args.burst)[: args.burst]
                if receiver is not None:
                    outbox = wait_outbox(stack, receiver)
            # uvloop for the measuring client too: the default loop's own time per request
            # would be counted in every latency
            burst = uvloop.run(status_burst(url, key, burst_ids))
            integrity = stack.integrity(res["job_ids"]) if stack and res else {}
        finally:
            if stack is not None:
                stack.close()

    load = os.getloadavg()
    burst_rows = [
        (f"idle: {args.burst} status requests at once, x10", len(burst["lat"])),
        ("idle burst: failed requests", len(burst["errors"])),
        ("idle burst: status p50 ms", round(pct(burst["lat"], 50), 1)),
        ("idle burst: status p99 ms", round(pct(burst["lat"], 99), 1)),
        ("idle burst: slowest answer per round ms", " ".join(f"{1000 * m:.0f}" for m in burst["round_max"])),
        ("api processes", f"{args.api_processes} ({args.server})"),
        ("load average (1, 5 min)", f"{load[0]:.2f}, {load[1]:.2f}"),
    ]
    if res is None:
        print(f"disasm service benchmark, status burst only ({os.cpu_count()} cores)")
        width = max(len(k) for k, _ in burst_rows)
        for k, v in burst_rows:
            print(f"  {k:<{width}}  {v}")
        if burst["errors"]:
            print("errors:", json.dumps(burst["errors"][:10]))
        return

    succeeded = sum(1 for s in res["final"].values() if s == "succeeded")
    rows = [
        ("jobs submitted (concurrently)", args.jobs),
        ("distinct job ids", len(set(res["job_ids"]))),
        ("failed requests", len(res["errors"])),
        ("jobs succeeded", succeeded),
        ("jobs not finished (lost?)", len(res["pending"])),
        ("jobs failed/cancelled", len(res["final"]) - succeeded),
        ("submit p50 ms", round(pct(res["submit_lat"], 50), 1)),
        ("submit p99 ms", round(pct(res["submit_lat"], 99), 1)),
        ("status p50 ms, one client", round(pct(res["seq_lat"], 50), 1)),
        ("status p99 ms, one client", round(pct(res["seq_lat"], 99), 1)),
        ("status calls (polling all jobs)", len(res["status_lat"])),
        ("status p50 ms, polling all", round(pct(res["status_lat"], 50), 1)),
        ("status p99 ms, polling all", round(pct(res["status_lat"], 99), 1)),
        ("all submissions took s", round(res["submit_s"], 2)),
        ("first submit -> last job done s", round(res["total_s"], 1)),
        ("jobs per minute", round(60.0 * succeeded / res["total_s"], 1) if res["total_s"] else 0),
        *integrity.items(),
        *webhook_rows(receiver, outbox),
        *burst_rows,
    ]
    width = max(len(k) for k, _ in rows)
    print(f"disasm service benchmark ({args.workers} workers, {os.cpu_count()} cores)")
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    if res["errors"] or burst["errors"]:
        print("errors:", json.dumps((res["errors"] + burst["errors"])[:10]))


def webhook_rows(receiver: BenchReceiver | None, outbox: dict[str, str]) -> list[tuple[str, Any]]:
    if receiver is None:
        return []
    receiver.close()
    delays = receiver.delays()
    lost = len(set(outbox) - set(receiver.first)) + receiver.gaps()
    return [
        ("webhook events received (distinct webhook-id)", len(receiver.first)),
        ("webhook events in the outbox", len(outbox) if outbox else "n/a (--url)"),
        ("webhook events lost", lost),
        (
            "webhook posts unsigned / duplicated",
            f"{receiver.unsigned} / {receiver.posts - len(receiver.first)}",
        ),
        ("webhook delay p50 ms (state change -> received)", round(pct(delays, 50), 1)),
        ("webhook delay p99 ms", round(pct(delays, 99), 1)),
    ]


if __name__ == "__main__":
    main()
