"""Coverage benchmark (issue 10): share of non-base parts removed with a collision-checked
trajectory, as a new user gets it (``disasm plan PATH --seed 1``: default cell, no manifest).

Run: ``python bench/coverage.py [--only NAME ...] [--json OUT]``. Prints one row per product:
planned / non-base parts, re-fixtures, feedback rounds, makespan, wall and CPU time, and the
parts left with their reasons (``--reasons``). Runs on any checkout of the project, also older
ones without re-fixturing (the "before" column of a before / after comparison in one run:
``git worktree add /tmp/before <commit>`` and run this file from there).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from planning_core.assembly import load_assembly
from planning_core.assembly.model import Assembly
from planning_core.cell import default_cell
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.samples import condenser_unit, television

HERE = Path(__file__).resolve().parent
# the four acceptance products are bundled; more real sets (IKEA) may lie in DISASM_SHARED
BUNDLED = HERE.parent / "examples" / "assemblies"
if not (BUNDLED / "cr10").is_dir():  # an older checkout (before the sets were bundled)
    BUNDLED = HERE.parent / ".." / "shared" / "assemblies"
SHARED = Path(os.environ.get("DISASM_SHARED", BUNDLED)).resolve()

CASES: dict[str, Callable[[], Assembly]] = {
    "step_as1": lambda: load_assembly(BUNDLED / "step_as1" / "as1-oc-214.stp"),
    "cr10/Y_limit_components": lambda: load_assembly(BUNDLED / "cr10" / "Y_limit_components"),
    "cr10/Sprinkler_assembly": lambda: load_assembly(BUNDLED / "cr10" / "Sprinkler_assembly"),
    "cr10/Controller_Box": lambda: load_assembly(BUNDLED / "cr10" / "Controller_Box"),
    # Furniture without fasteners, +Y up, metres: not acceptance products, a check that the
    # planner generalises (nothing was tuned on them).
    **{
        f"ikea/{d.parent.name}/{d.name}": (lambda d=d: load_assembly(d))
        for d in sorted((SHARED / "ikea").glob("*/*"))
        if d.is_dir()
    },
    "condenser-74 (generated)": condenser_unit,
    "television-133 (generated)": television,
}


def planned_parts(p: Any) -> list[int]:
    """Removals with a trajectory, over every fixture pose (older checkouts: the one pose)."""
    if hasattr(p, "planned_parts"):
        return list(p.planned_parts())
    return [] if p.motion is None else [t.part for t in p.motion.tasks if t.planned]


def run_case(name: str, make: Callable[[], Assembly], seed: int, robot_flip: bool = False) -> dict[str, Any]:
    a = make()
    t0, c0 = time.perf_counter(), time.process_time()
    cell = default_cell()
    cell.refixture.robot = robot_flip
    p = plan(a, cell, PlanOptions(seed=seed))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    done = set(p.planned_imported_parts() if hasattr(p, "planned_imported_parts") else planned_parts(p))
    movers = len(a.parts) - 1
    rounds = (
        [len(p.feedback)] + [len(ph.plan.feedback) for ph in p.phases] if hasattr(p, "feedback") else None
    )
    row: dict[str, Any] = {
        "product": name,
        "status": p.status,
        "planned": len(done),
        "parts": movers,
        "share": len(done) / movers if movers else 1.0,
        "refixtures": len(getattr(p, "phases", [])),
        "robot_flips": sum(getattr(ph, "method", "operator") == "robot" for ph in getattr(p, "phases", [])),
        "rounds": rounds,
        "makespan_s": None if p.schedule is None else p.schedule.makespan_s,
        "tool_changes": None if p.schedule is None else p.schedule.tool_changes,
        "wall_s": wall,
        "cpu_s": cpu,
        "timings": {k: round(v, 2) for k, v in p.timings.items()},
    }
    try:
        from planning_core.verify import verify_plan

        row["violations"] = verify_plan(p)
    except ImportError:  # older checkouts: the schedule checker only
        from planning_core.schedule import check_schedule

        row["violations"] = [] if p.schedule is None else check_schedule(p.schedule_problem, p.schedule)
    try:
        from planning_core.document import not_planned_reasons

        row["left"] = {a.parts[i].name: why for i, why in not_planned_reasons(p).items()}
    except ImportError:
        row["left"] = {a.parts[i].name: "" for i in range(len(a.parts)) if i != a.base and i not in done}
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="substrings of product names to run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write the rows as JSON")
    ap.add_argument("--reasons", action="store_true", help="print why each part left stays")
    ap.add_argument("--robot-flip", action="store_true", help="the cell's arms may flip the product")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    rows = []
    print(
        f"{'product':<28}{'planned':>10}{'share':>8}{'refix':>7}{'rounds':>12}{'makespan':>10}{'wall':>8}{'cpu':>8}"
    )
    for name, make in CASES.items():
        if args.only and not any(o in name for o in args.only):
            continue
        r = run_case(name, make, args.seed, args.robot_flip)
        rows.append(r)
        ms = "-" if r["makespan_s"] is None else f"{r['makespan_s']:.1f}"
        print(
            f"{name:<28}{r['planned']:>5}/{r['parts']:<4}{100 * r['share']:>7.0f}%{r['refixtures']:>7}"
            f"{r['rounds']!s:>12}{ms:>10}{r['wall_s']:>8.1f}{r['cpu_s']:>8.1f}",
            flush=True,
        )
        if r["violations"]:
            print(f"    VIOLATIONS: {r['violations'][:5]}")
        if args.reasons:
            for part, why in r["left"].items():
                print(f"    left: {part}: {why[:300]}")
    real = [r for r in rows if "generated" not in r["product"] and not r["product"].startswith("ikea")]
    if real:
        tot, n = sum(r["planned"] for r in real), sum(r["parts"] for r in real)
        print(f"{'real CAD together':<28}{tot:>5}/{n:<4}{100 * tot / n:>7.0f}%")
    ikea = [r for r in rows if r["product"].startswith("ikea")]
    if ikea:
        tot, n = sum(r["planned"] for r in ikea), sum(r["parts"] for r in ikea)
        print(f"{'ikea together':<28}{tot:>5}/{n:<4}{100 * tot / n:>7.0f}%")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
