"""Fixtures of the sequence tests: real structures, analysed once per session."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from seq_cases import SHARED_CASES

from planning_core.structure.model import StructureAnalysis


@pytest.fixture(scope="session")
def real_structure(real_assemblies: Path) -> Callable[[str], StructureAnalysis]:
    """``real_structure(name)``: the analysed shared assembly ``name`` (cached)."""
    from planning_core.assembly import load_assembly
    from planning_core.structure import analyze

    cache: dict[str, StructureAnalysis] = {}

    def get(name: str) -> StructureAnalysis:
        if name not in cache:
            rel, manifest = SHARED_CASES[name]
            cache[name] = analyze(load_assembly(real_assemblies / rel, manifest))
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
