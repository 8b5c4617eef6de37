"""Local search on the per-objective extremes of the front **(ours, memetic step)**.

NSGA-III spreads its population over the whole 4-objective front; within a modest
budget it reaches each objective's extreme only approximately. After the last
generation each objective's best plans are improved by variable-neighbourhood descent
(VND) over their decoded prefix:

1. *block insertion* (or-opt): move a segment of 1..``max_block`` consecutive removals
   to another position of the prefix. Segments matter for the integer-valued
   efficiency objective: a pair of nuts that must leave together changes nothing when
   moved one by one, and a direction/tool run only shortens when they move at once;
2. *swap* of two removals.

Moves are tried in random order (the run's Generator) with first improvement; after
an improvement the descent restarts at neighbourhood 1. Every neighbour is repaired and
decoded like any GA child. A neighbour is accepted when it does not raise the
violations and it is lexicographically better on (objective k, sum of the other
objectives): ties on the objective (plateaus are common: efficiency counts changes)
are broken towards better plans on the rest of the front, and the strict order rules
out cycling.

The descent starts from the ``starts`` best distinct plans of objective k (they often
lie in different basins). The budget is ``max_evaluations`` decodings per objective,
shared by its starts; what an objective leaves unspent (its descents converged, or its
best is already 0, the lower bound) goes to the next one. Cached prefixes count too, so
the run is deterministic for a seed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from planning_core.errors import PlanningCancelled
from planning_core.sequence.nsga3 import Member
from planning_core.sequence.objectives import Decoded, OrderEvaluator

Repair = Callable[[npt.NDArray[np.int64], np.random.Generator], npt.NDArray[np.int64]]
Move = tuple[int, int, int, int]  # (kind, i, j, length): kind 0 = block insertion, 1 = swap


def default_budget(population: int, generations: int, n_movers: int) -> int:
    """Evaluations per objective when the options leave it open **(ours)**.

    ``8 L^2`` (about four cycles of both neighbourhoods: enough to converge on small
    products, measured on step_as1 and Sprinkler), bounded by a quarter of the GA's own
    evaluations (``P G / 4``) and by ``1.2e5 / L`` (an evaluation costs roughly in
    proportion to L: a 133-part product then spends ~900 per objective, about 8 s next
    to a 43 s GA run, keeping 100 x 100 under a minute); never fewer than one
    generation's worth (``P``)."""
    L = max(n_movers, 1)
    return max(population, min(population * generations // 4, 8 * L * L, 120_000 // L))


def _key(dec: Decoded, k: int) -> tuple[float, float]:
    obj = dec.objectives
    return (obj[k], sum(obj) - obj[k])


def accepts(a: Decoded, b: Decoded, k: int) -> bool:
    """Is ``a`` accepted over the incumbent ``b`` for objective ``k``?"""
    if a.violations != b.violations:
        return a.violations < b.violations
    ka, kb = _key(a, k), _key(b, k)
    if ka[0] < kb[0] - 1e-12:
        return True
    return abs(ka[0] - kb[0]) <= 1e-12 and ka[1] < kb[1] - 1e-12


def neighbourhood(L: int, kind: int, max_block: int, rng: np.random.Generator) -> list[Move]:
    """Every move of neighbourhood ``kind`` on a prefix of length ``L``, shuffled."""
    if kind == 0:
        moves = [
            (0, i, j, ln)
            for ln in range(1, min(max_block, L - 1) + 1)
            for i in range(L - ln + 1)
            for j in range(L - ln + 1)
            if j != i
        ]
    else:
        moves = [(1, i, j, 1) for i in range(L) for j in range(i + 1, L)]
    return [moves[int(k)] for k in rng.permutation(len(moves))]


def apply_move(genes: npt.NDArray[np.int64], move: Move) -> npt.NDArray[np.int64]:
    """The chromosome after ``move`` (block insertion: the segment lands at index j of
    the chromosome without it)."""
    kind, i, j, ln = move
    if kind == 1:
        g = genes.copy()
        g[i], g[j] = g[j], g[i]
        return g
    seg = genes[i : i + ln]
    rest = np.concatenate([genes[:i], genes[i + ln :]])
    return np.concatenate([rest[:j], seg, rest[j:]]).astype(np.int64)


def polish_extremes(
    pool: list[Member],
    evaluator: OrderEvaluator,
    repair: Repair | None,
    rng: np.random.Generator,
    max_evaluations: int,
    cancel: Callable[[], bool] | None = None,
    *,
    starts: int = 2,
    max_block: int = 3,
    objectives: Sequence[int] | None = None,
) -> list[Member]:
    """Improved members (possibly empty) found from each objective's best in ``pool``.

    ``objectives``: indices of the objectives to polish (default: all, in order)."""
    if not pool or max_evaluations <= 0:
        return []
    vmin = min(m.decoded.violations for m in pool)
    basis: dict[tuple[int, ...], Member] = {}
    for m in pool:
        if m.decoded.violations == vmin:
            basis.setdefault(m.decoded.prefix, m)
    members = sorted(basis.values(), key=lambda m: m.decoded.prefix)
    found: list[Member] = []
    n_obj = len(members[0].decoded.objectives)
    budget = 0
    for k in range(n_obj) if objectives is None else objectives:
        # unspent budget carries over: objectives whose descent converges early (or that
        # are already at their lower bound 0) leave more to the harder ones
        budget += max_evaluations
        ranked = sorted(members, key=lambda m: (_key(m.decoded, k), m.decoded.prefix))
        if ranked[0].decoded.objectives[k] <= 1e-12:
            continue
        for start in ranked[:starts]:
            budget = _descend(start, k, evaluator, repair, rng, budget, cancel, max_block, found)
            if budget <= 0:
                break
    return found


def _descend(
    start: Member,
    k: int,
    evaluator: OrderEvaluator,
    repair: Repair | None,
    rng: np.random.Generator,
    budget: int,
    cancel: Callable[[], bool] | None,
    max_block: int,
    found: list[Member],
) -> int:
    """VND from ``start`` on objective ``k``; appends improvements, returns the budget left.

    Each neighbourhood's shuffled move list is scanned cyclically: after an improvement
    the scan goes on from the next move rather than from the top (the moves just
    rejected are unlikely to improve the new incumbent right away), and a neighbourhood
    is exhausted once a whole cycle brings nothing.
    """
    cur = start
    lists: dict[tuple[int, int], list[Move]] = {}  # (kind, prefix length) -> shuffled moves
    pos: dict[tuple[int, int], int] = {}
    kind = 0
    while kind < 2 and budget > 0:
        key = (kind, cur.decoded.removed)
        if key not in lists:
            lists[key] = neighbourhood(key[1], kind, max_block, rng)
            pos[key] = 0
        moves = lists[key]
        improved = False
        for _ in range(len(moves)):
            if budget <= 0:
                break
            if cancel is not None and cancel():
                raise PlanningCancelled("sequence planning cancelled")
            move = moves[pos[key]]
            pos[key] = (pos[key] + 1) % len(moves)
            g = apply_move(cur.genes, move)
            if repair is not None:
                g = repair(g, rng)
            dec = evaluator(g)
            budget -= 1
            if accepts(dec, cur.decoded, k):
                cur = Member(g, dec)
                found.append(cur)
                improved = True
                break
        kind = 0 if improved else kind + 1
    return budget
