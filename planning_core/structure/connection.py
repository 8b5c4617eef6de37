"""Fastener connections ``K[f, p]`` and the fastener axis blocking model.

``K[f, p]``: fastener ``f`` fixes part ``p`` (``p`` cannot leave before ``f``). Evidence
is gathered per fastener from dense surface samples of the fastener and two rays per
sample cast along its outward normal and along its axis (see :mod:`raycast`):

* *touching*: the normal ray enters ``p`` within ``reach`` of the surface;
* *inside*: the first hit on ``p`` along both rays leaves ``p`` (the sample lies in ``p``:
  the fastener is modelled overlapping its host, no hole).

With the axial coordinate ``t`` (head top -> tip) and the head underside ``t_head``:

* a *headed* fastener (screw, bolt) fixes ``p`` when its shank (``t > t_head``) lies in
  ``p`` or touches it from several sides (passes through / threads into), or when the
  underside of its head (normals facing the tip) touches or sinks into ``p`` (clamps).
  A part touching only the head's top or side (a bed resting on flush heads) is not
  fixed by it.
* a *headless* nut or washer (T-slot nut included) fixes what it overlaps or touches
  with an end face or its bore; touching only its outer side (a nut next to a wall) is
  not a fastening. A headless screw (set screw, stud) fixes whatever it touches: its
  outer side is its thread.

Between two fasteners (ours): a nut fixes the bolt through it (``K[nut, bolt]``: the
nut comes off first); a screw, bolt or nut fixes the washer it clamps (a washer under a
nut is fixed by the nut only, not by the bolt through it); two screws or a washer and
anything never fix each other. Headless fasteners then take their axis from
the partner (nut: opposite the bolt's axis, i.e. its tip points into the joint; washer:
the clamping fastener's axis) or point their tip towards the parts they fix.

Clearance holes and near misses (ours): CAD often draws a screw in a clearance hole of a
host it does not touch (radial gap above the contact tolerance), so the host never
becomes a contact candidate. :func:`hole_hosts` finds them from the host's surface around
the axis: rays cast radially from stations on the axis of a threaded fastener's shank
(``_HOLE_STATIONS`` stations between the head underside and the tip, ``_HOLE_RAYS``
directions each) must first *enter* ``p`` within ``r_shank + gap`` in at least
``_HOLE_COVER`` of the directions (the hole wall surrounds the shank), at
``_HOLE_MIN_STATIONS`` stations or more. ``gap = _HOLE_GAP_R x r_shank + tol``:
ISO 273 coarse clearance holes leave a radial gap of about 0.1 d = 0.2 r (M3: 3.6 mm,
M10: 11 mm); 0.3 r plus the contact tolerance admits CAD slop but not a part merely
standing 1 mm beside the screw. A part lying across the exit path (beyond the head) or
on one side of the shank is never a hole host: it neither surrounds the shank nor lies
between head and tip. A head seated with a small gap is found the same way: rays towards
the tip from two rings inside the head (0.35 and 0.7 of the way from the shank radius to
the head radius) must enter ``p`` within ``_HEAD_GAP_R x r_shank + tol`` of the
underside for at least ``_HEAD_COVER`` of them (the host lies under the head all round,
not off to one side). Hole hosts are connected (``K[f, p]``) and get the axis model
below although they do not touch the fastener.

Axis blocking model (ours): a fastener and a part it fixes overlap or touch in CAD that
rarely models the hole faithfully (shanks inside their host, heads a few tenths of a
millimetre into a counterbore). For every such pair the geometric blocking is replaced
by the physical one: ``B_d[f, p]`` is True for every direction more than
``axis_tol`` away from the fastener's removal direction ``u = -axis`` (tip -> head) and
False along ``u``. The opposite entries ``B_-d[p, f]`` follow.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import FastenerType, Part
from planning_core.structure.fastener import (
    FastenerGeometry,
    fastener_geometry,
    oriented_towards,
    with_axis,
)
from planning_core.structure.raycast import RayHits, SceneSet
from planning_core.structure.sampling import sample_surface

log = logging.getLogger(__name__)

_MIN_EVIDENCE = 3  # samples needed before a relation is believed
_SIDE_COS = 0.7  # |n.axis| below this: a radial (side) surface
_UNDER_COS = 0.3  # n.axis above this: faces the tip (head underside, cone, nut face)
_MIN_OCTANTS = 3  # a shank passes through p when touching samples span >= 3 octants
_HOLE_STATIONS = 16  # axial stations along the shank for the clearance-hole test
_HOLE_RAYS = 16  # radial rays per station
_HOLE_COVER = 0.75  # share of a station's radial rays that must enter the host first
_HOLE_MIN_STATIONS = 2  # stations with a surrounding hole wall needed
_HOLE_GAP_R = 0.3  # admitted radial gap, in shank radii (plus the contact tolerance)
_HEAD_GAP_R = 0.1  # admitted gap under a head, in shank radii (plus the contact tolerance)
_HEAD_COVER = 0.5  # share of the head-underside rays that must meet the host

Role = str  # "threaded" | "nut" | "washer"


def fastener_role(part: Part, geo: FastenerGeometry) -> Role:
    """Role of a fastener in a joint, from its label subtype or (missing) its geometry."""
    ft = part.label.fastener_type
    if ft in (FastenerType.NUT, FastenerType.CLIP):
        return "nut"
    if ft is FastenerType.WASHER:
        return "washer"
    if ft in (FastenerType.SCREW, FastenerType.BOLT, FastenerType.RIVET):
        return "threaded"
    # No subtype: thin discs are washers, short headless rings nuts, the rest threaded.
    if not geo.has_head and geo.length < 0.35 * geo.r_head:
        return "washer"
    if not geo.has_head and geo.length < 1.2 * geo.r_head:
        return "nut"
    return "threaded"


@dataclass
class Evidence:
    """Sample counts supporting ``f`` fixing ``p``."""

    shank_inside: int = 0
    shank_touch: int = 0
    shank_octants: int = 0
    under: int = 0
    any_contact: int = 0
    inside: int = 0
    clamp: int = 0  # headless: overlap, or touching with an end face or the bore
    centroid: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def fixes(self, headed: bool, role: Role) -> bool:
        if not headed:
            # A headless screw (set screw, stud) threads in with its outer side; nuts and
            # washers hold with their end faces and bore only.
            return (self.any_contact if role == "threaded" else self.clamp) >= _MIN_EVIDENCE
        return (
            self.shank_inside >= _MIN_EVIDENCE
            or (self.shank_touch >= _MIN_EVIDENCE and self.shank_octants >= _MIN_OCTANTS)
            or self.under >= _MIN_EVIDENCE
        )


@dataclass
class ConnectionResult:
    connection: npt.NDArray[np.bool_]  # (n, n) [fastener, part]
    geometry: dict[int, FastenerGeometry]
    roles: dict[int, Role]
    evidence: dict[tuple[int, int], Evidence]
    notes: list[str]
    # (n, n) [fastener, part]: connected through a clearance hole without touching (the
    # axis model applies to these pairs as well as to touching ones).
    hole: npt.NDArray[np.bool_] | None = None


def _first_hits(
    hits: RayHits, n: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int8]]:
    """First non-grazing hit per (ray, part): sorted keys ``ray * n + part``, distance, sense."""
    keep = hits.sense != 0
    key = hits.ray[keep] * n + hits.part[keep]
    t = hits.t[keep]
    sense = hits.sense[keep]
    order = np.lexsort((t, key))
    key, t, sense = key[order], t[order], sense[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    return key[first], t[first], sense[first]


@dataclass
class _FastenerSamples:
    """Dense samples of all fasteners, concatenated, with per-sample axial features."""

    points: npt.NDArray[np.float64]
    normals: npt.NDArray[np.float64]
    owner: npt.NDArray[np.int64]
    axis: npt.NDArray[np.float64]
    shank: npt.NDArray[np.bool_]
    cos_a: npt.NDArray[np.float64]
    octant: npt.NDArray[np.int64]
    reach: npt.NDArray[np.float64]
    bore: npt.NDArray[np.bool_]


def _features(
    geo: FastenerGeometry,
    pts: npt.NDArray[np.float64],
    nrm: npt.NDArray[np.float64],
    tol: float,
    inward: float,
) -> tuple[
    npt.NDArray[np.bool_],
    npt.NDArray[np.float64],
    npt.NDArray[np.int64],
    npt.NDArray[np.float64],
    npt.NDArray[np.bool_],
]:
    t_ax, _ = geo.axial(pts)
    cos_a = nrm @ geo.axis
    delta = max(tol, 0.04 * geo.length)
    shank = t_ax > geo.t_head + delta if geo.has_head else np.zeros(len(pts), dtype=bool)
    # Touch reach: face contact within 2 tol; a shank in a clearance hole a bit further.
    reach = np.where(shank, inward + 2.0 * tol + 0.15 * geo.r_shank, inward + 2.0 * tol)
    helper = np.array([1.0, 0.0, 0.0]) if abs(geo.axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(geo.axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(geo.axis, e1)
    rel = pts - geo.center
    octant = (((np.arctan2(rel @ e2, rel @ e1) + np.pi) / (2 * np.pi) * 8).astype(np.int64)) % 8
    # Bore surfaces face the axis (a nut's thread, a washer's hole).
    radial = rel - np.outer(rel @ geo.axis, geo.axis)
    rnorm = np.maximum(np.linalg.norm(radial, axis=1), 1e-12)
    bore = np.einsum("ij,ij->i", nrm, radial) / rnorm < -0.5
    return shank, cos_a, octant, reach, bore


def _gather_evidence(
    fs: _FastenerSamples,
    targets: npt.NDArray[np.bool_],
    scenes: SceneSet,
    geometry: dict[int, FastenerGeometry],
    inward: float,
    max_t: npt.NDArray[np.float64],
    max_hits: int,
) -> dict[tuple[int, int], Evidence]:
    """Evidence of every (fastener, candidate part) pair from three ray families.

    Touch: along the outward normal, short (``reach``). Inside: the first hit on ``p``
    leaves it both towards the head (``-axis``; a host's entry face is at most the
    fastener's length away) and towards the tip (``+axis``, unbounded).
    """
    n = scenes.n
    origins = fs.points - inward * fs.normals

    def first(dirs: npt.NDArray[np.float64], limit: npt.NDArray[np.float64] | None):
        # only the first non-grazing hit of a ray on each target is used (_first_hits, valid)
        hits = scenes.cast(
            origins, dirs, fs.owner, 0.02, targets=targets, max_t=limit, max_hits=max_hits, stop_after="solid"
        )
        return _first_hits(hits, n)

    kn, tn, sn = first(fs.normals, fs.reach + inward)
    km, _, sm = first(-fs.axis, max_t)
    kp, _, sp = first(fs.axis, None)

    def lookup(keys: npt.NDArray[np.int64], vals: npt.NDArray[np.int8], query: npt.NDArray[np.int64]):
        if len(keys) == 0:
            return np.zeros(len(query), dtype=np.int8)
        pos = np.minimum(np.searchsorted(keys, query), len(keys) - 1)
        return np.where(keys[pos] == query, vals[pos], 0).astype(np.int8)

    allk = np.union1d(kn, km)
    ray = allk // n
    part = allk % n
    valid = targets[fs.owner[ray], part]
    allk, ray, part = allk[valid], ray[valid], part[valid]
    touch = np.zeros(len(allk), dtype=bool)
    if len(kn):
        pos = np.minimum(np.searchsorted(kn, allk), len(kn) - 1)
        found = kn[pos] == allk
        touch = found & (sn[pos] == 1) & (tn[pos] <= fs.reach[ray])
    inside = (lookup(km, sm, allk) == -1) & (lookup(kp, sp, allk) == -1)
    contact = touch | inside
    shank = fs.shank[ray]
    cos_a = fs.cos_a[ray]
    side_touch = touch & shank & (np.abs(cos_a) < _SIDE_COS)
    tip_touch = touch & shank & (cos_a >= _SIDE_COS)
    under = contact & ~shank & (cos_a > _UNDER_COS)
    f_of = fs.owner[ray]
    out: dict[tuple[int, int], Evidence] = {}
    pair = f_of * n + part
    for key in np.unique(pair[contact]):
        sel = (pair == key) & contact
        f, p = int(key // n), int(key % n)
        ev = Evidence()
        ev.any_contact = int(sel.sum())
        ev.inside = int((sel & inside).sum())
        ev.clamp = int((sel & (inside | (touch & ((np.abs(cos_a) > 0.5) | fs.bore[ray])))).sum())
        ev.centroid = fs.points[ray[sel]].mean(axis=0)
        if geometry[f].has_head:
            ev.shank_inside = int((sel & inside & shank).sum())
            st = sel & side_touch
            tt = sel & tip_touch
            ev.shank_touch = int(st.sum() + tt.sum())
            ev.shank_octants = len(np.unique(fs.octant[ray[st]]))
            if tt.sum() >= _MIN_EVIDENCE:
                ev.shank_octants = max(ev.shank_octants, _MIN_OCTANTS)
            ev.under = int((sel & under).sum())
        out[(f, p)] = ev
    return out


def hole_hosts(
    geometry: dict[int, FastenerGeometry],
    roles: dict[int, Role],
    bounds: npt.NDArray[np.float64],
    scenes: SceneSet,
    tol: float,
    graze_cos: float,
    max_hits: int,
) -> dict[tuple[int, int], int]:
    """``(fastener, host) -> stations`` where the host's surface surrounds the shank (see
    the module docstring: clearance holes). Only threaded fasteners (screws, bolts, studs)."""
    n = scenes.n
    angles = np.linspace(0.0, 2.0 * np.pi, _HOLE_RAYS, endpoint=False)
    origins, dirs, owner, limit, station = [], [], [], [], []
    targets = np.zeros((n, n), dtype=bool)
    k = 0
    for f, g in sorted(geometry.items()):
        if roles[f] != "threaded" or g.r_shank <= 0:
            continue
        delta = max(tol, 0.04 * g.length)
        t0 = (g.t_head if g.has_head else g.t_top) + delta
        t1 = g.t_tip - delta
        if t1 <= t0:
            continue
        gap = _HOLE_GAP_R * g.r_shank + tol
        reach = g.r_shank + gap
        lo = bounds[f, 0] - reach
        hi = bounds[f, 1] + reach
        cand = np.all((bounds[:, 0] <= hi) & (bounds[:, 1] >= lo), axis=1)
        cand[f] = False
        if not cand.any():
            continue
        targets[f] = cand
        helper = np.array([1.0, 0.0, 0.0]) if abs(g.axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(g.axis, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(g.axis, e1)
        ring = np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2
        for t in np.linspace(t0, t1, _HOLE_STATIONS):
            origins.append(np.repeat((g.center + t * g.axis)[None, :], _HOLE_RAYS, axis=0))
            dirs.append(ring)
            owner += [f] * _HOLE_RAYS
            limit += [reach] * _HOLE_RAYS
            station += [k] * _HOLE_RAYS
            k += 1
        if g.has_head and g.r_head > g.r_shank:
            # Head underside seated with a small gap: rays towards the tip from two rings
            # inside the head, just above its underside (one "station" per fastener).
            back = min(delta, 0.25 * (g.t_head - g.t_top)) if g.t_head > g.t_top else 0.0
            for frac in (0.35, 0.7):
                r = g.r_shank + frac * (g.r_head - g.r_shank)
                origins.append(g.center + (g.t_head - back) * g.axis + r * ring)
                dirs.append(np.repeat(g.axis[None, :], _HOLE_RAYS, axis=0))
                owner += [f] * _HOLE_RAYS
                limit += [back + _HEAD_GAP_R * g.r_shank + tol] * _HOLE_RAYS
                station += [-1 - f] * _HOLE_RAYS
    if not origins:
        return {}
    own = np.asarray(owner, dtype=np.int64)
    hits = scenes.cast(
        np.concatenate(origins),
        np.concatenate(dirs),
        own,
        graze_cos,
        targets=targets,
        max_t=np.asarray(limit, dtype=float),
        max_hits=max_hits,
        stop_after="solid",  # the first non-grazing hit on each target decides (ok below)
    )
    key, _, sense = _first_hits(hits, n)
    ray, part = key // n, key % n
    ok = (sense == 1) & targets[own[ray], part]
    st = np.asarray(station, dtype=np.int64)[ray[ok]]
    fp = own[ray[ok]] * n + part[ok]
    # rays entering each (station, fastener, part) first
    combo, counts = np.unique(np.stack([st, fp], axis=1), axis=0, return_counts=True)
    shank = combo[:, 0] >= 0
    good = combo[shank & (counts >= int(np.ceil(_HOLE_COVER * _HOLE_RAYS)))]
    out: dict[tuple[int, int], int] = {}
    if len(good):
        pairs, n_st = np.unique(good[:, 1], return_counts=True)
        for key_fp, c in zip(pairs.tolist(), n_st.tolist(), strict=True):
            if c >= _HOLE_MIN_STATIONS:
                out[(int(key_fp // n), int(key_fp % n))] = int(c)
    # Head rings: 2 x _HOLE_RAYS rays; a seat needs _HEAD_COVER of them on p.
    for key_fp in combo[~shank & (counts >= int(np.ceil(_HEAD_COVER * 2 * _HOLE_RAYS))), 1].tolist():
        out.setdefault((int(key_fp // n), int(key_fp % n)), 0)
    return out


def compute_connections(
    parts: list[Part],
    meshes: list[trimesh.Trimesh],
    contact: npt.NDArray[np.bool_],
    scenes: SceneSet,
    tol: float,
    inward: float,
    n_samples: int,
    seed: int,
    max_hits: int,
    check_cancel: Callable[[], None],
    bounds: npt.NDArray[np.float64] | None = None,
    graze_cos: float = 0.02,
) -> ConnectionResult:
    """Connection matrix, fastener axes and roles (see module docstring).

    ``meshes[i]`` is part ``i``'s mesh with outward winding (analyze flips inside-out ones).
    """
    n = len(parts)
    fasteners = [p.index for p in parts if p.is_fastener]
    geometry: dict[int, FastenerGeometry] = {}
    roles: dict[int, Role] = {}
    evidence: dict[tuple[int, int], Evidence] = {}
    verts: dict[int, npt.NDArray[np.float64]] = {}
    notes: list[str] = []
    chunks: list[tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    targets = np.zeros((n, n), dtype=bool)
    for f in fasteners:
        check_cancel()
        mesh = meshes[f]
        geo = fastener_geometry(mesh)
        geometry[f] = geo
        roles[f] = fastener_role(parts[f], geo)
        verts[f] = np.asarray(mesh.vertices, dtype=float)
        targets[f] = contact[f]
        if contact[f].any():
            s = sample_surface(mesh, n_samples, n_samples, np.random.default_rng([seed, 7919, f]))
            chunks.append((f, s.points, s.normals))
    if chunks:
        feats = [_features(geometry[f], p, nm, tol, inward) for f, p, nm in chunks]
        fs = _FastenerSamples(
            points=np.concatenate([c[1] for c in chunks]),
            normals=np.concatenate([c[2] for c in chunks]),
            owner=np.concatenate([np.full(len(c[1]), c[0], dtype=np.int64) for c in chunks]),
            axis=np.concatenate([np.repeat(geometry[c[0]].axis[None, :], len(c[1]), axis=0) for c in chunks]),
            shank=np.concatenate([x[0] for x in feats]),
            cos_a=np.concatenate([x[1] for x in feats]),
            octant=np.concatenate([x[2] for x in feats]),
            reach=np.concatenate([x[3] for x in feats]),
            bore=np.concatenate([x[4] for x in feats]),
        )
        # Rays need not go much further than the fastener's size: an overlap is left nearby.
        size = {f: float(np.linalg.norm(meshes[f].extents)) for f, _, _ in chunks}
        max_t = np.array([1.5 * size[int(f)] + 10 * tol for f in fs.owner])
        check_cancel()
        evidence = _gather_evidence(fs, targets, scenes, geometry, inward, max_t, max_hits)

    K = np.zeros((n, n), dtype=bool)
    for (f, p), ev in evidence.items():
        if not ev.fixes(geometry[f].has_head, roles[f]):
            continue
        if not parts[p].is_fastener:
            K[f, p] = True
            continue
        rf, rp = roles[f], roles[p]
        if rf == "threaded" and rp == "nut":
            K[p, f] = True
        elif (rf == "nut" and rp == "threaded") or (rf in ("threaded", "nut") and rp == "washer"):
            K[f, p] = True

    # Clearance holes: hosts around the shank that need not touch it (module docstring).
    hole = np.zeros((n, n), dtype=bool)
    if bounds is not None and geometry:
        check_cancel()
        for (f, p), stations in hole_hosts(geometry, roles, bounds, scenes, tol, graze_cos, max_hits).items():
            if parts[p].is_fastener:
                if roles[p] == "nut":
                    pair = (p, f)
                elif roles[p] == "washer":
                    pair = (f, p)
                else:
                    continue
            else:
                pair = (f, p)
            if K[pair]:
                continue
            K[pair] = True
            hole[pair] = not contact[f, p]
            notes.append(
                f"fastener {parts[f].name!r}: {parts[p].name!r} surrounds "
                + (f"its shank ({stations} stations" if stations else "under its head (seat")
                + (", no contact)" if hole[pair] else ")")
                + ": connected"
            )

    # A washer under a nut is clamped by the nut, not by the bolt through it: it may come
    # off between the nut and the bolt.
    for w in fasteners:
        if roles[w] != "washer":
            continue
        nuts = [int(g) for g in np.flatnonzero(K[:, w]) if roles.get(int(g)) == "nut"]
        for g in np.flatnonzero(K[:, w]):
            if roles.get(int(g)) == "threaded" and any(K[nut, int(g)] for nut in nuts):
                K[int(g), w] = False

    def washer_holder(w: int) -> int | None:
        holders = [int(g) for g in np.flatnonzero(K[:, w]) if int(g) in geometry]
        holders.sort(key=lambda g: roles[g] != "nut")  # a nut's washer follows the nut
        return holders[0] if holders else None

    # Orient headless fasteners: from the partner bolt / clamping fastener, else the host side.
    for f in fasteners:
        geo = geometry[f]
        if geo.oriented:
            continue
        partner = None
        if roles[f] == "nut":
            bolts = [b for b in np.flatnonzero(K[f]) if roles.get(int(b)) == "threaded"]
            if bolts:
                partner = (int(bolts[0]), -1.0)
        elif roles[f] == "washer":
            holder = washer_holder(f)
            if holder is not None:
                partner = (holder, 1.0)
        if partner is not None and geometry[partner[0]].oriented:
            geometry[f] = with_axis(geo, verts[f], partner[1] * geometry[partner[0]].axis)
            continue
        fixed = [int(p) for p in np.flatnonzero(K[f])]
        pool = fixed or [int(p) for p in np.flatnonzero(contact[f])]
        pts = [evidence[(f, p)].centroid for p in pool if (f, p) in evidence and evidence[(f, p)].any_contact]
        target = np.mean(pts, axis=0) if pts else geo.center + geo.axis
        geometry[f] = oriented_towards(geo, verts[f], target)
    # Second pass: washers whose clamping nut was only oriented in the first pass.
    for f in fasteners:
        if roles[f] != "washer":
            continue
        holder = washer_holder(f)
        if holder is not None:
            geometry[f] = with_axis(geometry[f], verts[f], geometry[holder].axis)

    # Every fastener must hold something: fall back to the best-evidenced contact partner.
    for f in fasteners:
        if K[f].any() or K[:, f].any():
            continue
        scored = [(ev.any_contact, p) for (g, p), ev in evidence.items() if g == f and ev.any_contact]
        if not scored:
            notes.append(f"fastener {parts[f].name!r} touches no part: it fixes nothing")
            continue
        _, p = max(scored)
        if parts[p].is_fastener and roles[p] == "nut" and roles[f] == "threaded":
            K[p, f] = True
        else:
            K[f, p] = True
        notes.append(
            f"fastener {parts[f].name!r}: no shank/head-underside evidence; assumed to fix "
            f"{parts[p].name!r}, the part it touches most"
        )
    return ConnectionResult(K, geometry, roles, evidence, notes, hole)


def apply_axis_model(
    blocking: npt.NDArray[np.bool_],
    directions: npt.NDArray[np.float64],
    opposite: npt.NDArray[np.int64],
    connection: npt.NDArray[np.bool_],
    contact: npt.NDArray[np.bool_],
    geometry: dict[int, FastenerGeometry],
    axis_tol_deg: float,
) -> list[tuple[int, int]]:
    """Replace the blocking of every touching (f fixes p) pair by the axis model, in place.

    Returns the pairs that had no direction of ``directions`` within ``axis_tol_deg`` of
    the removal direction (left to geometry).
    """
    cos_tol = np.cos(np.radians(axis_tol_deg))
    skipped: list[tuple[int, int]] = []
    for f, p in zip(*np.nonzero(connection & contact), strict=True):
        f, p = int(f), int(p)
        u = -geometry[f].axis
        free = directions @ u >= cos_tol
        if not free.any():
            skipped.append((f, p))
            continue
        blocking[:, f, p] = ~free
        for d in range(len(directions)):
            if opposite[d] >= 0:
                blocking[opposite[d], p, f] = blocking[d, f, p]
    return skipped
