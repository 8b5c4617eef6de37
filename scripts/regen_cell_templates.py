"""Regenerate the shipped cell templates (``planning_core/cell/data/default_cell*.yaml``) from
``planning_core.cell.defaults`` after changing the default cell; their comment header is kept.

Run: ``python scripts/regen_cell_templates.py`` (``--check`` only reports whether they agree;
``tests/cell/test_cell_defaults.py`` checks the same)."""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path
from typing import Any

import yaml

from planning_core.cell import default_cell

DATA = Path(__file__).resolve().parents[1] / "planning_core" / "cell" / "data"
TEMPLATES = {"default_cell.yaml": True, "default_cell_no_stage.yaml": False}
ROBOT_COMMENT = "  # true: the two arms flip the product with their grippers when the flip plans"


class _Dumper(yaml.SafeDumper):
    """Flow style for lists and mappings of scalars (a pose's xyz, a bit), block otherwise."""


def _flat(values: Any) -> bool:
    return all(not isinstance(x, dict | list) for x in values)


_Dumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=_flat(v))
)
_Dumper.add_representer(
    dict, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v.items(), flow_style=_flat(v.values()))
)


def render(rotary_stage: bool) -> str:
    text = yaml.dump(
        default_cell(rotary_stage).model_dump(mode="json"), Dumper=_Dumper, sort_keys=False, width=100
    )
    return text.replace("  robot: false\n", f"  robot: false{ROBOT_COMMENT}\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="report differences, write nothing")
    args = ap.parse_args()
    stale = 0
    for name, stage in TEMPLATES.items():
        path = DATA / name
        old = path.read_text()
        lines = old.splitlines(keepends=True)
        start = next(k for k, line in enumerate(lines) if line.startswith("schema_version"))
        header, body = "".join(lines[:start]), render(stage)
        if body == "".join(lines[start:]):
            continue
        stale += 1
        if args.check:
            diff = difflib.unified_diff(lines[start:], body.splitlines(keepends=True), name, "defaults.py")
            print("".join(diff))
        else:
            path.write_text(header + body)
            print(f"wrote {path}")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    raise SystemExit(main())
