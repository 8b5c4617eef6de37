"""Fixtures of the motion tests: built default cells (with / without the rotary stage)."""

from __future__ import annotations

import pytest

from planning_core.cell import Cell, default_cell


@pytest.fixture(scope="session")
def stage_cell() -> Cell:
    return Cell.build(default_cell(True))


@pytest.fixture(scope="session")
def fixed_cell() -> Cell:
    """The default cell without the rotary stage (only angle 0, no offsets)."""
    return Cell.build(default_cell(False))
