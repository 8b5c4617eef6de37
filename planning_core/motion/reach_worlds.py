"""The product posed once per stage angle, shared by every part's reachability check.

:func:`planning_core.motion.reach.reachability` asks, per part ``p`` and removal direction
``d``, whether the tool (grasp sampling) and the arm (at the grasp configuration) hit the cell
or any part *other than* ``p`` and its blockers along ``d``. Building one fcl world of those
parts per question (``MotionContext.worlds``) costs O(n) each, O(n^2) over the product, and
fcl's broad phase then calls back into Python for every pair whose loose boxes overlap.

Here the static cell and every part are posed once per product transform
(:class:`PosedProduct`, with every object's k-DOP bounds in one array), and a question is
answered against that shared pose *ignoring* the excluded parts:

* :class:`ExcludingWorld` (the tool test): a :class:`CollisionWorld` whose ``objects`` and
  ``labels`` are exactly those of the per-part world (static cell, then the kept parts in
  index order), so ``hits`` (failure reasons) is unchanged; its ``collides`` hands to fcl's
  narrow phase only the kept objects whose bounds overlap the query object's bounds
  (:class:`BoundedTool` gives the tool pieces bounds), after the few objects the same piece
  hit last. A pair whose bounds are apart cannot be reported colliding by fcl (the argument
  of :mod:`planning_core.motion.scene_fast`), and the verdict is the OR over the pairs, in
  whatever order, so it is the per-part world's verdict. ``hits`` lists the same labels in
  the same order, narrow-phasing only the overlapping ones. A query object without bounds
  falls back to a broad-phase manager of the kept objects, built on first use.
* :meth:`PosedProduct.near_world` (the arm test): a real :class:`CollisionWorld` of the static
  cell and only those kept parts whose bounds overlap the bounds of some arm link or tool
  piece at the configuration. Every part left out is apart from every moving object, so the
  :class:`~planning_core.motion.scene.TaskScene` verdict equals the one against the full
  per-part world.

Exclusion is by index into the shared objects, not by the objects fcl hands to a manager
callback: python-fcl 0.7 wraps each object anew for the callback (``o is registered`` never
holds there, checked with 0.7.0.11), so one manager of every part cannot skip some of them.
``tests/motion/test_motion_reach_fast.py`` compares both worlds with the per-part ones and
the whole reachability with the per-part reference (``reach._reachability_reference``).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import fields
from functools import cached_property
from typing import Any

import fcl
import numpy as np
import numpy.typing as npt

from planning_core.collision import BOUNDS_EPS_M, KDOP_AXES, PosedObject, box_of_geometry, fcl_transform
from planning_core.motion.scene import CollisionWorld, PartGeometries, ToolSpec, product_objects
from planning_core.motion.scene_fast import MovingBoxes, object_bounds

FloatArray = npt.NDArray[np.float64]

_REQUEST = fcl.CollisionRequest()

RECENT_HITS = 3
"""Objects a tool piece hit last that :meth:`ExcludingWorld.collides` tries first (a miss
among them costs one narrow-phase call, mostly the BVH root's box test)."""


class PosedProduct:
    """The static cell followed by every part of the product at one product transform, each
    object created once (parts with their k-DOP bounds), and the bounds of all of them in
    one (W, 13) pair of arrays."""

    def __init__(
        self,
        static: list[fcl.CollisionObject],
        static_names: list[str],
        parts: PartGeometries,
        part_names: list[str],
        T: FloatArray,
    ) -> None:
        self.n_static = len(static)
        self.n_parts = len(part_names)
        self.objects: list[fcl.CollisionObject] = list(static) + product_objects(
            parts, list(range(self.n_parts)), T
        )
        self.labels = list(static_names) + list(part_names)
        # (W, 13) bounds of every object (a plain fcl object is unbounded: always a
        # candidate): one query tests them all in a single numpy expression, cheaper than
        # a hierarchical index for one query object against a few hundred
        bounds = object_bounds(self.objects)
        self.lo = np.ascontiguousarray(bounds[:, 0])
        self.hi = np.ascontiguousarray(bounds[:, 1])

    def overlapping(self, lo: FloatArray, hi: FloatArray) -> npt.NDArray[np.bool_]:
        """(W,) which objects' bounds overlap at least one of the query bounds (Q, 13)."""
        near = np.zeros(len(self.objects), dtype=bool)
        for q_lo, q_hi in zip(lo, hi, strict=True):
            near |= np.all((self.lo <= q_hi) & (q_lo <= self.hi), axis=1)
        return near

    def kept(self, excluded: Collection[int]) -> list[int]:
        """Object indices of the per-part world without the parts ``excluded``: the static cell,
        then the other parts in index order (the order ``MotionContext.worlds`` uses)."""
        ex = set(excluded)
        return list(range(self.n_static)) + [self.n_static + j for j in range(self.n_parts) if j not in ex]

    def excluding(self, excluded: Collection[int]) -> ExcludingWorld:
        """The world of the static cell and every part but ``excluded`` (see the module doc)."""
        return ExcludingWorld(self, excluded)

    def near_world(self, excluded: Collection[int], lo: FloatArray, hi: FloatArray) -> CollisionWorld:
        """A world of the static cell and the parts not ``excluded`` whose bounds overlap any of
        the movers' bounds ``lo``, ``hi`` (M, 13): the same verdict for those movers as the
        world of every non-excluded part, far fewer objects."""
        near = self.overlapping(lo, hi)
        near[: self.n_static] = True  # the static cell always (a few objects)
        near[[self.n_static + j for j in excluded]] = False
        ids = np.flatnonzero(near).tolist()
        return CollisionWorld([self.objects[i] for i in ids], [self.labels[i] for i in ids])


class ExcludingWorld(CollisionWorld):
    """A :class:`PosedProduct` without some parts, answering like the per-part world built of
    the remaining objects (same ``objects``, ``labels``, ``collides`` and ``hits``)."""

    def __init__(self, product: PosedProduct, excluded: Collection[int]) -> None:
        # no CollisionWorld.__init__: its manager is the O(n) build this class avoids; the
        # manager is built only if someone asks for it (see __getattr__)
        self.product = product
        ids = product.kept(excluded)
        self.objects = [product.objects[i] for i in ids]
        self.labels = [product.labels[i] for i in ids]
        self._index = None
        self._keep = np.zeros(len(product.objects), dtype=bool)
        self._keep[ids] = True
        # per tool piece (its box's id; 0: any other object): the kept objects it hit last,
        # most recent first (at most RECENT_HITS)
        self._recent: dict[int, list[int]] = {}

    def __getattr__(self, name: str) -> Any:
        # only reached for attributes not set in __init__: the broad-phase manager of the
        # kept objects, for callers that query the manager itself (and for unbounded queries)
        if name == "manager":
            manager = fcl.DynamicAABBTreeCollisionManager()
            if self.objects:
                manager.registerObjects(self.objects)
            manager.setup()
            self.manager = manager
            return manager
        raise AttributeError(name)

    def collides(self, obj: fcl.CollisionObject) -> bool:
        """Does ``obj`` hit a kept object? (world object first in every narrow-phase call, as
        fcl's manager calls back.)

        The verdict is the OR over the kept objects, so the order they are tried in is free:
        the objects this tool piece hit last (``RECENT_HITS``) are tried first, without any
        bounds (the grasp sampler rejects most candidates, and consecutive candidates of one
        part mostly hit the same few neighbours); then the narrow phase runs on the kept objects whose bounds
        overlap ``obj``'s. An object without bounds is asked of the kept objects' manager,
        like the per-part world."""
        objects = self.product.objects
        key = id(obj.box) if isinstance(obj, BoxedPiece) else 0
        recent = self._recent.setdefault(key, [])
        for i in recent:
            if fcl.collide(objects[i], obj, _REQUEST, fcl.CollisionResult()) > 0:
                if i != recent[0]:  # most recent first
                    recent.remove(i)
                    recent.insert(0, i)
                return True
        bounds = obj.kdop() if isinstance(obj, BoxedPiece) else getattr(obj, "bounds", None)
        if bounds is None:
            return super().collides(obj)
        pr = self.product
        near = self._keep & np.all((pr.lo <= bounds[1]) & (bounds[0] <= pr.hi), axis=1)
        for i in np.flatnonzero(near).tolist():
            if i not in recent and fcl.collide(objects[i], obj, _REQUEST, fcl.CollisionResult()) > 0:
                recent.insert(0, i)
                del recent[RECENT_HITS:]
                return True
        return False

    def hits(self, obj: fcl.CollisionObject) -> list[str]:
        """Labels of every kept object ``obj`` collides with, in the world's order: the narrow
        phase only on those whose bounds overlap ``obj``'s (the others cannot collide), with
        ``CollisionWorld.hits``'s argument order (``obj`` first)."""
        bounds = obj.kdop() if isinstance(obj, BoxedPiece) else getattr(obj, "bounds", None)
        if bounds is None:
            return super().hits(obj)
        pr = self.product
        near = self._keep & np.all((pr.lo <= bounds[1]) & (bounds[0] <= pr.hi), axis=1)
        req = fcl.CollisionRequest()
        return [
            pr.labels[i]
            for i in np.flatnonzero(near).tolist()
            if fcl.collide(obj, pr.objects[i], req, fcl.CollisionResult()) > 0
        ]


class BoundedTool(ToolSpec):
    """A :class:`ToolSpec` whose posed pieces carry k-DOP bounds (from the pieces' boxes), so
    :meth:`ExcludingWorld.collides` can skip the parts they are apart from. Otherwise the same
    tool: same pieces, same poses, same collision objects for fcl."""

    @staticmethod
    def of_spec(spec: ToolSpec) -> BoundedTool:
        return BoundedTool(**{f.name: getattr(spec, f.name) for f in fields(spec)})

    @cached_property
    def piece_supports(self) -> list[tuple[FloatArray, FloatArray, FloatArray] | None]:
        """Per piece, (centre, axes (columns), half extents) of a box containing it in its own
        frame: a primitive's exact box, else the piece's box from ``boxes`` (a deep socket's
        tube); None for a piece of unknown extent (unbounded)."""
        out: list[tuple[FloatArray, FloatArray, FloatArray] | None] = []
        for k, (g, _) in enumerate(self.pieces):
            box = box_of_geometry(g)
            if box is None and k < len(self.boxes):
                box = self.boxes[k]
            out.append(None if box is None else (box.centre, box.axes, box.half + BOUNDS_EPS_M))
        return out

    def objects_at_tcp(self, tcp_pose: FloatArray) -> list[fcl.CollisionObject]:
        F = self.flange_from_tcp(tcp_pose)
        out: list[fcl.CollisionObject] = []
        for (g, P), box in zip(self.pieces, self.piece_supports, strict=True):
            T = F @ P
            obj = BoxedPiece(g, fcl_transform(T))
            obj.pose, obj.box = T, box
            out.append(obj)
        return out


class BoxedPiece(PosedObject):
    """A tool piece posed at ``pose`` with a box containing it (``box``: centre, axes, grown
    half extents, own frame; None: unknown extent). Its k-DOP bounds are computed only when
    a world asks (:meth:`kdop`): the tool test stops at the first piece that hits, so most
    pieces of a rejected grasp are never asked. ``bounds`` stays None (unbounded) for every
    other reader. Construct with (geometry, transform) only, like :class:`PosedObject`."""

    pose: FloatArray
    box: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def kdop(self) -> FloatArray | None:
        """(2, 13) bounds: the box's support along each direction u, |u . axis_i| * half_i
        summed (``MovingBoxes.bounds`` for one box); None for unknown extent."""
        if self.box is None:
            return None
        centre, axes, half = self.box
        R = self.pose[:3, :3]
        mid = KDOP_AXES @ (R @ centre + self.pose[:3, 3])
        rad = np.abs(KDOP_AXES @ (R @ axes)) @ half
        return np.stack([mid - rad, mid + rad])


def mover_bounds(boxes: MovingBoxes, poses: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(lo, hi) of shape (M, 13) of M movers with oriented boxes ``boxes`` at ``poses``
    (M, 4, 4); unknown boxes are unbounded."""
    lo, hi, _, _ = boxes.bounds(poses[None])
    return lo[0], hi[0]


__all__ = ["BoundedTool", "BoxedPiece", "ExcludingWorld", "PosedProduct", "mover_bounds"]
