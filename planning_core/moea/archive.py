"""Archives of the best members seen over a run (NSGA-III's population may lose a
per-objective extreme of a many-objective front between generations; an archive keeps it)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Generic, TypeVar

import numpy as np

from planning_core.moea.dominance import non_dominated, non_dominated_mask
from planning_core.moea.engine import Member

M = TypeVar("M", bound=Member)


class EliteArchive(Generic[M]):
    """The non-dominated members of the least-violating group seen so far, one per ``key``
    **(ours)**. A group with fewer violations replaces the archive; a worse one is ignored.
    Bounded by ``capacity``: when full, the member nearest to another in objective space
    (most crowded) is dropped first, never a per-objective extreme."""

    def __init__(self, capacity: int = 200) -> None:
        self.capacity = capacity
        self.violations: int | None = None
        self.members: dict[object, M] = {}

    def update(self, pop: Sequence[M]) -> None:
        vmin = min(m.violations for m in pop)
        if self.violations is None or vmin < self.violations:
            self.violations = vmin
            self.members = {}
        elif vmin > self.violations:
            return
        for m in pop:
            if m.violations == self.violations:
                self.members.setdefault(m.key, m)
        items = list(self.members.values())
        F = np.array([m.vector for m in items], dtype=float)
        keep = [items[i] for i in non_dominated(F)]
        while len(keep) > self.capacity:
            G = np.array([m.vector for m in keep], dtype=float)
            d = np.sqrt(((G[:, None, :] - G[None, :, :]) ** 2).sum(-1))
            np.fill_diagonal(d, np.inf)
            protected = {int(i) for i in G.argmin(axis=0)}
            order = np.argsort(d.min(axis=1), kind="stable")
            drop = next(int(i) for i in order if int(i) not in protected)
            keep.pop(drop)
        self.members = {m.key: m for m in keep}

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.members.values())


class NonDominatedArchive(Generic[M]):
    """Every feasible (0 violations), non-dominated member seen, one per objective vector."""

    def __init__(self) -> None:
        self.members: list[M] = []

    def update(self, candidates: Sequence[M]) -> None:
        seen = {tuple(m.vector) for m in self.members}
        pool = list(self.members)
        for c in candidates:
            v = tuple(c.vector)
            if c.violations == 0 and v not in seen:
                seen.add(v)
                pool.append(c)
        if not pool:
            return
        keep = non_dominated_mask(np.array([c.vector for c in pool]))
        self.members = [c for c, k in zip(pool, keep, strict=True) if k]
