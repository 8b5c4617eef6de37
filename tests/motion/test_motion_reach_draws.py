"""Reachability rows do not depend on which other parts are asked, where, or in what order.

Each part draws from its own random stream (``part_rng`` of the seed, the part and the
estimate's ``draw``), so two worker processes give the rows of one, and a part asked alone
gives its row of the whole matrix; another ``draw`` (the next motion feedback round) is a
new estimate.
"""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.assembly.model import Assembly
from planning_core.cell import Cell, default_cell
from planning_core.motion import MotionOptions
from planning_core.motion.context import MotionContext
from planning_core.motion.reach import Reachability, _PartJob, reachability
from planning_core.parallel import can_fork
from planning_core.samples import SAMPLES
from planning_core.structure import analyze
from planning_core.structure.model import StructureAnalysis


@pytest.fixture(scope="module")
def condenser() -> tuple[Assembly, StructureAnalysis, Cell]:
    asm = SAMPLES["condenser"]()
    return asm, analyze(asm), Cell.build(default_cell())


def _same(a: Reachability, b: Reachability) -> None:
    assert np.array_equal(a.matrix, b.matrix)
    assert np.array_equal(a.angle_masks, b.angle_masks)
    assert a.reasons == b.reasons
    assert a.angles == b.angles


@pytest.mark.skipif(not can_fork(), reason="no fork start method on this platform")
def test_two_processes_give_the_rows_of_one(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    one = reachability(asm, s, cell, processes=1)
    two = reachability(asm, s, cell, processes=2)
    _same(one, two)
    assert one.matrix.sum() > 50 and one.reasons  # a real answer, with unreachable pairs too


def test_a_part_asked_alone_gets_its_row_of_the_matrix(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    o = MotionOptions(seed=4)
    whole = reachability(asm, s, cell, o, draw=2)
    job = _PartJob(MotionContext.build(asm, s, cell, o, None), s, cell, o, True, 2)
    for p in (s.n - 1, 40, 3):  # out of order, in a fresh context
        row = job(p)
        assert list(row.reachable) == whole.matrix[p].tolist()
        assert [why for why in row.reasons] == [whole.reasons.get((p, a)) for a in range(len(cell.arms))]


def test_another_draw_is_another_estimate(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    draws = [reachability(asm, s, cell, draw=d) for d in range(4)]
    # the grasp sampler and IK restarts draw anew: the reasons' sampled figures differ
    assert len({tuple(sorted(r.reasons.items())) for r in draws}) > 1
    _same(reachability(asm, s, cell, draw=3), draws[3])  # and each draw is reproducible
