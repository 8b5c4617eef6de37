"""Sequence-level benchmark: the paper's initialisation comparison and GA figures.

For every shared assembly and generated 74-/133-part products:

* share of *available* initial chromosomes (feasible and stable on their prefix, and the
  prefix maximal: nothing else could come out) for CCC, CC and random, with the mean
  number of parts their prefix removes (paper: CCC 100 %, CC 22 % / 46 %);
* NSGA-III from CCC (and, on the generated products, from CC and random): the
  many-objective score at generation 0 and at the end and its reduction. Score
  **(ours)** = mean over the four objectives of the best value in the population
  (over available individuals; over the least-violating group when none is available),
  lower is better (paper: always below generation 0, mean reduction > 20 %);
* GA evaluations per second (``eval/s``: the run's evaluator calls, prefix-cache hits
  included, over the GA's wall time, so mating and selection count too), time to
  convergence (elapsed time of the last generation that raised the hypervolume by more than
  1e-6), and the time of one reference (numpy) order check. The well-defined figure "full
  order evaluations per CPU second" is ``bench/sequence_eval.py``'s.

Run: ``python bench/sequence.py [--population 100] [--generations 100] [--quick]``.
Timings on a shared 2-core machine are inflated by other jobs.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from planning_core.assembly import load_assembly
from planning_core.samples import generate_product
from planning_core.sequence import SequenceModel, SequenceOptions, initialise, plan_sequence
from planning_core.sequence.feasibility import trace_order
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.sequence.result import SequenceResult
from planning_core.structure import analyze
from planning_core.structure.model import StructureAnalysis

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"  # bundled real CAD
CR10 = {"units": "mm", "up_axis": "-y"}
IKEA = {"units": "m", "up_axis": "+y"}
CASES: list[tuple[str, str, dict[str, str] | None]] = [
    ("step_as1", "step_as1/as1-oc-214.stp", None),
    ("sprinkler", "cr10/Sprinkler_assembly", CR10),
    ("y_limit", "cr10/Y_limit_components", CR10),
    ("controller_box", "cr10/Controller_Box", CR10),
    ("ikea_bench", "ikea/Bench/hemnes_2", IKEA),
    ("ikea_chair", "ikea/Chair/agam", IKEA),
    ("ikea_desk", "ikea/Desk/pahl", IKEA),
    ("ikea_misc", "ikea/Misc/olivblad", IKEA),
    ("ikea_shelf", "ikea/Shelf/laiva", IKEA),
    ("ikea_table", "ikea/Table/lunnarp", IKEA),
]


def score(values: tuple[float, ...]) -> float:
    return float(np.mean(values))


def convergence_time(r: SequenceResult) -> float:
    t, best = 0.0, -1.0
    for h in r.history:
        if h.hypervolume > best + 1e-6:
            best, t = h.hypervolume, h.elapsed_s
    return t


def init_shares(s: StructureAnalysis, count: int, seed: int) -> dict[str, tuple[float, float, float]]:
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    out = {}
    for method in ("ccc", "cc", "random"):
        t0 = time.perf_counter()
        chroms = initialise(model, method, count, np.random.default_rng(seed))
        dt = (time.perf_counter() - t0) / max(count, 1)
        decs = [ev(np.asarray(c)) for c in chroms]
        out[method] = (sum(d.available for d in decs) / count, float(np.mean([d.removed for d in decs])), dt)
    return out


def check_time_us(s: StructureAnalysis, reps: int = 300) -> float:
    model = SequenceModel.build(s)
    order = np.asarray(initialise(model, "ccc", 1, np.random.default_rng(0))[0], dtype=np.int64)
    trace_order(model, order)
    t0 = time.perf_counter()
    for _ in range(reps):
        trace_order(model, order).first_failure()
    return (time.perf_counter() - t0) / reps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--generations", type=int, default=100)
    ap.add_argument("--shared-generations", type=int, default=50)
    ap.add_argument("--baseline-generations", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="population 40, 20 generations, fewer cases")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.quick:
        args.population, args.generations, args.shared_generations, args.baseline_generations = 40, 20, 10, 10

    structures: list[tuple[str, StructureAnalysis, float, bool]] = []
    for name, rel, man in CASES if not args.quick else CASES[:4]:
        t0 = time.perf_counter()
        s = analyze(load_assembly(SHARED / rel, man))
        structures.append((name, s, time.perf_counter() - t0, False))
    for n in (74, 133):
        t0 = time.perf_counter()
        s = analyze(generate_product(n, seed=0))
        structures.append((f"generated_{n}", s, time.perf_counter() - t0, True))

    print(f"# sequence benchmark  population={args.population}  seed={args.seed}  (2 shared cores)")
    print()
    print("## initial chromosomes: share available (mean parts removed by the prefix)")
    hdr = f"{'case':<16}{'parts':>6}{'analyse s':>10}{'CCC':>16}{'CC':>16}{'random':>16}{'CCC ms/chrom':>14}"
    print(hdr)
    print("-" * len(hdr))
    for name, s, ta, _ in structures:
        sh = init_shares(s, args.population, args.seed)
        cells = "".join(f"{f'{sh[m][0]:.0%} ({sh[m][1]:.1f})':>16}" for m in ("ccc", "cc", "random"))
        print(f"{name:<16}{s.n:>6}{ta:>10.1f}{cells}{sh['ccc'][2] * 1e3:>14.1f}")
    print()
    print("## NSGA-III: many-objective score (mean of per-objective bests), gen 0 -> end")
    hdr = (
        f"{'case':<16}{'init':>7}{'gens':>6}{'removed':>9}{'score0':>8}{'end':>8}{'reduct':>8}"
        f"{'HV end':>8}{'avail':>7}{'evals':>7}{'eval/s':>8}{'conv s':>8}{'total s':>9}{'check us':>10}"
    )
    print(hdr)
    print("-" * len(hdr))
    for name, s, _, generated in structures:
        gens = args.generations if generated else args.shared_generations
        inits = ("ccc", "cc", "random") if generated else ("ccc",)
        cu = check_time_us(s)
        for init in inits:
            g = gens if init == "ccc" else args.baseline_generations
            r = plan_sequence(
                s,
                SequenceOptions(init=init, population=args.population, generations=g, seed=args.seed),  # type: ignore[arg-type]
            )
            s0, s1 = score(r.history[0].best), score(r.history[-1].best)
            red = (s0 - s1) / s0 if s0 > 0 else 0.0
            ga_time = max(r.history[-1].elapsed_s, 1e-9)
            print(
                f"{name:<16}{init:>7}{len(r.history) - 1:>6}{len(r.chosen.steps):>5}/{s.n - 1:<3}{s0:>8.3f}"
                f"{s1:>8.3f}{red:>8.1%}{r.history[-1].hypervolume:>8.3f}{r.history[-1].share_feasible:>7.0%}"
                f"{r.evaluations:>7}{r.evaluations / ga_time:>8.0f}{convergence_time(r):>8.1f}"
                f"{r.elapsed_s:>9.1f}{cu:>10.0f}"
            )


if __name__ == "__main__":
    main()
