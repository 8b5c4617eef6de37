"""Benchmark: the fast arm collision check's pre-test, numpy vs compiled, on recorded queries.

Run as ``python bench/motion_check.py`` (``--products condenser,television``, ``--repeat 3``).
For each product it records every batch the motion level asks for (as ``bench/motion_collision.py``
does: the reference check, the scene, the configurations in the order they are decided), then
replays them through :meth:`TaskScene._check_fast` with the numpy pre-test
(:mod:`planning_core.motion.scene_fast`) and with the compiled one
(:mod:`planning_core.motion.scene_kernels`), alternately ``--repeat`` times, and through the
reference path. Batches of one configuration (``TaskScene.valid``) are timed apart: they show
whether the fast path pays for a single configuration (``FAST_MIN_BATCH``). Prints the process
seconds (``time.process_time``: the machine is shared) of each path, the checks per second and
whether every verdict and every check count equals the recorded one.
"""

from __future__ import annotations

import argparse
import logging
import os
import time

from planning_core.motion import scene as scene_mod

# the recorder of bench/motion_collision.py (run from bench/, as both scripts are)
from motion_collision import CASES, Record, record  # isort: skip


def replay(records: list[Record], path: str) -> tuple[float, int, list[tuple[bool, int]]]:
    """(process seconds, configurations decided, per batch (verdict, checks)) of one path:
    ``reference``, ``numpy`` (fast path, numpy pre-test) or ``kernel`` (fast path, compiled)."""
    answers: list[tuple[bool, int]] = []
    decided = 0
    scene_mod.KERNEL_PRETEST = path == "kernel"
    try:
        t0 = time.process_time()
        for sc, flange, poses, c, n, st, _, _ in records:
            before = sc.checks
            check = sc._check_reference if path == "reference" else sc._check_fast
            ok = check(flange, poses, c, n, st)
            answers.append((ok, sc.checks - before))
            decided += sc.checks - before
        return time.process_time() - t0, decided, answers
    finally:
        scene_mod.KERNEL_PRETEST = True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--products", default="condenser,television")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(
        f"{'product':12s} {'batches':>8s} {'configs':>8s} {'path':>9s} {'equal':>6s} "
        f"{'cpu_s':>7s} {'checks/s':>9s} {'vs numpy':>9s}"
    )
    for name in [p for p in args.products.split(",") if p]:
        recs = record(CASES[name](), args.seed)
        recorded = [(r[6], r[7]) for r in recs]
        for label, subset in (
            ("batches", [r for r in recs if len(r[1]) > 1]),
            ("single", [r for r in recs if len(r[1]) == 1]),
        ):
            want = [(r[6], r[7]) for r in subset]
            times: dict[str, float] = {"reference": 0.0, "numpy": 0.0, "kernel": 0.0}
            equal = {p: True for p in times}
            decided = 0
            replay(subset[:50], "kernel")  # loads (or compiles) the kernel before timing
            for _ in range(args.repeat):
                for p in ("numpy", "kernel", "reference"):
                    t, decided, answers = replay(subset, p)
                    times[p] += t
                    equal[p] &= answers == want
            for p, t in times.items():
                print(
                    f"{name:12s} {len(subset):8d} {decided:8d} {p + ' ' + label[0]:>9s} "
                    f"{'yes' if equal[p] else 'NO':>6s} {t / args.repeat:7.3f} "
                    f"{decided * args.repeat / max(t, 1e-9):9.0f} {times['numpy'] / max(t, 1e-9):9.2f}",
                    flush=True,
                )
        assert len(recorded) == len(recs)


if __name__ == "__main__":
    main()
