"""Contact matrix ``C``: parts whose surfaces are within ``tol`` or that overlap.

Broad phase: axis-aligned boxes grown by ``tol`` (vectorised interval test). Narrow
phase on the candidates only, with python-fcl: a BVH collision test (surfaces
intersect -> overlap), else the BVH distance (<= tol -> touching). The BVHs of a pair
hold only the triangles that can matter to it: ``i``'s triangles whose boxes meet ``j``'s
box grown by ``tol``, then ``j``'s that meet the box of those grown by ``tol``, then ``i``'s
again against the box of ``j``'s survivors. Every pair of points closer than ``tol`` (and
every intersection point) survives each step, so the contact and overlap decisions are
those of the whole meshes. Building a BVH costs ~3.5 us per triangle in python-fcl, and a
casing's triangles near one screw are a few hundred of its 100 k; when a pair keeps most of
a part's triangles anyway, one BVH of the part clipped to all its partners' boxes is built
once and shared by those pairs instead. A BVH is a surface,
so a part lying entirely inside another reports neither: when one box contains the
other, a point of the inner part is tested for being inside the outer one with rays
(the first hit on the outer part leaves it, along +z, -z and +x).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import fcl
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.parallel import map_parts
from planning_core.structure.raycast import SceneSet, aabb_overlap


@dataclass(frozen=True)
class ContactResult:
    contact: npt.NDArray[np.bool_]  # (n, n) symmetric
    overlap: npt.NDArray[np.bool_]  # (n, n) symmetric: surfaces intersect or one inside the other
    # (n, n) min distance of candidate pairs (0 overlap, inf far); exact up to the contact
    # tolerance, beyond it the distance between the pair's clipped triangles (not less)
    distance: npt.NDArray[np.float64]
    candidates: int


def _bvh(vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]) -> fcl.CollisionObject:
    """BVH of the triangles ``faces`` (only the vertices they use go to fcl)."""
    used = np.zeros(len(vertices), dtype=bool)
    used[faces] = True
    local = (np.cumsum(used) - 1)[faces]  # vertex index among the used ones, in order
    model = fcl.BVHModel()
    model.beginModel(int(used.sum()), len(faces))
    model.addSubModel(vertices[used], local.astype(np.int32))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


# A pair gets its own clipped BVHs when it keeps less than this share of the triangles of
# the part's shared BVH (clipped to all its partners); otherwise it uses the shared one.
_OWN_SHARE = 0.5
_REFINE_ROUNDS = 4  # alternate box clipping of the two sides at most this often


Index = npt.NDArray[np.int64]


class _PartTriangles:
    """One part's triangles with their boxes (metres, stored per axis), and its BVHs built on
    demand. Triangle subsets are sorted index arrays, so a BVH gets its faces in mesh order."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.vertices = np.asarray(mesh.vertices, dtype=float)
        self.faces = np.asarray(mesh.faces, dtype=np.int64)
        vt = np.ascontiguousarray(self.vertices.T)
        corners = [vt[:, self.faces[:, c]] for c in range(3)]  # three (3, F) corner arrays
        self.lo = np.minimum(np.minimum(corners[0], corners[1]), corners[2])
        self.hi = np.maximum(np.maximum(corners[0], corners[1]), corners[2])
        self.shared_keep: Index | None = None
        self._shared: fcl.CollisionObject | None = None

    def meeting(self, box: npt.NDArray[np.float64], within: Index | None = None) -> Index:
        """Triangles whose boxes meet ``box`` (2, 3), among ``within`` (all when None); one
        axis at a time, each on the survivors of the previous one."""
        if within is None:
            ok = (self.lo[0] <= box[1, 0]) & (self.hi[0] >= box[0, 0])
            idx = np.flatnonzero(ok)
            axes: tuple[int, ...] = (1, 2)
        else:
            idx, axes = within, (0, 1, 2)
        for a in axes:
            idx = idx[(self.lo[a, idx] <= box[1, a]) & (self.hi[a, idx] >= box[0, a])]
        return idx

    def box_of(self, keep: Index) -> npt.NDArray[np.float64]:
        """(2, 3) box of the kept triangles."""
        return np.array([self.lo[:, keep].min(axis=1), self.hi[:, keep].max(axis=1)])

    def shared(self) -> fcl.CollisionObject:
        """The BVH of the triangles meeting any partner's grown box (``shared_keep``)."""
        if self._shared is None:
            assert self.shared_keep is not None
            self._shared = _bvh(self.vertices, self.faces[self.shared_keep])
        return self._shared

    def pair_bvh(self, keep: Index) -> fcl.CollisionObject:
        """The pair's own BVH of ``keep``, or the shared one when ``keep`` is most of it."""
        assert self.shared_keep is not None
        if len(keep) >= _OWN_SHARE * len(self.shared_keep):
            return self.shared()
        return _bvh(self.vertices, self.faces[keep])


