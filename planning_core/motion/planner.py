"""Joint-space RRT-Connect (OMPL 2.x) and densely checked straight segments.

Traps handled (``/work/shared/design/STACK.md``): start and goal validity are checked before
planning (an invalid goal makes RRT-Connect burn its budget); edges are checked by our own
motion validator at an absolute joint step (``MotionOptions.validity_resolution_rad``,
max-norm, batched forward kinematics) instead of OMPL's default resolution, a fraction of
the space extent that is coarse for +-6 rad wrists; the solution is simplified by greedy
shortcutting through the same validator (:func:`shortcut`).

Determinism: OMPL draws from a process-wide seed generator, re-seeded from the caller's
``numpy`` generator before every query, and the query stops after a fixed number of validity
checks (``rrt_max_checks``) rather than on wall time alone, so a plan does not depend on
machine speed; ``rrt_time_s`` is only a safety net. Before calling OMPL the straight
joint-space segment is tried (it is the first edge RRT-Connect would try to connect anyway).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import numpy.typing as npt
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

FloatArray = npt.NDArray[np.float64]

log = logging.getLogger(__name__)
ou.setLogLevel(ou.LogLevel.LOG_NONE)


class Checker(Protocol):
    """What the planner needs from a collision scene (one phase of one step)."""

    @property
    def checks(self) -> int:
        """Validity checks done so far (the deterministic budget counts these)."""
        ...

    def valid(self, q: FloatArray) -> bool: ...

    def segment(self, a: FloatArray, b: FloatArray) -> bool:
        """Every configuration on the straight joint-space segment a -> b (b included)."""
        ...


def path_valid(path: FloatArray, checker: Checker) -> bool:
    if not checker.valid(path[0]):
        return False
    return all(checker.segment(path[i], path[i + 1]) for i in range(len(path) - 1))


class _SegmentValidator(ob.MotionValidator):
    """OMPL motion validator delegating to the checker's batched segment check."""

    def __init__(self, si: ob.SpaceInformation, checker: Checker, dim: int) -> None:
        super().__init__(si)
        self.checker = checker
        self.dim = dim

    def checkMotion(self, s1: ob.State, s2: ob.State, *_: object) -> bool:  # noqa: N802 (OMPL API)
        a = np.fromiter((s1[i] for i in range(self.dim)), dtype=float, count=self.dim)
        b = np.fromiter((s2[i] for i in range(self.dim)), dtype=float, count=self.dim)
        return bool(self.checker.segment(a, b))


class RRTConnect:
    """RRT-Connect queries for one arm (joint limits as the state-space bounds)."""

    def __init__(self, lower: FloatArray, upper: FloatArray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.dim = len(self.lower)

    def plan(
        self,
        start: FloatArray,
        goal: FloatArray,
        checker: Checker,
        rng: np.random.Generator,
        max_checks: int,
        time_limit_s: float,
        stop: Callable[[], bool] | None = None,
    ) -> tuple[FloatArray | None, str]:
        """Collision-free joint path start -> goal, (N, J), or None and the reason.

        ``stop`` (e.g. the caller's cancellation check) ends the search early; the caller
        decides what to do (the planner raises ``PlanningCancelled``).
        """
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        t0, c0 = time.perf_counter(), checker.checks
        path, why = self._plan(start, goal, checker, rng, max_checks, time_limit_s, stop)
        log.debug(
            "RRT-Connect query: %s, %d checks, %.3f s", why, checker.checks - c0, time.perf_counter() - t0
        )
        return path, why

    def _plan(
        self,
        start: FloatArray,
        goal: FloatArray,
        checker: Checker,
        rng: np.random.Generator,
        max_checks: int,
        time_limit_s: float,
        stop: Callable[[], bool] | None,
    ) -> tuple[FloatArray | None, str]:
        if not checker.valid(start):
            return None, "start configuration in collision"
        if not checker.valid(goal):
            return None, "goal configuration in collision"
        if checker.segment(start, goal):
            return np.stack([start, goal]), "direct"

        space = ob.RealVectorStateSpace(self.dim)
        bounds = ob.RealVectorBounds(self.dim)
        for i in range(self.dim):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        dim = self.dim

        def state_valid(state: ob.State) -> bool:
            return bool(checker.valid(np.fromiter((state[i] for i in range(dim)), dtype=float, count=dim)))

        ss.setStateValidityChecker(state_valid)
        si = ss.getSpaceInformation()
        validator = _SegmentValidator(si, checker, dim)
        si.setMotionValidator(validator)
        s, g = space.allocState(), space.allocState()
        for i in range(self.dim):
            s[i], g[i] = float(start[i]), float(goal[i])
        ss.setStartAndGoalStates(s, g)
        ss.setPlanner(og.RRTConnect(si))
        ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))
        budget = checker.checks + max_checks
        t_end = time.monotonic() + time_limit_s
        last_poll = [time.monotonic()]

        def done() -> bool:
            now = time.monotonic()
            if stop is not None and now - last_poll[0] > 0.2:  # poll the caller ~5x per second
                last_poll[0] = now
                if stop():
                    return True
            return checker.checks >= budget or now > t_end

        ptc = ob.PlannerTerminationCondition(done)
        status = ss.solve(ptc)
        used = max_checks - (budget - checker.checks)
        if not ss.haveExactSolutionPath():
            return None, f"RRT-Connect found no path ({status}, {used} checks)"
        p = ss.getSolutionPath()
        raw = np.array([[p.getState(i)[j] for j in range(self.dim)] for i in range(p.getStateCount())])
        del validator
        c_solve = checker.checks
        path = shortcut(raw, checker)
        log.debug(
            "  solve %d checks, shortcut %d checks: %d -> %d vertices",
            used,
            checker.checks - c_solve,
            len(raw),
            len(path),
        )
        return path, "rrt-connect"


def shortcut(path: FloatArray, checker: Checker) -> FloatArray:
    """Greedy farthest-first shortcutting of a valid joint path (deterministic).

    From the current vertex, connect straight to the farthest later vertex whose segment is
    valid; repeat from there. The result keeps the endpoints, is valid segment by segment,
    and is never longer than the input. (OMPL's ``simplifySolution`` spent 4-8x the checks of
    the search itself here, for paths that this pass already brings to a few vertices.)
    """
    out = [path[0]]
    i, n = 0, len(path)
    while i < n - 1:
        for j in range(n - 1, i, -1):
            if j == i + 1 or checker.segment(path[i], path[j]):
                out.append(path[j])
                i = j
                break
    return np.asarray(out)
