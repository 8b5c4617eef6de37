"""The task level's makespan estimate and the ``min_makespan`` choice rule (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.task.ga import choose
from planning_core.task.makespan import StepTimes, estimated_makespan
from planning_core.task.model import TaskObjectives
from planning_core.task.objectives import TaskContext

G, S, D = 0, 1, 2  # gripper, suction, driver codes (fittings: 3, 4, ...)
TIMES = StepTimes(operation_s=(1.0, 1.0, 4.0), motion_s=2.0, station_s=10.0, fitting_s=5.0, turn_s=2.0)


def _ctx(codes: list[int], initial: list[int], masks: list[list[int]] | None = None) -> TaskContext:
    n = len(codes)
    return TaskContext(
        tools=np.array(codes, dtype=np.int64),
        centroids=np.zeros((n, 3)),
        reachable=np.ones((n, len(initial)), dtype=bool),
        initial_tools=np.array(initial, dtype=np.int64),
        f_max=1.0,
        angle_masks=None if masks is None else np.array(masks, dtype=np.int64),
        times=TIMES,
    )


def test_hand_computed_schedules() -> None:
    ctx = _ctx([D, G, D, G], initial=[D, G])
    # each arm keeps its tool: four S3 in a row (6 + 3 + 6 + 3)
    assert estimated_makespan(ctx, np.array([0, 1, 0, 1])) == pytest.approx(18.0)
    # one arm does all: three station changes on the chain (6 + 10 + 3 + 10 + 6 + 10 + 3)
    assert estimated_makespan(ctx, np.array([0, 0, 0, 0])) == pytest.approx(48.0)
    # step 1 on arm 1 needs its 10 s station change (from t = 0, arm 1 is idle): 6 s of it
    # hide under step 0; step 3's change waits for arm 1's step 1 to end (16 + 10)
    ctx2 = _ctx([D, D, D, G], initial=[D, G])
    assert estimated_makespan(ctx2, np.array([0, 1, 0, 1])) == pytest.approx(29.0)


def test_fitting_changes_and_turns() -> None:
    # two fittings of one driver: a 5 s change, hidden under the other arm's S3 only in part
    ctx = _ctx([3, 4], initial=[-1, G])
    assert estimated_makespan(ctx, np.array([0, 0])) == pytest.approx(6 + 5 + 6)
    # a turn between steps whose masks do not meet adds its 2 s to the chain
    turned = _ctx([G, G], initial=[G, G], masks=[[1, 1], [2, 2]])
    assert estimated_makespan(turned, np.array([0, 1])) == pytest.approx(3 + 2 + 3)
    kept = _ctx([G, G], initial=[G, G], masks=[[3, 3], [1, 1]])
    assert estimated_makespan(kept, np.array([0, 1])) == pytest.approx(6.0)


def test_min_makespan_is_not_alternation() -> None:
    # screws then a cover, twice: alternating arms makes every step change tool; giving the
    # driver to arm 0 and the cover to arm 1 makes none
    ctx = _ctx([D, D, D, G, D, D, G], initial=[D, G])
    alternate = np.array([0, 1, 0, 1, 0, 1, 0])
    dedicated = np.array([0, 0, 0, 1, 0, 0, 1])
    front = [
        (alternate, TaskObjectives(0.0, 0.5, 0.3)),  # what f_parallel rewards: smallest sum
        (dedicated, TaskObjectives(0.6, 0.0, 0.3)),
    ]
    assert choose(ctx, front, "min_total") == 0
    assert choose(ctx, front, "min_makespan") == 1
    assert estimated_makespan(ctx, dedicated) < estimated_makespan(ctx, alternate)


def test_the_bound_puts_every_change_on_the_chain() -> None:
    ctx = _ctx([D, D, D, G], initial=[D, G])
    arms = np.array([0, 1, 0, 1])
    # overlapping: 29 s (above); the bound adds both station changes in full: 6+10+6+6+10+3
    assert estimated_makespan(ctx, arms, overlap=False) == pytest.approx(41.0)
    assert estimated_makespan(ctx, arms, overlap=False) >= estimated_makespan(ctx, arms)
    # no change at all: both the same
    same = np.array([0, 0, 0, 1])
    assert (
        estimated_makespan(ctx, same, overlap=False) == estimated_makespan(ctx, same) == pytest.approx(21.0)
    )
