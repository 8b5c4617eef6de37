"""``map_parts`` gives the results of running the job in turn, in item order, with 1 or N
worker processes; a worker's exception reaches the caller; ``cancel`` stops it."""

from __future__ import annotations

import os

import numpy as np
import pytest

from planning_core import parallel
from planning_core.errors import PlanningCancelled
from planning_core.parallel import can_fork, map_parts


class _Draws:
    """A job over a context that cannot be pickled (a lambda), drawing from a per-item stream."""

    def __init__(self) -> None:
        self.scale = lambda x: 3.0 * x  # inherited by fork, never pickled

    def __call__(self, item: int) -> tuple[int, float, int]:
        rng = np.random.default_rng([11, item])
        return item, self.scale(float(rng.random())), os.getpid()


needs_fork = pytest.mark.skipif(not can_fork(), reason="no fork start method on this platform")


@needs_fork
def test_results_equal_in_turn_and_in_two_processes_in_item_order() -> None:
    items = [5, 0, 17, 3, 9, 12, 1, 8, 30, 2]
    serial = list(map_parts(_Draws(), items, processes=1))
    forked = list(map_parts(_Draws(), items, processes=2))
    assert [i for i, _ in forked] == items
    assert [r[:2] for _, r in forked] == [r[:2] for _, r in serial]
    assert {r[2] for _, r in serial} == {os.getpid()}
    assert os.getpid() not in {r[2] for _, r in forked}  # the work did run in other processes
    assert parallel._JOB is None  # the parent keeps no reference to the job


def test_few_items_or_one_process_run_in_this_process() -> None:
    for processes, items in ((1, list(range(20))), (4, [1, 2, 3])):  # 3 items: less than one chunk each
        out = list(map_parts(_Draws(), items, processes=processes))
        assert {r[2] for _, r in out} == {os.getpid()}
        assert [i for i, _ in out] == items


class _Fails:
    def __call__(self, item: int) -> int:
        if item == 7:
            raise ValueError(f"part {item} is broken")
        return item


@needs_fork
@pytest.mark.parametrize("processes", [1, 2])
def test_an_exception_in_the_job_reaches_the_caller(processes: int) -> None:
    with pytest.raises(ValueError, match="part 7 is broken"):
        list(map_parts(_Fails(), list(range(16)), processes=processes))


@pytest.mark.parametrize("processes", [1, 2])
def test_cancel_stops_between_results(processes: int) -> None:
    seen: list[int] = []

    def cancel() -> bool:
        return len(seen) >= 5

    with pytest.raises(PlanningCancelled):
        for i, _ in map_parts(_Fails(), list(range(6, 0, -1)) + list(range(8, 40)), processes, cancel):
            seen.append(i)
    assert 5 <= len(seen) < 38
