"""Run one job per item in worker processes, with the same results as running them in turn.

The planning levels are CPU-bound Python (the GIL rules out threads), and some of their work
is a set of independent questions over one large, unpicklable context (fcl objects, meshes):
the structure level's contact pairs, for example. :func:`map_parts` forks worker processes
that inherit the job (copy-on-write, nothing is pickled but the items and the results) and
yields the results in item order. A job whose result depends only on its item (no random
draws shared with other items, no shared mutable state) gives byte-identical plans with 1 or
N processes; that is the contract for every caller, and the tests check it.

Not every loop over parts qualifies: the reachability check draws grasps and IK restarts from
one generator part after part, so a part's verdict depends on the draws of the parts before
it. Giving each part its own stream would make it parallel, but changes the draws and so the
plans; with the per-part draw the condenser planned fewer removals in 6 of 7 seeds. Those
seeds share one reachability draw, though (the pipeline runs the check with the default
motion options, seed 0), so that compares two draws, not two methods: it stays serial until
the check is seeded per plan (``bench/RESULTS.md``, session 12).
"""

from __future__ import annotations

import logging
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from planning_core.errors import PlanningCancelled

log = logging.getLogger(__name__)

R = TypeVar("R")
R_co = TypeVar("R_co", covariant=True)


class PartJob(Protocol[R_co]):
    """``job(item) -> result``; what it reads it holds itself (inherited by the workers)."""

    def __call__(self, item: int, /) -> R_co: ...


# the job the forked workers run: set just before the pool forks, read only in the children
_JOB: Callable[[int], Any] | None = None

CHUNK_ITEMS = 4
"""Items per task sent to a worker by default: small, so that workers stay balanced when items
differ a lot in cost; a caller whose neighbouring items share work passes a larger ``chunk``."""


def can_fork() -> bool:
    """Whether worker processes can be forked from this process."""
    return "fork" in multiprocessing.get_all_start_methods() and not multiprocessing.current_process().daemon


def _run_chunk(items: list[int]) -> list[tuple[int, Any]]:
    assert _JOB is not None, "map_parts' worker runs without its job"
    return [(i, _JOB(i)) for i in items]


def map_parts(
    job: PartJob[R],
    items: Sequence[int],
    processes: int = 1,
    cancel: Callable[[], bool] | None = None,
    chunk: int = CHUNK_ITEMS,
) -> Iterator[tuple[int, R]]:
    """``(item, job(item))`` for every item, in item order.

    ``processes`` > 1 forks that many workers (when :func:`can_fork`; fewer when there are
    few items), each taking ``chunk`` consecutive items at a time (larger chunks: a worker
    reuses more of what it built for its neighbours); ``cancel`` is asked between results and
    raises :class:`PlanningCancelled` (the workers are terminated). An exception in a worker
    is raised here."""
    global _JOB
    chunk = max(1, chunk)
    n = min(processes, (len(items) + chunk - 1) // chunk)
    if n <= 1 or not can_fork():
        for i in items:
            if cancel is not None and cancel():
                raise PlanningCancelled()
            yield i, job(i)
        return
    log.debug("map_parts: %d items in %d worker processes", len(items), n)
    chunks = [list(items[k : k + chunk]) for k in range(0, len(items), chunk)]
    _JOB = job
    try:
        with multiprocessing.get_context("fork").Pool(n) as pool:
            for done in pool.imap(_run_chunk, chunks):
                if cancel is not None and cancel():
                    raise PlanningCancelled()
                yield from done
    finally:
        _JOB = None
