"""Task-level objectives (paper Eq. task) and the fast allocation shared with the sequence level.

Counting rules **(ours, PLANNING.md §Task)**, for removal steps ``k = 0..n-1`` with arm
``A[k]`` and tool ``T[k]``:

* ``C_parallel``: consecutive steps on the same arm (``A[k] == A[k-1]``), the lost
  chances to overlap one arm's tool change with the other arm's work;
* ``C_change``: tool changes summed over arms, i.e. for each arm the number of its
  consecutive tasks whose tools differ, plus one when its first task needs a tool other
  than the arm's initial tool (when that is known); a change of a driver's bit / socket /
  extension counts as one, as the schedule counts it. **Stage turns (ours, issue 11):** each
  turn of the rotary stage the assignment needs adds ``ChangeCosts.turn`` (a pose
  adjustment's time over a tool change's), so the optimiser sees that turning the product
  toward the arm that already holds the right tool (2 s) is cheaper than a tool change (8 s
  at the station plus the travel). With the default :class:`ChangeCosts` (turn 0) it is the
  paper's plain count;
* stage turns: step k on arm a may be done at the stage angles of ``angle_masks[k, a]``
  (bits, :class:`planning_core.motion.reach.Reachability`); the stage stays at an angle as
  long as every step accepts it and turns when the next step does not (the fewest turns for
  the assignment: the running intersection of the masks, restarted at each turn), starting
  from ``start_mask`` (angle 0);
* ``S_distance``: per-arm travel between the centres of mass of consecutive parts it
  removes (metres);
* ``f_max``: the largest distance between two parts' centres of mass.

Normalised: ``f_parallel = C_parallel / n``, ``f_change = C_change / (n - 1)``,
``f_distance = S_distance / (n * f_max)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Tool
from planning_core.task.model import Allocation, TaskObjectives

if TYPE_CHECKING:
    from planning_core.task.makespan import StepTimes

TOOL_CODES: dict[Tool, int] = {Tool.GRIPPER: 0, Tool.SUCTION: 1, Tool.DRIVER: 2}
FIRST_FITTING_CODE = 3
"""Setup codes from this one up are fittings of the library driver (:mod:`planning_core.task.setups`)."""


@dataclass(frozen=True)
class ChangeCosts:
    """The cost of a stage turn in tool changes (see the module doc).

    ``tool_change_s``: one tool change at the station (its change time plus the travel
    allowance, seconds), ``turn``: a pose adjustment of the stage over that. The default
    counts turns as nothing (the paper's plain count of tool changes).

    A bit / socket change (3 s) is not weighted below a tool change on purpose: measured on
    the condenser with the paper's cell (seed 1), weighting it by its time (0.29) cut the
    makespan 9 % but raised the tool changes from 15 to 23, the count the user asked to keep
    low.
    """

    turn: float = 0.0
    tool_change_s: float = 0.0


@dataclass(frozen=True)
class TaskContext:
    """Everything the task objectives need about one removal order, as arrays.

    ``tools[k]`` is the tool code (see ``TOOL_CODES``; or a setup code, which also tells a
    driver's bits apart, :mod:`planning_core.task.setups`) of step k, ``centroids[k]`` the
    centre of mass (metres, assembly frame) of the part removed at step k,
    ``reachable[k, a]`` whether arm a can do step k, ``initial_tools[a]`` the tool code
    arm a starts with (-1: unknown, the first mount is then free). ``angle_masks[k, a]``
    the stage angles (bits) at which arm a may do step k (None: the stage never turns),
    ``start_mask`` the stage's angle before the first step, ``costs`` the weights of
    :class:`ChangeCosts`.
    """

    tools: npt.NDArray[np.int64]
    centroids: npt.NDArray[np.float64]
    reachable: npt.NDArray[np.bool_]
    initial_tools: npt.NDArray[np.int64]
    f_max: float
    angle_masks: npt.NDArray[np.int64] | None = None
    start_mask: int = 1
    costs: ChangeCosts = ChangeCosts()
    times: StepTimes | None = None  # nominal times of the makespan estimate (task.makespan)

    def steps(self, idx: npt.NDArray[np.int64]) -> TaskContext:
        """The context of the steps ``idx`` (a prefix or a sub-order), other fields kept."""
        return replace(
            self,
            tools=self.tools[idx],
            centroids=self.centroids[idx],
            reachable=self.reachable[idx],
            angle_masks=None if self.angle_masks is None else self.angle_masks[idx],
        )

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
        angle_masks: npt.NDArray[np.int64] | None = None,
        costs: ChangeCosts | None = None,
        start_mask: int = 1,
        times: StepTimes | None = None,
    ) -> TaskContext:
        """``reachable`` and ``angle_masks`` are indexed by *part* (n_parts, n_arms); None
        means all reachable / no stage turns. ``setups`` (per part,
        :func:`planning_core.task.setups.setup_codes`) replaces the tool kinds as the codes
        compared for tool changes (a driver's bit change counts too)."""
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
            angle_masks=None if angle_masks is None else np.asarray(angle_masks, dtype=np.int64)[order_a],
            start_mask=int(start_mask),
            costs=costs or ChangeCosts(),
            times=times,
        )


def stage_turns(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> int:
    """The fewest stage turns the assignment needs (see the module doc)."""
    if ctx.angle_masks is None or ctx.n == 0:
        return 0
    masks = ctx.angle_masks[np.arange(ctx.n), np.asarray(arms, dtype=np.int64)].tolist()
    current, turns = ctx.start_mask, 0
    for mk in masks:
        if mk == 0:  # an unreachable step: it will not be planned, the stage stays
            continue
        both = current & mk
        if both:
            current = both
        else:
            current, turns = mk, turns + 1
    return turns


def _changes(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> int:
    """Tool changes summed over the arms (a fitting change counts as one)."""
    count = 0
    for a in range(ctx.n_arms):
        tools = ctx.tools[arms == a]
        if tools.size == 0:
            continue
        count += int(np.count_nonzero(tools[1:] != tools[:-1]))
        first = int(ctx.initial_tools[a])
        if first >= 0 and tools[0] != first:
            count += 1
    return count


def raw_counts(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> tuple[int, float, float]:
    """(C_parallel, C_change, S_distance) for one arm assignment; ``C_change`` includes the
    stage turns weighted by :class:`ChangeCosts` (the plain count with the defaults)."""
    arms = np.asarray(arms, dtype=np.int64)
    c_parallel = int(np.count_nonzero(arms[1:] == arms[:-1]))
    c_change = _changes(ctx, arms) + ctx.costs.turn * stage_turns(ctx, arms)
    s_distance = 0.0
    for a in range(ctx.n_arms):
        idx = np.flatnonzero(arms == a)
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


def greedy_scored(ctx: TaskContext) -> tuple[npt.NDArray[np.int64], tuple[int, float, float], int]:
    """:func:`greedy_allocation` with its ``raw_counts`` and ``unreachable_steps``.

    It runs once per fitness evaluation of the sequence GA (thousands of times per
    run), and each step depends on the previous ones, so it is a scalar loop over plain
    Python lists that also accumulates the counts: numpy per-step calls cost ~10x more
    at these sizes (measured), and a second numpy pass for the counts cost as much as
    the loop itself. The stage state (the angles the current run of steps all accept)
    is carried along as in :func:`stage_turns`, so an arm whose step would turn the
    stage pays ``ChangeCosts.turn``.
    """
    n, m = ctx.n, ctx.n_arms
    tools = ctx.tools.tolist()
    reach = ctx.reachable.tolist()
    masks = ctx.angle_masks.tolist() if ctx.angle_masks is not None else None
    cx, cy, cz = (ctx.centroids[:, i].tolist() for i in range(3))
    last_tool = ctx.initial_tools.tolist()
    last_step = [-1] * m
    used = [0] * m
    arms = [0] * n
    w_par, w_chg, w_dst = 1.0 / max(n, 1), 1.0 / max(n - 1, 1), 1.0 / (max(n, 1) * ctx.f_max)
    w_turn = ctx.costs.turn
    stage = ctx.start_mask
    prev_arm = -1
    c_parallel = unreachable = 0
    c_change = s_distance = 0.0
    for k in range(n):
        best, best_cost, best_d, best_chg = 0, math.inf, 0.0, 0.0
        tk, rk = tools[k], reach[k]
        # no arm reaches step k: it goes to arm 0, scored alike and counted as a violation
        candidates = [a for a in range(m) if rk[a]] or [0]
        unreachable += not rk[candidates[0]]
        for a in candidates:
            cost = w_par if a == prev_arm else 0.0
            lt = last_tool[a]
            chg = 1.0 if lt >= 0 and lt != tk else 0.0
            if masks is not None and masks[k][a] and not stage & masks[k][a]:
                chg += w_turn
            cost += w_chg * chg
            j = last_step[a]
            d = 0.0
            if j >= 0:
                d = math.sqrt((cx[k] - cx[j]) ** 2 + (cy[k] - cy[j]) ** 2 + (cz[k] - cz[j]) ** 2)
                cost += w_dst * d
            cost += 1e-9 * used[a]
            if cost < best_cost:
                best, best_cost, best_d, best_chg = a, cost, d, chg
        if masks is not None and masks[k][best]:
            both = stage & masks[k][best]
            stage = both if both else masks[k][best]
        c_parallel += best == prev_arm
        c_change += best_chg
        s_distance += best_d
        arms[k] = best
        last_tool[best] = tk
        last_step[best] = k
        used[best] += 1
        prev_arm = best
    return np.asarray(arms, dtype=np.int64), (c_parallel, c_change, s_distance), unreachable


def objectives_of_counts(ctx: TaskContext, counts: tuple[int, float, float]) -> TaskObjectives:
    """Normalised objectives from ``(C_parallel, C_change, S_distance)`` (see the module doc)."""
    n = max(ctx.n, 1)
    c_parallel, c_change, s_distance = counts
    return TaskObjectives(
        parallel=c_parallel / n,
        change=c_change / max(n - 1, 1),
        distance=s_distance / (n * ctx.f_max),
    )


def tool_change_count(ctx: TaskContext, arms: npt.NDArray[np.int64]) -> int:
    """Tool changes as the schedule incurs them (a fitting change counts as one)."""
    return _changes(ctx, np.asarray(arms, dtype=np.int64))


def allocation_from_arms(
    ctx: TaskContext, arms: npt.NDArray[np.int64], tools_by_step: Sequence[Tool], method: str
) -> Allocation:
    return Allocation(
        arms=[int(a) for a in arms],
        tools=list(tools_by_step),
        objectives=evaluate(ctx, arms),
        tool_changes=tool_change_count(ctx, arms),
        method=method,
        stage_turns=stage_turns(ctx, arms),
    )
