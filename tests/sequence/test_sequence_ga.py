"""plan_sequence: valid plans, near-exact objectives, determinism, selective disassembly."""

from __future__ import annotations

from collections.abc import Callable
from itertools import permutations

import numpy as np
import pytest
from seq_builders import fig3_structure, stacked_product

from planning_core.errors import InputError, PlanningCancelled
from planning_core.sequence import (
    SequenceModel,
    SequenceOptions,
    SequenceResult,
    check_order,
    exact_optimum,
    plan_sequence,
)
from planning_core.sequence.exact import OBJECTIVES
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.structure.model import StructureAnalysis


def assert_valid_result(s: StructureAnalysis, r: SequenceResult) -> None:
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    removed_max = max(len(c.steps) for c in r.front)
    for cand in [r.chosen, *r.front]:
        check = check_order(model, cand.order)
        assert check.ok, check.failures[:3]
        assert [st.direction for st in cand.steps] == check.directions
        assert len(cand.steps) == removed_max  # the front shares the largest removal count
        assert ev.is_maximal(cand.order)
    left = {p.part for p in r.left_in_place}
    assert left | set(r.chosen.order) == set(range(s.n)) and not left & set(r.chosen.order)
    assert any(p.part == s.base and p.reason == "base (fixture-held)" for p in r.left_in_place)


def best_per_objective(r: SequenceResult) -> list[float]:
    F = np.array([c.objectives.as_tuple() for c in r.front])
    return [float(x) for x in F.min(axis=0)]


def assert_near_exact(
    s: StructureAnalysis,
    r: SequenceResult,
    objectives: tuple[str, ...] = OBJECTIVES,
    tolerance: dict[str, float] | None = None,
) -> None:
    best = best_per_objective(r)
    for name in objectives:
        opt, _ = exact_optimum(s, name)
        got = best[OBJECTIVES.index(name)]
        tol = (tolerance or {}).get(name, 0.05)
        assert got >= opt - 1e-9, (name, got, opt)  # the oracle is a lower bound
        assert got <= opt * (1.0 + tol) + 1e-9, (name, got, opt)


def test_exact_matches_brute_force_on_fig3() -> None:
    s = fig3_structure()
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    decs = [ev(np.asarray(p)) for p in permutations([0, 1, 2, 3, 4, 6])]
    full = [d for d in decs if d.removed == 6]
    assert full  # the paper's example comes apart completely
    for k, name in enumerate(OBJECTIVES):
        opt, order = exact_optimum(s, name)
        assert opt == pytest.approx(min(d.objectives[k] for d in full), abs=1e-12)
        assert check_order(s, order).ok


@pytest.mark.parametrize("seed", [0, 1])
def test_exact_matches_brute_force_on_voxel_products(seed: int) -> None:
    s = stacked_product(seed, n_plates=2)
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    movers = [int(p) for p in model.movers]
    assert 4 <= len(movers) <= 7
    decs = [ev(np.asarray(p)) for p in permutations(movers)]
    top = max(d.removed for d in decs)
    for k, name in enumerate(OBJECTIVES):
        opt, _ = exact_optimum(s, name)
        assert opt == pytest.approx(min(d.objectives[k] for d in decs if d.removed == top), abs=1e-12)


def test_ga_on_hand_made_fig3_is_valid_and_optimal() -> None:
    s = fig3_structure()
    r = plan_sequence(s, SequenceOptions(population=20, generations=15, seed=0))
    assert_valid_result(s, r)
    assert len(r.chosen.steps) == 6 and r.unreachable_targets == []
    assert_near_exact(s, r)
    assert r.history[0].share_feasible == 1.0  # CCC: every initial chromosome is available
    assert len(r.history) == 16 and r.evaluations > 0


def test_ga_on_real_fig3_is_valid_and_optimal() -> None:
    from planning_core.samples import fig3_example
    from planning_core.structure import analyze

    s = analyze(fig3_example())
    r = plan_sequence(s, SequenceOptions(population=20, generations=15, seed=0))
    assert_valid_result(s, r)
    assert_near_exact(s, r)


@pytest.mark.parametrize("name", ["sprinkler", "step_as1"])
def test_ga_on_real_assemblies_is_within_5_percent_of_exact(
    name: str, real_structure: Callable[[str], StructureAnalysis]
) -> None:
    # the paper's settings (population 100, 100 generations); every objective, the
    # allocation oracle included (about a minute of exact search on step_as1)
    s = real_structure(name)
    r = plan_sequence(s, SequenceOptions(seed=0))
    assert_valid_result(s, r)
    assert_near_exact(s, r)


