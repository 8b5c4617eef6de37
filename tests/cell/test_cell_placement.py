"""Placing products on the stage."""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.cell import Cell, default_cell
from planning_core.cell.placement import centred_product_pose, product_on_stage
from planning_core.errors import InputError


def _corners(b: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z, 1.0] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])


def test_product_is_centred_on_the_axis_and_stands_on_the_fixture() -> None:
    bounds = np.array([[0.3, -0.2, -0.05], [0.5, 0.1, 0.15]])  # CAD coordinates, off-centre
    base = default_cell()
    assert base.product_pose is None and base.stage.fixture_radius_m is None
    cfg = product_on_stage(base, bounds)
    h = cfg.stage.fixture_height_m
    assert h == pytest.approx(0.08)
    # a third of the smaller footprint side (0.2 m), within 5-80 mm
    assert cfg.stage.fixture_radius_m == pytest.approx(0.2 / 3)
    cell = Cell.build(cfg)
    assert "fixture" in cell.static_names
    P = (cell.product_transform(0.0) @ _corners(bounds).T).T[:, :3]
    assert np.allclose((P.min(axis=0) + P.max(axis=0))[:2] / 2, 0.0)
    assert P[:, 2].min() == pytest.approx(h)
    # turning the stage keeps it centred and on the fixture
    P90 = (cell.product_transform(np.pi / 2) @ _corners(bounds).T).T[:, :3]
    assert np.allclose((P90.min(axis=0) + P90.max(axis=0))[:2] / 2, 0.0)
    assert P90[:, 2].min() == pytest.approx(h)
    assert base.product_pose is None  # the input config is not modified


def test_without_fixture_the_product_stands_on_the_stage_top() -> None:
    bounds = np.array([[0.0, 0.0, 0.01], [0.012, 0.4, 0.1]])
    base = default_cell()
    base.stage.fixture_height_m = 0.0
    cfg = product_on_stage(base, bounds)
    cell = Cell.build(cfg)
    assert "fixture" not in cell.static_names and cfg.stage.fixture_radius_m is None
    P = (cell.product_transform(0.0) @ _corners(bounds).T).T[:, :3]
    assert P[:, 2].min() == pytest.approx(0.0)
    # a set radius is kept; a thin product gets the smallest pedestal
    base.stage.fixture_height_m = 0.05
    assert product_on_stage(base, bounds).stage.fixture_radius_m == pytest.approx(0.005)
    base.stage.fixture_radius_m = 0.03
    assert product_on_stage(base, bounds).stage.fixture_radius_m == 0.03


def test_rotated_placement_keeps_orientation() -> None:
    bounds = np.array([[0.0, 0.0, 0.0], [0.2, 0.1, 0.4]])
    pose = centred_product_pose(bounds, (np.pi / 2, 0.0, 0.0))  # lay it on its side
    T = pose.matrix()
    P = (T @ _corners(bounds).T).T[:, :3]
    assert P[:, 2].min() == pytest.approx(0.0)
    assert np.ptp(P[:, 2]) == pytest.approx(0.1)  # y extent is now vertical
    assert pose.rpy == [np.pi / 2, 0.0, 0.0]


def test_bad_bounds() -> None:
    with pytest.raises(InputError):
        centred_product_pose(np.array([[0.0, 0.0, 0.0], [-1.0, 1.0, 1.0]]))
