"""Benchmark: import + structural analysis of every shared assembly and generated products.

Run as ``python bench/structure.py`` (``--with-600`` adds the 600-part product). Prints one row per
product: parts, import wall time, analysis wall and CPU time, the per-stage breakdown
(``StructureAnalysis.timings``), relation counts, and how many non-base parts a greedy
peeling removes (out-of-bbox model and, for the shared CAD, the local-escape model).
Wall times on a shared machine are inflated; CPU time is the better figure there.

``python -m bench.structure --commands [--before DIR] [--repeat N]`` (from the checkout root)
times what a user waits for, as commands: ``disasm --help``, ``disasm analyze --help``, the
imports ``disasm analyze`` needs, ``disasm analyze`` on Controller_Box, and the structure level
(load excluded; wall and CPU) on the ~1 M-face case (``bench/dense.py``). With ``--before`` the
same commands run in that checkout too (a ``git worktree add`` of the branch point with a
``.venv``), interleaved run by run, and the table gives medians and after/before ratios, with
the load average before and after the run.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import subprocess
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


ROOT = Path(__file__).resolve().parents[1]
_IMPORTS = (
    "from planning_core.structure import analyze; from planning_core.structure.summary import summary_text; "
    "from planning_core.assembly import load_assembly; import planning_core.assembly.io"
)
# The structure level on the dense case, in the checkout under test (PYTHONPATH: its
# planning_core first, then this checkout's bench/ for the case): prints wall and CPU seconds.
_DENSE_LEVEL = (
    "import time; from bench.dense import dense_controller_box; from planning_core.structure import analyze; "
    "a = dense_controller_box(); w, c = time.perf_counter(), time.process_time(); analyze(a); "
    "print(time.perf_counter() - w, time.process_time() - c)"
)
# the same with 2 worker processes where the checkout has them (older ones: 1); the CPU
# figure is then the main process's only
_DENSE_LEVEL_2 = _DENSE_LEVEL.replace(
    "analyze(a);",
    "import inspect; kw = {'processes': 2} if 'processes' in inspect.signature(analyze).parameters else {}; "
    "analyze(a, **kw);",
)


def _commands(dense: str) -> dict[str, list[str]]:
    box = str(Path("examples") / "assemblies" / "cr10" / "Controller_Box")
    return {
        "disasm --help": ["-m", "disasm_cli.main", "--help"],
        "disasm analyze --help": ["-m", "disasm_cli.main", "analyze", "--help"],
        "imports of analyze": ["-c", _IMPORTS],
        # each checkout's default: 1 process before --processes existed, the cores (2) after
        "disasm analyze Controller_Box": ["-m", "disasm_cli.main", "analyze", box],
        "structure level, 1 M faces (wall)": ["-c", _DENSE_LEVEL],
        "same, 2 processes (wall)": ["-c", _DENSE_LEVEL_2],
        "disasm analyze 1 M faces": ["-m", "disasm_cli.main", "analyze", dense],
    }


def _run(checkout: Path, argv: list[str]) -> tuple[float, float | None]:
    """Wall seconds of one command in ``checkout`` (its .venv, cwd first on sys.path), and the
    CPU seconds it printed when it prints two numbers (the dense structure level)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": f"{checkout}{os.pathsep}{ROOT}"}
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(checkout / ".venv" / "bin" / "python"), *argv],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    wall = time.perf_counter() - t0
    words = proc.stdout.split()
    if argv[0] == "-c" and len(words) == 2:
        return float(words[0]), float(words[1])
    return wall, None


def commands(before: Path | None, repeat: int) -> None:
    """The command table (module docstring); one warm-up run of each command first."""
    from bench.dense import dense_folder

    cmds = _commands(str(dense_folder()))
    trees = {"after": ROOT} if before is None else {"before": before.resolve(), "after": ROOT}
    print(f"load average at start: {os.getloadavg()}")
    for argv in cmds.values():  # warm the file cache (and the kernels' caches) once
        for tree in trees.values():
            _run(tree, argv)
    wall: dict[tuple[str, str], list[float]] = {}
    cpu: dict[tuple[str, str], list[float]] = {}
    for _ in range(repeat):
        for name, argv in cmds.items():
            for label, tree in trees.items():  # interleaved: before, after, before, ...
                w, c = _run(tree, argv)
                wall.setdefault((name, label), []).append(w)
                if c is not None:
                    cpu.setdefault((name, label), []).append(c)
    print(f"load average at end: {os.getloadavg()}; median of {repeat} runs, seconds")
    head = f"{'command':36s}" + "".join(f" {lab:>8s}" for lab in trees) + ("  after/before" if before else "")
    print(head)
    print("-" * len(head))
    for name in cmds:
        for kind, table in (("", wall), (" CPU", cpu)):
            if (name, "after") not in table:
                continue
            med = {lab: statistics.median(table[(name, lab)]) for lab in trees}
            row = f"{(name + kind):36s}" + "".join(f" {med[lab]:8.2f}" for lab in trees)
            if before:
                row += f"  {med['after'] / med['before']:12.2f}"
            print(row)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--with-600", action="store_true", help="also the 600-part product")
    parser.add_argument("--commands", action="store_true", help="the command timings instead of the table")
    parser.add_argument("--before", type=Path, help="with --commands: the checkout to compare with")
    parser.add_argument("--repeat", type=int, default=5, help="with --commands: runs per command")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    if args.commands:
        commands(args.before, args.repeat)
        return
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
