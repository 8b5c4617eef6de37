"""Directional blocking ``B_d`` by batched ray casting.

``B_d[i, j]``: translating part ``i`` along ``d`` until it leaves the product's bounding
box would collide with part ``j`` (``j`` stays). Computed as (PLANNING.md):

* rays from surface samples of ``i`` along ``d`` that *enter* ``j``, and
* rays from surface samples of ``j`` along ``-d`` that enter ``i``
  (a small ``j`` ahead of a big ``i`` is caught by its own rays).

Rules that make this robust on real CAD (ours):

* Ray origins are pulled inside their part by ``inward`` along the inward normal, so a
  ray from a face that slides along a touching face of ``j`` runs strictly inside its
  own part and never grazes ``j``; a face of ``j`` touching ``i`` head-on is still hit
  (at distance ~``inward``).
* Only *entering* hits count (the hit face points against the ray). A ray that starts
  inside ``j`` - the parts overlap, e.g. a press-fit plug or a pin faceted differently
  from its hole - first *leaves* ``j``; that exit is ignored, so an overlap never blocks
  by itself. Geometry of ``j`` beyond the overlap region (re-entering) still blocks.
* Hits on faces within ``graze_cos`` of parallel to the ray are grazing and ignored.
* Only samples whose normal faces forwards (``n.d > 0``) emit rays along ``d``: a
  back-face ray crosses its own part and duplicates a front-face ray; a side-face ray
  runs along its face (edge vertices, whose normals are diagonal, still emit). Parts
  that overlap another part also emit from side faces (``n.d > -0.2``): the front face
  of a press-fit plug lies inside the bore wall, but rays from its side faces run
  through the plug and enter the wall - the plug is blocked sideways, the overlap
  itself still blocks nothing.

Fastener-host pairs are resolved afterwards in :mod:`connection` (the hole is often not
modelled; the fastener can only leave along its axis). With the local-escape option
(``StructureOptions.escape_factor``) only hits within the mover's own travel count.
All rays of all directions go to Embree in one batch (see :mod:`raycast`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from planning_core.structure.raycast import SceneSet
from planning_core.structure.sampling import SurfaceSamples

# Samples whose normal makes less than this cosine with d (side and back faces) emit no
# ray along d: a side-face ray runs parallel to its face, a back-face ray crosses its own
# part; front faces and the (diagonal-normal) vertices on their edges cover both.
_SIDE_COS = 0.0
# Parts overlapping another part also emit from side faces: their front faces may lie in
# the overlap (a press-fit plug), and side-face rays cross the plug to the bore wall.
_SIDE_COS_OVERLAP = -0.2


def _basis(d: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(d, u)


def sweep_candidates(
    bounds: npt.NDArray[np.float64], d: npt.NDArray[np.float64], margin: float
) -> npt.NDArray[np.bool_]:
    """(n, n) conservative test: ``j`` can be hit when ``i`` sweeps along ``d``.

    Boxes are projected onto the plane orthogonal to ``d`` (two interval tests) and ``j``
    must reach beyond the back of ``i`` along ``d``.
    """
    corners = np.stack(
        [
            np.stack([bounds[:, a, 0], bounds[:, b, 1], bounds[:, c, 2]], axis=1)
            for a in (0, 1)
            for b in (0, 1)
            for c in (0, 1)
        ],
        axis=1,
    )  # (n, 8, 3)
    u, v = _basis(d)
    out = np.ones((len(bounds), len(bounds)), dtype=bool)
    for axis in (u, v):
        proj = corners @ axis
        lo, hi = proj.min(axis=1) - margin, proj.max(axis=1) + margin
        out &= (lo[:, None] <= hi[None, :]) & (lo[None, :] <= hi[:, None])
    proj = corners @ d
    out &= proj.max(axis=1)[None, :] + margin >= proj.min(axis=1)[:, None]
    np.fill_diagonal(out, False)
    return out


def ray_blocking(
    samples: list[SurfaceSamples],
    scenes: SceneSet,
    bounds: npt.NDArray[np.float64],
    directions: npt.NDArray[np.float64],
    *,
    opposite: npt.NDArray[np.int64],
    inward: float,
    graze_cos: float,
    max_hits: int,
    check_cancel: Callable[[], None],
    progress: Callable[[float], None] | None = None,
    travel: npt.NDArray[np.float64] | None = None,
    overlapping: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.bool_]:
    """(D, n, n) blocking from geometry alone; ``directions`` must contain all opposites.

    ``travel`` (D, n), metres: how far part ``i`` is translated along direction ``d``
    (None: until it leaves the bounding box, PLANNING's definition). A ray from ``j``
    along ``-d`` that enters ``i`` after ``t`` means ``i`` collides after moving ``t``.
    ``overlapping`` (n,): parts that overlap another part (emit from side faces too).
    """
    n = len(samples)
    pts = np.concatenate([s.points for s in samples]) if n else np.zeros((0, 3))
    nrm = np.concatenate([s.normals for s in samples]) if n else np.zeros((0, 3))
    owner = np.concatenate([np.full(len(s), i, dtype=np.int64) for i, s in enumerate(samples)])
    origins = pts - inward * nrm
    blocking = np.zeros((len(directions), n, n), dtype=bool)
    reach = np.full((len(directions), n), np.inf) if travel is None else travel
    # All directions in one batch: the multi-hit loop then runs as many rounds as the
    # deepest ray needs once, not once per direction.
    ray_idx, ray_dir = [], []
    # Row k * n + i: the parts part i can meet sweeping along direction k. A ray is cast
    # against a scene only when its own row has a part there: whatever it hits lies in the
    # sweep of its owner's box, so a scene without a candidate cannot give it a hit.
    cands = np.zeros((len(directions) * n, n), dtype=bool)
    over = np.zeros(n, dtype=bool) if overlapping is None else overlapping
    for k, d in enumerate(directions):
        cand = sweep_candidates(bounds, d, 2 * inward)
        cands[k * n : (k + 1) * n] = cand
        has_cand = np.asarray(cand.any(axis=1), dtype=bool)
        cos_min = np.where(over[owner], _SIDE_COS_OVERLAP, _SIDE_COS)
        emit = np.flatnonzero((nrm @ d > cos_min) & has_cand[owner])
        ray_idx.append(emit)
        ray_dir.append(np.full(len(emit), k, dtype=np.int64))
    idx = np.concatenate(ray_idx) if ray_idx else np.zeros(0, dtype=np.int64)
    kdir = np.concatenate(ray_dir) if ray_dir else np.zeros(0, dtype=np.int64)
    check_cancel()
    hits = scenes.cast(
        origins[idx],
        directions[kdir],
        owner[idx],
        graze_cos=graze_cos,
        targets=cands,
        target_row=kdir * n + owner[idx],
        stop_after="entry",  # only a ray's first entry into a part is used below
        skip_own=True,
        max_hits=max_hits,
        check_cancel=check_cancel,
        progress=progress,
    )
    entering = hits.sense == 1
    mover = owner[idx[hits.ray]]
    kh = kdir[hits.ray]
    opp = opposite[kh]
    # The owner moving along d hits the part ahead ...
    fwd = entering & (hits.t <= reach[kh, mover])
    blocking[kh[fwd], mover[fwd], hits.part[fwd]] = True
    # ... and the part hit, moving along -d, would hit the owner.
    rev = entering & (opp >= 0) & (hits.t <= reach[np.maximum(opp, 0), hits.part])
    blocking[opp[rev], hits.part[rev], mover[rev]] = True
    return blocking
