"""Placing products on the stage."""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.cell import Cell, default_cell
from planning_core.cell.placement import centred_product_pose, product_on_stage
from planning_core.errors import InputError


def _corners(b: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z, 1.0] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])


def test_product_is_centred_on_the_axis_and_stands_on_the_stage() -> None:
    bounds = np.array([[0.3, -0.2, -0.05], [0.5, 0.1, 0.15]])  # CAD coordinates, off-centre
    cfg = product_on_stage(default_cell(), bounds)
    cell = Cell.build(cfg)
    P = (cell.product_transform(0.0) @ _corners(bounds).T).T[:, :3]
    assert np.allclose((P.min(axis=0) + P.max(axis=0))[:2] / 2, 0.0)
    assert P[:, 2].min() == pytest.approx(0.0)
    # turning the stage keeps it centred and on the stage top
    P90 = (cell.product_transform(np.pi / 2) @ _corners(bounds).T).T[:, :3]
    assert np.allclose((P90.min(axis=0) + P90.max(axis=0))[:2] / 2, 0.0)
    assert P90[:, 2].min() == pytest.approx(0.0)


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
