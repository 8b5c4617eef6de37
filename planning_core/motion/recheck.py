"""Independent dense re-check of a :class:`MotionPlan` (validation, tests, the API's verify).

The scene of each planned task is rebuilt from the plan alone: the parts not removed before
the step, placed by ``Cell.product_transform(stage_angle, stage_offset)``, the other arms at
the last configuration of their previous planned task (home before), the arm's tool, and
the carried part attached to the flange from the waypoint where the TCP reaches the grasp
pose on. Consecutive waypoints are interpolated linearly in joint space every
``MotionOptions.recheck_step_rad`` (max-norm, finer than the planner's checking step) and
every state is checked with the *nominal* geometry (no planning clearance), as well as
joint limits and the tool at the grasp pose. The extraction (waypoint range of the
plan's ``stats["phases"]``) must be a straight TCP line at the grasp orientation; along it
the documented exceptions of :mod:`planning_core.motion.scene` apply (sliding along
non-blocking neighbours, static contact within ``contact_ignore_m``), with the removal
direction recovered from the line itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan, TaskMotion
from planning_core.motion.options import MotionOptions

if TYPE_CHECKING:
    from planning_core.cell.runtime import Cell
    from planning_core.sequence.result import RemovalStep
    from planning_core.structure.model import StructureAnalysis

GRASP_MATCH_M = 1e-4
LINE_TOL_M = 2e-3  # IK is FK-verified to 1 mm


def recheck_plan(
    assembly: Assembly,
    structure: StructureAnalysis,
    steps: list[RemovalStep],
    plan: MotionPlan,
    cell: Cell,
    options: MotionOptions | None = None,
) -> list[str]:
    """Violations found (empty list: every planned trajectory is collision-free and in limits)."""
    o = options or MotionOptions()
    ctx = MotionContext.build(assembly, structure, cell, o, margin=0.0)
    present = np.ones(structure.n, dtype=bool)
    arm_q = [np.asarray(a.home_q, dtype=float) for a in cell.arms]
    arm_tool: list[str | None] = [a.initial_tool for a in cell.config.arms]
    out: list[str] = []
    for k, (step, task) in enumerate(zip(steps, plan.tasks, strict=True)):
        part = step.part
        if task.planned:
            fast = structure.fastened_by(part, present)
            if fast:
                out.append(
                    f"step {k} ({task.name}): still fastened by "
                    + ", ".join(assembly.parts[f].name for f in fast)
                )
        names = cell.tools_for(task.arm, task.tool)
        if task.planned and task.tool_name is not None:
            arm_tool[task.arm] = task.tool_name  # the tool the step used (of several of a kind)
        elif names:
            arm_tool[task.arm] = arm_tool[task.arm] if arm_tool[task.arm] in names else names[0]
        if task.planned:
            tool = arm_tool[task.arm]
            assert tool is not None
            all_phases = plan.stats.get("phases", [None] * len(plan.tasks))
            phases = all_phases[k]
            others = arm_q
            nxt = plan.tasks[k + 1] if k + 1 < len(plan.tasks) else None
            if nxt is not None and nxt.planned and nxt.holds_during == k and all_phases[k + 1]:
                # a supported removal: the other arm stands at its grasp of the held part meanwhile
                others = list(arm_q)
                others[nxt.arm] = np.asarray(nxt.trajectory[int(all_phases[k + 1]["extract"][0])].q)
            viol = _check_task(ctx, task, part, present, others, tool, phases)
            out += [f"step {k} ({task.name}): {v}" for v in viol]
            arm_q[task.arm] = np.asarray(task.trajectory[-1].q)
            present[part] = False  # an unplanned step's part stays in place
    return out


def _check_task(
    ctx: MotionContext,
    task: TaskMotion,
    part: int,
    present: npt.NDArray[np.bool_],
    arm_q: list[npt.NDArray[np.float64]],
    tool: str,
    phases: dict[str, list[int]] | None,
) -> list[str]:
    o = ctx.options
    cell = ctx.cell
    a = cell.arms[task.arm]
    viol: list[str] = []
    T = cell.product_transform(task.stage_angle_rad, np.asarray(task.stage_offset_m))
    remaining = [int(j) for j in np.flatnonzero(present) if j != part]
    plain = ctx.worlds(remaining, T, task.arm, arm_q)
    spec = ctx.tool(tool, part, task.fitting)
    G = np.asarray(task.grasp_pose)
    if spec.collides_at_tcp(G, [plain.world]):
        viol.append("tool collides at the grasp pose")
    Q = np.array([w.q for w in task.trajectory])
    times = np.array([w.t_s for w in task.trajectory])
    if np.any(np.diff(times) < -1e-12):
        viol.append("waypoint times decrease")
    if np.any(a.lower - 1e-9 > Q) or np.any(a.upper + 1e-9 < Q):
        viol.append("joint limits exceeded")
    tcp = a.fk(Q) @ spec.tcp
    dist = np.linalg.norm(tcp[:, :3, 3] - G[:3, 3], axis=1)
    hits = np.flatnonzero(dist < GRASP_MATCH_M)
    if len(hits) == 0:
        return [*viol, "trajectory never reaches the grasp pose"]
    i_g = int(hits[0])
    if phases is None or "extract" not in phases:
        return [*viol, "no extraction phase recorded"]
    e0, e1 = (int(x) for x in phases["extract"])
    if not e0 <= i_g + 1 or e1 <= e0:
        viol.append("extraction does not start at the grasp")
    # the extraction is a straight TCP line at the grasp orientation
    line = tcp[e1, :3, 3] - G[:3, 3]
    length = float(np.linalg.norm(line))
    d_cell = line / max(length, 1e-12)
    off_line = tcp[e0 : e1 + 1, :3, 3] - G[:3, 3]
    off_line -= np.outer(off_line @ d_cell, d_cell)
    if float(np.max(np.linalg.norm(off_line, axis=1))) > LINE_TOL_M:
        viol.append("extraction leaves its straight line")
    rot = np.einsum("nij,ij->n", tcp[e0 : e1 + 1, :3, :3], G[:3, :3])  # trace(R^T G)
    if float(np.min(rot)) < 3.0 - 1e-3:
        viol.append("tool orientation changes during the extraction")
    direction = int(np.argmax(ctx.structure.directions @ (T[:3, :3].T @ d_cell)))
    in_flange = np.linalg.inv(a.fk(Q[i_g])) @ T
    worlds = ctx.worlds(
        remaining, T, task.arm, arm_q, sliding=ctx.sliding_neighbours(part, direction, remaining)
    )
    free = ctx.scene(task.arm, tool, worlds, part=part, fitting=task.fitting)
    carry = ctx.scene(task.arm, tool, worlds, carried=(part, in_flange), fitting=task.fitting)
    for i in range(len(Q) - 1):
        n = max(1, int(np.ceil(float(np.max(np.abs(Q[i + 1] - Q[i]))) / o.recheck_step_rad)))
        for s in np.linspace(0.0, 1.0, n + 1)[: n if i < len(Q) - 2 else n + 1]:
            q = Q[i] + s * (Q[i + 1] - Q[i])
            if i < i_g:
                ok = free.valid(q)
            elif i < e1:
                d = float(np.linalg.norm((a.fk(q) @ spec.tcp)[:3, 3] - G[:3, 3]))
                ok = carry.valid(
                    q, carrying=True, ignore_neighbours=True, ignore_static=d <= o.contact_ignore_m
                )
            else:
                ok = carry.valid(q, carrying=True)
            if not ok:
                viol.append(f"collision between waypoints {i} and {i + 1} (s={s:.3f})")
                break
        if len(viol) > 5:
            break
    return viol
