"""Constraint edges, greedy peeling and stuck parts, derived from ``B`` and ``K``.

Constraint edges (PLANNING.md, ours): directed ``a -> b`` (a leaves before b).

* every fastener ``f`` fixing ``p`` gives ``f -> p``;
* a part ``b`` with no free direction in the full assembly gets ``a -> b`` for every
  blocker ``a`` of ``b`` in the direction with the fewest blockers. Ties go to the
  direction closest to +z (against gravity), then to the lower direction index.
  Directions with a blocker that must already leave after ``b`` (e.g. the part a
  fastener fixes) are passed over while another direction is available.
  Directions in which the base blocks ``b`` are not eligible (the base never leaves
  before anything); when all are, ``b`` gets no such edge and is reported stuck.

An edge that would close a directed cycle is dropped and reported in the notes (the
structure is then interlocked and no order satisfies every edge).

Stuck parts (ours): parts that the greedy peeling below cannot remove. Blocking only
shrinks as parts leave, so the set the peeling reaches is the same in any order: what
is left is stuck for every removal order over the directions ``D``.

Interlocked units (ours): among the stuck parts, ``b`` waits for ``a`` when ``a`` blocks
``b`` in some direction or fastens it. The strongly connected components (two or more
parts) of that graph are groups whose members can only leave together; each is reported
with the directions along which the group, moved as one rigid body, is free of every
other part still present (see :class:`~planning_core.structure.model.InterlockedUnit`).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import numpy.typing as npt

from planning_core.structure.model import InterlockedUnit, StuckPart


def removable(
    part: int,
    present: npt.NDArray[np.bool_],
    blocking: npt.NDArray[np.bool_],
    connection: npt.NDArray[np.bool_],
) -> bool:
    """``part`` can leave now: no present fastener fixes it and some direction is free."""
    if (connection[:, part] & present).any():
        return False
    others = present.copy()
    others[part] = False
    return bool((~(blocking[:, part, :] & others[None, :]).any(axis=1)).any())


def greedy_peel(
    blocking: npt.NDArray[np.bool_],
    connection: npt.NDArray[np.bool_],
    is_fastener: npt.NDArray[np.bool_],
    base: int,
) -> list[int]:
    """Removal order (first removed first) of a greedy peeling; the base never leaves.

    Each round removes a removable fastener when there is one, otherwise any removable
    part (lowest index first, for determinism).
    """
    n = blocking.shape[1]
    present = np.ones(n, dtype=bool)
    others = ~np.eye(n, dtype=bool)
    # Incremental counts: blockers still present per (direction, part), fasteners still on.
    n_blockers = (blocking & others[None]).sum(axis=2)  # (D, n)
    n_holders = connection.sum(axis=0)  # (n,)
    order: list[int] = []
    while True:
        ok = present & (n_holders == 0) & (n_blockers == 0).any(axis=0)
        ok[base] = False
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return order
        fast = cand[is_fastener[cand]]
        pick = int(fast[0] if len(fast) else cand[0])
        present[pick] = False
        order.append(pick)
        n_blockers -= blocking[:, :, pick] & others[None, :, pick]
        n_holders -= connection[pick]


def _direction_priority(directions: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Direction indices ordered for tie breaks: most upward (+z) first, then by index."""
    return np.array(sorted(range(len(directions)), key=lambda d: (-round(float(directions[d, 2]), 9), d)))


def constraint_edges(
    blocking: npt.NDArray[np.bool_],
    connection: npt.NDArray[np.bool_],
    directions: npt.NDArray[np.float64],
    base: int,
    names: list[str] | None = None,
) -> tuple[list[tuple[int, int]], list[str]]:
    """Constraint edges (see module docstring) and notes about dropped edges."""
    n = blocking.shape[1]
    notes: list[str] = []

    def label(i: int) -> str:
        return names[i] if names is not None else str(i)

    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    edges: list[tuple[int, int]] = []
    dropped: list[tuple[int, int]] = []
    for f, p in zip(*np.nonzero(connection), strict=True):
        graph.add_edge(int(f), int(p))
        edges.append((int(f), int(p)))
    priority = _direction_priority(directions)
    others = ~np.eye(n, dtype=bool)
    counts = (blocking & others[None]).sum(axis=2)  # (D, n)
    for b in range(n):
        if b == base or (counts[:, b] == 0).any():
            continue
        eligible = [d for d in priority if not blocking[d, b, base]]
        if not eligible:
            continue
        # Prefer directions whose blockers may all leave before b (no blocker already
        # ordered after b, e.g. the part a fastener fixes).
        after_b = nx.descendants(graph, b)
        acyclic = [d for d in eligible if not any(int(a) in after_b for a in np.flatnonzero(blocking[d, b]))]
        best = min(acyclic or eligible, key=lambda d: counts[d, b])  # stable: priority breaks ties
        for blocker in np.flatnonzero(blocking[best, b] & others[b]):
            a = int(blocker)
            if graph.has_edge(a, b):
                continue
            if nx.has_path(graph, b, a):
                dropped.append((a, b))
                continue
            graph.add_edge(a, b)
            edges.append((a, b))
    if dropped:
        notes.append(
            f"{len(dropped)} constraint edges dropped because they would close a cycle "
            "(interlocked parts): " + ", ".join(f"{label(a)}->{label(b)}" for a, b in dropped)
        )
    return edges, notes


