"""Task-level NSGA-III: reachability, greedy baseline, exhaustive oracle, determinism."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planning_core.assembly.model import Tool
from planning_core.errors import InputError, PlanningCancelled
from planning_core.task import (
    TaskContext,
    TaskObjectives,
    TaskOptions,
    choose,
    evaluate,
    greedy_allocation,
    make_allocation_evaluator,
    optimise_allocation,
    unreachable_steps,
)
from planning_core.task.objectives import greedy_scored, raw_counts, tool_change_count

TOOLS = list(Tool)


def random_case(
    n: int, seed: int, p_unreach: float = 0.25, n_arms: int = 2
) -> tuple[TaskContext, list[Tool], list[Tool], np.ndarray, np.ndarray]:
    """Random parts: tools, centroids (metres) and per-part reachability, all steps reachable."""
    rng = np.random.default_rng(seed)
    part_tools = [TOOLS[i] for i in rng.integers(0, 3, n)]
    cents = rng.uniform(-0.3, 0.3, (n, 3))
    reach = rng.random((n, n_arms)) > p_unreach
    reach[~reach.any(axis=1), int(rng.integers(n_arms))] = True
    order = [int(x) for x in rng.permutation(n)]
    ctx = TaskContext.build(order, part_tools, cents, reach, n_arms, [Tool.GRIPPER, Tool.DRIVER][:n_arms])
    tools_by_step = [part_tools[p] for p in order]
    return ctx, tools_by_step, part_tools, cents, reach


def test_never_unreachable_when_reachable_exists() -> None:
    for seed in range(4):
        ctx, tools, *_ = random_case(40, seed, p_unreach=0.4)
        alloc = optimise_allocation(ctx, TaskOptions(population=24, generations=20, seed=seed), tools)
        assert unreachable_steps(ctx, np.array(alloc.arms)) == 0
        for arms, _ in alloc.front:
            assert unreachable_steps(ctx, np.array(arms)) == 0


def test_step_no_arm_reaches_is_reported_not_hidden() -> None:
    _, _, part_tools, cents, reach = random_case(12, 3)
    reach = reach.copy()
    reach[5] = False  # part 5: no arm reaches it
    order = list(range(12))
    ctx = TaskContext.build(order, part_tools, cents, reach, 2, None)
    alloc = optimise_allocation(ctx, TaskOptions(population=16, generations=10), part_tools)
    assert unreachable_steps(ctx, np.array(alloc.arms)) == 1
    assert any("no arm can reach steps 5" in note for note in alloc.notes)


def test_at_least_as_good_as_greedy_on_summed_objective() -> None:
    for seed in range(5):
        ctx, tools, *_ = random_case(60, 100 + seed)
        greedy = evaluate(ctx, greedy_allocation(ctx)).total
        options = TaskOptions(population=32, generations=30, seed=seed, choice="min_total")
        alloc = optimise_allocation(ctx, options, tools)
        assert alloc.objectives.total <= greedy + 1e-12
        assert alloc.objectives == evaluate(ctx, np.array(alloc.arms))


@pytest.mark.parametrize(("n", "seed"), [(6, 1), (8, 2), (10, 3), (10, 4)])
def test_finds_exhaustive_optimum_of_each_objective(n: int, seed: int) -> None:
    ctx, tools, *_ = random_case(n, seed, p_unreach=0.2)
    best = [np.inf, np.inf, np.inf]
    for arms_t in itertools.product(range(2), repeat=n):
        arms = np.array(arms_t, dtype=np.int64)
        if unreachable_steps(ctx, arms):
            continue
        o = evaluate(ctx, arms)
        best = [min(b, v) for b, v in zip(best, (o.parallel, o.change, o.distance), strict=True)]
    alloc = optimise_allocation(ctx, TaskOptions(population=40, generations=60, seed=seed), tools)
    found = [
        min(o.parallel for _, o in alloc.front),
        min(o.change for _, o in alloc.front),
        min(o.distance for _, o in alloc.front),
    ]
    assert found == pytest.approx(best, abs=1e-12)


def test_front_is_mutually_non_dominated() -> None:
    ctx, tools, *_ = random_case(30, 9)
    alloc = optimise_allocation(ctx, TaskOptions(population=24, generations=25), tools)
    vecs = [(o.parallel, o.change, o.distance) for _, o in alloc.front]
    assert len(set(vecs)) == len(vecs)
    for a in vecs:
        for b in vecs:
            dominates = all(x <= y for x, y in zip(a, b, strict=True)) and a != b
            assert not dominates
    assert (alloc.arms, alloc.objectives) in [(list(a), o) for a, o in alloc.front]


def test_same_seed_same_result() -> None:
    ctx, tools, *_ = random_case(50, 21)
    opts = TaskOptions(population=20, generations=15, seed=7)
    a = optimise_allocation(ctx, opts, tools)
    b = optimise_allocation(ctx, opts, tools)
    assert a.arms == b.arms
    assert a.front == b.front


def test_one_and_two_point_crossover_run() -> None:
    ctx, tools, *_ = random_case(25, 5)
    greedy = evaluate(ctx, greedy_allocation(ctx)).total
    for kind in ("one_point", "two_point"):
        options = TaskOptions(population=16, generations=15, crossover=kind, choice="min_total")
        alloc = optimise_allocation(ctx, options, tools)
        assert alloc.objectives.total <= greedy + 1e-12
        assert unreachable_steps(ctx, np.array(alloc.arms)) == 0


def test_three_arms() -> None:
    ctx, tools, *_ = random_case(20, 8, n_arms=3)
    alloc = optimise_allocation(ctx, TaskOptions(population=24, generations=15), tools)
    assert set(alloc.arms) <= {0, 1, 2}
    assert unreachable_steps(ctx, np.array(alloc.arms)) == 0


def test_progress_and_cancel() -> None:
    ctx, tools, *_ = random_case(20, 2)
    seen: list[float] = []
    optimise_allocation(
        ctx, TaskOptions(population=8, generations=5), tools, progress=lambda f, d: seen.append(f)
    )
    assert seen == sorted(seen) and seen[-1] == pytest.approx(1.0) and len(seen) == 5
    with pytest.raises(PlanningCancelled):
        optimise_allocation(ctx, TaskOptions(population=8, generations=5), tools, cancel=lambda: True)


def test_bad_input_is_an_input_error() -> None:
    ctx, tools, *_ = random_case(10, 1)
    with pytest.raises(InputError):
        optimise_allocation(ctx, TaskOptions(), tools[:-1])
    wrong = [Tool.SUCTION if t != Tool.SUCTION else Tool.DRIVER for t in tools]
    with pytest.raises(InputError):
        optimise_allocation(ctx, TaskOptions(), wrong)
    with pytest.raises(InputError):
        TaskOptions(population=2)
    with pytest.raises(InputError):
        TaskOptions(crossover="pmx")  # type: ignore[arg-type]


def test_allocation_evaluator_shares_the_objective_definition() -> None:
    _, _, part_tools, cents, reach = random_case(30, 4)
    init = [Tool.GRIPPER, Tool.DRIVER]
    greedy_eval = make_allocation_evaluator(part_tools, cents, reach, 2, init, method="greedy")
    ga_eval = make_allocation_evaluator(part_tools, cents, reach, 2, init, method="ga")
    rng = np.random.default_rng(0)
    for _ in range(3):
        order = [int(x) for x in rng.permutation(30)][:25]  # a prefix: selective disassembly
        ctx = TaskContext.build(order, part_tools, cents, reach, 2, init)
        expect = evaluate(ctx, greedy_allocation(ctx))
        got, violations = greedy_eval(order)
        assert violations == 0
        assert (got.parallel, got.change) == (expect.parallel, expect.change)
        assert got.distance == pytest.approx(expect.distance, rel=1e-12)
        ga_obj, ga_viol = ga_eval(order)
        assert ga_viol == 0 and ga_obj.total <= expect.total + 1e-12
    with pytest.raises(InputError):
        greedy_eval([0, 99])


@pytest.mark.parametrize("seed", range(6))
def test_greedy_counts_in_loop_equal_the_separate_count(seed: int) -> None:
    n = 9 + 7 * seed
    rng = np.random.default_rng(seed)
    part_tools = [TOOLS[i] for i in rng.integers(0, 3, n)]
    cents = rng.uniform(-0.3, 0.3, (n, 3))
    reach = rng.random((n, 2)) > 0.35  # some steps reachable by no arm
    init = [[Tool.GRIPPER, None], None, [Tool.DRIVER, Tool.SUCTION]][seed % 3]
    ctx = TaskContext.build([int(x) for x in rng.permutation(n)], part_tools, cents, reach, 2, init)
    arms, counts, unreachable = greedy_scored(ctx)
    assert arms.tolist() == greedy_allocation(ctx).tolist()
    expect = raw_counts(ctx, arms)
    assert counts[:2] == expect[:2] and counts[2] == pytest.approx(expect[2], rel=1e-12)
    assert unreachable == unreachable_steps(ctx, arms)
    assert unreachable == int((~ctx.reachable.any(axis=1)).sum())


def test_choice_rules() -> None:
    ctx, _, *_ = random_case(4, 0)
    a = np.array([0, 0, 0, 0], dtype=np.int64)
    b = np.array([0, 1, 0, 1], dtype=np.int64)
    c = np.array([1, 1, 0, 0], dtype=np.int64)
    front = [
        (a, TaskObjectives(0.0, 0.9, 0.9)),  # best parallel, worst elsewhere
        (b, TaskObjectives(0.5, 0.5, 0.5)),  # balanced: closest to the ideal point
        (c, TaskObjectives(0.9, 0.0, 0.2)),  # smallest sum
    ]
    assert choose(ctx, front, "min_total") == 2
    assert choose(ctx, front, "ideal") == 1
    counts = [tool_change_count(ctx, arms) for arms, _ in front]
    assert counts[choose(ctx, front, "fewest_changes")] == min(counts)


def test_time_budget_stops_early() -> None:
    ctx, tools, *_ = random_case(40, 6)
    alloc = optimise_allocation(ctx, TaskOptions(population=16, generations=10_000, time_budget_s=0.3), tools)
    assert any("time budget" in note for note in alloc.notes)
    assert unreachable_steps(ctx, np.array(alloc.arms)) == 0
