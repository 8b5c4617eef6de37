"""Supported removal (issue 10): the other arm holds a part while its last hold is removed,
then carries it off as the very next step; never two at once, never later."""

from __future__ import annotations

import numpy as np
from seq_builders import from_relations

from planning_core.assembly.model import PartKind
from planning_core.sequence.feasibility import check_order, trace_order
from planning_core.sequence.objectives import OrderEvaluator
from planning_core.sequence.repair import PriorityRepair
from planning_core.sequence.state import SequenceModel

F, R, B = PartKind.FASTENER, PartKind.REGULAR, PartKind.BASE
SIDE = ["+x", "-x", "+y", "-y"]


def hanging_bracket():
    """A bracket screwed up under a plate (the base): only the screw holds it against gravity.
    A lid lies on top of the plate."""
    base, bracket, screw, lid = range(4)
    return from_relations(
        ["plate", "bracket", "screw", "lid"],
        [B, R, F, R],
        base,
        blocks=[
            (screw, base, [*SIDE, "+z"]),
            (screw, bracket, SIDE),
            (bracket, screw, [*SIDE, "-z"]),  # the head under the bracket
            (bracket, base, ["+z"]),
            (lid, base, ["-z"]),
        ],
        contacts=[(bracket, base), (lid, base)],
        connections=[(screw, bracket), (screw, base)],
    )


def _free(no_alloc: object) -> tuple[object, int]:  # the allocation hook: no arm constraints
    from planning_core.task.objectives import TaskObjectives

    return TaskObjectives(0.0, 0.0, 0.0), 0


def test_strict_stability_refuses_and_supported_removal_allows_the_pair() -> None:
    s = hanging_bracket()
    _, bracket, screw, lid = range(4)
    strict = SequenceModel.build(s)
    supported = SequenceModel.build(s, supported=True)
    order = np.array([screw, bracket, lid])
    assert not check_order(strict, order).stable
    tr = trace_order(supported, order)
    assert tr.first_failure() == 3
    assert list(tr.carried_after) == [bracket, -1, -1]
    assert supported.supported_pair(screw, supported.all_bits) == bracket
    assert strict.supported_pair(screw, strict.all_bits) == -1


def test_the_held_part_must_leave_at_once() -> None:
    s = hanging_bracket()
    base, bracket, screw, lid = range(4)
    m = SequenceModel.build(s, supported=True)
    late = trace_order(m, np.array([screw, lid, bracket]))
    assert late.first_failure() == 0, "the bracket would hang from nothing while the lid leaves"
    # a prefix never ends on a supported step: its carry-off belongs to it. Here a cup sits in
    # the bracket: carrying the bracket off would leave the cup with nothing under it, and the
    # arm carrying the bracket cannot hold the cup too, so the pair fails and so does the step
    cup = 4
    with_cup = from_relations(
        ["plate", "bracket", "screw", "lid", "cup"],
        [B, R, F, R, R],
        base,
        blocks=[
            (screw, base, [*SIDE, "+z"]),
            (screw, bracket, SIDE),
            (bracket, screw, [*SIDE, "-z"]),
            (bracket, base, ["+z"]),
            (lid, base, ["-z"]),
            (cup, bracket, ["-z"]),
        ],
        contacts=[(bracket, base), (lid, base), (cup, bracket)],
        connections=[(screw, bracket), (screw, base)],
    )
    mc = SequenceModel.build(with_cup, supported=True)
    tr = trace_order(mc, np.array([screw, bracket, cup, lid]))
    assert tr.first_failure() == 0
    assert mc.supported_pair(screw, mc.all_bits) == -1


def test_repair_and_objectives_know_the_pair() -> None:
    s = hanging_bracket()
    _, bracket, screw, lid = range(4)
    m = SequenceModel.build(s, supported=True)
    repaired = PriorityRepair(m)(np.array([screw, lid, bracket]))
    assert trace_order(m, repaired).first_failure() == 3
    i = list(repaired).index(screw)
    assert repaired[i + 1] == bracket
    ev = OrderEvaluator(m, _free)  # type: ignore[arg-type]
    dec = ev(repaired)
    assert dec.removed == 3
    assert dec.steps[i].holds == bracket and all(st.holds == -1 for k, st in enumerate(dec.steps) if k != i)
    strict_eff = OrderEvaluator(SequenceModel.build(s, stability=False), _free)(repaired).objectives[1]  # type: ignore[arg-type]
    assert dec.objectives[1] > strict_eff, "a supported step costs like a change"
