"""Geometry-aware validation of a cell configuration.

``validate_cell(config)`` builds the cell (``Cell.build``), which runs the checks below in
three stages; each problem raises :class:`planning_core.errors.InputError` with ``field``
set to the dotted path of the offending configuration entry (e.g. ``arms.1.base_pose``).

1. ``check_static``: what needs no robot model (stage axis and angles, camera FOV, tool
   opening ranges).
2. ``check_arm_models``: with the URDFs loaded: arm bases clear of the stage and of each
   other.
3. ``check_cell_reachability``: each tool station and drop-off pose reachable by IK with at
   least one collision-free solution; the arms (and their initial tools) at home clear of the
   static obstacles and of each other.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import fcl
import numpy as np

from planning_core.cell.config import CellConfig
from planning_core.collision import fcl_transform
from planning_core.errors import InputError

if TYPE_CHECKING:
    from planning_core.cell.runtime import ArmModel, Cell

log = logging.getLogger(__name__)

MIN_FOV_RAD = float(np.deg2rad(1.0))
MAX_FOV_RAD = float(np.deg2rad(170.0))
MIN_BASE_SEPARATION_M = 0.05


def validate_cell(config: CellConfig) -> None:
    """Raise :class:`InputError` naming the field if ``config`` is not a usable cell."""
    from planning_core.cell.runtime import Cell

    Cell.build(config)


def check_static(config: CellConfig) -> None:
    """Checks that need no kinematics."""
    st = config.stage
    axis = np.asarray(st.axis, dtype=float)
    if np.linalg.norm(axis) < 1e-9:
        raise InputError("stage axis must be a non-zero vector", code="bad-stage", field="stage.axis")
    if st.enabled:
        if not st.allowed_angles_rad:
            raise InputError(
                "an enabled rotary stage needs at least one allowed angle",
                code="bad-stage",
                field="stage.allowed_angles_rad",
            )
        if not all(np.isfinite(st.allowed_angles_rad)):
            raise InputError(
                "stage angles must be finite", code="bad-stage", field="stage.allowed_angles_rad"
            )
        if st.max_offset_m >= st.radius_m:
            raise InputError(
                f"stage max_offset_m={st.max_offset_m} must be smaller than its radius {st.radius_m}",
                code="bad-stage",
                field="stage.max_offset_m",
            )
    for k, cam in enumerate(config.cameras):
        f = f"cameras.{k}"
        if not (MIN_FOV_RAD <= cam.fov_rad <= MAX_FOV_RAD):
            raise InputError(
                f"camera {cam.name!r}: field of view {np.rad2deg(cam.fov_rad):.1f} deg is outside "
                f"[{np.rad2deg(MIN_FOV_RAD):.0f}, {np.rad2deg(MAX_FOV_RAD):.0f}] deg",
                code="bad-camera",
                field=f"{f}.fov_rad",
            )
        if cam.facing_tolerance_rad > np.pi / 2:
            raise InputError(
                f"camera {cam.name!r}: facing tolerance above 90 deg would accept heads facing away",
                code="bad-camera",
                field=f"{f}.facing_tolerance_rad",
            )
        # The stage centre (where the product stands) must be in view: else the camera is
        # useless for the head-facing constraint.
        T = cam.pose.matrix()
        target = np.zeros(3)
        ray = target - T[:3, 3]
        dist = float(np.linalg.norm(ray))
        if dist < 1e-6:
            raise InputError(
                f"camera {cam.name!r} sits on the stage centre", code="bad-camera", field=f"{f}.pose"
            )
        ang = float(np.arccos(np.clip(ray @ T[:3, 2] / dist, -1.0, 1.0)))
        if ang > cam.fov_rad / 2:
            raise InputError(
                f"camera {cam.name!r} does not see the product: its optical axis (+z) is "
                f"{np.rad2deg(ang):.0f} deg off the stage centre, half FOV "
                f"{np.rad2deg(cam.fov_rad / 2):.0f} deg",
                code="bad-camera",
                field=f"{f}.pose",
            )
    for k, t in enumerate(config.tools):
        if t.min_opening_m > t.max_opening_m:
            raise InputError(
                f"tool {t.name!r}: min_opening_m > max_opening_m",
                code="bad-tool",
                field=f"tools.{k}.min_opening_m",
            )


def _base_object(arm: ArmModel) -> fcl.CollisionObject | None:

    if not arm.base_links:
        return None
    i = arm.base_links[0]
    T = arm.link_poses(arm.home_q)[i]
    return fcl.CollisionObject(arm.collision_geometries[i], fcl_transform(T))


def check_arm_models(config: CellConfig, arms: list[ArmModel]) -> None:
    """Arm bases outside the stage cylinder (and its column) and clear of one another."""

    st = config.stage
    # The stage and the column under it, as one tall cylinder down to well below any base.
    depth = 5.0
    stage = fcl.CollisionObject(
        fcl.Cylinder(st.radius_m, depth), fcl_transform(_translation(np.array([0.0, 0.0, -depth / 2])))
    )
    bases = [_base_object(a) for a in arms]
    for a, b in zip(arms, bases, strict=True):
        f = f"arms.{a.index}.base_pose"
        p = a.base_transform[:3, 3]
        if float(np.linalg.norm(p[:2])) < st.radius_m and p[2] <= 1e-6:
            raise InputError(
                f"arm {a.name!r}: base at {p.round(3).tolist()} is inside the rotary stage "
                f"(radius {st.radius_m} m around the cell z axis)",
                code="base-in-stage",
                field=f,
            )
        if b is not None and fcl.collide(b, stage, fcl.CollisionRequest(), fcl.CollisionResult()):
            raise InputError(
                f"arm {a.name!r}: base link overlaps the rotary stage (radius {st.radius_m} m)",
                code="base-in-stage",
                field=f,
            )
    for i in range(len(arms)):
        for j in range(i + 1, len(arms)):
            pi, pj = arms[i].base_transform[:3, 3], arms[j].base_transform[:3, 3]
            bi, bj = bases[i], bases[j]
            close = float(np.linalg.norm(pi - pj)) < MIN_BASE_SEPARATION_M
            if close or (
                bi is not None
                and bj is not None
                and fcl.collide(bi, bj, fcl.CollisionRequest(), fcl.CollisionResult())
            ):
                raise InputError(
                    f"arm {arms[j].name!r}: base overlaps the base of arm {arms[i].name!r}",
                    code="bases-overlap",
                    field=f"arms.{j}.base_pose",
                )


def _translation(xyz: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _arm_hits_static(cell: Cell, arm: ArmModel, q: np.ndarray) -> str | None:
    """Name of the first static obstacle a moving link of ``arm`` touches at ``q``, else None."""
    req = fcl.CollisionRequest()
    objs = arm.collision_objects(q)
    for k, o in enumerate(objs):
        if k in arm.base_links:
            continue
        for name, s in zip(cell.static_names, cell.static_objects, strict=True):
            if fcl.collide(o, s, req, fcl.CollisionResult()):
                return f"{arm.collision_link_names[k]} vs {name}"
    return None


def _ik_solutions(arm: ArmModel, pose: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    """Every closed-form IK solution of a cell-frame flange pose, or TRAC-IK's closest one."""
    if arm.robot.has_analytic_ik:
        target = np.linalg.inv(arm.base_transform) @ pose
        return list(arm.robot.analytic_solutions(target, arm.home_q))
    q = arm.ik(pose, rng=rng, attempts=16)
    return [] if q is None else [q]


