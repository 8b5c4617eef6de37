"""The repair operator is the priority-list decoder its module describes, step for step.

The operator keeps feasibility incrementally, scans candidates as bitsets and skips parts
known to stay unstable; the reference below does none of that (it asks the model about
every remaining part at every step), so any shortcut that changes a decision shows here.
"""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.samples import generate_product
from planning_core.sequence import SequenceModel, initialise
from planning_core.sequence.feasibility import trace_order
from planning_core.sequence.operators import insertion_mutation, order_crossover, swap_mutation
from planning_core.sequence.repair import PriorityRepair
from planning_core.structure import analyze


def reference_repair(m: SequenceModel, child: np.ndarray) -> list[int]:
    L = trace_order(m, child).first_failure()
    out = [int(x) for x in child[:L]]
    present = m.all_bits
    for x in out:
        present &= ~(1 << x)
    remaining = [int(x) for x in child[L:]]
    while remaining:
        pick: tuple[int, int] | None = None
        for x in remaining:
            if not (m.fastener_free(x, present) and m.any_free(x, present)):
                continue
            if m.stable_after(x, present & ~(1 << x)):
                pick = (x, -1)
                break
            h = m.supported_pair(x, present)
            if h >= 0 and h in remaining:
                pick = (x, h)
                break
        if pick is None:
            break
        for q in pick:
            if q >= 0:
                remaining.remove(q)
                out.append(q)
                present &= ~(1 << q)
    return out + remaining


@pytest.mark.parametrize(("kind", "supported"), [("condenser", True), ("enclosure", False)])
def test_repair_equals_the_reference_decoder(kind: str, supported: bool) -> None:
    model = SequenceModel.build(analyze(generate_product(74, seed=3, kind=kind)), supported=supported)
    rng = np.random.default_rng(7)
    parents = [np.asarray(p, dtype=np.int64) for p in initialise(model, "ccc", 12, rng)]
    parents += [np.asarray(p, dtype=np.int64) for p in initialise(model, "random", 4, rng)]
    repair = PriorityRepair(model)
    changed = 0
    for i in range(150):
        a, b = parents[rng.integers(len(parents))], parents[rng.integers(len(parents))]
        child, _ = order_crossover(a, b, rng)
        child = swap_mutation(child, rng) if i % 2 else insertion_mutation(child, rng)
        got = repair(child)
        assert got.tolist() == reference_repair(model, child), i
        assert sorted(got.tolist()) == sorted(child.tolist())
        changed += got.tolist() != child.tolist()
    assert changed > 20  # the children really needed repairing