def stuck_parts(
    blocking: npt.NDArray[np.bool_],
    connection: npt.NDArray[np.bool_],
    is_fastener: npt.NDArray[np.bool_],
    base: int,
    names: list[str],
    direction_names: list[str],
) -> list[StuckPart]:
    """Parts the greedy peeling cannot remove, each with its blockers per direction."""
    n = blocking.shape[1]
    removed = set(greedy_peel(blocking, connection, is_fastener, base))
    present = np.array([i not in removed for i in range(n)], dtype=bool)
    out: list[StuckPart] = []
    for b in range(n):
        if not present[b] or b == base:
            continue
        parts = []
        holders = [names[f] for f in np.flatnonzero(connection[:, b] & present)]
        if holders:
            parts.append("fixed by " + ", ".join(holders))
        for d, dname in enumerate(direction_names):
            blk = [names[j] for j in np.flatnonzero(blocking[d, b] & present) if j != b]
            parts.append(f"{dname}: " + (", ".join(blk) if blk else "free"))
        out.append(StuckPart(b, "cannot leave after every removable part is gone; " + "; ".join(parts)))
    return out


def interlocked_units(
    blocking: npt.NDArray[np.bool_],
    connection: npt.NDArray[np.bool_],
    is_fastener: npt.NDArray[np.bool_],
    base: int,
    names: list[str],
    direction_names: list[str],
) -> list[InterlockedUnit]:
    """Strongly connected groups of stuck parts (see module docstring), largest first."""
    n = blocking.shape[1]
    removed = set(greedy_peel(blocking, connection, is_fastener, base))
    present = np.array([i not in removed for i in range(n)], dtype=bool)
    stuck = present.copy()
    stuck[base] = False
    others = ~np.eye(n, dtype=bool)
    waits = (blocking.any(axis=0) | connection.T) & others & stuck[:, None] & stuck[None, :]
    graph = nx.DiGraph()
    graph.add_nodes_from(np.flatnonzero(stuck).tolist())
    ii, jj = np.nonzero(waits)
    graph.add_edges_from(zip(ii.tolist(), jj.tolist(), strict=True))
    units: list[InterlockedUnit] = []
    for comp in nx.strongly_connected_components(graph):
        if len(comp) < 2:
            continue
        members = sorted(int(i) for i in comp)
        inside = np.zeros(n, dtype=bool)
        inside[members] = True
        outside = present & ~inside
        per_dir = [np.flatnonzero(blocking[d][members].any(axis=0) & outside) for d in range(len(blocking))]
        free = [d for d, blk in enumerate(per_dir) if len(blk) == 0]
        holders = np.flatnonzero(connection[:, members].any(axis=1) & outside)
        who = [names[i] for i in members]
        text = f"interlocked: {', '.join(who)} each wait for another member (blocking or fastening)"
        blockers: set[int] = {int(h) for h in holders}
        if free:
            text += "; together free along " + ", ".join(direction_names[d] for d in free)
        else:
            fewest = min(range(len(per_dir)), key=lambda d: len(per_dir[d]))
            blockers |= {int(j) for j in per_dir[fewest]}
            text += (
                "; blocked as a group too, fewest blockers along "
                f"{direction_names[fewest]}: " + ", ".join(names[j] for j in per_dir[fewest])
            )
            if base in per_dir[fewest]:
                text += " (the base: the group stays with it)"
        if len(holders):
            text += "; fastened by " + ", ".join(names[h] for h in holders)
        units.append(InterlockedUnit(members, free, sorted(blockers), text))
    units.sort(key=lambda u: (-len(u.parts), u.parts))
    return units
