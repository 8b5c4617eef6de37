"""Benchmark: import + structural analysis of every shared assembly and generated products.

Run as ``python bench/structure.py`` (``--with-600`` adds the 600-part product). Prints one row per
product: parts, import wall time, analysis wall and CPU time, the per-stage breakdown
(``StructureAnalysis.timings``), relation counts, and how many non-base parts a greedy
peeling removes (out-of-bbox model and, for the shared CAD, the local-escape model).
Wall times on a shared machine are inflated; CPU time is the better figure there.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from planning_core.assembly import Assembly, load_assembly
from planning_core.samples import generate_product
from planning_core.structure import StructureOptions, analyze, greedy_peel

SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"  # bundled real CAD
CR10 = {"units": "mm", "up_axis": "-y"}
STAGES = ("prepare", "contact", "connection", "blocking", "constraints")


def _cr10(name: str) -> Callable[[], Assembly]:
    return lambda: load_assembly(SHARED / "cr10" / name, manifest=CR10)


def _generated(n: int) -> Callable[[], Assembly]:
    return lambda: generate_product(n, seed=0)


def _cases(include_600: bool) -> list[tuple[str, Callable[[], Assembly], bool]]:
    cases: list[tuple[str, Callable[[], Assembly], bool]] = [
        ("step_as1", lambda: load_assembly(SHARED / "step_as1" / "as1-oc-214.stp"), True),
    ]
    for name in ("Y_limit_components", "Sprinkler_assembly", "Controller_Box"):
        cases.append((f"cr10/{name}", _cr10(name), True))
    for n in [74, 133, 300] + ([600] if include_600 else []):
        cases.append((f"generated-{n}", _generated(n), False))
    return cases


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--with-600", action="store_true", help="also the 600-part product")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    header = (
        f"{'product':28s} {'parts':>5s} {'import':>7s} {'wall':>6s} {'cpu':>6s} "
        + " ".join(f"{s[:7]:>7s}" for s in STAGES)
        + f" {'contact':>7s} {'conn':>5s} {'edges':>5s} {'peel':>9s} {'local':>5s}"
    )
    print(header)
    print("-" * len(header))
    for label, load, shared in _cases(args.with_600):
        t0 = time.perf_counter()
        asm = load()
        t_import = time.perf_counter() - t0
        w0, c0 = time.perf_counter(), time.process_time()
        s = analyze(asm)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        peeled = len(greedy_peel(s.blocking, s.connection, s.is_fastener, s.base))
        local = ""
        if shared:
            loc = analyze(asm, StructureOptions(escape_factor=1.0))
            local = str(len(greedy_peel(loc.blocking, loc.connection, loc.is_fastener, loc.base)))
        print(
            f"{label:28s} {s.n:5d} {t_import:7.2f} {wall:6.2f} {cpu:6.2f} "
            + " ".join(f"{s.timings.get(k, 0.0):7.2f}" for k in STAGES)
            + f" {int(np.triu(s.contact, 1).sum()):7d} {int(s.connection.sum()):5d}"
            + f" {len(s.constraint_edges):5d} {peeled:4d}/{s.n - 1:<4d} {local:>5s}"
        )


if __name__ == "__main__":
    main()