def _tool_hits_static(cell: Cell, tool: str, flange: np.ndarray) -> str | None:

    req = fcl.CollisionRequest()
    for geom, pose in cell.tool_geometries(tool):
        obj = fcl.CollisionObject(geom, fcl_transform(flange @ pose))
        for name, s in zip(cell.static_names, cell.static_objects, strict=True):
            if fcl.collide(obj, s, req, fcl.CollisionResult()):
                return name
    return None


def check_cell_reachability(cell: Cell) -> None:
    """Tool stations and drop-offs reachable by IK; arms at home clear of obstacles and each other."""
    rng = np.random.default_rng(0)
    for arm, ac in zip(cell.arms, cell.config.arms, strict=True):
        f = f"arms.{arm.index}"
        hit = _arm_hits_static(cell, arm, arm.home_q)
        if hit is not None:
            raise InputError(
                f"arm {arm.name!r} collides with the cell at its home configuration ({hit})",
                code="home-collision",
                field=f"{f}.home_q",
            )
        if ac.initial_tool is not None:
            hit = _tool_hits_static(cell, ac.initial_tool, arm.fk(arm.home_q))
            if hit is not None:
                raise InputError(
                    f"arm {arm.name!r}: its initial tool {ac.initial_tool!r} collides with {hit} at home",
                    code="home-collision",
                    field=f"{f}.home_q",
                )
        for what, pose, field in (
            ("tool station", cell.tool_station_pose(arm.index), f"{f}.tool_station.pose"),
            ("drop-off", cell.dropoff_pose(arm.index), f"{f}.dropoff"),
        ):
            solutions = _ik_solutions(arm, pose, rng)
            if not solutions:
                raise InputError(
                    f"arm {arm.name!r} cannot reach its {what} at {pose[:3, 3].round(3).tolist()} "
                    f"(no IK solution within the joint limits)",
                    code="unreachable",
                    field=field,
                )
            hits = [_arm_hits_static(cell, arm, q) for q in solutions]
            if all(h is not None for h in hits):
                raise InputError(
                    f"arm {arm.name!r} reaches its {what} only in collision with the cell ({hits[0]})",
                    code="blocked",
                    field=field,
                )
        if ac.initial_tool is None and not ac.tools:
            log.warning("arm %s has no tools", arm.name)
    for i in range(len(cell.arms)):
        for j in range(i + 1, len(cell.arms)):
            oi = cell.arms[i].collision_objects(cell.arms[i].home_q)
            oj = cell.arms[j].collision_objects(cell.arms[j].home_q)
            req = fcl.CollisionRequest()
            if any(fcl.collide(a, b, req, fcl.CollisionResult()) for a in oi for b in oj):
                raise InputError(
                    f"arms {cell.arms[i].name!r} and {cell.arms[j].name!r} collide at their home "
                    "configurations",
                    code="home-collision",
                    field=f"arms.{j}.home_q",
                )
