"""Fixtures of the motion tests: built default cells (with / without the rotary stage)."""

from __future__ import annotations

import pytest
from motion_fixtures import on_stage_top

from planning_core.cell import Cell


@pytest.fixture(scope="session")
def stage_cell() -> Cell:
    return Cell.build(on_stage_top(True))


@pytest.fixture(scope="session")
def fixed_cell() -> Cell:
    """The default cell without the rotary stage (only angle 0, no offsets)."""
    return Cell.build(on_stage_top(False))
