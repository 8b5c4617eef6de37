"""The API process loads the web stack only: planning (geometry, solvers, the worker
package) is imported by workers, never by ``import app.main`` (issue 16)."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = (
    "trimesh",
    "fcl",
    "ompl",
    "scipy",
    "embreex",
    "cascadio",
    "yourdfpy",
    "ortools",
    "deap",
    "matplotlib",
)
WATCHED = [*HEAVY, "worker"]


def _loaded_after(statement: str) -> list[str]:
    code = f"import sys, json\n{statement}\nprint(json.dumps([m for m in {WATCHED!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return list(json.loads(out.stdout.strip().splitlines()[-1]))


def test_importing_the_api_loads_no_geometry_stack_and_no_worker() -> None:
    assert _loaded_after("import app.main; app.main.create_app") == []


def test_package_faces_import_only_what_is_named() -> None:
    # the cell's pydantic configuration and the manifest model are light
    assert _loaded_after("from planning_core.cell.config import CellConfig") == []
    assert _loaded_after("from planning_core.assembly.manifest import Manifest") == []
    # the names of a package face still resolve (loaded on first use)
    assert "trimesh" in _loaded_after("from planning_core.assembly import load_assembly")
