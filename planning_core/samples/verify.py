"""Self-check of a generated product: one complete straight-line disassembly.

This is *not* the structural analysis (``planning_core.structure`` discovers relations
from meshes alone). It uses what the generator knows: each part is covered by a few
axis-aligned boxes (:class:`~planning_core.samples.builder.Proxy`, conservative: the
mesh lies inside their union), and each fastener knows its hosts. Sweeping boxes can
only *over*-estimate blocking, so a plan found here is also valid for the real meshes.

Rules (directions: the six axes, metres):

* part ``i`` moving along ``d`` is blocked by a remaining part ``j`` when a proxy of
  ``i``, swept along ``d`` to infinity, overlaps a proxy of ``j`` by more than ``eps``
  (touching faces do not block);
* along its own axis (tip -> head), a fastener's *bore* proxies (shank, nut bore)
  ignore the fastener's hosts - the threaded hole / bolt it slides out of - but its
  head proxy does not; in every other direction the shank is caught in its hole;
* ``before`` lists (fasteners of a part, the nut of a bolt) must be gone first;
* the base never moves.

Parts are peeled in rounds (everything removable in the current state), fasteners
first within a round; removing parts only frees others, so the order within a round
does not matter.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import PartKind
from planning_core.samples.builder import GeneratedProduct

DIRECTION_ORDER: tuple[str, ...] = ("+z", "+x", "-x", "+y", "-y", "-z")
"""Preference when several directions are free: upward first (no reorientation)."""

EPS = 1e-6  # 1 micrometre: overlaps below this are touching faces


def blocking_matrices(product: GeneratedProduct, eps: float = EPS) -> dict[str, npt.NDArray[np.bool_]]:
    """``B[d][i, j]``: moving part ``i`` along ``d`` hits part ``j`` (proxy boxes)."""
    recs = product.records
    n = len(recs)
    lo = np.array([p.lo for r in recs for p in r.proxies])
    hi = np.array([p.hi for r in recs for p in r.proxies])
    owner = np.array([i for i, r in enumerate(recs) for _ in r.proxies])
    bore = np.array([p.bore for r in recs for p in r.proxies])
    host = np.zeros((n, n), dtype=bool)
    for i, r in enumerate(recs):
        host[i, r.hosts] = True
    axis_of = np.array([r.axis or "" for r in recs])[owner]
    # Pairs (a, b) of proxies of different parts; a bore proxy is exempt from its hosts,
    # but only along the fastener's own axis (sideways the shank is caught in its hole).
    same = owner[:, None] == owner[None, :]
    bore_in_host = bore[:, None] & host[owner[:, None], owner[None, :]]
    base_ok = ~same
    # Strict interval overlap per axis, computed once and shared by the six directions.
    overlap = [
        (lo[:, None, k] < hi[None, :, k] - eps) & (lo[None, :, k] < hi[:, None, k] - eps) for k in range(3)
    ]
    out: dict[str, npt.NDArray[np.bool_]] = {}
    for key in DIRECTION_ORDER:
        axis = "xyz".index(key[1])
        o1, o2 = (overlap[k] for k in range(3) if k != axis)
        hit = base_ok & o1 & o2
        hit &= ~(bore_in_host & (axis_of == key)[:, None])
        if key[0] == "+":
            hit &= hi[None, :, axis] > lo[:, None, axis] + eps
        else:
            hit &= lo[None, :, axis] < hi[:, None, axis] - eps
        B = np.zeros((n, n), dtype=bool)
        a, b = np.nonzero(hit)
        B[owner[a], owner[b]] = True
        out[key] = B
    return out


def plan_removal(product: GeneratedProduct, eps: float = EPS) -> list[tuple[int, str]]:
    """One straight-line disassembly order (first removed first) with a direction per part.

    Returns as many steps as could be found; a complete plan has ``len(parts) - 1``
    steps (everything but the base).
    """
    return [(i, d) for i, d, _ in plan_rounds(product, eps)]


def plan_rounds(product: GeneratedProduct, eps: float = EPS) -> list[tuple[int, str, int]]:
    """:func:`plan_removal` with the peeling round of each step (0 = removable at once).

    The number of rounds is the least number of stages any disassembly of the product
    needs when each stage may remove everything that is free at that moment: a measure
    of how deeply the product is nested.
    """
    recs = product.records
    n = len(recs)
    base = product.assembly.base
    B = blocking_matrices(product, eps)
    B_f = {k: v.astype(np.float32) for k, v in B.items()}  # BLAS matvec per round
    remaining = np.ones(n, dtype=bool)
    is_fastener = np.array([r.label.kind is PartKind.FASTENER for r in recs])
    before = [np.array(r.before, dtype=int) for r in recs]
    plan: list[tuple[int, str, int]] = []
    round_no = 0
    while True:
        rem_f = remaining.astype(np.float32)
        blocked = {k: (B_f[k] @ rem_f) > 0.5 for k in DIRECTION_ORDER}
        step: list[tuple[int, str]] = []
        for i in np.nonzero(remaining)[0]:
            if i == base or (len(before[i]) and remaining[before[i]].any()):
                continue
            for k in DIRECTION_ORDER:
                if not blocked[k][i]:
                    step.append((int(i), k))
                    break
        if not step:
            return plan
        step.sort(key=lambda s: (not is_fastener[s[0]], s[0]))
        for part, _ in step:
            remaining[part] = False
        plan.extend((part, key, round_no) for part, key in step)
        round_no += 1
