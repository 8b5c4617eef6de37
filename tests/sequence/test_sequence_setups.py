"""Setup codes in the sequence objective: a driver's bit change counts as a tool change in
``f_efficiency`` (the schedule spends a tool-change task on it)."""

from __future__ import annotations

import numpy as np
import pytest
from seq_builders import from_relations

from planning_core.assembly.model import PartKind, Tool
from planning_core.errors import InputError
from planning_core.sequence import SequenceModel
from planning_core.sequence.objectives import OrderEvaluator, default_allocation

# a base plate and four screws standing on it, each free along +z: two take bit A, two bit B
NAMES = ["plate", "m3_a", "m4_a", "m3_b", "m4_b"]
SETUPS = [0, 3, 4, 3, 4]  # plate: gripper; screws: the first and second fitting of the library


def _structure():  # type: ignore[no-untyped-def]
    kinds = [PartKind.REGULAR] + [PartKind.FASTENER] * 4
    tools = [Tool.GRIPPER] + [Tool.DRIVER] * 4
    return from_relations(
        NAMES,
        kinds,
        0,
        blocks=[(i, 0, ["-z", "+x", "-x", "+y", "-y"]) for i in range(1, 5)],
        connections=[(i, 0) for i in range(1, 5)],
        tools=tools,
    )


def _efficiency(model: SequenceModel, order: list[int]) -> float:
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    return ev(np.asarray(order)).objectives[1]


def test_bit_changes_count_in_efficiency_with_setups() -> None:
    s = _structure()
    by_kind = SequenceModel.build(s)
    by_setup = SequenceModel.build(s, setups=SETUPS)
    grouped, interleaved = [1, 3, 2, 4], [1, 2, 3, 4]
    # by tool kind every screw is "driver": the two orders cost the same
    assert _efficiency(by_kind, grouped) == pytest.approx(_efficiency(by_kind, interleaved))
    # with the setups the interleaved order pays three bit changes, the grouped one one
    assert _efficiency(by_setup, grouped) < _efficiency(by_setup, interleaved)
    assert list(by_setup.tool_codes) == SETUPS


def test_setups_of_the_wrong_length_name_the_field() -> None:
    with pytest.raises(InputError) as e:
        SequenceModel.build(_structure(), setups=[0, 3, 4])
    assert e.value.field == "setups"
