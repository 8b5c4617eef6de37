"""Task-level objectives (paper Eq. task) and the fast allocation shared with the sequence level.

Counting rules **(ours, PLANNING.md §Task)**, for removal steps ``k = 0..n-1`` with arm
``A[k]`` and tool ``T[k]``:

* ``C_parallel``: consecutive steps on the same arm (``A[k] == A[k-1]``), the lost
  chances to overlap one arm's tool change with the other arm's work;
* ``C_change``: tool changes summed over arms, i.e. for each arm the number of its
  consecutive tasks whose tools differ, plus one when its first task needs a tool other
  than the arm's initial tool (when that is known);
* ``S_distance``: per-arm travel between the centres of mass of consecutive parts it
  removes (metres);
* ``f_max``: the largest distance between two parts' centres of mass.

Normalised: ``f_parallel = C_parallel / n``, ``f_change = C_change / (n - 1)``,
``f_distance = S_distance / (n * f_max)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Tool
from planning_core.task.model import Allocation, TaskObjectives

TOOL_CODES: dict[Tool, int] = {Tool.GRIPPER: 0, Tool.SUCTION: 1, Tool.DRIVER: 2}


@dataclass(frozen=True)
class TaskContext:
    """Everything the task objectives need about one removal order, as arrays.

    ``tools[k]`` is the tool code (see ``TOOL_CODES``; or a setup code, which also tells a
    driver's bits apart, :mod:`planning_core.task.setups`) of step k, ``centroids[k]`` the
    centre of mass (metres, assembly frame) of the part removed at step k,
    ``reachable[k, a]`` whether arm a can do step k, ``initial_tools[a]`` the tool code
    arm a starts with (-1: unknown, the first mount is then free).
    """

    tools: npt.NDArray[np.int64]
    centroids: npt.NDArray[np.float64]
    reachable: npt.NDArray[np.bool_]
    initial_tools: npt.NDArray[np.int64]
    f_max: float

    @property
    def n(self) -> int:
        return len(self.tools)

    @property
    def n_arms(self) -> int:
        return self.reachable.shape[1]

    @staticmethod
    def build(
        order: Sequence[int],
        part_tools: Sequence[Tool],
        part_centroids: npt.NDArray[np.float64],
        reachable: npt.NDArray[np.bool_] | None = None,
        n_arms: int = 2,
        initial_tools: Sequence[Tool | None] | None = None,
        setups: Sequence[int] | None = None,
    ) -> TaskContext:
        """``reachable`` is indexed by *part* (n_parts, n_arms); None means all reachable.
        ``setups`` (per part, :func:`planning_core.task.setups.setup_codes`) replaces the tool
        kinds as the codes compared for tool changes (a driver's bit change counts too)."""
        order_a = np.asarray(order, dtype=np.int64)
        cents = np.asarray(part_centroids, dtype=float)
        if reachable is None:
            reach = np.ones((len(order_a), n_arms), dtype=bool)
        else:
            reach = np.asarray(reachable, dtype=bool)[order_a]
            n_arms = reach.shape[1]
        init = np.full(n_arms, -1, dtype=np.int64)
        if initial_tools is not None:
            for a, t in enumerate(initial_tools):
                init[a] = -1 if t is None else TOOL_CODES[t]
        diff = cents[:, None, :] - cents[None, :, :]
        f_max = float(np.sqrt((diff**2).sum(-1)).max()) if len(cents) > 1 else 1.0
        return TaskContext(
            tools=np.array(
                [TOOL_CODES[part_tools[p]] if setups is None else int(setups[p]) for p in order_a],
                dtype=np.int64,
            ),
            centroids=cents[order_a],
            reachable=reach,
            initial_tools=init,
            f_max=f_max if f_max > 0 else 1.0,
        )


def raw_counts(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> tuple[int, int, float]:
    """(C_parallel, C_change, S_distance) for one arm assignment."""
    arms = np.asarray(arms, dtype=np.int64)
    c_parallel = int(np.count_nonzero(arms[1:] == arms[:-1]))
    c_change = 0
    s_distance = 0.0
    for a in range(ctx.n_arms):
        idx = np.flatnonzero(arms == a)
        if idx.size == 0:
            continue
        tools = ctx.tools[idx]
        c_change += int(np.count_nonzero(tools[1:] != tools[:-1]))
        if ctx.initial_tools[a] >= 0 and tools[0] != ctx.initial_tools[a]:
            c_change += 1
        if idx.size > 1:
            s_distance += float(np.linalg.norm(np.diff(ctx.centroids[idx], axis=0), axis=1).sum())
    return c_parallel, c_change, s_distance


def evaluate(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> TaskObjectives:
    """Normalised objectives of an arm assignment (reachability is *not* checked here)."""
    return objectives_of_counts(ctx, raw_counts(ctx, arms))


def unreachable_steps(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> int:
    """Number of steps assigned to an arm that cannot do them (constraint violation)."""
    arms = np.asarray(arms, dtype=np.int64)
    return int(np.count_nonzero(~ctx.reachable[np.arange(ctx.n), arms]))


def greedy_allocation(ctx: TaskContext) -> npt.NDArray[np.int64]:
    """Fast allocation used inside the sequence GA's ``f_allocation``.

    Walks the steps in order and gives each to the reachable arm with the smallest
    marginal cost (same-arm repeat, tool change, travel), ties to the arm used least.
    O(n * m); no search. Steps no arm can reach go to arm 0 (and count as violations
    in :func:`unreachable_steps`).
    """
    return greedy_scored(ctx)[0]


def greedy_scored(ctx: TaskContext) -> tuple[npt.NDArray[np.int64], tuple[int, int, float], int]:
    """:func:`greedy_allocation` with its ``raw_counts`` and ``unreachable_steps``.

    It runs once per fitness evaluation of the sequence GA (thousands of times per
    run), and each step depends on the previous ones, so it is a scalar loop over plain
    Python lists that also accumulates the counts: numpy per-step calls cost ~10x more
    at these sizes (measured), and a second numpy pass for the counts cost as much as
    the loop itself.
    """
    n, m = ctx.n, ctx.n_arms
    tools = ctx.tools.tolist()
    reach = ctx.reachable.tolist()
    cx, cy, cz = (ctx.centroids[:, i].tolist() for i in range(3))
    last_tool = ctx.initial_tools.tolist()
    last_step = [-1] * m
    used = [0] * m
    arms = [0] * n
    w_par, w_chg, w_dst = 1.0 / max(n, 1), 1.0 / max(n - 1, 1), 1.0 / (max(n, 1) * ctx.f_max)
    prev_arm = -1
    c_parallel = c_change = unreachable = 0
    s_distance = 0.0
    for k in range(n):
        best, best_cost, best_d = 0, math.inf, 0.0
        tk, rk = tools[k], reach[k]
        for a in range(m):
            if not rk[a]:
                continue
            cost = w_par if a == prev_arm else 0.0
            if last_tool[a] >= 0 and last_tool[a] != tk:
                cost += w_chg
            j = last_step[a]
            d = 0.0
            if j >= 0:
                d = math.sqrt((cx[k] - cx[j]) ** 2 + (cy[k] - cy[j]) ** 2 + (cz[k] - cz[j]) ** 2)
                cost += w_dst * d
            cost += 1e-9 * used[a]
            if cost < best_cost:
                best, best_cost, best_d = a, cost, d
        if best_cost == math.inf:  # no arm reaches step k: arm 0, counted as a violation
            unreachable += 1
            j = last_step[0]
            if j >= 0:
                best_d = math.sqrt((cx[k] - cx[j]) ** 2 + (cy[k] - cy[j]) ** 2 + (cz[k] - cz[j]) ** 2)
        c_parallel += best == prev_arm
        c_change += last_tool[best] >= 0 and last_tool[best] != tk
        s_distance += best_d
        arms[k] = best
        last_tool[best] = tk
        last_step[best] = k
        used[best] += 1
        prev_arm = best
    return np.asarray(arms, dtype=np.int64), (c_parallel, int(c_change), s_distance), unreachable


def objectives_of_counts(ctx: TaskContext, counts: tuple[int, int, float]) -> TaskObjectives:
    """Normalised objectives from ``(C_parallel, C_change, S_distance)`` (see the module doc)."""
    n = max(ctx.n, 1)
    c_parallel, c_change, s_distance = counts
    return TaskObjectives(
        parallel=c_parallel / n,
        change=c_change / max(n - 1, 1),
        distance=s_distance / (n * ctx.f_max),
    )


def tool_change_count(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> int:
    return raw_counts(ctx, arms)[1]


def allocation_from_arms(
    ctx: TaskContext, arms: npt.NDArray[np.int64], tools_by_step: Sequence[Tool], method: str
) -> Allocation:
    return Allocation(
        arms=[int(a) for a in arms],
        tools=list(tools_by_step),
        objectives=evaluate(ctx, arms),
        tool_changes=tool_change_count(ctx, arms),
        method=method,
    )
