"""CPU seconds of the motion level's reachability pre-check inside ``disasm sequence``.

Run: ``python -m bench.reach_time PRODUCT --out DIR [--reference]`` with ``PYTHONPATH`` set to
the checkout to measure (this script only uses ``disasm_cli.main.main`` and
``planning_core.motion.reachability``, present in every version, so a worktree of an older
commit can be measured with this file).

Runs ``disasm sequence PRODUCT --json`` in this process with ``reachability`` wrapped: writes
the sequence output to ``DIR/sequence.json``, the reachability result (matrix, angle masks,
reasons, witnessing angles) to ``DIR/reach.pkl`` and the wrapped call's ``time.process_time``
seconds to ``DIR/reach_cpu.json``. ``--reference`` measures
``planning_core.motion.reach._reachability_reference`` (the per-part worlds) instead.
Compare two runs' files with ``cmp`` / ``pickle``; take ratios from interleaved runs only
(the machine is shared).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import pickle
import time
from pathlib import Path
from typing import Any

import planning_core.motion as motion
from disasm_cli.main import main as cli_main


def run(product: str, out: Path, reference: bool) -> float:
    """Run the sequence level on ``product``; the reachability call's CPU seconds."""
    out.mkdir(parents=True, exist_ok=True)
    if reference:
        from planning_core.motion.reach import _reachability_reference as inner
    else:
        inner = motion.reachability
    spent: list[float] = []

    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        r = inner(*args, **kwargs)
        spent.append(time.process_time() - t0)
        with open(out / "reach.pkl", "wb") as f:
            fields = ("matrix", "angle_masks", "reasons", "angles")
            pickle.dump({k: getattr(r, k) for k in fields}, f)
        return r

    motion.reachability = timed  # type: ignore[assignment]
    with open(out / "sequence.json", "w") as f, contextlib.redirect_stdout(f):
        cli_main(["sequence", product, "--json"])
    (out / "reach_cpu.json").write_text(json.dumps({"reach_cpu_s": sum(spent), "calls": len(spent)}))
    return sum(spent)


def _main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("product")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--reference", action="store_true")
    a = ap.parse_args()
    run(a.product, a.out, a.reference)


if __name__ == "__main__":
    _main()
