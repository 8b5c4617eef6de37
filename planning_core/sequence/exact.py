"""Exact optimum of one sequence objective for small assemblies (the GA's test oracle).

Search over removal states (bitsets of removed parts). Pass 1 enumerates every state
reachable through feasible + stable removals and the largest number of parts any order
can remove, ``L``. Pass 2 is a dynamic programme over (state, objective memory) with
``L`` fixed: plans are compared lexicographically like the GA does (more parts removed
first, then the objective), so the optimum is over orders removing ``L`` parts.

The objective memory makes each objective additive over transitions:

* ``difficulty``: the previous step's blocked-direction count;
* ``efficiency``: the previous tool and the running intersection of free-direction
  masks of the current direction segment (greedy segmentation is optimal for a fixed
  order, so the DP over it is exact);
* ``priority``: nothing (a target removed at step k adds its weight * k / (N - 1));
* ``allocation``: the full state of the greedy allocation of
  :func:`planning_core.task.objectives.greedy_allocation` (previous arm, each arm's last
  part and its use count), replayed step by step with the same arithmetic; the returned
  value is re-scored with the real evaluator (and must agree).

Full disassembly only (no ``targets_only``); the default allocation (greedy, every arm
reaching every part unless ``reachable`` is given, no initial tools).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from typing import cast

import numpy as np
import numpy.typing as npt

from planning_core.errors import InputError, LevelFailure
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.sequence.options import OBJECTIVE_NAMES
from planning_core.sequence.state import SequenceModel
from planning_core.structure.model import StructureAnalysis

OBJECTIVES = OBJECTIVE_NAMES  # the sequence objectives, in the order of every objective vector
MAX_STATES = 3_000_000

Transition = tuple[int, int, int]  # (part, free mask, blocked-direction count)


def reachable_states(model: SequenceModel) -> tuple[list[dict[int, list[Transition]]], int]:
    """Layers of removed-set bitsets with their feasible+stable transitions; and L."""
    layers: list[dict[int, list[Transition]]] = []
    current = {0}
    D = model.n_directions
    float_cache: dict[int, bool] = {}
    total = 0
    while current:
        layer: dict[int, list[Transition]] = {}
        nxt: set[int] = set()
        for S in current:
            present = model.all_bits & ~S
            trans: list[Transition] = []
            for q in model.movers:
                q = int(q)
                if (S >> q) & 1:
                    continue
                if not model.fastener_free(q, present):
                    continue
                fm = model.free_mask(q, present)
                if not fm:
                    continue
                after = present & ~(1 << q)
                if model.unsupported_after(q, after):
                    continue
                S2 = S | (1 << q)
                fl = float_cache.get(S2)
                if fl is None:
                    fl = bool(model.floating_in(after))
                    float_cache[S2] = fl
                if fl:
                    continue
                trans.append((q, fm, D - bin(fm).count("1")))
                nxt.add(S2)
            layer[S] = trans
        layers.append(layer)
        total += len(layer)
        if total > MAX_STATES:
            raise LevelFailure("sequence", f"exact search exceeds {MAX_STATES} removal states")
        current = nxt
    L = len(layers) - 1
    return layers, L


def _dp(
    layers: list[dict[int, list[Transition]]],
    L: int,
    init_extra: Hashable,
    step: Callable[[int, Hashable, Transition], tuple[Hashable, float]],
    final: Callable[[int, Hashable, float], float],
) -> tuple[float, list[int]]:
    """Min over paths of length L of ``final(S, extra, sum of step costs)``."""
    frontier: dict[tuple[int, Hashable], float] = {(0, init_extra): 0.0}
    parents: list[dict[tuple[int, Hashable], tuple[tuple[int, Hashable], int]]] = []
    n_states = 1
    for k in range(L):
        layer = layers[k]
        new: dict[tuple[int, Hashable], float] = {}
        par: dict[tuple[int, Hashable], tuple[tuple[int, Hashable], int]] = {}
        for key, cost in frontier.items():
            S, extra = key
            for tr in layer.get(S, ()):
                q = tr[0]
                e2, c = step(k, extra, tr)
                k2 = (S | (1 << q), e2)
                v = cost + c
                old = new.get(k2)
                if old is None or v < old - 1e-15:
                    new[k2] = v
                    par[k2] = (key, q)
        n_states += len(new)
        if n_states > MAX_STATES:
            raise LevelFailure("sequence", f"exact search exceeds {MAX_STATES} DP states")
        parents.append(par)
        frontier = new
    best_key, best_val = None, math.inf
    for key, cost in sorted(frontier.items(), key=lambda kv: (kv[0][0], repr(kv[0][1]))):
        v = final(key[0], key[1], cost)
        if v < best_val - 1e-15:
            best_key, best_val = key, v
    if best_key is None:
        return 1.0, []
    order: list[int] = []
    key = best_key
    for k in range(L - 1, -1, -1):
        key, q = parents[k][key]
        order.append(q)
    order.reverse()
    return best_val, order


def exact_optimum(
    structure: StructureAnalysis | SequenceModel,
    objective: str,
    max_parts: int = 18,
    *,
    reachable: npt.NDArray[np.bool_] | None = None,
    n_arms: int = 2,
    target_weights: dict[int, float] | None = None,
) -> tuple[float, list[int]]:
    """(optimal value, an optimal removal order) of ``objective`` over maximal plans."""
    if objective not in OBJECTIVES:
        raise InputError(
            f"Unknown objective {objective!r}; use one of {', '.join(OBJECTIVES)}.",
            code="invalid-option",
            field="objective",
        )
    model = structure if isinstance(structure, SequenceModel) else SequenceModel.build(structure)
    if model.n > max_parts:
        raise InputError(
            f"The exact search handles at most {max_parts} parts; this assembly has {model.n}.",
            code="too-many-parts",
            field="max_parts",
        )
    layers, L = reachable_states(model)
    if L == 0:
        return 1.0, []
    D = max(model.n_directions, 1)
    tools = model.tool_codes
    N = model.n_movers

    if objective == "difficulty":

        def step(k: int, extra: Hashable, tr: Transition) -> tuple[Hashable, float]:
            deg = tr[2]
            c = deg / D / L
            if extra is not None and L > 1:
                c += abs(deg - int(extra)) / D / (L - 1)  # type: ignore[call-overload]
            return deg, c

        val, order = _dp(layers, L, None, step, lambda S, e, c: 0.5 * c)
    elif objective == "efficiency":

        def step(k: int, extra: Hashable, tr: Transition) -> tuple[Hashable, float]:
            q, fm, _ = tr
            if extra is None:
                return (int(tools[q]), fm), 0.0
            last_tool, mask = cast(tuple[int, int], extra)
            c = 1.0 if tools[q] != last_tool else 0.0
            if mask & fm:
                mask &= fm
            else:
                mask = fm
                c += 1.0
            return (int(tools[q]), mask), c

        denom = 2.0 * (L - 1)
        val, order = _dp(layers, L, None, step, lambda S, e, c: c / denom if L > 1 else 0.0)
    elif objective == "priority":
        targets = list(model.targets)
        if not targets:
            val, order = _dp(layers, L, None, lambda k, e, tr: (None, 0.0), lambda S, e, c: 0.0)
        else:
            tw = target_weights or {}
            w = {t: float(tw.get(t, 1.0)) for t in targets}
            wsum = sum(w.values())
            pden = max(N - 1, 1)

            def step(k: int, extra: Hashable, tr: Transition) -> tuple[Hashable, float]:
                q = tr[0]
                return None, (w[q] * k / pden if q in w else 0.0)

            def final(S: int, extra: Hashable, c: float) -> float:
                return (c + sum(w[t] for t in targets if not (S >> t) & 1)) / wsum

            val, order = _dp(layers, L, None, step, final)
    else:
        val, order = _allocation_dp(model, layers, L, reachable, n_arms)

    # re-score with the GA's own evaluator: the oracle and the GA share one definition
    ev = OrderEvaluator(model, default_allocation(model, reachable, n_arms), target_weights=target_weights)
    dec = ev.score_prefix(np.asarray(order, dtype=np.int64), _blocked_of(model, order))
    real = dec.objectives[OBJECTIVES.index(objective)]
    if abs(real - val) > 1e-9:
        raise LevelFailure(
            "sequence", f"exact {objective}: DP value {val:.12f} disagrees with the evaluator's {real:.12f}"
        )
    return float(real), order


def _blocked_of(model: SequenceModel, order: list[int]) -> npt.NDArray[np.bool_]:
    from planning_core.sequence.feasibility import trace_order

    return trace_order(model, np.asarray(order, dtype=np.int64)).blocked


def _allocation_dp(
    model: SequenceModel,
    layers: list[dict[int, list[Transition]]],
    L: int,
    reachable: npt.NDArray[np.bool_] | None,
    n_arms: int,
) -> tuple[float, list[int]]:
    """Replay of ``greedy_allocation`` inside the DP (see module docstring)."""
    cents = np.asarray(model.structure.centroids, dtype=float)
    diff = cents[:, None, :] - cents[None, :, :]
    dist = np.sqrt((diff**2).sum(-1))
    f_max = float(dist.max()) if len(cents) > 1 else 1.0
    f_max = f_max if f_max > 0 else 1.0
    reach_a = (
        np.ones((model.n, n_arms), dtype=bool) if reachable is None else np.asarray(reachable, dtype=bool)
    )
    m = reach_a.shape[1]
    reach = [[bool(x) for x in row] for row in reach_a]
    tools = [int(t) for t in model.tool_codes]
    # the same float the greedy computes for each pair (np.linalg.norm of a 3-vector)
    norm = [[float(np.linalg.norm(cents[q] - cents[r])) for r in range(model.n)] for q in range(model.n)]
    n = L
    w_par, w_chg, w_dst = 1.0 / max(n, 1), 1.0 / max(n - 1, 1), 1.0 / (max(n, 1) * f_max)
    inc_par, inc_chg, inc_dst = 1.0 / n, 1.0 / max(n - 1, 1), 1.0 / (n * f_max)
    arms = range(m)

    # extra = (prev_arm, last_part per arm (-1 none), used per arm)
    def step(k: int, extra: Hashable, tr: Transition) -> tuple[Hashable, float]:
        prev_arm, last, used = cast(tuple[int, tuple[int, ...], tuple[int, ...]], extra)
        q = tr[0]
        tq = tools[q]
        nq = norm[q]
        best, best_cost = 0, math.inf
        for a in arms:
            if not reach[q][a]:
                continue
            la = last[a]
            cost = w_par * (a == prev_arm)
            cost += w_chg * (la >= 0 and tools[la] != tq)
            if la >= 0:
                cost += w_dst * nq[la]
            cost += 1e-9 * used[a]
            if cost < best_cost:
                best, best_cost = a, cost
        a = best
        la = last[a]
        inc = inc_par * (a == prev_arm)
        if la >= 0:
            inc += inc_chg * (tools[la] != tq) + inc_dst * nq[la]
        new_last = tuple(q if i == a else last[i] for i in arms)
        new_used = tuple(used[i] + (1 if i == a else 0) for i in arms)
        return (a, new_last, new_used), inc

    init = (-1, tuple([-1] * m), tuple([0] * m))
    val, order = _dp(layers, L, init, step, lambda S, e, c: c / 3.0)
    return val, order


__all__ = ["OBJECTIVES", "exact_optimum", "reachable_states"]
