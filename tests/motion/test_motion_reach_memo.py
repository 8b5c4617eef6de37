"""``ReachMemo``: rows kept across the feedback rounds give the result of a fresh call.

The parts draw from one generator in part order, so a row is reused only when the part's
inputs and the generator's state at its turn both equal an earlier call's; the first part
whose blocking changed (a learned precedence) and every part after it are asked again.
"""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.assembly.model import Assembly
from planning_core.cell import Cell, default_cell
from planning_core.fixture import with_precedences
from planning_core.motion import MotionOptions
from planning_core.motion.reach import Reachability, ReachMemo, reachability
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


def _precedence(s: StructureAnalysis, then: int) -> StructureAnalysis:
    """``then`` may not leave while some part that does not block it yet is present."""
    first = next(j for j in range(s.n) if j not in (then, s.base) and not s.blocking[:, then, j].all())
    return with_precedences(s, [(first, then)])


def test_a_repeated_call_takes_every_row_from_the_memo(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    memo = ReachMemo()
    first = reachability(asm, s, cell, memo=memo)
    assert memo.hits == 0
    _same(reachability(asm, s, cell, memo=memo), first)
    assert memo.hits == s.n
    assert first.matrix.sum() > 50 and first.reasons  # a real answer, with unreachable pairs too


def test_rows_before_the_first_changed_part_are_kept_and_the_result_is_a_fresh_calls(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    memo = ReachMemo()
    reachability(asm, s, cell, memo=memo)
    # a part with random draws before and after it, so that a stale generator state would show
    then = 40
    learned = _precedence(s, then)
    hits = memo.hits
    kept = reachability(asm, learned, cell, memo=memo)
    # parts 0 .. then-1: same inputs, same generator state; ``then`` itself is asked again (the
    # parts after it are kept too where its draws left the generator as before)
    assert then <= memo.hits - hits < s.n
    _same(kept, reachability(asm, learned, cell))


def test_a_memo_starts_empty_for_other_options_or_another_cell(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    memo = ReachMemo()
    reachability(asm, s, cell, memo=memo)
    other = reachability(asm, s, cell, MotionOptions(seed=5), memo=memo)
    assert memo.hits == 0
    _same(other, reachability(asm, s, cell, MotionOptions(seed=5)))
    reachability(asm, s, Cell.build(default_cell()), MotionOptions(seed=5), memo=memo)
    assert memo.hits == 0  # an equal cell, but another object: not trusted


def test_after_a_part_that_draws_otherwise_every_later_part_is_asked_again(condenser) -> None:  # type: ignore[no-untyped-def]
    """Part 12 held by the base in every direction: it no longer samples grasps, so the
    generator reaches part 13 in another state, and no later row may be reused."""
    asm, s, cell = condenser
    memo = ReachMemo()
    reachability(asm, s, cell, memo=memo)
    pinned = with_precedences(s, [(s.base, 12)])
    kept = reachability(asm, pinned, cell, memo=memo)
    assert memo.hits == 12
    assert kept.reasons[(12, 0)] == "blocked by the base part in every direction"
    _same(kept, reachability(asm, pinned, cell))
