"""Environmental selection with constraint domination, cut by NSGA-III niching.

Both survivals rank feasibility first (Deb's constraint domination: fewer violations
first) and treat duplicates (members with the same ``key``, i.e. the same decoded solution)
as worse than every distinct member, as pymoo's duplicate elimination does, so the population
stays diverse. They differ in how the violating members compete (each level keeps the
rule its stored plans were made with):

* :class:`GroupedSurvival` (sequence level): members are grouped by (duplicate, violations);
  whole groups are taken in that order while they fit, and the group that overflows is cut by
  NSGA-III niching;
* :class:`CleanFirstSurvival` (task level): when more feasible distinct members exist than
  places, NSGA-III niching chooses among them alone; otherwise all feasible distinct members
  survive, then the violating ones by (violations, sum of objectives), then duplicates.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from planning_core.moea.engine import Member
from planning_core.moea.niching import select_nsga3

M = TypeVar("M", bound=Member)


class Survival(Protocol):
    def select(self, members: list[M], k: int, rng: np.random.Generator) -> list[M]:
        """The ``k`` members that survive out of ``members`` (parents + offspring)."""
        ...


class GroupedSurvival:
    """Fill by (duplicate, violations) groups, NSGA-III cut of the overflowing group."""

    def __init__(self, ref_points: npt.NDArray[np.float64]) -> None:
        self.ref_points = ref_points

    def _cut(self, group: Sequence[M], k: int, rng: np.random.Generator) -> list[M]:
        py_seed = int(rng.integers(0, 2**63 - 1))
        np_seed = int(rng.integers(0, 2**32 - 1))
        chosen = select_nsga3([m.vector for m in group], k, self.ref_points, py_seed, np_seed)
        return [group[i] for i in chosen]

    def select(self, members: list[M], k: int, rng: np.random.Generator) -> list[M]:
        groups: dict[tuple[int, int], list[M]] = {}
        seen: set[object] = set()
        for mem in members:
            dup = mem.key in seen
            seen.add(mem.key)
            groups.setdefault((int(dup), mem.violations), []).append(mem)
        out: list[M] = []
        for v in sorted(groups):
            g = groups[v]
            if len(out) + len(g) <= k:
                out.extend(g)
                if len(out) == k:
                    break
                continue
            out.extend(self._cut(g, k - len(out), rng))
            break
        return out


class CleanFirstSurvival:
    """NSGA-III among the feasible distinct members when they overflow (see module)."""

    def __init__(self, ref_points: npt.NDArray[np.float64]) -> None:
        self.ref_points = ref_points

    def select(self, members: list[M], k: int, rng: np.random.Generator) -> list[M]:
        distinct: dict[object, M] = {}
        repeats: list[M] = []
        for s in members:
            if s.key in distinct:
                repeats.append(s)
            else:
                distinct[s.key] = s
        pool = list(distinct.values())
        clean = [s for s in pool if s.violations == 0]
        if len(clean) > k:
            seed = int(rng.integers(2**32 - 1))
            chosen = select_nsga3([s.vector for s in clean], k, self.ref_points, seed, seed)
            return [clean[i] for i in chosen]
        rest = sorted(
            (s for s in pool if s.violations > 0), key=lambda s: (s.violations, float(sum(s.vector)))
        )
        return (clean + rest + repeats)[:k]