def test_same_seed_same_result_different_seed_may_differ() -> None:
    s = stacked_product(3, n_plates=9)
    opts = SequenceOptions(population=16, generations=8, seed=7)
    a = plan_sequence(s, opts)
    b = plan_sequence(s, opts)
    assert a.chosen.order == b.chosen.order
    assert [c.order for c in a.front] == [c.order for c in b.front]
    assert [h.hypervolume for h in a.history] == [h.hypervolume for h in b.history]
    others = [plan_sequence(s, SequenceOptions(population=16, generations=8, seed=k)) for k in (8, 9, 10)]
    assert any([c.order for c in o.front] != [c.order for c in a.front] for o in others)


def test_targets_only_stops_once_targets_are_out() -> None:
    s = fig3_structure()  # target P7, reachable only after P3, P4, P5, P1, P2
    r = plan_sequence(s, SequenceOptions(population=16, generations=5, seed=0, targets_only=True))
    assert r.chosen.order[-1] == 6 and len(r.chosen.order) == 6
    s2 = stacked_product(1, n_plates=9)
    target = s2.targets[0]
    r = plan_sequence(s2, SequenceOptions(population=16, generations=5, seed=0, targets_only=True))
    assert r.chosen.order[-1] == target  # nothing after the target
    assert check_order(s2, r.chosen.order).ok
    full = plan_sequence(s2, SequenceOptions(population=16, generations=5, seed=0))
    assert len(r.chosen.order) <= len(full.chosen.order)
    assert all("not needed" in p.reason for p in r.left_in_place if p.part != s2.base)


def test_unreachable_targets_are_reported() -> None:
    s = fig3_structure()
    s.targets = [6]
    # make P7 stuck: P6 blocks it along +z too
    s.blocking[4, 6, 5] = True
    s.blocking[5, 5, 6] = True
    r = plan_sequence(s, SequenceOptions(population=12, generations=3, seed=0))
    assert r.unreachable_targets == [6]
    p7 = next(p for p in r.left_in_place if p.part == 6)
    assert "blocked in every direction" in p7.reason and "P6" in p7.reason
    assert len(r.chosen.steps) == 5  # the rest still comes out


def test_progress_and_cancel() -> None:
    s = stacked_product(0, n_plates=6)
    events: list[tuple[float, dict]] = []
    plan_sequence(
        s, SequenceOptions(population=8, generations=4), progress=lambda f, d: events.append((f, d))
    )
    assert [d["generation"] for _, d in events] == [0, 1, 2, 3, 4]
    assert events[-1][0] == pytest.approx(1.0)
    assert {"elapsed_s", "best", "share_feasible"} <= set(events[-1][1])
    calls = {"n": 0}

    def cancel() -> bool:
        calls["n"] += 1
        return calls["n"] > 2

    with pytest.raises(PlanningCancelled):
        plan_sequence(s, SequenceOptions(population=8, generations=50), cancel=cancel)


def test_termination_by_stagnation_and_bad_options() -> None:
    s = fig3_structure()
    r = plan_sequence(s, SequenceOptions(population=12, generations=200, stagnation_generations=3))
    assert len(r.history) < 200 and any("no hypervolume gain" in n for n in r.notes)
    with pytest.raises(InputError) as e:
        plan_sequence(s, SequenceOptions(init="magic"))  # type: ignore[arg-type]
    assert e.value.field == "init"
    with pytest.raises(InputError):
        plan_sequence(s, SequenceOptions(population=2))


@pytest.mark.parametrize("init", ["cc", "random"])
def test_baseline_initialisers_still_yield_valid_plans(init: str) -> None:
    s = stacked_product(4, n_plates=7)
    r = plan_sequence(s, SequenceOptions(population=20, generations=10, init=init, seed=1))  # type: ignore[arg-type]
    assert_valid_result(s, r)
    assert r.init_method == init


def test_json_export_has_the_sequence() -> None:
    s = fig3_structure()
    r = plan_sequence(s, SequenceOptions(population=12, generations=3))
    doc = r.to_json(s.part_names, s.directions)
    assert [st["name"] for st in doc["sequence"]][-1] in ("P7", "P1", "P2")
    assert doc["removed"] == 6 and doc["left_in_place"][0]["name"] == "P6"
