"""How planning time and memory scale with the product's size (issue 12).

Run: ``python -m bench.scaling [--sizes 74 133 300 600 1000] [--repo DIR ...]``.

Each size is planned end to end by ``disasm plan`` in its own process (so its peak resident
memory is its own), with the CLI of each checkout given by ``--repo`` (default: this one).
Give two checkouts -- this one and a git worktree of the previous commit -- to measure the
before and the after in the same run, interleaved size by size, since on a shared machine only
ratios taken in the same minutes mean anything. Sizes 74 and 133 are the bundled condenser and
television; other sizes are generated enclosures (``disasm generate --parts N``, seed 0).

``--processes 1 2`` plans each size with 1 and with 2 worker processes in every checkout whose
CLI has ``--processes`` (the plans must be equal: ``python -m bench.plan_diff``).

Prints, per size and checkout, the seconds of each level (the plan's own ``timings``), the
process's user CPU and peak RSS, and the removals planned; ``--json FILE`` also writes them.
``--feedback-rounds`` defaults to 0 (one pass of every level: the motion -> sequence feedback
rounds multiply the sequence and motion levels by a product-dependent count, which would hide
how each level scales). Figures go into ``bench/RESULTS.md`` by hand, with the date, the
machine and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]
LEVELS = ("structure", "sequence", "task", "motion", "refixture", "schedule", "total")
BUNDLED = {74: "sample:condenser", 133: "sample:television"}

# Runs the checkout's CLI and reports the process's own peak RSS and CPU (the same call in
# every version of the CLI: ``disasm_cli.main.main(argv)``).
_WRAP = """
import json, os, resource, sys
from disasm_cli.main import main
try:
    rc = main(sys.argv[1:])
finally:
    r = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)  # forked planning workers (--processes)
    with open(os.environ["DISASM_BENCH_USAGE"], "w") as f:
        json.dump({"maxrss_kb": r.ru_maxrss, "user_s": r.ru_utime + c.ru_utime, "sys_s": r.ru_stime}, f)
sys.exit(rc)
"""


def _python(repo: Path) -> str:
    py = repo / ".venv" / "bin" / "python"
    return str(py) if py.exists() else sys.executable


def _product(size: int, work: Path, seed: int) -> str:
    if size in BUNDLED:
        return BUNDLED[size]
    out = work / f"enclosure-{size}"
    if not out.exists():
        cmd = ["generate", "--parts", str(size), "--seed", str(seed), "--out", str(out)]
        subprocess.run(
            [_python(HERE), "-m", "disasm_cli.main", *cmd],
            cwd=HERE,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    return str(out)


def _has_processes(repo: Path) -> bool:
    """Whether ``repo``'s CLI has ``--processes`` (older checkouts plan in one process)."""
    text = (repo / "disasm_cli" / "main.py").read_text()
    return '"--processes"' in text


def run_case(
    repo: Path, product: str, args: argparse.Namespace, work: Path, processes: int | None = None
) -> dict[str, Any]:
    """Plan ``product`` with ``repo``'s CLI; the plan's timings, CPU (with its worker
    processes'), peak RSS (of the main process), coverage."""
    out = Path(tempfile.mkdtemp(dir=work))
    usage = out / "usage.json"
    cmd = [
        _python(repo),
        "-c",
        _WRAP,
        "plan",
        product,
        "--seed",
        str(args.seed),
        "--feedback-rounds",
        str(args.feedback_rounds),
        "--out",
        str(out),
        *([] if processes is None else ["--processes", str(processes)]),
    ]
    env = dict(os.environ, DISASM_BENCH_USAGE=str(usage), OMP_NUM_THREADS="1", PYTHONPATH=str(repo))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {args.timeout:.0f} s"}
    wall = time.perf_counter() - t0
    if not (out / "plan.json").exists():
        return {"error": f"exit {proc.returncode}: {proc.stderr.strip().splitlines()[-1:]}"}
    doc = json.loads((out / "plan.json").read_text())
    use = json.loads(usage.read_text()) if usage.exists() else {}
    cov = doc.get("coverage") or {}
    return {
        "wall_s": round(wall, 1),
        "timings": doc.get("timings", {}),
        "user_s": round(use.get("user_s", float("nan")), 1),
        "maxrss_mb": round(use.get("maxrss_kb", 0) / 1024.0, 0),
        "planned": cov.get("planned"),
        "parts": cov.get("parts"),
        "status": doc.get("status"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[74, 133, 300, 600, 1000])
    ap.add_argument("--repo", type=Path, nargs="+", default=[HERE], help="checkouts to compare")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--feedback-rounds", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per plan")
    ap.add_argument(
        "--processes",
        type=int,
        nargs="+",
        default=[1],
        help="worker process counts to run with each checkout that has --processes (others: once, 1)",
    )
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="disasm-scaling-") as tmp:
        work = Path(tmp)
        for size in args.sizes:
            product = _product(size, work, args.seed)
            for repo in args.repo:  # interleaved: the checkouts of one size in the same minutes
                counts: list[int | None] = list(args.processes) if _has_processes(repo) else [None]
                for n in counts:
                    r = run_case(repo.resolve(), product, args, work, n)
                    r.update(size=size, repo=str(repo), processes=n or 1)
                    rows.append(r)
                    _print_row(r)
    load1 = os.getloadavg()
    print(f"load average at start {load0[0]:.2f} / {load0[1]:.2f}, at end {load1[0]:.2f} / {load1[1]:.2f}")
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(f"largest child peak RSS {peak:.0f} MB")
    if args.json:
        args.json.write_text(json.dumps({"load": [load0, load1], "rows": rows}, indent=1))
    return 0


def _print_row(r: dict[str, Any]) -> None:
    if "error" in r:
        print(f"{r['size']:>5} {r['repo']} x{r['processes']}: {r['error']}", flush=True)
        return
    t = r["timings"]
    levels = " ".join(f"{k} {t.get(k, float('nan')):7.1f}" for k in LEVELS)
    print(
        f"{r['size']:>5} {r['repo']} x{r['processes']}: {levels} | user {r['user_s']:7.1f} s, "
        f"peak {r['maxrss_mb']:6.0f} MB, planned {r['planned']}/{r['parts']} ({r['status']})",
        flush=True,
    )


if __name__ == "__main__":
    raise SystemExit(main())
