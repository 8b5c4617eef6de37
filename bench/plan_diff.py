"""Are two plans the same plan? Compares the ``plan.json`` and ``schedule.json`` of two output
directories of ``disasm plan``, leaving out what measures the run rather than the plan
(timings, CPU and wall seconds, the library versions).

Run: ``python -m bench.plan_diff DIR_A DIR_B``. Prints each difference (its JSON path and both
values) and exits 1 when there is any: a speed change that claims "same plans" is checked so.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

# keys whose values are measurements of the run, not part of the plan
RUN_KEYS = frozenset(
    {
        "timings",
        "timings_s",
        "versions",
        "elapsed_s",
        "planning_time_s",
        "planning_time_per_task_s",
        "planning_cpu_s",
        "solve_time_s",
    }
)


def strip(x: Any) -> Any:
    """``x`` without the run's measurements (recursively)."""
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in RUN_KEYS}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Every place where ``a`` and ``b`` differ, as 'path: a != b'."""
    if type(a) is not type(b):
        return [f"{path}: {type(a).__name__} != {type(b).__name__}"]
    if isinstance(a, dict):
        out: list[str] = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'the second' if k in b else 'the first'}")
            else:
                out += differences(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items != {len(b)}"]
        return [
            d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{path}[{i}]")
        ]
    return [] if a == b else [f"{path}: {str(a)[:80]} != {str(b)[:80]}"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("first", type=Path)
    ap.add_argument("second", type=Path)
    args = ap.parse_args(argv)
    total = 0
    for name in ("plan.json", "schedule.json"):
        a = strip(json.loads((args.first / name).read_text()))
        b = strip(json.loads((args.second / name).read_text()))
        found = differences(a, b, name)
        for d in found[:50]:
            print(d)
        print(f"{name}: {'equal' if not found else f'{len(found)} differences'}")
        total += len(found)
    return 1 if total else 0


if __name__ == "__main__":
    raise SystemExit(main())
