"""Local search on the front's extremes: moves, acceptance, budget, cancellation."""

from __future__ import annotations

import numpy as np
import pytest
from seq_builders import stacked_product

from planning_core.errors import PlanningCancelled
from planning_core.sequence import SequenceModel, check_order, exact_optimum, initialise
from planning_core.sequence.exact import OBJECTIVES
from planning_core.sequence.nsga3 import Member
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.sequence.polish import accepts, apply_move, default_budget, neighbourhood, polish_extremes
from planning_core.sequence.repair import PriorityRepair


def test_block_insertion_and_swap_moves() -> None:
    g = np.arange(7, dtype=np.int64)
    # the segment [2, 3] lands at index 4 of the chromosome without it: 0 1 4 5 | 2 3 | 6
    assert apply_move(g, (0, 2, 4, 2)).tolist() == [0, 1, 4, 5, 2, 3, 6]
    assert apply_move(g, (0, 5, 0, 1)).tolist() == [5, 0, 1, 2, 3, 4, 6]
    assert apply_move(g, (1, 1, 5, 1)).tolist() == [0, 5, 2, 3, 4, 1, 6]
    assert g.tolist() == list(range(7))  # moves never alter their input


def test_budget_grows_with_size_and_stays_bounded() -> None:
    assert default_budget(100, 100, 3) == 100  # never below one generation's worth
    assert default_budget(100, 100, 17) == 8 * 17 * 17
    assert default_budget(50, 50, 17) == 625  # a quarter of the GA's evaluations
    assert default_budget(100, 100, 133) == 120_000 // 133  # cost grows with the prefix
    assert default_budget(100, 100, 1200) == 100 < default_budget(200, 100, 1200) == 200


def _pool(seed: int) -> tuple[SequenceModel, OrderEvaluator, list[Member]]:
    s = stacked_product(seed, n_plates=3)
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    chroms = initialise(model, "random", 6, np.random.default_rng(seed))
    repair = PriorityRepair(model)
    members = []
    for c in chroms:
        g = repair(np.asarray(c, dtype=np.int64))
        members.append(Member(g, ev(g)))
    return model, ev, members


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("k", range(4))
def test_descent_ends_in_a_local_optimum(seed: int, k: int) -> None:
    model, ev, pool = _pool(seed)
    repair = PriorityRepair(model)
    rng = np.random.default_rng(seed)
    found = polish_extremes(pool, ev, repair, rng, 20_000, starts=1, objectives=[k])
    vmin = min(m.decoded.violations for m in pool)
    start = min(
        (m for m in pool if m.decoded.violations == vmin),
        key=lambda m: (m.decoded.objectives[k], sum(m.decoded.objectives), m.decoded.prefix),
    )
    end = found[-1] if found else start
    assert end.decoded.violations <= vmin  # improvements never trade parts for objectives
    assert end.decoded.objectives[k] <= start.decoded.objectives[k] + 1e-12
    assert check_order(model, list(end.decoded.prefix)).ok
    opt, _ = exact_optimum(model, OBJECTIVES[k])
    assert end.decoded.objectives[k] >= opt - 1e-9
    # converged: no block insertion or swap of the final plan is accepted
    L = end.decoded.removed
    for move in [*neighbourhood(L, 0, 3, rng), *neighbourhood(L, 1, 3, rng)]:
        dec = ev(repair(apply_move(end.genes, move)))
        assert not accepts(dec, end.decoded, k), move


def test_budget_and_cancellation_are_honoured() -> None:
    model, ev, pool = _pool(0)
    e0 = ev.evaluations
    polish_extremes(pool, ev, PriorityRepair(model), np.random.default_rng(0), 7)
    assert ev.evaluations - e0 <= 4 * 7
    assert polish_extremes(pool, ev, None, np.random.default_rng(0), 0) == []
    with pytest.raises(PlanningCancelled):
        polish_extremes(pool, ev, None, np.random.default_rng(0), 100, cancel=lambda: True)