def _pair_objects(
    a: _PartTriangles, b: _PartTriangles, box_b: npt.NDArray[np.float64], tol: float
) -> tuple[fcl.CollisionObject, fcl.CollisionObject] | None:
    """BVHs of the triangles of ``a`` and ``b`` that may be within ``tol`` of the other part
    (module docstring), or None when no triangle of one can be: the pair cannot touch."""
    grow = np.array([[-tol], [tol]])
    keep_a = a.meeting(box_b + grow, a.shared_keep)
    if len(keep_a) == 0:
        return None
    keep_b = b.meeting(a.box_of(keep_a) + grow, b.shared_keep)
    if len(keep_b) == 0:
        return None
    for _ in range(_REFINE_ROUNDS):
        n_a, n_b = len(keep_a), len(keep_b)
        keep_a = a.meeting(b.box_of(keep_b) + grow, keep_a)
        if len(keep_a) == 0:
            return None
        keep_b = b.meeting(a.box_of(keep_a) + grow, keep_b)
        if len(keep_b) == 0:
            return None
        if len(keep_a) == n_a and len(keep_b) == n_b:
            break
    # Finer than one box where it pays (a grid costs about as much as a few hundred BVH
    # triangles): one side against the other's triangles, then the other way round.
    if len(keep_a) >= _GRID_MIN:
        keep_a = keep_a[_near_cells(a.lo[:, keep_a], a.hi[:, keep_a], b.lo[:, keep_b], b.hi[:, keep_b], tol)]
        if len(keep_a) == 0:
            return None
    if len(keep_b) >= _GRID_MIN:
        keep_b = keep_b[_near_cells(b.lo[:, keep_b], b.hi[:, keep_b], a.lo[:, keep_a], a.hi[:, keep_a], tol)]
        if len(keep_b) == 0:
            return None
    return a.pair_bvh(keep_a), b.pair_bvh(keep_b)


_GRID = 32  # cells per axis of the pair's region in _near_cells
_GRID_MIN = 1000  # triangles of one side from which a pair is clipped on the grid too


