"""Independent re-sampling of two planned motions placed in time (parallel S3 tests).

Nothing here uses :mod:`planning_core.motion.concurrency`: the joint values at a time come
from the stored waypoints, along an edge that is a rest-to-rest move of its own (its duration
is the trapezoid's: speed and acceleration limits synchronised to the slowest joint) by that
profile written out forward, along other edges (pieces of a longer straight move) linearly
in time; every link comes from ``ArmModel.collision_objects``
(nominal geometry), tool pieces from ``Cell.tool_geometries`` and the part from its mesh, all
tested pairwise with fcl.
"""

from __future__ import annotations

import fcl
import numpy as np

from planning_core.cell import Cell
from planning_core.cell.library import fitting_geometries, fitting_tcp
from planning_core.cell.runtime import fcl_transform
from planning_core.motion.model import TaskMotion
from planning_core.motion.scene import mesh_bvh


class Timed:
    """A task's bodies at any time of its trajectory, from the cell model alone."""

    def __init__(self, cell: Cell, asm, task: TaskMotion) -> None:  # type: ignore[no-untyped-def]
        assert task.tool_name is not None and task.grasp_pose is not None
        self.cell, self.task = cell, task
        self.arm = cell.arms[task.arm]
        self.moving = [
            i for i in range(len(self.arm.collision_geometries)) if i not in set(self.arm.base_links or [0])
        ]
        # the tool as the step used it: a driver with its library bit / socket and extension
        if task.fitting is not None:
            cfg = cell.config.tool(task.tool_name)
            self.tool = fitting_geometries(cfg, task.fitting)
            tcp = np.asarray(fitting_tcp(cfg, task.fitting))
        else:
            self.tool = cell.tool_geometries(task.tool_name)
            tcp = np.asarray(cell.tool_tcp(task.tool_name))
        self.times = np.array([w.t_s for w in task.trajectory])
        self.Q = np.array([w.q for w in task.trajectory])
        self.placed = cell.product_transform(task.stage_angle_rad, np.asarray(task.stage_offset_m))
        self.part = mesh_bvh(asm.parts[task.part].mesh)
        G = np.asarray(task.grasp_pose)
        i_g = next(
            i for i, q in enumerate(self.Q) if np.linalg.norm((self.arm.fk(q) @ tcp)[:3, 3] - G[:3, 3]) < 1e-4
        )
        self.grasp_t = float(self.times[i_g])
        self.in_flange = np.linalg.inv(self.arm.fk(self.Q[i_g])) @ self.placed

    def config(self, t: float) -> np.ndarray:
        times, Q = self.times, self.Q
        if t <= times[0]:
            return Q[0]
        if t >= times[-1]:
            return Q[-1]
        i = int(np.searchsorted(times, t, side="right")) - 1
        a, b, span = Q[i], Q[i + 1], times[i + 1] - times[i]
        length = float(np.linalg.norm(b - a))
        if span <= 0 or length <= 0:
            return a
        tau = t - times[i]
        frac = tau / span
        ratio = np.abs(b - a) / length
        nz = ratio > 1e-12
        v = float(np.min(self.arm.max_velocity[nz] / ratio[nz]))
        acc = float(np.min(self.arm.max_acceleration[nz] / ratio[nz]))
        if length >= v * v / acc:  # trapezoid
            t_acc, v_top = v / acc, v
            total = length / v + v / acc
        else:  # triangle
            t_acc = float(np.sqrt(length / acc))
            v_top, total = acc * t_acc, 2.0 * t_acc
        if abs(total - span) < 1e-6:  # a rest-to-rest move of its own: its profile
            if tau <= t_acc:
                dist = 0.5 * acc * tau * tau
            elif tau <= total - t_acc:
                dist = 0.5 * acc * t_acc * t_acc + v_top * (tau - t_acc)
            else:
                dist = length - 0.5 * acc * (total - tau) ** 2
            frac = dist / length
        return a + frac * (b - a)

    def bodies(self, t: float) -> list[fcl.CollisionObject]:
        q = self.config(t)
        links = self.arm.collision_objects(q)
        F = self.arm.fk(q)
        part_pose = F @ self.in_flange if t >= self.grasp_t else self.placed
        return (
            [links[i] for i in self.moving]
            + [fcl.CollisionObject(g, fcl_transform(F @ P)) for g, P in self.tool]
            + [fcl.CollisionObject(self.part, fcl_transform(part_pose))]
        )


def collide_in_time(a: Timed, b: Timed, offset: float, dt: float = 0.02) -> bool:
    """``b`` starts ``offset`` s after ``a``: does anything collide while both run?"""
    lo, hi = max(0.0, offset), min(a.task.duration_s, offset + b.task.duration_s)
    req = fcl.CollisionRequest()
    for t in np.arange(lo, hi + 1e-9, dt):
        for oa in a.bodies(float(t)):
            for ob in b.bodies(float(t - offset)):
                if fcl.collide(oa, ob, req, fcl.CollisionResult()) > 0:
                    return True
    return False
