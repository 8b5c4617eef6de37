"""Fixtures of the structure tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from structure_builders import independent_peel

from planning_core.structure.model import StructureAnalysis


@pytest.fixture(scope="session")
def peel() -> Callable[[StructureAnalysis], int]:
    return independent_peel
