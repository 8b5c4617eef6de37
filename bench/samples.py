"""Benchmark of the sample generator: time to build each product and to self-check it.

Run: ``python bench/samples.py``. Prints one row per product: parts, fastener share,
extent, peeling rounds, total build time (geometry + self-check) and the self-check
(:func:`planning_core.samples.verify.plan_rounds`) alone, best of 3.
"""

from __future__ import annotations

import time

import numpy as np

from planning_core.samples import build_product, fig3_product
from planning_core.samples.builder import GeneratedProduct
from planning_core.samples.verify import plan_rounds

CASES: list[tuple[str, int, str]] = [
    ("condenser", 74, "condenser"),
    ("television", 133, "television"),
    ("enclosure-300", 300, "enclosure"),
    ("enclosure-600", 600, "enclosure"),
    ("enclosure-1000", 1000, "enclosure"),
]


def _best(fn, repeats: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _row(label: str, product: GeneratedProduct, t_build: float) -> str:
    a = product.assembly
    t_check, _ = _best(lambda: plan_rounds(product))
    ext = (a.bounds[1] - a.bounds[0]) * 1000
    share = float(np.mean([p.is_fastener for p in a.parts]))
    faces = sum(len(p.mesh.faces) for p in a.parts)
    complete = len(product.removal_plan) == len(a) - 1
    return (
        f"{label:<16}{len(a):>6}{share:>8.0%}{faces:>9}  {ext[0]:>4.0f}x{ext[1]:>4.0f}x{ext[2]:>4.0f}"
        f"{max(product.removal_rounds) + 1:>8}{'yes' if complete else 'NO':>6}"
        f"{t_build:>10.3f}{t_check:>10.3f}"
    )


def main() -> None:
    print(f"{'product':<16}{'parts':>6}{'fasten':>8}{'faces':>9}  {'extent mm':>14}{'rounds':>8}{'plan':>6}"
          f"{'build s':>10}{'check s':>10}")  # fmt: skip
    t, p = _best(fig3_product)
    print(_row("fig3", p, t))  # type: ignore[arg-type]
    for label, n, kind in CASES:
        t, p = _best(lambda n=n, kind=kind: build_product(n, 0, kind))
        print(_row(label, p, t))  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