def _near_cells(
    a_lo: npt.NDArray[np.float64],
    a_hi: npt.NDArray[np.float64],
    b_lo: npt.NDArray[np.float64],
    b_hi: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.bool_]:
    """Which triangle boxes of ``a`` (3, m) share a grid cell with a box of ``b`` (3, k) grown
    by ``tol``: conservative, a triangle of ``a`` within ``tol`` of one of ``b`` always does
    (the point where their boxes meet lies in the region the grid covers, in one cell of both
    ranges; clamping to the region only widens a range). Metres.

    ``b``'s cell ranges are counted with a 3-D difference array, ``a``'s ranges are queried
    with a summed-volume table: O(m + k + cells), no per-pair loop.
    """
    r0 = np.maximum(a_lo.min(axis=1), b_lo.min(axis=1) - tol)
    r1 = np.minimum(a_hi.max(axis=1), b_hi.max(axis=1) + tol)
    if np.any(r1 < r0):
        return np.zeros(a_lo.shape[1], dtype=bool)
    g = _GRID
    h = np.maximum((r1 - r0) / g, 1e-12)

    def cell(x: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
        return np.clip(np.floor((x - r0[:, None]) / h[:, None]), 0, g - 1).astype(np.int64)

    b0, b1 = cell(b_lo - tol), cell(b_hi + tol) + 1  # half-open ranges
    n = g + 1
    corners = [(sx, sy, sz) for sx in (0, 1) for sy in (0, 1) for sz in (0, 1)]
    flat = np.concatenate(
        [
            ((b1[0] if sx else b0[0]) * n + (b1[1] if sy else b0[1])) * n + (b1[2] if sz else b0[2])
            for sx, sy, sz in corners
        ]
    )
    signs = np.concatenate(
        [np.full(b0.shape[1], -1.0 if (sx + sy + sz) % 2 else 1.0) for sx, sy, sz in corners]
    )
    diff = np.bincount(flat, weights=signs, minlength=n**3).reshape(n, n, n)
    covered = diff.cumsum(0).cumsum(1).cumsum(2)[:g, :g, :g] > 0.5
    table = np.zeros((n, n, n), dtype=np.int32)
    table[1:, 1:, 1:] = covered.cumsum(0, dtype=np.int32).cumsum(1).cumsum(2)
    a0, a1 = cell(a_lo), cell(a_hi) + 1
    total = np.zeros(a_lo.shape[1], dtype=np.int32)
    for sx, sy, sz in corners:
        sign = -1 if (sx + sy + sz) % 2 == 0 else 1
        total += sign * table[a1[0] if sx else a0[0], a1[1] if sy else a0[1], a1[2] if sz else a0[2]]
    # a box clamped into the region from outside it meets no box of b (grown)
    inside = np.all((a_lo <= r1[:, None]) & (a_hi >= r0[:, None]), axis=0)
    return np.asarray((total > 0) & inside, dtype=bool)


def _box_contains(outer: npt.NDArray[np.float64], inner: npt.NDArray[np.float64]) -> bool:
    return bool(np.all(outer[0] <= inner[0]) and np.all(inner[1] <= outer[1]))


def point_inside(scenes: SceneSet, point: npt.NDArray[np.float64], part: int, owner: int) -> bool:
    """True when ``point`` lies inside ``part``: the first hit on it along +z, -z and +x leaves it."""
    dirs = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    # Only hits on ``part`` count: cast against its scene alone (the others cannot hit it).
    targets = np.zeros((scenes.n, scenes.n), dtype=bool)
    targets[owner, part] = True
    hits = scenes.cast(
        np.repeat(point[None, :], 3, axis=0), dirs, np.full(3, owner), graze_cos=0.0, targets=targets
    )
    for r in range(3):
        sel = (hits.ray == r) & (hits.part == part) & (hits.sense != 0)
        if not sel.any():
            return False
        first = np.argmin(np.where(sel, hits.t, np.inf))
        if hits.sense[first] != -1:
            return False
    return True


class _PairTest:
    """Candidate pair ``k``'s surfaces: ``(True, 0)`` when they intersect, else ``(False, d)``
    with their distance (m; inf when no triangle of one is near the other). fcl only, so that
    :func:`planning_core.parallel.map_parts` may run it in worker processes (each builds the
    BVHs its pairs need)."""

    def __init__(
        self,
        tri: dict[int, _PartTriangles],
        bounds: npt.NDArray[np.float64],
        ii: Index,
        jj: Index,
        tol: float,
    ) -> None:
        self.tri, self.bounds, self.ii, self.jj, self.tol = tri, bounds, ii, jj, tol
        self.creq, self.dreq = fcl.CollisionRequest(), fcl.DistanceRequest()

    def __call__(self, k: int) -> tuple[bool, float]:
        i, j = int(self.ii[k]), int(self.jj[k])
        objs = _pair_objects(self.tri[i], self.tri[j], self.bounds[j], self.tol)
        if objs is None:
            return False, float(np.inf)
        if fcl.collide(objs[0], objs[1], self.creq, fcl.CollisionResult()) > 0:
            return True, 0.0
        return False, float(fcl.distance(objs[0], objs[1], self.dreq, fcl.DistanceResult()))


def compute_contacts(
    meshes: list[trimesh.Trimesh],
    bounds: npt.NDArray[np.float64],
    tol: float,
    scenes: SceneSet,
    check_cancel: Callable[[], None],
    processes: int = 1,
) -> ContactResult:
    """Contacts between all parts (see module docstring). ``tol`` in metres. ``processes``:
    the pairs' fcl tests in that many worker processes (the same result for any number)."""
    n = len(meshes)
    cand = np.triu(aabb_overlap(bounds, tol))
    ii, jj = np.nonzero(cand)
    sym = cand | cand.T
    grow = np.array([[-tol], [tol]])
    tri: dict[int, _PartTriangles] = {}
    for k, p in enumerate(np.flatnonzero(sym.any(axis=1))):
        t = _PartTriangles(meshes[int(p)])
        union = np.zeros(len(t.faces), dtype=bool)
        for box in bounds[np.flatnonzero(sym[p])] + grow:
            union[t.meeting(box)] = True
        t.shared_keep = np.flatnonzero(union)
        tri[int(p)] = t
        if k % 16 == 0:
            check_cancel()
    contact = np.zeros((n, n), dtype=bool)
    overlap = np.zeros((n, n), dtype=bool)
    dist = np.full((n, n), np.inf)
    pairs = _PairTest(tri, bounds, ii, jj, tol)
    # about 8 chunks per process: consecutive pairs share a part, whose BVH a worker reuses
    chunk = max(8, len(ii) // (8 * max(processes, 1)))
    for k, (collided, d) in map_parts(pairs, range(len(ii)), processes, chunk=chunk):
        if k % 32 == 0:
            check_cancel()
        i, j = int(ii[k]), int(jj[k])
        if collided:
            overlap[i, j] = contact[i, j] = True
            dist[i, j] = 0.0
            continue
        dist[i, j] = max(d, 0.0)
        if d <= tol:
            contact[i, j] = True
            continue
        # Disjoint surfaces: one part may still be entirely inside the other.
        for inner, outer in ((i, j), (j, i)):
            if _box_contains(bounds[outer], bounds[inner]):
                pt = np.asarray(meshes[inner].vertices[0], dtype=float)
                if point_inside(scenes, pt, outer, inner):
                    overlap[i, j] = contact[i, j] = True
                    dist[i, j] = 0.0
                    break
    contact |= contact.T
    overlap |= overlap.T
    dist = np.minimum(dist, dist.T)
    return ContactResult(contact, overlap, dist, len(ii))
