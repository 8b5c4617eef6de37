"""GA best vs exact optimum, per objective, over seeds (issue: within 5 % of the oracle).

For the Fig. 3 example and the small shared assemblies (step_as1, Sprinkler): the exact
optimum of each objective (:func:`planning_core.sequence.exact_optimum`, over maximal
plans) and, for each seed, the best value of that objective on the GA's final front,
with the gap in percent ((GA - exact) / exact; absolute when the optimum is 0). Also
the same with the final local search off (``polish_evaluations=0``), to show what the
memetic step contributes, and the wall time of each run.

Run: ``python bench/sequence_exact.py [--seeds 10] [--population 100] [--generations 100]``.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from planning_core.assembly import load_assembly
from planning_core.samples import fig3_example
from planning_core.sequence import SequenceOptions, exact_optimum, plan_sequence
from planning_core.sequence.exact import OBJECTIVES
from planning_core.structure import analyze
from planning_core.structure.model import StructureAnalysis

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"  # bundled real CAD
CASES: dict[str, tuple[str, dict[str, str] | None] | None] = {
    "fig3": None,
    "step_as1": ("step_as1/as1-oc-214.stp", None),
    "sprinkler": ("cr10/Sprinkler_assembly", {"units": "mm", "up_axis": "-y"}),
}


def structure_of(name: str) -> StructureAnalysis:
    case = CASES[name]
    if case is None:
        return analyze(fig3_example())
    rel, manifest = case
    return analyze(load_assembly(SHARED / rel, manifest))


def gap(got: float, opt: float) -> float:
    return 100.0 * ((got - opt) / opt if opt > 1e-12 else got - opt)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--generations", type=int, default=100)
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--no-baseline", action="store_true", help="skip the runs without local search")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    for name in args.cases:
        s = structure_of(name)
        optima = {}
        for o in OBJECTIVES:
            t = time.perf_counter()
            optima[o] = exact_optimum(s, o)[0]
            print(f"{name}: exact {o} = {optima[o]:.5f} ({time.perf_counter() - t:.1f} s)", flush=True)
        variants = [("GA + local search", None)] + ([] if args.no_baseline else [("GA only", 0)])
        for label, polish in variants:
            gaps = np.zeros((args.seeds, len(OBJECTIVES)))
            times = []
            for seed in range(args.seeds):
                opts = SequenceOptions(
                    population=args.population,
                    generations=args.generations,
                    seed=seed,
                    polish_evaluations=polish,
                )
                t = time.perf_counter()
                r = plan_sequence(s, opts)
                times.append(time.perf_counter() - t)
                best = np.array([c.objectives.as_tuple() for c in r.front]).min(axis=0)
                gaps[seed] = [gap(best[k], optima[o]) for k, o in enumerate(OBJECTIVES)]
            cells = "  ".join(
                f"{o[:5]} max {gaps[:, k].max():+5.1f}% mean {gaps[:, k].mean():+5.2f}%"
                for k, o in enumerate(OBJECTIVES)
            )
            within = int((gaps.max(axis=1) <= 5.0 + 1e-9).sum())
            print(
                f"{name:<10} {label:<18} {args.population}x{args.generations} "
                f"{args.seeds} seeds: {cells}  all within 5 %: {within}/{args.seeds}  "
                f"{np.mean(times):.1f} s/run",
                flush=True,
            )


if __name__ == "__main__":
    main()
