"""The paper's table over seeds: with and without the rotary stage, like for like.

Runs ``disasm compare PRODUCT --cell CELL --seed S --json`` for every product and seed (one
process each, ``--jobs`` at a time) into ``--out`` (a run already there is reused), then prints
per run and per product (mean and worst over the seeds): makespan, tool changes (all, and
those at the station), pose adjustments and planned removals without / with the stage over
the removals both runs plan, and the cuts. Figures go into ``bench/RESULTS.md`` by hand.

Run: ``python bench/stage_table.py --products sample:condenser sample:television --seeds 0 1 2 3 4
--cell paper --out /tmp/stage-table [--jobs 2] [--manifest FILE] [--options FILE]`` (a run's
file name carries the options file's stem).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any


def _run(product: str, seed: int, cell: str, out: Path, manifest: Path | None, options: Path | None) -> Path:
    tag = "" if options is None else f"_{options.stem}"
    path = out / f"{product.replace(':', '_').replace('/', '_')}_{cell}{tag}_s{seed}.json"
    if path.exists() and path.stat().st_size > 0:
        return path
    cmd = [sys.executable, "-m", "disasm_cli.main", "compare", product, "--cell", cell, "--seed", str(seed)]
    cmd += ["--json"] + ([] if manifest is None else ["--manifest", str(manifest)])
    cmd += [] if options is None else ["--options", str(options)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    try:  # exit code 1: one of the two plans failed; its figures say how (status, planned)
        json.loads(done.stdout)
    except json.JSONDecodeError:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}") from None
    path.write_text(done.stdout)
    return path


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _s(x: float | None) -> str:
    return "-" if x is None else f"{x:.1f}"


def _row(name: str, seed: int, c: dict[str, Any]) -> str:
    wo, w = c["like_for_like"]["without_stage"], c["like_for_like"]["with_stage"]
    cut = c["cut"]
    return (
        f"| {name} | {seed} | {c['common_removals']} ({c['without_stage']['planned']} / "
        f"{c['with_stage']['planned']}) | {_s(wo['makespan_s'])} → {_s(w['makespan_s'])} | "
        f"{wo['tool_changes']} → {w['tool_changes']} | {wo.get('station_changes')} → "
        f"{w.get('station_changes')} | {w['pose_adjustments']} | {_pct(cut['makespan'])} | "
        f"{_pct(cut['tool_changes'])} | {_pct(cut.get('station_changes'))} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--products", nargs="+", default=["sample:condenser", "sample:television"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--cell", default="paper")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--manifest", type=Path, help="manifest for every product (cr10: units, up axis)")
    ap.add_argument("--options", type=Path, help="planning options JSON for both runs (as disasm --options)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [(p, s) for p in args.products for s in args.seeds]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        paths = list(
            pool.map(lambda r: _run(r[0], r[1], args.cell, args.out, args.manifest, args.options), runs)
        )
    print(
        "| product | seed | common (without / with planned) | makespan s without → with | tool changes "
        "| at the station | pose adj. (with) | makespan cut | tool change cut | station change cut |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    by_product: dict[str, list[dict[str, Any]]] = {}
    for (product, seed), path in zip(runs, paths, strict=True):
        c = json.loads(path.read_text())
        by_product.setdefault(product, []).append(c)
        print(_row(product, seed, c))
    print()
    print("| product | cut | mean | worst |")
    print("|---|---|---|---|")
    for product, cs in by_product.items():
        for key in ("makespan", "tool_changes", "station_changes"):
            vals = [c["cut"].get(key) for c in cs]
            vals = [v for v in vals if v is not None]
            if vals:
                print(f"| {product} | {key} | {_pct(statistics.mean(vals))} | {_pct(min(vals))} |")


if __name__ == "__main__":
    main()
