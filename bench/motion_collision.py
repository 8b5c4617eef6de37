"""Benchmark (issue 12): the arm collision check, reference path vs fast path, on recorded queries.

Run as ``python bench/motion_collision.py`` (``--products condenser,television,cr10/Controller_Box``).
For each product it runs structure -> reachability -> a small NSGA-III -> task allocation ->
motion with the *reference* check, recording every batch the planner asked for (the scene, the
configurations in the order they are decided, the phase flags). It then replays the recorded
batches through both paths and prints the number of batches and configurations, whether every
verdict and every check count agrees, and the process-time of each path (``time.process_time``,
the machine is shared), with the ratio and the checks per second.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from planning_core.assembly import Assembly, load_assembly
from planning_core.cell import Cell, default_cell, product_on_stage
from planning_core.motion import MotionOptions, plan_motions, reachability
from planning_core.motion import scene as scene_mod
from planning_core.samples import condenser_unit, television
from planning_core.structure import analyze

# the same small sequence and task GA as bench/motion.py (run from bench/, as both scripts are)
from motion import small_sequence_and_allocation  # isort: skip

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"

CASES: dict[str, Callable[[], Assembly]] = {
    "condenser": condenser_unit,
    "television": television,
    "cr10/Controller_Box": lambda: load_assembly(
        SHARED / "cr10" / "Controller_Box", manifest={"units": "mm", "up_axis": "-y"}
    ),
}

Record = tuple[Any, np.ndarray, np.ndarray, bool, bool, bool, bool, int]


def record(asm: Assembly, seed: int) -> list[Record]:
    """Plan the product's motions with the reference check, recording every batch."""
    cfg = product_on_stage(default_cell(True), asm.bounds)
    cell = Cell.build(cfg)
    s = analyze(asm)
    out: list[Record] = []
    original = scene_mod.TaskScene._check

    def spy(self: Any, flange: np.ndarray, poses: np.ndarray, c: bool, n: bool, st: bool) -> bool:
        before = self.checks
        ok = original(self, flange, poses, c, n, st)
        out.append((self, flange.copy(), poses.copy(), c, n, st, ok, self.checks - before))
        return ok

    scene_mod.FAST_CHECK = False
    scene_mod.TaskScene._check = spy  # type: ignore[method-assign,assignment]
    try:
        reach = reachability(asm, s, cell, MotionOptions(seed=seed))
        seq, alloc = small_sequence_and_allocation(s, cfg, reach, seed)
        plan_motions(asm, s, seq.chosen.steps, alloc, cell, MotionOptions(seed=seed))
    finally:
        scene_mod.TaskScene._check = original  # type: ignore[method-assign]
        scene_mod.FAST_CHECK = True
    return out


def replay(records: list[Record], fast: bool) -> tuple[float, int, list[tuple[bool, int]]]:
    """(process seconds, configurations decided, per batch (verdict, checks))."""
    answers: list[tuple[bool, int]] = []
    decided = 0
    t0 = time.process_time()
    for sc, flange, poses, c, n, st, _, _ in records:
        before = sc.checks
        check = sc._check_fast if fast else sc._check_reference
        ok = check(flange, poses, c, n, st)
        answers.append((ok, sc.checks - before))
        decided += sc.checks - before
    return time.process_time() - t0, decided, answers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--products", default="condenser,television,cr10/Controller_Box")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(
        f"{'product':22s} {'batches':>8s} {'configs':>8s} {'equal':>6s} "
        f"{'ref_s':>7s} {'fast_s':>7s} {'ratio':>6s} {'ref_c/s':>9s} {'fast_c/s':>9s}"
    )
    for name in [p for p in args.products.split(",") if p]:
        recs = record(CASES[name](), args.seed)
        t_ref, n_ref, a_ref = replay(recs, fast=False)
        t_fast, n_fast, a_fast = replay(recs, fast=True)
        recorded = [(r[6], r[7]) for r in recs]
        equal = a_ref == a_fast == recorded
        print(
            f"{name:22s} {len(recs):8d} {n_ref:8d} {'yes' if equal else 'NO':>6s} "
            f"{t_ref:7.2f} {t_fast:7.2f} {t_ref / max(t_fast, 1e-9):6.2f} "
            f"{n_ref / max(t_ref, 1e-9):9.0f} {n_fast / max(t_fast, 1e-9):9.0f}",
            flush=True,
        )
        if not equal:
            bad = [i for i, (x, y) in enumerate(zip(a_ref, a_fast, strict=True)) if x != y]
            print(f"    {len(bad)} batches differ, first: {bad[:5]}")


if __name__ == "__main__":
    main()
