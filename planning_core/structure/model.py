"""Result of the structural analysis: the relation matrices ``X`` and the CCC graph.

Everything here is indexed by part index (``Assembly.parts[i].index == i``).
Directions are unit vectors in the assembly frame (+z up). All matrices are numpy
``bool`` arrays; they are exported as sparse index lists by :meth:`to_json`.

Definitions (``../shared/design/PLANNING.md``):

* ``contact[i, j]``: parts i and j touch (distance <= tol) or overlap. Symmetric.
* ``blocking[d, i, j]``: translating i along ``directions[d]`` out of the assembly
  would collide with j (j stays). Not symmetric; ``blocking[d, i, j] ==
  blocking[opposite(d), j, i]`` holds by construction for opposite direction pairs.
* ``gravity_blocking[i, j]``: moving i along gravity (-z) would collide with j,
  i.e. j supports i against gravity.
* ``connection[f, p]``: fastener f fixes part p (passes through, threads into or
  clamps it). Rows of non-fasteners are all False.
* ``constraint_edges``: directed ``(a, b)``: a must be removed before b.
* ``units``: interlocked groups of stuck parts that can only leave together
  (:class:`InterlockedUnit`, from :func:`~planning_core.structure.constraints.interlocked_units`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import PartKind, Tool

BoolMatrix = npt.NDArray[np.bool_]
"""(n, n) boolean relation matrix indexed by part index."""


@dataclass(frozen=True)
class StuckPart:
    """A part that cannot leave along any direction of ``D`` in the full assembly."""

    part: int
    reason: str


@dataclass(frozen=True)
class InterlockedUnit:
    """A strongly connected group of stuck parts that can only leave together **(ours)**.

    ``parts``: the members (part indices, ascending), each stuck in the full assembly and
    each waiting for another member (blocked by it in some direction, or fastened by it):
    a strongly connected component of that dependency graph among the stuck parts.
    ``directions``: direction indices along which the whole group, moved rigidly as one
    body, collides with no other part that is still present after the greedy peeling
    (empty: the group is blocked as a whole too). ``blockers``: parts outside the group
    that block it along every direction (per the direction with the fewest) or fasten a
    member. ``reason``: the same in words.
    """

    parts: list[int]
    directions: list[int]
    blockers: list[int]
    reason: str


@dataclass
class StructureAnalysis:
    part_names: list[str]
    kinds: list[PartKind]
    tools: list[Tool]
    base: int
    targets: list[int]
    directions: npt.NDArray[np.float64]  # (D, 3) unit vectors, assembly frame
    contact: BoolMatrix  # (n, n)
    blocking: npt.NDArray[np.bool_]  # (D, n, n)
    gravity_blocking: BoolMatrix  # (n, n)
    connection: BoolMatrix  # (n, n), [fastener, part]
    constraint_edges: list[tuple[int, int]]
    centroids: npt.NDArray[np.float64]  # (n, 3) metres
    fastener_axes: npt.NDArray[np.float64]  # (n, 3) unit axis head->tip; NaN for non-fasteners
    stuck: list[StuckPart] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage
    notes: list[str] = field(default_factory=list)
    # (n,) parts resting on the product's lowest plane (the stage top): held against gravity
    # by the fixture (stability), though not blocked by it. None: unknown (hand-made input).
    grounded: npt.NDArray[np.bool_] | None = None
    # Interlocked groups among the stuck parts (see InterlockedUnit); the pipeline removes
    # those that can leave as one body as units (planning_core.units).
    units: list[InterlockedUnit] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.part_names)

    @property
    def is_fastener(self) -> npt.NDArray[np.bool_]:
        return np.array([k is PartKind.FASTENER for k in self.kinds], dtype=bool)

    def free_directions(self, part: int, present: npt.NDArray[np.bool_] | None = None) -> list[int]:
        """Direction indices along which ``part`` can leave while ``present`` parts stay."""
        others = np.ones(self.n, dtype=bool) if present is None else present.copy()
        others[part] = False
        blocked = (self.blocking[:, part, :] & others[None, :]).any(axis=1)
        return [int(d) for d in np.flatnonzero(~blocked)]

    def attachment(self) -> npt.NDArray[np.bool_]:
        """``(n, n)`` bool, ``[p, f]``: fastener ``f`` fixes part ``p`` (rule 1 of the
        sequence level's feasibility): a regular part is held by every fastener connected
        to it; a fastener only by a fastener it does not hold back (the nut on a bolt: the
        bolt cannot be driven out while the nut spins with it). Diagonal cleared."""
        is_f = self.is_fastener
        conn = np.asarray(self.connection, dtype=bool) & ~np.eye(self.n, dtype=bool)
        conn &= is_f[:, None]  # only fastener rows carry connections
        return np.asarray(conn.T & (~is_f[:, None] | ~conn), dtype=bool)

    def fastened_by(self, part: int, present: npt.NDArray[np.bool_] | None = None) -> list[int]:
        """Fasteners among ``present`` that still fix ``part`` (see :meth:`attachment`)."""
        row = self.attachment()[part]
        if present is not None:
            row &= present
        return [int(f) for f in np.flatnonzero(row)]

    def to_json(self) -> dict[str, Any]:
        """JSON-ready export: parts, labels, sparse matrices and edges."""

        def pairs(m: BoolMatrix, symmetric: bool = False) -> list[list[int]]:
            ii, jj = np.nonzero(m)
            return [[int(i), int(j)] for i, j in zip(ii, jj, strict=True) if not symmetric or i < j]

        return {
            "parts": [
                {
                    "id": i,
                    "name": self.part_names[i],
                    "kind": self.kinds[i].value,
                    "tool": self.tools[i].value,
                    "centroid_m": [float(x) for x in self.centroids[i]],
                }
                for i in range(self.n)
            ],
            "base": self.base,
            "targets": list(self.targets),
            "directions": [[float(x) for x in d] for d in self.directions],
            "contact": pairs(self.contact, symmetric=True),
            "connection": pairs(self.connection),
            "blocking": {str(d): pairs(self.blocking[d]) for d in range(len(self.directions))},
            "gravity_blocking": pairs(self.gravity_blocking),
            "constraint_edges": [[a, b] for a, b in self.constraint_edges],
            "grounded": [] if self.grounded is None else [int(i) for i in np.flatnonzero(self.grounded)],
            "stuck": [
                {"part": s.part, "name": self.part_names[s.part], "reason": s.reason} for s in self.stuck
            ],
            "units": [
                {
                    "parts": list(u.parts),
                    "names": [self.part_names[i] for i in u.parts],
                    "directions": list(u.directions),
                    "blockers": list(u.blockers),
                    "reason": u.reason,
                }
                for u in self.units
            ],
            "timings_s": dict(self.timings),
            "notes": list(self.notes),
        }
