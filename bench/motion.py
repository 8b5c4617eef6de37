"""Benchmark: the motion level on shared CAD and generated products, with / without the stage.

Run as ``python bench/motion.py`` (``--products generated-74,cr10/Y_limit_components`` to pick;
``--no-133`` to skip the largest). For each product and cell variant (default cell with the
rotary stage, and without it) it runs structure -> sequence (small NSGA-III) -> task ->
reachability -> motion and prints one row: parts, steps, reachability time, motion time,
planning time per task (median, p95, wall), planned share, success rates of IK / grasp sampling /
paths, stage offsets used, tool changes and pose adjustments; then the most frequent failure
reasons. The shared CAD keeps its own coordinates: each product is placed as ``plan()``
does (footprint centred on the stage axis, standing on the fixture). Wall times on a
shared machine are inflated: the CPU-second columns (process time) are the better figure.
"""

from __future__ import annotations

import argparse
import collections
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planning_core.assembly import Assembly, load_assembly
from planning_core.cell import Cell, default_cell, product_on_stage
from planning_core.motion import MotionOptions, plan_motions, reachability
from planning_core.samples import generate_product
from planning_core.sequence import SequenceOptions, plan_sequence
from planning_core.structure import analyze
from planning_core.task import TaskOptions, make_allocation_evaluator, optimise_allocation
from planning_core.task.objectives import TaskContext

if TYPE_CHECKING:
    from planning_core.cell.config import CellConfig
    from planning_core.motion.reach import Reachability
    from planning_core.sequence import SequenceResult
    from planning_core.structure.model import StructureAnalysis
    from planning_core.task import Allocation

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"  # bundled real CAD
CR10 = {"units": "mm", "up_axis": "-y"}


def _cases() -> dict[str, Callable[[], Assembly]]:
    cases: dict[str, Callable[[], Assembly]] = {
        "step_as1": lambda: load_assembly(SHARED / "step_as1" / "as1-oc-214.stp"),
    }
    for name in ("Y_limit_components", "Sprinkler_assembly", "Controller_Box"):
        cases[f"cr10/{name}"] = lambda name=name: load_assembly(SHARED / "cr10" / name, manifest=CR10)  # type: ignore[misc]
    cases["generated-74"] = lambda: generate_product(74, seed=0)
    cases["generated-133"] = lambda: generate_product(133, seed=0)
    return cases


def small_sequence_and_allocation(
    s: StructureAnalysis, cfg: CellConfig, reach: Reachability, seed: int
) -> tuple[SequenceResult, Allocation]:
    """The motion benchmarks' input: the order of a small NSGA-III (population 24, 12
    generations, greedy arm assignment in the loop) and its arms from a small task GA."""
    initial = [cfg.tool(a.initial_tool).kind if a.initial_tool else None for a in cfg.arms]
    evaluator = make_allocation_evaluator(
        part_tools=s.tools,
        centroids=s.centroids,
        reachable=reach.matrix,
        n_arms=len(cfg.arms),
        initial_tools=initial,
        method="greedy",
    )
    seq = plan_sequence(
        s,
        SequenceOptions(population=24, generations=12, seed=seed),
        allocation=evaluator,
        reachable=reach.matrix,
        n_arms=len(cfg.arms),
    )
    order = seq.chosen.order
    ctx = TaskContext.build(
        order, s.tools, s.centroids, reachable=reach.matrix, n_arms=len(cfg.arms), initial_tools=initial
    )
    alloc = optimise_allocation(
        ctx, TaskOptions(population=24, generations=12, seed=seed), tools_by_step=[s.tools[p] for p in order]
    )
    return seq, alloc


def run(label: str, asm: Assembly, stage: bool, seed: int) -> tuple[str, list[str]]:
    # centred on the stage axis, standing on the fixture, as plan() does
    cfg = product_on_stage(default_cell(stage), asm.bounds)
    cell = Cell.build(cfg)
    s = analyze(asm)
    t0, c0 = time.perf_counter(), time.process_time()
    reach = reachability(asm, s, cell, MotionOptions(seed=seed))
    t_reach, cpu_reach = time.perf_counter() - t0, time.process_time() - c0
    seq, alloc = small_sequence_and_allocation(s, cfg, reach, seed)
    t0 = time.perf_counter()
    m = plan_motions(asm, s, seq.chosen.steps, alloc, cell, MotionOptions(seed=seed))
    t_motion = time.perf_counter() - t0
    cpu_motion = m.stats["planning_cpu_s"]
    st = m.stats
    times = np.array([t.planning_time_s for t in m.tasks]) if m.tasks else np.zeros(1)

    def rate(key: str) -> str:
        a, ok = st[key]["attempts"], st[key]["success"]
        return f"{100 * ok / a:5.1f}%" if a else "    -"

    n_steps = len(m.tasks)
    row = (
        f"{label:26s} {'yes' if stage else 'no':>5s} {s.n:5d} {n_steps:5d} {int(reach.matrix.sum()):5d} "
        f"{t_reach:7.1f} {cpu_reach:6.1f} {t_motion:7.1f} {cpu_motion:6.1f} "
        f"{np.median(times):6.2f} {np.percentile(times, 95):6.2f} "
        f"{st['planned']:4d}/{n_steps:<4d} {rate('ik')} {rate('grasps')} {rate('paths')} "
        f"{len(st['offsets_used']):4d} {st['tool_changes']:4d} {st['pose_adjustments']:4d}"
    )
    reasons = collections.Counter(_reason_kind(t.reason) for t in m.tasks if t.reason)
    return row, [f"    {n:3d} x {r}" for r, n in reasons.most_common(4)]


def _reason_kind(reason: str) -> str:
    """The last failure of a reason chain, without angles / millimetres."""
    last = reason.split(";")[-1].strip()
    return last.split(": ", 1)[-1][:90] if ": " in last else last[:90]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--products", default="", help="comma-separated subset of the case names")
    parser.add_argument("--no-133", action="store_true", help="skip the 133-part product")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    cases = _cases()
    names = [n for n in (args.products.split(",") if args.products else cases) if n]
    if args.no_133:
        names = [n for n in names if n != "generated-133"]
    header = (
        f"{'product':26s} {'stage':>5s} {'parts':>5s} {'steps':>5s} {'reach':>5s} {'reach_s':>7s} "
        f"{'cpu_s':>6s} {'motion_s':>7s} {'cpu_s':>6s} {'med_s':>6s} {'p95_s':>6s} {'planned':>9s} "
        f"{'IK':>6s} {'grasp':>6s} "
        f"{'path':>6s} {'offs':>4s} {'tchg':>4s} {'padj':>4s}"
    )
    print(header)
    print("-" * len(header))
    for name in names:
        for stage in (True, False):
            asm = cases[name]()
            row, reasons = run(name, asm, stage, args.seed)
            print(row, flush=True)
            for r in reasons:
                print(r, flush=True)


if __name__ == "__main__":
    main()
