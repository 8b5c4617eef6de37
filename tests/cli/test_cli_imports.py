"""The `disasm` command starts light: a command imports only the libraries it uses.

Each case runs in a fresh interpreter (the test process has imported everything already)
from the checkout root, so the checkout's code is the one imported, and lists the
top-level modules loaded when the command returns.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Nothing of the geometry, optimisation, plotting or service stacks at start or for --help.
START_FORBIDDEN = frozenset(
    {
        "numpy", "scipy", "trimesh", "fcl", "embreex", "networkx", "pydantic",
        "ortools", "ompl", "deap", "numba", "llvmlite", "matplotlib",
        "fastapi", "starlette", "sqlalchemy", "celery", "redis", "httpx",
    }
)  # fmt: skip
# `analyze` needs the geometry stack, not the planners, plots or the service.
ANALYZE_FORBIDDEN = frozenset(
    {
        "ortools", "ompl", "deap", "numba", "llvmlite", "matplotlib",
        "fastapi", "starlette", "sqlalchemy", "celery", "redis", "httpx",
    }
)  # fmt: skip

_PROBE = """
import contextlib, io, json, sys
argv = json.loads(sys.argv[1])
code = None
if argv is not None:
    from disasm_cli.main import main
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
else:
    import disasm_cli.main
print(json.dumps({"code": code, "modules": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def _probe(argv: list[str] | None) -> tuple[object, set[str]]:
    res = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(argv)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    out = json.loads(res.stdout.strip().splitlines()[-1])
    return out["code"], set(out["modules"])


def test_importing_the_cli_loads_no_heavy_library() -> None:
    _, modules = _probe(None)
    assert "disasm_cli" in modules
    assert not modules & START_FORBIDDEN, sorted(modules & START_FORBIDDEN)


@pytest.mark.parametrize("argv", [["--help"], ["analyze", "--help"], ["plan", "--help"]])
def test_help_exits_0_without_heavy_libraries(argv: list[str]) -> None:
    code, modules = _probe(argv)
    assert code in (0, None)
    assert not modules & START_FORBIDDEN, sorted(modules & START_FORBIDDEN)


def test_analyze_loads_neither_planners_nor_plots_nor_the_service() -> None:
    code, modules = _probe(["analyze", "sample:fig3", "--json"])
    assert code == 0
    assert {"trimesh", "embreex"} <= modules  # it did analyse
    assert not modules & ANALYZE_FORBIDDEN, sorted(modules & ANALYZE_FORBIDDEN)


def test_disasm_help_command_exits_0() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "disasm_cli.main", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0 and "analyze" in res.stdout
