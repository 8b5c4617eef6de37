"""Benchmark (issue 12): the schedule level's parallel-S3 check (sweeps and their collision test).

Run from the repository root as ``python -m bench.parallel_s3 [--products television,condenser]
[--repeat 3] [--out DIR]`` (``-m`` puts the working directory first on ``sys.path``, so a
worktree times its own code; ``OMP_NUM_THREADS=1`` on a shared machine). For each product it
plans ``sample:NAME`` end to end through the CLI (``disasm plan sample:NAME --seed 0 --out
DIR/NAME``), recording the schedule level's ``_verify_parallel`` call (plan, problem, solver)
and every ``sweeps_collide`` call it makes (which sweeps, the offset, the verdict and the
count of narrow-phase checks). It then replays, ``--repeat`` times each, taking the fastest:

* ``sweeps``: every sweep the check used, built again in fresh ``SweepCache`` objects
  (``time.process_time``);
* ``checks``: every recorded ``sweeps_collide`` call on those sweeps (``time.process_time``);
* ``verify``: the whole ``_verify_parallel`` again (fresh caches, CP-SAT solves included),
  wall clock and process time.

It prints whether the replayed outcomes agree with the recorded ones and a digest of the
(verdict, count) sequence, which two versions of the code that decide the same way share
(compare a before and an after run), and the schedule level's time in the plan. Only
figures: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import planning_core.levels as levels
import planning_core.motion.concurrency as concurrency
from disasm_cli.main import main as cli_main

Call = tuple[tuple[int, int], tuple[int, int], float | None, bool | None, int]
"""(cache id, step) of sweep a and of sweep b, offset (s), verdict, fcl calls."""


class Recorder:
    """Wraps ``_verify_parallel``, ``SweepCache.__getitem__`` and ``sweeps_collide`` during a plan."""

    def __init__(self) -> None:
        self.verify: list[tuple[Any, Any, Any]] = []  # (plan, problem, solve)
        self.caches: list[Any] = []
        self.owner: dict[int, tuple[int, int]] = {}  # id(sweep) -> (cache index, step)
        self.calls: list[Call] = []

    def __enter__(self) -> Recorder:
        self._orig = (levels._verify_parallel, concurrency.SweepCache.__getitem__, concurrency.sweeps_collide)
        verify, getitem, collide = self._orig
        rec = self

        def spy_verify(plan: Any, problem: Any, solve: Any) -> Any:
            rec.verify.append((plan, problem, solve))
            return verify(plan, problem, solve)

        def spy_getitem(cache: Any, step: int) -> Any:
            if not any(c is cache for c in rec.caches):
                rec.caches.append(cache)
            sweep = getitem(cache, step)
            rec.owner[id(sweep)] = (next(i for i, c in enumerate(rec.caches) if c is cache), step)
            return sweep

        def spy_collide(a: Any, b: Any, offset: float | None = None, *args: Any) -> tuple[bool | None, int]:
            hit, calls = collide(a, b, offset, *args)
            rec.calls.append((rec.owner[id(a)], rec.owner[id(b)], offset, hit, calls))
            return hit, calls

        levels._verify_parallel = spy_verify  # type: ignore[assignment]
        concurrency.SweepCache.__getitem__ = spy_getitem  # type: ignore[method-assign]
        concurrency.sweeps_collide = spy_collide  # type: ignore[assignment]
        return self

    def __exit__(self, *exc: object) -> None:
        levels._verify_parallel, concurrency.SweepCache.__getitem__, concurrency.sweeps_collide = self._orig  # type: ignore[method-assign]


def fresh(cache: Any) -> Any:
    """A new, empty SweepCache with the same inputs as ``cache``."""
    assembly, structure, cell, margin = cache._build
    return concurrency.SweepCache(assembly, structure, cache.plan, cell, cache.options, margin)


def replay(rec: Recorder) -> tuple[float, float, list[tuple[bool | None, int]]]:
    """(sweep build s, check s, the (verdict, calls) of every recorded call), process time."""
    caches = [fresh(c) for c in rec.caches]
    t0 = time.process_time()
    sweeps = {key: caches[key[0]][key[1]] for call in rec.calls for key in call[:2]}
    t1 = time.process_time()
    out = [concurrency.sweeps_collide(sweeps[a], sweeps[b], off) for a, b, off, _, _ in rec.calls]
    t2 = time.process_time()
    return t1 - t0, t2 - t1, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--products", default="television,condenser")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=None, help="keep the plans' outputs here (DIR/NAME)")
    args = parser.parse_args()
    out_root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="parallel_s3_"))
    print(f"code {Path(concurrency.__file__).resolve().parents[2]}  load {os.getloadavg()}", flush=True)
    print(
        f"{'product':11s} {'calls':>5s} {'fcl':>7s} {'agree':>5s} {'digest':>12s} "
        f"{'sweeps_s':>8s} {'checks_s':>8s} {'verify_wall':>11s} {'verify_cpu':>10s} {'schedule_s':>10s}"
    )
    for name in [p for p in args.products.split(",") if p]:
        with Recorder() as rec, contextlib.redirect_stdout(io.StringIO()):  # the plan's text
            cli_main(["plan", f"sample:{name}", "--seed", str(args.seed), "--out", str(out_root / name)])
        recorded = [(hit, calls) for _, _, _, hit, calls in rec.calls]
        best_sweeps = best_checks = best_wall = best_cpu = float("inf")
        agree = True
        for _ in range(args.repeat):
            t_sweeps, t_checks, answers = replay(rec)
            agree &= answers == recorded
            best_sweeps, best_checks = min(best_sweeps, t_sweeps), min(best_checks, t_checks)
            for plan, problem, solve in rec.verify:
                w0, c0 = time.perf_counter(), time.process_time()
                levels._verify_parallel(plan, problem, solve)
                best_wall = min(best_wall, time.perf_counter() - w0)
                best_cpu = min(best_cpu, time.process_time() - c0)
        digest = hashlib.sha256(repr(recorded).encode()).hexdigest()[:12]
        schedule_s = rec.verify[0][0].timings.get("schedule", float("nan")) if rec.verify else float("nan")
        print(
            f"{name:11s} {len(recorded):5d} {sum(c for _, c in recorded):7d} {'yes' if agree else 'NO':>5s} "
            f"{digest:>12s} {best_sweeps:8.2f} {best_checks:8.2f} {best_wall:11.2f} {best_cpu:10.2f} "
            f"{schedule_s:10.2f}",
            flush=True,
        )
    print(f"outputs in {out_root}; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
