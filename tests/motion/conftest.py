"""Fixtures of the motion tests: built default cells (with / without the rotary stage)."""

from __future__ import annotations

import pytest

from planning_core.cell import Cell, CellConfig, default_cell


def on_stage_top(stage: bool) -> CellConfig:
    """The default cell with the product standing on the stage top (no fixture): the test
    products are built around the stage axis with their bottom at z = 0."""
    cfg = default_cell(stage)
    cfg.stage.fixture_height_m = 0.0
    return cfg


@pytest.fixture(scope="session")
def stage_cell() -> Cell:
    return Cell.build(on_stage_top(True))


@pytest.fixture(scope="session")
def fixed_cell() -> Cell:
    """The default cell without the rotary stage (only angle 0, no offsets)."""
    return Cell.build(on_stage_top(False))
