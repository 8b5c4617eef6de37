"""Final local search on the per-objective extremes **(ours, memetic step)**.

NSGA-III spreads its population over the whole 4-objective front; its extremes are
reached only approximately within a modest budget. After the last generation, each
objective's best plan is hill-climbed by first-improvement over insertion moves of its
prefix (moves of one part to another position of the prefix, tried in random order,
each neighbour repaired and decoded like any child), accepting a neighbour that
lowers that objective without raising the violations. Bounded by ``max_evaluations``
per objective.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from planning_core.sequence.nsga3 import Member
from planning_core.sequence.objectives import OrderEvaluator

Repair = Callable[[npt.NDArray[np.int64], np.random.Generator], npt.NDArray[np.int64]]


def polish_extremes(
    pool: list[Member],
    evaluator: OrderEvaluator,
    repair: Repair | None,
    rng: np.random.Generator,
    max_evaluations: int,
    cancel: Callable[[], bool] | None = None,
) -> list[Member]:
    """Improved members (possibly empty) found from each objective's best in ``pool``."""
    if not pool or max_evaluations <= 0:
        return []
    vmin = min(m.decoded.violations for m in pool)
    basis = [m for m in pool if m.decoded.violations == vmin]
    found: list[Member] = []
    n_obj = len(basis[0].decoded.objectives)
    for k in range(n_obj):
        budget = max_evaluations
        cur = min(basis, key=lambda m: (m.decoded.objectives[k], m.decoded.prefix))
        improved = True
        while improved and budget > 0:
            improved = False
            L = cur.decoded.removed
            moves = [(i, j) for i in range(L) for j in range(L) if j != i]
            order = rng.permutation(len(moves))
            for mi in order:
                if budget <= 0 or (cancel is not None and cancel()):
                    break
                i, j = moves[int(mi)]
                rest = np.delete(cur.genes, i)
                g = np.insert(rest, j, cur.genes[i]).astype(np.int64)
                if repair is not None:
                    g = repair(g, rng)
                dec = evaluator(g)
                budget -= 1
                if (
                    dec.violations <= cur.decoded.violations
                    and dec.objectives[k] < cur.decoded.objectives[k] - 1e-12
                ):
                    cur = Member(g, dec)
                    found.append(cur)
                    improved = True
                    break
    return found
