"""Fixtures of the sequence tests: real structures, analysed once per session."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from planning_core.structure.model import StructureAnalysis

CR10 = {"units": "mm", "up_axis": "-y"}
IKEA = {"units": "m", "up_axis": "+y"}
SHARED_CASES: dict[str, tuple[str, dict[str, str] | None]] = {
    "step_as1": ("step_as1/as1-oc-214.stp", None),
    "sprinkler": ("cr10/Sprinkler_assembly", CR10),
    "y_limit": ("cr10/Y_limit_components", CR10),
    "controller_box": ("cr10/Controller_Box", CR10),
    "ikea_bench": ("ikea/Bench/hemnes_2", IKEA),
    "ikea_chair": ("ikea/Chair/agam", IKEA),
    "ikea_desk": ("ikea/Desk/pahl", IKEA),
    "ikea_misc": ("ikea/Misc/olivblad", IKEA),
    "ikea_shelf": ("ikea/Shelf/laiva", IKEA),
    "ikea_table": ("ikea/Table/lunnarp", IKEA),
}


@pytest.fixture(scope="session")
def real_structure(shared_assemblies: Path) -> Callable[[str], StructureAnalysis]:
    """``real_structure(name)``: the analysed shared assembly ``name`` (cached)."""
    from planning_core.assembly import load_assembly
    from planning_core.structure import analyze

    cache: dict[str, StructureAnalysis] = {}

    def get(name: str) -> StructureAnalysis:
        if name not in cache:
            rel, manifest = SHARED_CASES[name]
            cache[name] = analyze(load_assembly(shared_assemblies / rel, manifest))
        return cache[name]

    return get


@pytest.fixture(scope="session")
def generated_structure() -> Callable[[int], StructureAnalysis]:
    """``generated_structure(n)``: the analysed generated product of about n parts (cached)."""
    from planning_core.samples import generate_product
    from planning_core.structure import analyze

    cache: dict[int, StructureAnalysis] = {}

    def get(n: int) -> StructureAnalysis:
        if n not in cache:
            cache[n] = analyze(generate_product(n, seed=0))
        return cache[n]

    return get
