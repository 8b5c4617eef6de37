"""Stage turns and time-weighted changes in the task objectives (issue 11, item 2)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from planning_core.assembly.model import Tool
from planning_core.task import TaskContext, TaskOptions, optimise_allocation
from planning_core.task.makespan import DEFAULT_TIMES
from planning_core.task.objectives import (
    FIRST_FITTING_CODE,
    ChangeCosts,
    greedy_scored,
    raw_counts,
    stage_turns,
    tool_change_count,
)

TOOLS = list(Tool)


def _ctx(masks: list[list[int]], tools: list[Tool] | None = None, **kw: object) -> TaskContext:
    n = len(masks)
    tools = tools or [Tool.GRIPPER] * n
    cents = np.zeros((n, 3))
    return TaskContext.build(range(n), tools, cents, None, 2, None, angle_masks=np.array(masks), **kw)  # type: ignore[arg-type]


def _turns_by_enumeration(masks: list[int], start: int, n_angles: int) -> int:
    """The fewest angle changes over every angle sequence the masks admit (oracle)."""
    best = None
    choices = [[i for i in range(n_angles) if m >> i & 1] if m else [None] for m in masks]
    for seq in itertools.product(*choices):
        current, turns = start.bit_length() - 1, 0
        for a in seq:
            if a is None:
                continue
            if a != current:
                current, turns = a, turns + 1
        best = turns if best is None else min(best, turns)
    return 0 if best is None else best


@pytest.mark.parametrize("seed", range(12))
def test_stage_turns_is_the_fewest_the_masks_admit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    masks = rng.integers(0, 16, (n, 2))  # four angles; 0 = the arm cannot do the step
    arms = rng.integers(0, 2, n)
    ctx = _ctx(masks.tolist())
    chosen = masks[np.arange(n), arms].tolist()
    assert stage_turns(ctx, arms) == _turns_by_enumeration(chosen, 1, 4)


def test_without_masks_the_stage_never_turns_and_counts_are_plain() -> None:
    tools = [Tool.DRIVER, Tool.GRIPPER, Tool.DRIVER, Tool.SUCTION]
    ctx = TaskContext.build(range(4), tools, np.zeros((4, 3)), None, 2, None)
    arms = np.array([0, 0, 0, 1])
    assert stage_turns(ctx, arms) == 0
    assert raw_counts(ctx, arms)[1] == tool_change_count(ctx, arms) == 2


def test_turns_are_weighted_and_fitting_changes_count_one() -> None:
    # one arm, driver fittings A B A, then a gripper; angles: step 2 needs a turn
    setups = [FIRST_FITTING_CODE, FIRST_FITTING_CODE + 1, FIRST_FITTING_CODE, 0]
    tools = [Tool.DRIVER, Tool.DRIVER, Tool.DRIVER, Tool.GRIPPER]
    masks = [[0b0001, 0b0001], [0b0001, 0b0001], [0b0100, 0b0100], [0b0100, 0b0100]]
    costs = ChangeCosts(turn=0.2, tool_change_s=10.0)
    ctx = TaskContext.build(range(4), tools, np.zeros((4, 3)), None, 2, None, setups, np.array(masks), costs)
    arms = np.zeros(4, dtype=np.int64)
    assert tool_change_count(ctx, arms) == 3  # two fitting swaps + driver -> gripper
    assert stage_turns(ctx, arms) == 1
    assert raw_counts(ctx, arms)[1] == pytest.approx(3 + 0.2)


@pytest.mark.parametrize("seed", range(8))
def test_greedy_counts_equal_the_separate_count_with_turns(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 10 + 5 * seed
    setups = rng.integers(0, FIRST_FITTING_CODE + 3, n).tolist()
    tools = [Tool.DRIVER if c >= 2 else TOOLS[c] for c in setups]
    masks = rng.integers(0, 16, (n, 2))
    reach = masks > 0
    costs = ChangeCosts(turn=float(rng.uniform(0, 1)), tool_change_s=10.0)
    order = [int(x) for x in rng.permutation(n)]
    cents = rng.uniform(-0.3, 0.3, (n, 3))
    ctx = TaskContext.build(order, tools, cents, reach, 2, None, setups, masks, costs)
    arms, counts, _ = greedy_scored(ctx)
    expect = raw_counts(ctx, arms)
    assert counts[0] == expect[0]
    assert counts[1] == pytest.approx(expect[1], rel=1e-12)
    assert counts[2] == pytest.approx(expect[2], rel=1e-12)


def _two_tool_cell_case(turn: float) -> tuple[TaskContext, list[Tool]]:
    """Arm 0 starts with the driver, arm 1 with suction; drivers and suction alternate. Each
    arm may do any step at its own angle (arm 0 at angle 0, arm 1 at angle 2): giving every
    step to the arm that holds its tool turns the stage at each step, keeping one arm changes
    tools at each step."""
    n = 8
    tools = [Tool.DRIVER if k % 2 == 0 else Tool.SUCTION for k in range(n)]
    masks = np.array([[0b0001, 0b0100]] * n)
    costs = ChangeCosts(turn=turn, tool_change_s=10.5)
    cents = np.zeros((n, 3))
    cents[:, 0] = np.linspace(0, 0.01, n)
    # the makespan estimate of the choice rule sees the same price of a turn
    times = replace(DEFAULT_TIMES, turn_s=turn * DEFAULT_TIMES.station_s)
    ctx = TaskContext.build(
        range(n),
        tools,
        cents,
        None,
        2,
        [Tool.DRIVER, Tool.SUCTION],
        angle_masks=masks,
        costs=costs,
        times=times,
    )
    return ctx, tools


def test_the_optimiser_turns_the_stage_when_a_turn_is_cheaper_than_a_tool_change() -> None:
    ctx, tools = _two_tool_cell_case(turn=2.0 / 10.5)
    alloc = optimise_allocation(ctx, TaskOptions(population=24, generations=30, seed=1), tools)
    assert alloc.tool_changes == 0
    assert alloc.arms == [0, 1] * 4
    assert alloc.stage_turns == 7


def test_the_optimiser_changes_tools_when_a_turn_is_dearer() -> None:
    ctx, tools = _two_tool_cell_case(turn=3.0)  # a turn costs three tool changes
    alloc = optimise_allocation(ctx, TaskOptions(population=24, generations=30, seed=1), tools)
    assert alloc.stage_turns < 7
    assert alloc.tool_changes > 0
