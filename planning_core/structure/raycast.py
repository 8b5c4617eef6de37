"""Batched multi-hit ray casting against all parts with Embree (embreex).

Why several scenes: rays start just inside their own part, so every ray first leaves
its own part. With one scene holding every part, a face of another part that
*coincides* with that exit face (touching parts - the common case) would be stepped
over together with it. Parts are therefore split into groups with pairwise disjoint
(tolerance-expanded) bounding boxes - a greedy colouring of the box-overlap graph - and
one Embree scene is built per group: inside a group no other part can coincide with
the owner's surface, and a part touching the owner always sits in another scene.
Each scene is built once (building costs ~3 us per triangle in embreex); rays are
batched per scene.

Coordinates are shifted and scaled to a ~100-unit box before they reach Embree's
float32 (as trimesh does); hit distances are returned in metres.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import networkx as nx
import numpy as np
import numpy.typing as npt
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

log = logging.getLogger(__name__)

_SCENE_UNITS = 100.0  # scaled size of the product for float32 precision
_STEP_UNITS = 2e-4  # step past a hit face (scaled units; ~2e-6 of the product size)


@dataclass(frozen=True)
class RayHits:
    """All hits of a ray batch on parts other than each ray's owner.

    ``ray`` indexes the input rays, ``part`` the part hit, ``t`` the distance from the
    ray origin (metres), ``sense`` +1 when the ray enters the part (hit face points
    against the ray), -1 when it leaves it, 0 when it grazes (face nearly parallel).
    """

    ray: npt.NDArray[np.int64]
    part: npt.NDArray[np.int64]
    t: npt.NDArray[np.float64]
    sense: npt.NDArray[np.int8]

    @staticmethod
    def empty() -> RayHits:
        return RayHits(
            np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.float64), np.zeros(0, np.int8)
        )

    @staticmethod
    def concat(items: list[RayHits]) -> RayHits:
        if not items:
            return RayHits.empty()
        return RayHits(
            np.concatenate([h.ray for h in items]),
            np.concatenate([h.part for h in items]),
            np.concatenate([h.t for h in items]),
            np.concatenate([h.sense for h in items]),
        )


@dataclass
class _Scene:
    scene: rtcore_scene.EmbreeScene
    face_offsets: npt.NDArray[np.int64]  # cumulative face counts, len = len(parts) + 1
    parts: npt.NDArray[np.int64]  # part index of each geometry slot


def aabb_overlap(bounds: npt.NDArray[np.float64], margin: float) -> npt.NDArray[np.bool_]:
    """(n, n) boolean: axis-aligned boxes (n, 2, 3) overlap after growing by ``margin``."""
    lo = bounds[:, 0, :] - margin
    hi = bounds[:, 1, :] + margin
    ov = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    np.fill_diagonal(ov, False)
    return ov


class SceneSet:
    """Embree scenes over all parts, grouped so that no two parts of a scene nearly touch."""

    def __init__(self, meshes: list[trimesh.Trimesh], bounds: npt.NDArray[np.float64], margin: float):
        self.n = len(meshes)
        lo = bounds[:, 0, :].min(axis=0)
        hi = bounds[:, 1, :].max(axis=0)
        self.origin = lo
        self.scale = _SCENE_UNITS / max(float(np.linalg.norm(hi - lo)), 1e-9)
        # Each part's box grown by ``margin``, scaled: no other part of its scene reaches in.
        self.own_box = (bounds - lo + np.array([[-margin], [margin]])) * self.scale
        graph = nx.Graph()
        graph.add_nodes_from(range(self.n))
        ii, jj = np.nonzero(np.triu(aabb_overlap(bounds, margin)))
        graph.add_edges_from(zip(ii.tolist(), jj.tolist(), strict=True))
        colour = nx.greedy_color(graph, strategy="largest_first")
        n_groups = max(colour.values()) + 1 if colour else 0
        self.group_of = np.array([colour[i] for i in range(self.n)], dtype=np.int64)
        self.scenes: list[_Scene] = []
        for g in range(n_groups):
            members = np.flatnonzero(self.group_of == g)
            verts, faces, offsets, voff = [], [], [0], 0
            for p in members:
                v = (np.asarray(meshes[p].vertices, dtype=float) - self.origin) * self.scale
                f = np.asarray(meshes[p].faces, dtype=np.int64)
                verts.append(v)
                faces.append(f + voff)
                voff += len(v)
                offsets.append(offsets[-1] + len(f))
            scene = rtcore_scene.EmbreeScene()
            TriangleMesh(
                scene=scene,
                vertices=np.concatenate(verts).astype(np.float32),
                indices=np.concatenate(faces).astype(np.int32),
            )
            self.scenes.append(_Scene(scene, np.array(offsets, dtype=np.int64), members))
        log.debug("ray scenes: %d groups for %d parts", n_groups, self.n)

    def cast(
        self,
        origins: npt.NDArray[np.float64],
        directions: npt.NDArray[np.float64],
        owner: npt.NDArray[np.int64],
        graze_cos: float,
        targets: npt.NDArray[np.bool_] | None = None,
        max_t: float | npt.NDArray[np.float64] | None = None,
        max_hits: int = 200,
        check_cancel: Callable[[], None] | None = None,
        progress: Callable[[float], None] | None = None,
        target_row: npt.NDArray[np.int64] | None = None,
        stop_after: Literal["entry", "solid"] | None = None,
        skip_own: bool = False,
    ) -> RayHits:
        """Cast rays (metres, unit directions) and return every hit on a non-owner part.

        ``targets`` (n, n) restricts the scenes a ray is cast against to those holding a
        part ``j`` with ``targets[owner, j]``; hits on other parts of such scenes are
        still reported. ``target_row`` (per ray) picks the row of ``targets`` instead of the
        owner, so ``targets`` may have any number of rows (one per direction and owner,
        say). ``max_t`` (metres, scalar or per ray) stops rays after that distance.

        ``stop_after`` (needs ``targets``): a ray stops in a scene once it has *entered*
        (``"entry"``: ``sense`` +1) or hit non-grazing (``"solid"``: ``sense`` != 0) every part
        of its targets row in that scene, for callers that use only that first hit of a ray on
        each target (blocking: a later entry into the same part is farther, so it decides
        nothing the first did not; the fastener evidence: the first non-grazing hit). Each
        ray's path and hits are those of the full cast up to where it stops (rays do not
        interact): only hits after it are missing, on targets already hit or on other parts.

        ``skip_own``: in its owner's scene a ray starts where it leaves the owner's grown box
        (the scene's other parts are outside it, and hits on the owner are never reported),
        instead of stepping through the owner's own faces (a screw's thread: dozens); its
        distances still count from the given origin.
        """
        if len(origins) == 0:
            return RayHits.empty()
        org = (np.asarray(origins, dtype=float) - self.origin) * self.scale
        dirs = np.asarray(directions, dtype=float)
        dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        limit = (
            np.full(len(org), np.inf)
            if max_t is None
            else np.broadcast_to(np.asarray(max_t, dtype=float) * self.scale, (len(org),))
        )
        out: list[RayHits] = []
        row_all = owner if target_row is None else target_row
        for k, sc in enumerate(self.scenes):
            goal: npt.NDArray[np.bool_] | None = None
            if targets is not None:
                # Only rays whose owner has a target in this scene (Embree culls the rest
                # cheaply; a per-ray box test in numpy costs more than it saves).
                in_scene = targets[:, sc.parts]
                wanted = np.asarray(in_scene.any(axis=1), dtype=bool)
                rays = np.flatnonzero(wanted[row_all])
                if stop_after is not None:
                    goal = np.asarray(in_scene[row_all[rays]], dtype=bool)  # (rays, scene slots)
            else:
                rays = np.arange(len(org))
            if len(rays) == 0:
                continue
            if check_cancel is not None:
                check_cancel()
            start = self._own_exit(org, dirs, owner, rays, k) if skip_own else None
            out.append(
                self._cast_scene(
                    sc,
                    org,
                    dirs,
                    owner,
                    rays,
                    graze_cos,
                    limit,
                    max_hits,
                    check_cancel,
                    goal,
                    start,
                    solid=stop_after == "solid",
                )
            )
            if progress is not None:
                progress((k + 1) / len(self.scenes))
        return RayHits.concat(out)

    def _own_exit(
        self,
        org: npt.NDArray[np.float64],
        dirs: npt.NDArray[np.float64],
        owner: npt.NDArray[np.int64],
        rays: npt.NDArray[np.int64],
        group: int,
    ) -> npt.NDArray[np.float64]:
        """Per ray of ``rays`` (scaled units): where it leaves its owner's grown box when the
        owner is in scene ``group``, else 0 (slab test; origins lie inside their box)."""
        mine = self.group_of[owner[rays]] == group
        start = np.zeros(len(rays))
        sel = rays[mine]
        if len(sel) == 0:
            return start
        box = self.own_box[owner[sel]]  # (m, 2, 3)
        d = dirs[sel]
        with np.errstate(divide="ignore", invalid="ignore"):
            far = np.where(d > 0, box[:, 1], box[:, 0])
            t = np.where(d != 0, (far - org[sel]) / d, np.inf)
        start[mine] = np.maximum(t.min(axis=1), 0.0)
        return start

    def _cast_scene(
        self,
        sc: _Scene,
        org_all: npt.NDArray[np.float64],
        dirs_all: npt.NDArray[np.float64],
        owner_all: npt.NDArray[np.int64],
        rays: npt.NDArray[np.int64],
        graze_cos: float,
        limit_all: npt.NDArray[np.float64],
        max_hits: int,
        check_cancel: Callable[[], None] | None = None,
        goal: npt.NDArray[np.bool_] | None = None,
        start: npt.NDArray[np.float64] | None = None,
        solid: bool = False,
    ) -> RayHits:
        """Multi-hit loop of ``rays`` in one scene; ``goal`` (rays, scene slots): the parts
        each ray may stop after entering (after any non-grazing hit when ``solid``; ``cast``'s
        ``stop_after``), cleared as hit;
        ``start`` (rays, scaled units): how far along its direction each ray starts."""
        org = org_all[rays].copy()
        limit = limit_all[rays]
        dirs = dirs_all[rays]
        dirs32 = dirs.astype(np.float32)
        owner = owner_all[rays]
        travelled = np.zeros(len(rays)) if start is None else start.copy()
        if start is not None:
            org += dirs * start[:, None]
        last_prim = np.full(len(rays), -1, dtype=np.int64)
        live = np.arange(len(rays)) if start is None else np.flatnonzero(start <= limit)
        rec_ray, rec_part, rec_t, rec_sense = [], [], [], []
        for _ in range(max_hits):
            if len(live) == 0:
                break
            if check_cancel is not None:
                check_cancel()
            res = sc.scene.run(org[live].astype(np.float32), dirs32[live], output=1)
            prim = res["primID"].astype(np.int64)
            hit = prim >= 0
            if not hit.any():
                break
            idx = live[hit]
            prim = prim[hit]
            tfar = res["tfar"][hit].astype(float)
            ng = res["Ng"][hit].astype(float)
            fresh = last_prim[idx] != prim
            last_prim[idx] = prim
            slot = np.searchsorted(sc.face_offsets, prim, side="right") - 1
            part = sc.parts[slot]
            keep = fresh & (part != owner[idx]) & (travelled[idx] + tfar <= limit[idx])
            done = np.zeros(len(idx), dtype=bool)
            if keep.any():
                d = dirs[idx[keep]]
                g = ng[keep]
                cosang = np.einsum("ij,ij->i", g, d) / np.maximum(np.linalg.norm(g, axis=1), 1e-30)
                sense = np.where(cosang < -graze_cos, 1, np.where(cosang > graze_cos, -1, 0))
                rec_ray.append(rays[idx[keep]])
                rec_part.append(part[keep])
                rec_t.append((travelled[idx[keep]] + tfar[keep]) / self.scale)
                rec_sense.append(sense.astype(np.int8))
                if goal is not None:
                    entered = np.flatnonzero(keep)[(sense != 0) if solid else (sense == 1)]
                    goal[idx[entered], slot[entered]] = False
                    done[entered] = ~goal[idx[entered]].any(axis=1)
            step = tfar + _STEP_UNITS * np.where(fresh, 1.0, 8.0)
            org[idx] += dirs[idx] * step[:, None]
            travelled[idx] += step
            live = idx[(travelled[idx] <= limit[idx]) & ~done]
        else:
            log.info("ray casting: %d rays stopped after %d hits", len(live), max_hits)
        if not rec_ray:
            return RayHits.empty()
        return RayHits(
            np.concatenate(rec_ray),
            np.concatenate(rec_part),
            np.concatenate(rec_t),
            np.concatenate(rec_sense),
        )
