"""Placing a product on the rotary stage.

Imported assemblies keep their CAD coordinates (``planning_core.assembly.normalise`` never
re-centres them), so the assembly origin can be anywhere relative to the parts. The cell's
``product_pose`` maps the assembly frame onto the stage (cell frame: origin on the stage axis
at the stage top, +z up); :func:`product_on_stage` computes the one that centres the
product's bounding box on the stage axis and sets its lowest point on the stage top.
"""

from __future__ import annotations

import itertools
import logging

import numpy as np

from planning_core.cell.config import CellConfig, Pose
from planning_core.errors import InputError

log = logging.getLogger(__name__)


FIXTURE_RADIUS_RANGE_M = (0.005, 0.08)


def fixture_radius_for(bounds: np.ndarray) -> float:
    """Pedestal radius for a product: a third of its smaller footprint side, within
    :data:`FIXTURE_RADIUS_RANGE_M` (small enough to leave tool room under the edges)."""
    b = np.asarray(bounds, dtype=float)
    side = float(min(b[1, 0] - b[0, 0], b[1, 1] - b[0, 1]))
    lo, hi = FIXTURE_RADIUS_RANGE_M
    return float(min(max(side / 3.0, lo), hi))


def rotated_bounds(bounds: np.ndarray, rpy: tuple[float, float, float]) -> np.ndarray:
    """(2, 3) min / max corner of the box ``bounds`` turned by ``rpy`` (its axis-aligned hull)."""
    b = np.asarray(bounds, dtype=float)
    R = Pose(rpy=list(rpy)).matrix()[:3, :3]
    corners = np.array(list(itertools.product(*zip(b[0], b[1], strict=True)))) @ R.T
    return np.array([corners.min(axis=0), corners.max(axis=0)])


def centred_product_pose(
    bounds: np.ndarray, rpy: tuple[float, float, float] = (0.0, 0.0, 0.0), lift_m: float = 0.0
) -> Pose:
    """Pose (assembly frame -> cell frame) with orientation ``rpy`` that puts the centre of the
    product's (rotated) bounding box on the stage axis and its bottom ``lift_m`` above the
    stage top (on the fixture).

    ``bounds``: (2, 3) min / max corner of the product in the assembly frame, metres.
    """
    b = np.asarray(bounds, dtype=float)
    if b.shape != (2, 3) or not np.all(np.isfinite(b)) or np.any(b[1] < b[0]):
        raise InputError("product bounds must be finite (2, 3) min/max corners", code="bad-bounds")
    lo, hi = rotated_bounds(b, rpy)
    xyz = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2] + lift_m]
    return Pose(xyz=[float(v) for v in xyz], rpy=[float(v) for v in rpy])


def product_on_stage(config: CellConfig, bounds: np.ndarray) -> CellConfig:
    """A copy of ``config`` whose ``product_pose`` centres the product on the stage, standing
    on the fixture (keeping the configured orientation ``product_pose.rpy``), and whose
    ``stage.fixture_radius_m`` is sized for the product when the config leaves it open.
    Logs a warning when the footprint overhangs the stage."""
    r, p, y = (0.0, 0.0, 0.0) if config.product_pose is None else config.product_pose.rpy
    pose = centred_product_pose(bounds, (r, p, y), config.stage.fixture_height_m)
    out = config.model_copy(deep=True)
    out.product_pose = pose
    if out.stage.fixture_radius_m is None and out.stage.fixture_height_m > 0:
        out.stage.fixture_radius_m = fixture_radius_for(rotated_bounds(bounds, (r, p, y)))
    b = np.asarray(bounds, dtype=float)
    half_diag = float(np.linalg.norm(b[1, :2] - b[0, :2])) / 2
    if half_diag > config.stage.radius_m:
        log.warning(
            "product footprint (half diagonal %.3f m) overhangs the stage (radius %.3f m)",
            half_diag,
            config.stage.radius_m,
        )
    return out
