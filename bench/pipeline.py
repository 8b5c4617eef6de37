"""End-to-end benchmark: the paper's table (makespan and tool changes without / with the
rotary stage), CP status and solve time, time per level.

Run: ``python bench/pipeline.py [--quick] [--only NAME ...]``. Prints a table and saves
Gantt charts and convergence plots under ``bench/figures/``. Figures go into
``bench/RESULTS.md`` by hand, with the date and the machine.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from planning_core.assembly import load_assembly
from planning_core.assembly.model import Assembly
from planning_core.cell import default_cell
from planning_core.options import PlanOptions
from planning_core.pipeline import Plan, plan
from planning_core.samples import condenser_unit, television

HERE = Path(__file__).resolve().parent
SHARED = Path(__file__).resolve().parents[1] / "examples" / "assemblies"  # bundled real CAD
FIG = HERE / "figures"
CR10 = {"units": "mm", "up_axis": "-y"}

CASES: dict[str, Callable[[], Assembly]] = {
    "condenser-74 (generated)": condenser_unit,
    "television-133 (generated)": television,
    "step_as1": lambda: load_assembly(SHARED / "step_as1" / "as1-oc-214.stp"),
    "cr10/Controller_Box": lambda: load_assembly(SHARED / "cr10" / "Controller_Box", manifest=CR10),
    "cr10/Sprinkler_assembly": lambda: load_assembly(SHARED / "cr10" / "Sprinkler_assembly", manifest=CR10),
}


def _convergence(p: Plan, path: Path) -> None:
    if p.sequence is None or not p.sequence.history:
        return
    h = p.sequence.history
    gens = [x.generation for x in h]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    names = ["difficulty", "efficiency", "priority", "allocation"]
    for i, name in enumerate(names):
        ax[0].plot(gens, [x.best[i] for x in h], label=f"best {name}")
    ax[0].set_xlabel("generation")
    ax[0].set_ylabel("normalised objective")
    ax[0].legend(fontsize=7)
    ax[1].plot(gens, [x.hypervolume for x in h], label="hypervolume")
    ax[1].plot(gens, [x.share_feasible for x in h], label="share feasible")
    ax[1].set_xlabel("generation")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_case(name: str, make: Callable[[], Assembly], opts: PlanOptions) -> list[dict[str, Any]]:
    from planning_core.schedule import render_gantt

    rows = []
    slug = name.split(" ")[0].replace("/", "_")
    for stage in (False, True):
        assembly = make()
        o = opts.model_copy(deep=True)
        o.rotary_stage = stage
        t0 = time.perf_counter()
        p = plan(assembly, default_cell(rotary_stage=stage), o)
        wall = time.perf_counter() - t0
        sc = p.schedule
        row = {
            "case": name,
            "stage": "with" if stage else "without",
            "parts": len(assembly.parts),
            "removed": len(p.sequence.chosen.steps) if p.sequence else 0,
            # over every fixture pose (the first pose alone undercounts a plan with re-fixtures)
            "planned": len(set(p.planned_imported_parts())) if p.motion else 0,
            "first_pose_planned": sum(t.planned for t in p.motion.tasks) if p.motion else 0,
            "refixtures": len(p.phases),
            "makespan_s": sc.makespan_s if sc else float("nan"),
            "tool_changes": sc.tool_changes if sc else -1,
            "pose_adj": sc.pose_adjustments if sc else -1,
            "cp_status": sc.solver_status if sc else (p.failed_level or "-"),
            "cp_s": sc.solve_time_s if sc else float("nan"),
            "timings": {k: v for k, v in p.timings.items()},
            "wall_s": wall,
            "status": p.status,
        }
        rows.append(row)
        if sc is not None:
            render_gantt(
                sc,
                png_path=FIG / f"gantt_{slug}_{row['stage']}_stage.png",
                title=f"{name}, {row['stage']} stage",
            )
        if stage:
            _convergence(p, FIG / f"convergence_{slug}.png")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small GA budgets (smoke run)")
    ap.add_argument("--only", nargs="*", help="case names (substring match)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    FIG.mkdir(exist_ok=True)
    opts = PlanOptions()
    if args.quick:
        opts.sequence.generations = 10
        opts.sequence.population = 24
        opts.task.generations = 10
        opts.task.population = 16
    rows: list[dict[str, Any]] = []
    for name, make in CASES.items():
        if args.only and not any(s in name for s in args.only):
            continue
        rows += run_case(name, make, opts)
    head = (
        f"{'case':<28}{'stage':>8}{'parts':>6}{'removed':>8}{'planned':>8}{'refix':>6}{'makespan':>10}"
        f"{'tool ch.':>9}{'pose adj':>9}{'CP':>9}{'CP s':>7}  per level [s]"
    )
    print(head)
    for r in rows:
        lv = " ".join(f"{k[:4]}={v:.1f}" for k, v in r["timings"].items())
        print(
            f"{r['case']:<28}{r['stage']:>8}{r['parts']:>6}{r['removed']:>8}{r['planned']:>8}{r['refixtures']:>6}"
            f"{r['makespan_s']:>10.1f}{r['tool_changes']:>9}{r['pose_adj']:>9}{r['cp_status']:>9}"
            f"{r['cp_s']:>7.2f}  {lv}"
        )
    for i in range(0, len(rows) - 1, 2):
        a, b = rows[i], rows[i + 1]
        if a["makespan_s"] == a["makespan_s"] and b["makespan_s"] == b["makespan_s"] and a["makespan_s"] > 0:
            change = 100 * (b["makespan_s"] / a["makespan_s"] - 1)
            per_a = a["makespan_s"] / max(a["planned"], 1)
            per_b = b["makespan_s"] / max(b["planned"], 1)
            print(
                f"{a['case']}: makespan {a['makespan_s']:.1f} -> {b['makespan_s']:.1f} s "
                f"({change:+.0f} %; {per_a:.1f} -> {per_b:.1f} s per planned removal, "
                f"{a['planned']} -> {b['planned']} planned), "
                f"tool changes {a['tool_changes']} -> {b['tool_changes']}"
            )


if __name__ == "__main__":
    main()
