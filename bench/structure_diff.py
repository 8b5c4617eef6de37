"""Check that a change left the structure analysis unchanged: dump, then diff, two checkouts.

``python -m bench.structure_diff dump OUT [--checkout DIR]`` runs ``disasm analyze PATH --json``
as a command in checkout ``DIR`` (default: this one; its ``.venv`` and its code, cwd first on
``sys.path``) for every real assembly of ``bench/coverage.py``, the generated samples and the
~1 M-face case (``bench/dense.py``), writing one JSON per case to ``OUT`` without
``timings_s`` (wall times).
``python -m bench.structure_diff compare A B`` diffs two dumps key by key (parts and labels,
contacts, connections, every direction's blocking, gravity blocking, CCC edges, stuck parts,
interlocked units, notes) and exits 1 on any difference.
The "before" checkout is a ``git worktree add`` of the branch point, as in ``bench/coverage.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from bench.dense import dense_folder

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = Path("examples") / "assemblies"  # relative to the checkout

COMMAND_CASES: dict[str, str] = {
    "step_as1": str(BUNDLED / "step_as1" / "as1-oc-214.stp"),
    "Y_limit": str(BUNDLED / "cr10" / "Y_limit_components"),
    "Sprinkler": str(BUNDLED / "cr10" / "Sprinkler_assembly"),
    "Controller_Box": str(BUNDLED / "cr10" / "Controller_Box"),
    **{
        f"ikea-{d.parent.name}-{d.name}": str(BUNDLED / "ikea" / d.parent.name / d.name)
        for d in sorted((ROOT / BUNDLED / "ikea").glob("*/*"))
        if d.is_dir()
    },
    "condenser": "sample:condenser",
    "television": "sample:television",
}


def _clean(doc: dict[str, Any]) -> dict[str, Any]:
    doc.pop("timings_s", None)
    return doc


def _dump_one(out: Path, name: str, path: str, python: str, checkout: Path, env: dict[str, str]) -> None:
    proc = subprocess.run(
        [python, "-m", "disasm_cli.main", "analyze", path, "--json"],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    doc = _clean(json.loads(proc.stdout))
    (out / f"{name}.json").write_text(json.dumps(doc, indent=0, sort_keys=True))
    print(f"{name}: {len(doc['parts'])} parts", flush=True)


def dump(out: Path, checkout: Path, only: list[str] | None, dense: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    python = str(checkout / ".venv" / "bin" / "python")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for name, path in COMMAND_CASES.items():
        if not only or name in only:
            _dump_one(out, name, path, python, checkout, env)
    if dense and (not only or "dense" in only):
        _dump_one(out, "dense", str(dense_folder()), python, checkout, env)


def compare(a: Path, b: Path) -> int:
    names = sorted({p.name for p in a.glob("*.json")} | {p.name for p in b.glob("*.json")})
    bad = 0
    for name in names:
        pa, pb = a / name, b / name
        if not (pa.exists() and pb.exists()):
            print(f"{name}: only in {'A' if pa.exists() else 'B'}")
            bad += 1
            continue
        da, db = json.loads(pa.read_text()), json.loads(pb.read_text())
        diff = sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))
        print(f"{name}: {'identical' if not diff else 'DIFFERENT in ' + ', '.join(diff)}")
        bad += bool(diff)
    return 1 if bad else 0


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out", type=Path)
    d.add_argument("--checkout", type=Path, default=ROOT)
    d.add_argument("--only", nargs="*")
    d.add_argument("--no-dense", action="store_true", help="skip the ~1 M-face case")
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = parser.parse_args()
    if args.cmd == "dump":
        dump(args.out, args.checkout.resolve(), args.only, not args.no_dense)
    else:
        sys.exit(compare(args.a, args.b))


if __name__ == "__main__":
    main()
