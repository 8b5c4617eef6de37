"""The greedy arm allocation compiled with numba: the sequence GA's ``f_allocation``.

:func:`planning_core.task.objectives.greedy_scored` stays the reference; this module gives the
same arms, counts and objectives bit for bit (``tests/sequence/test_sequence_kernels.py``):

* the same float operations in the same order (no fastmath, so no reassociation or fused
  multiply-adds);
* the squared differences of the travel distance go through libm's ``pow`` like Python's
  ``x ** 2``: with a constant exponent LLVM would turn ``pow(x, 2.0)`` into ``x * x``, which
  differs from ``pow`` in the last bit for about one value in a thousand, so the exponent
  is passed in at run time (``_TWO``).

:class:`GreedyAllocation` is the hook ``make_allocation_evaluator(method="greedy")`` returns;
the sequence level recognises it and scores a whole population in one call
(:func:`greedy_batch`). The kernels are ``cache=True`` (see
:mod:`planning_core.sequence.kernels` on the cache directory).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planning_core.errors import InputError
from planning_core.jit import jit
from planning_core.task.model import TaskObjectives
from planning_core.task.objectives import TaskContext

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]
_TWO = np.array([2.0])
MAX_TABLE = 2048  # parts up to which the n x n distance table is precomputed (32 MB)


@jit
def _dist(c: F64, a: int, b: int, two: F64) -> float:
    """math.sqrt((x_a - x_b) ** 2 + (y_a - y_b) ** 2 + (z_a - z_b) ** 2), as Python does it."""
    e = two[0]
    return math.sqrt(
        math.pow(c[a, 0] - c[b, 0], e) + math.pow(c[a, 1] - c[b, 1], e) + math.pow(c[a, 2] - c[b, 2], e)
    )


@jit
def distances(c: F64, two: F64) -> F64:
    """``_dist`` of every ordered pair of parts (the greedy looks them up)."""
    n = c.shape[0]
    out = np.zeros((n, n), dtype=np.float64)
    for a in range(n):
        for b in range(n):
            out[a, b] = _dist(c, a, b, two)
    return out


@jit
def greedy_counts(
    order: I64,
    n: int,
    tools: I64,
    reach: npt.NDArray[np.bool_],
    masks: I64,
    has_masks: bool,
    cent: F64,
    initial: I64,
    f_max: float,
    w_turn: float,
    start_mask: int,
    two: F64,
    dist: F64,
    arms: I64,
) -> tuple[int, float, float, int]:
    """greedy_scored on the steps ``order[:n]`` (part indices; the per-part arrays are
    indexed by part): fills ``arms[:n]``, returns (C_parallel, C_change, S_distance,
    unreachable steps). ``dist``: :func:`distances`, or an empty array to compute them here."""
    m = reach.shape[1]
    table = dist.shape[0] > 0
    last_tool = initial.copy()
    last_step = np.full(m, -1, dtype=np.int64)
    used = np.zeros(m, dtype=np.int64)
    w_par = 1.0 / max(n, 1)
    w_chg = 1.0 / max(n - 1, 1)
    w_dst = 1.0 / (max(n, 1) * f_max)
    stage = start_mask
    prev_arm = -1
    c_parallel = 0
    unreachable = 0
    c_change = 0.0
    s_distance = 0.0
    for k in range(n):
        part = order[k]
        best, best_cost, best_d, best_chg = 0, math.inf, 0.0, 0.0
        tk = tools[part]
        # no arm reaches step k: it goes to arm 0, scored alike and counted as a violation
        reached = False
        for a in range(m):
            reached = reached or reach[part, a]
        if not reached:
            unreachable += 1
        for a in range(m):
            if not (reach[part, a] or (not reached and a == 0)):
                continue
            cost = w_par if a == prev_arm else 0.0
            lt = last_tool[a]
            chg = 1.0 if lt >= 0 and lt != tk else 0.0
            if has_masks and masks[part, a] != 0 and (stage & masks[part, a]) == 0:
                chg += w_turn
            cost += w_chg * chg
            j = last_step[a]
            d = 0.0
            if j >= 0:
                d = dist[part, order[j]] if table else _dist(cent, part, order[j], two)
                cost += w_dst * d
            cost += 1e-9 * used[a]
            if cost < best_cost:
                best, best_cost, best_d, best_chg = a, cost, d, chg
        if has_masks and masks[part, best] != 0:
            both = stage & masks[part, best]
            stage = both if both != 0 else masks[part, best]
        if best == prev_arm:
            c_parallel += 1
        c_change += best_chg
        s_distance += best_d
        arms[k] = best
        last_tool[best] = tk
        last_step[best] = k
        used[best] += 1
        prev_arm = best
    return c_parallel, c_change, s_distance, unreachable


@jit
def greedy_batch(
    orders: I64,
    lengths: I64,
    tools: I64,
    reach: npt.NDArray[np.bool_],
    masks: I64,
    has_masks: bool,
    cent: F64,
    initial: I64,
    f_max: float,
    w_turn: float,
    start_mask: int,
    two: F64,
    dist: F64,
    f_alloc: F64,
    violations: I64,
) -> None:
    """``f_allocation`` (the task total over 3, clamped to [0, 1]) and the unreachable steps of
    the prefix ``orders[i, :lengths[i]]`` of every row; an empty prefix scores 1 with none."""
    arms = np.zeros(max(orders.shape[1], 1), dtype=np.int64)
    for i in range(orders.shape[0]):
        n = lengths[i]
        if n == 0:
            f_alloc[i] = 1.0
            violations[i] = 0
            continue
        cp, cc, sd, un = greedy_counts(
            orders[i],
            n,
            tools,
            reach,
            masks,
            has_masks,
            cent,
            initial,
            f_max,
            w_turn,
            start_mask,
            two,
            dist,
            arms,
        )
        # objectives_of_counts, then TaskObjectives.total, in the same order
        nn = max(n, 1)
        total = cp / nn + cc / max(nn - 1, 1) + sd / (nn * f_max)
        v = total / 3.0
        v = v if v > 0.0 else 0.0
        f_alloc[i] = v if v < 1.0 else 1.0
        violations[i] = un


class GreedyAllocation:
    """``(order) -> (TaskObjectives, unreachable steps)`` of the greedy allocation on the
    context ``full`` (every part, in part order: per-part tools, reach, angle masks)."""

    def __init__(self, full: TaskContext) -> None:
        self.full = full
        self.n_parts = full.n
        self.tools = np.ascontiguousarray(full.tools, dtype=np.int64)
        self.reach = np.ascontiguousarray(full.reachable, dtype=np.bool_)
        self.has_masks = full.angle_masks is not None
        self.masks = (
            np.ascontiguousarray(full.angle_masks, dtype=np.int64)
            if full.angle_masks is not None
            else np.zeros((full.n, full.n_arms), dtype=np.int64)
        )
        self.centroids = np.ascontiguousarray(full.centroids, dtype=np.float64)
        self.initial = np.ascontiguousarray(full.initial_tools, dtype=np.int64)
        self.f_max = float(full.f_max)
        self.w_turn = float(full.costs.turn)
        self.start_mask = int(full.start_mask)
        # the pair distances, computed once (n^2 pow calls) unless the table would be large
        n = len(self.centroids)
        self.dist = distances(self.centroids, _TWO) if n <= MAX_TABLE else np.zeros((0, 0), dtype=np.float64)

    def counts(self, order: I64) -> tuple[I64, tuple[int, float, float], int]:
        """(arms, (C_parallel, C_change, S_distance), unreachable) like ``greedy_scored``."""
        arms = np.zeros(max(len(order), 1), dtype=np.int64)
        cp, cc, sd, un = greedy_counts(
            order,
            len(order),
            self.tools,
            self.reach,
            self.masks,
            self.has_masks,
            self.centroids,
            self.initial,
            self.f_max,
            self.w_turn,
            self.start_mask,
            _TWO,
            self.dist,
            arms,
        )
        return arms[: len(order)], (int(cp), float(cc), float(sd)), int(un)

    def __call__(self, order: Sequence[int] | I64) -> tuple[TaskObjectives, int]:
        idx = np.ascontiguousarray(order, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_parts):
            raise InputError("Removal order names a part that does not exist.", code="unknown-part")
        if idx.size == 0:
            return TaskObjectives(0.0, 0.0, 0.0), 0
        _, (cp, cc, sd), unreachable = self.counts(idx)
        # objectives_of_counts on the steps' context, which needs only their number and f_max
        n = idx.size
        obj = TaskObjectives(parallel=cp / n, change=cc / max(n - 1, 1), distance=sd / (n * self.f_max))
        return obj, unreachable

    def batch(self, orders: I64, lengths: I64) -> tuple[F64, I64]:
        """(f_allocation, unreachable steps) per row's prefix (see :func:`greedy_batch`)."""
        f = np.zeros(len(orders), dtype=np.float64)
        v = np.zeros(len(orders), dtype=np.int64)
        greedy_batch(
            orders,
            lengths,
            self.tools,
            self.reach,
            self.masks,
            self.has_masks,
            self.centroids,
            self.initial,
            self.f_max,
            self.w_turn,
            self.start_mask,
            _TWO,
            self.dist,
            f,
            v,
        )
        return f, v
