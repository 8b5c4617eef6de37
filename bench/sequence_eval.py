"""Sequence evaluation speed (issue 12): full order evaluations per CPU second.

The figure is defined as follows, so that runs on different trees compare:

* **chromosomes**: the ones a real ``plan_sequence`` run evaluates (seed 0, population 100,
  ``--generations`` generations, CCC initialisation, repair on, no final local search),
  recorded while it runs, together with the un-repaired children the repair operator gets;
* **full order evaluation**: decode one chromosome (feasibility and stability of every
  step up to its first failure), score its prefix (the four objectives, including the
  direction choice and the greedy two-arm allocation of ``default_allocation``, every arm
  reaching every part) and decide whether it is maximal (``available``), with the evaluator's
  prefix cache off (``cache_size=0``), so every call does the whole work;
* **time**: ``time.process_time`` (CPU seconds of this process, one core: nothing here
  runs threads), best of ``--repeats`` passes over the recorded chromosomes, after one
  warm-up call (numba compiles or loads its cache there).

It also prints the repair operator's calls per CPU second on the recorded children and the
CPU time of the recording run itself. Products: the 74-part condenser and the 133-part
television (:mod:`planning_core.samples`). The script only uses the public sequence API, so
the same file runs against an older checkout (``PYTHONPATH=/tmp/seq-before python
bench/sequence_eval.py``) for a before/after in one run.

Run: ``python bench/sequence_eval.py [--generations 15] [--repeats 3] [--limit 3000]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

import planning_core
from planning_core.samples import condenser_unit, television
from planning_core.sequence import SequenceModel, SequenceOptions, nsga3, plan_sequence
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.sequence.repair import PriorityRepair
from planning_core.structure import analyze
from planning_core.structure.model import StructureAnalysis

Chrom = npt.NDArray[np.int64]


def record(s: StructureAnalysis, generations: int) -> tuple[list[Chrom], list[Chrom], float, float]:
    """(evaluated chromosomes, children given to the repair, CPU s, wall s) of a GA run."""
    evaluated: list[Chrom] = []
    children: list[Chrom] = []
    orig_eval = nsga3.SequenceProblem.evaluate
    orig_repair = PriorityRepair.__call__

    def evaluate(self: nsga3.SequenceProblem, genes: Sequence[object]) -> list[nsga3.Member]:
        evaluated.extend(np.asarray(g, dtype=np.int64).copy() for g in genes)
        return orig_eval(self, genes)

    def repair(self: PriorityRepair, child: Chrom, rng: np.random.Generator | None = None) -> Chrom:
        children.append(np.asarray(child, dtype=np.int64).copy())
        return orig_repair(self, child, rng)

    nsga3.SequenceProblem.evaluate = evaluate  # type: ignore[method-assign]
    PriorityRepair.__call__ = repair  # type: ignore[method-assign]
    try:
        c0, w0 = time.process_time(), time.perf_counter()
        plan_sequence(
            s, SequenceOptions(population=100, generations=generations, seed=0, polish_evaluations=0)
        )
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    finally:
        nsga3.SequenceProblem.evaluate = orig_eval  # type: ignore[method-assign]
        PriorityRepair.__call__ = orig_repair  # type: ignore[method-assign]
    return evaluated, children, cpu, wall


def rate(fn: Callable[[Chrom], object], items: list[Chrom], repeats: int) -> float:
    """Calls per CPU second (best of ``repeats`` passes)."""
    fn(items[0])  # warm-up: compile or load the numba cache
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        for x in items:
            fn(x)
        best = min(best, time.process_time() - t0)
    return len(items) / max(best, 1e-9)


def batch_rate(ev: OrderEvaluator, items: list[Chrom], repeats: int) -> float | None:
    """Evaluations per CPU second through the population call, when the tree has one."""
    many = getattr(ev, "evaluate_many", None)
    if many is None:
        return None
    many(items[:2])
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        for i in range(0, len(items), 100):  # one population at a time, as the GA calls it
            many(items[i : i + 100])
        best = min(best, time.process_time() - t0)
    return len(items) / max(best, 1e-9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--generations", type=int, default=15)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--limit", type=int, default=3000, help="chromosomes timed per product")
    args = ap.parse_args()
    print(f"# sequence evaluation speed  tree={planning_core.__file__.rsplit('/', 2)[0]}")
    print(f"# load average {' '.join(f'{x:.2f}' for x in __import__('os').getloadavg())}")
    hdr = (
        f"{'product':<12}{'parts':>6}{'chroms':>8}{'eval/s':>10}{'batch/s':>10}{'repair/s':>10}"
        f"{'GA cpu s':>10}{'GA wall s':>10}"
    )
    print(hdr)
    print("-" * len(hdr))
    for name, make in (("condenser", condenser_unit), ("television", television)):
        s = analyze(make())
        evaluated, children, cpu, wall = record(s, args.generations)
        rng = np.random.default_rng(0)
        pick = rng.permutation(len(evaluated))[: args.limit]
        items = [evaluated[i] for i in sorted(pick)]
        kids = children[: args.limit]
        model = SequenceModel.build(s)
        ev = OrderEvaluator(model, default_allocation(model, None, 2), cache_size=0)
        r_eval = rate(ev, items, args.repeats)
        r_batch = batch_rate(ev, items, args.repeats)
        r_rep = rate(PriorityRepair(model), kids, args.repeats)
        batch = f"{r_batch:>10.0f}" if r_batch is not None else f"{'-':>10}"
        print(
            f"{name:<12}{s.n:>6}{len(items):>8}{r_eval:>10.0f}{batch}{r_rep:>10.0f}{cpu:>10.1f}{wall:>10.1f}"
        )


if __name__ == "__main__":
    main()
