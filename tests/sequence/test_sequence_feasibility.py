"""check_order: each rule rejected with the right reason; vectorised trace == step-by-step."""

from __future__ import annotations

import numpy as np
import pytest
from seq_builders import fig3_structure, from_relations, stacked_product

from planning_core.assembly.model import PartKind
from planning_core.sequence import SequenceModel, check_order
from planning_core.sequence.feasibility import choose_directions, trace_order

P1, P2, P3, P4, P5, P6, P7 = range(7)
F, R, B = PartKind.FASTENER, PartKind.REGULAR, PartKind.BASE


def rules(check) -> list[tuple[int, int, str]]:
    return [(f.step, f.part, f.rule) for f in check.failures]


def test_paper_order_is_feasible_and_stable() -> None:
    c = check_order(fig3_structure(), [P3, P4, P5, P1, P2, P7])
    assert c.ok and c.failures == [] and c.prefix == 6
    assert c.directions == [4] * 6  # all along +z


def test_fastener_still_attached_names_the_fasteners() -> None:
    c = check_order(fig3_structure(), [P3, P5])
    assert (1, P5, "fastener-attached") in rules(c)
    f = next(f for f in c.failures if f.rule == "fastener-attached")
    assert "P4" in f.reason and "P3" not in f.reason  # P3 is already out
    assert not c.feasible and c.prefix == 1


def test_blocked_names_the_blocker_per_direction() -> None:
    c = check_order(fig3_structure(), [P1])
    assert rules(c) == [(0, P1, "blocked")]
    reason = c.failures[0].reason
    assert "+z by P5" in reason and "-z by P6" in reason
    assert c.directions == [-1]


def test_base_not_last_duplicate_unknown() -> None:
    s = fig3_structure()
    c = check_order(s, [P3, P6, P4])
    assert (1, P6, "base-not-last") in rules(c)
    assert "P4" in next(f.reason for f in c.failures if f.rule == "base-not-last")
    assert check_order(s, [P3, P4, P5, P1, P2, P7, P6]).ok  # base last is fine
    c = check_order(s, [P3, P3])
    assert rules(c) == [(1, P3, "duplicate")]
    c = check_order(s, [P3, 42])
    assert rules(c) == [(1, 42, "unknown-part")]
    assert c.prefix == 1


def _tower(gap_to_base: bool, c_touches_base: bool):
    """Base 0, plate A (1) on the base, block C (2) on A; A slides out along +x."""
    contacts = [(0, 1), (1, 2)] + ([(0, 2)] if c_touches_base else [])
    blocks = [(1, 0, ["-z"]), (2, 1, ["-z"] if not gap_to_base else [])]
    if gap_to_base:
        blocks.append((2, 0, ["-z"]))  # C is carried by the base (through a gap), not by A
    return from_relations(["base", "A", "C"], [B, R, R], 0, blocks=blocks, contacts=contacts)


def test_unstable_unsupported_and_floating() -> None:
    # C rests on A and touches only A: removing A leaves it unsupported and floating
    c = check_order(_tower(gap_to_base=False, c_touches_base=False), [1])
    assert sorted(r for _, _, r in rules(c)) == ["unstable-floating", "unstable-unsupported"]
    assert all("C" in f.reason and "removing A" in f.reason for f in c.failures)
    assert c.feasible and not c.stable
    # C also touches the base but rests on A only: unsupported, not floating
    c = check_order(_tower(gap_to_base=False, c_touches_base=True), [1])
    assert rules(c) == [(0, 1, "unstable-unsupported")]
    # C is held from below by the base but touches only A: floating, not unsupported
    c = check_order(_tower(gap_to_base=True, c_touches_base=False), [1])
    assert rules(c) == [(0, 1, "unstable-floating")]
    # removing C first then A is fine
    assert check_order(_tower(gap_to_base=False, c_touches_base=False), [2, 1]).ok
    # stability can be switched off
    assert check_order(_tower(gap_to_base=False, c_touches_base=False), [1], stability=False).ok


def test_targets_only_judges_up_to_the_last_target() -> None:
    s = fig3_structure()  # target P7
    bad_tail = [P3, P4, P5, P1, P2, P7, P6, 99]
    assert not check_order(s, bad_tail).ok
    c = check_order(s, bad_tail, targets_only=True)
    assert c.ok and c.removed_targets and c.judged_steps == 6
    c = check_order(s, [P3, P4], targets_only=True)
    assert not c.removed_targets


def _reference_first_failure(model: SequenceModel, order: list[int]) -> int:
    present = model.all_bits
    for k, p in enumerate(order):
        ok, _ = model.removable(p, present)
        if not ok:
            return k
        present &= ~(1 << p)
    return len(order)


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_trace_matches_step_by_step(seed: int) -> None:
    model = SequenceModel.build(stacked_product(seed, n_plates=7))
    rng = np.random.default_rng(seed)
    top_down = list(range(model.n - 1, 0, -1))
    orders = [top_down] + [list(map(int, rng.permutation(model.movers))) for _ in range(40)]
    # near-valid orders: the top-down order with a few swaps
    for _ in range(40):
        o = list(top_down)
        i, j = rng.choice(len(o), size=2, replace=False)
        o[i], o[j] = o[j], o[i]
        orders.append(o)
    for o in orders:
        tr = trace_order(model, np.asarray(o, dtype=np.int64))
        assert tr.first_failure() == _reference_first_failure(model, o)


def test_direction_choice_minimises_changes() -> None:
    # masks: {0,1}, {1}, {1,2}, {2}, {0} -> 1,1,1 / 2 / 0 is 2 changes; 1,1,2,2,0 too
    dirs, changes = choose_directions([0b011, 0b010, 0b110, 0b100, 0b001], [0, 1, 2])
    assert changes == 2
    assert dirs[0] == dirs[1] == 1 and dirs[4] == 0
    assert all((m >> d) & 1 for d, m in zip(dirs, [0b011, 0b010, 0b110, 0b100, 0b001], strict=True))


def test_a_bolt_waits_for_its_nut() -> None:
    # base 0, plate 1 clamped by bolt 2 (head on top, +z out) and nut 3 under the base
    F, R, B = PartKind.FASTENER, PartKind.REGULAR, PartKind.BASE
    s = from_relations(
        ["base", "plate", "bolt", "nut"],
        [B, R, F, F],
        0,
        blocks=[
            (1, 0, ["-z"]),  # the plate rests on the base
            (2, 1, ["-z", "+x", "-x", "+y", "-y"]),
            (3, 0, ["+z", "+x", "-x", "+y", "-y"]),
        ],
        connections=[(2, 1), (2, 0), (3, 2), (3, 0)],  # the nut fixes the bolt, not vice versa
        contacts=[(1, 0)],
    )
    c = check_order(s, [2, 3, 1])
    assert (0, 2, "fastener-attached") in rules(c)
    assert "nut" in next(f.reason for f in c.failures if f.part == 2)
    assert check_order(s, [3, 2, 1]).ok
    assert s.fastened_by(2) == [3] and s.fastened_by(3) == [] and s.fastened_by(1) == [2]
