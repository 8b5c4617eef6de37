"""Driver access: the room a nut-runner needs on a fastener's axis **(ours, opt-in)**.

A fastener that is free along its axis can still be out of the robot's reach: the
driver's socket (or bit) and its motor body, coaxial with the fastener, must fit in
front of the head. Without this the sequence level happily orders a screw whose driver
would hit a nearby wall, and the motion level then fails it (and every part it holds).

The corridor is two coaxial cylinders in front of the head, along the removal
direction (head side): the tip, of the radius the driver set uses on that head
(:func:`socket_radius`) and ``tip_length_m`` long, then the body, ``body_radius_m`` and
``body_length_m``. Rays are cast along the axis from rings (``samples`` points each) at
1 and 0.6 of the tip's radius and 1, 0.7 and 0.4 of the body's: a part narrower than
the gap between rings can slip through (about 3 x 7.5 mm on the default body with 48
points per ring). A part a ray hits within the cylinder's length (entering it, or
leaving it when the ring starts inside it) blocks the fastener along that direction, and so
does a part a ring point lies inside (its first hit on the ray, however far, is an exit),
except the fastener itself and, for the tip's rays only, the parts the fastener fixes (a
counterbore in the clamped part is where the head sits; a wall of that part further up
still stops the driver's body).

Enabled by ``StructureOptions.driver_corridor``; the defaults of
:class:`~planning_core.structure.options.DriverCorridor` are the default cell's
nut-runner, :meth:`DriverCorridor.of_tool` builds one from a cell's driver geometry.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import FastenerType
from planning_core.structure.fastener import FastenerGeometry
from planning_core.structure.options import DriverCorridor
from planning_core.structure.raycast import SceneSet

SOCKET_WALL_M = 0.002
"""Wall thickness of a driver socket around a hex head, at the corners (thin-wall sockets:
~2 mm)."""

BIT_MIN_RADIUS_M = 0.0035
"""Smallest bit holder radius (a 1/4-inch hex bit in a slim holder, ~7 mm across)."""


CLOSED_SOCKET = frozenset({FastenerType.BOLT, FastenerType.NUT, FastenerType.WASHER})
"""Fastener types the driver takes in a socket closing around them (the rest: a bit)."""


def socket_radius(head_radius_m: float, external_hex: bool, largest_m: float) -> float:
    """Outer radius (m) of the driver tip the set uses on a head of ``head_radius_m``
    (across corners / 2), at most the set's largest tip ``largest_m``.

    Bolts and nuts (``external_hex``) take a socket that closes around the head: head +
    wall, rounded up to half millimetres (a set has discrete sizes). Screws are driven by a
    bit in their recess (cross, hex socket, Torx): the bit holder is no wider than the head,
    and never thinner than :data:`BIT_MIN_RADIUS_M`.
    """
    if external_hex:
        r = float(np.ceil((head_radius_m + SOCKET_WALL_M) * 2000.0 - 1e-6) / 2000.0)
    else:
        r = max(float(head_radius_m), BIT_MIN_RADIUS_M)
    return min(r, largest_m)


def driver_access_blocking(
    geometry: dict[int, FastenerGeometry],
    fastener_types: list[FastenerType | None],
    connection: npt.NDArray[np.bool_],
    scenes: SceneSet,
    directions: npt.NDArray[np.float64],
    corridor: DriverCorridor,
    axis_tol_deg: float,
    graze_cos: float,
) -> list[tuple[int, int, int]]:
    """``(direction, fastener, blocker)`` triples: ``blocker`` is in the driver's way
    when ``fastener`` leaves along ``direction`` (an index of ``directions``)."""
    cos_tol = np.cos(np.radians(axis_tol_deg))
    origins: list[npt.NDArray[np.float64]] = []
    dirs: list[npt.NDArray[np.float64]] = []
    owner: list[int] = []
    limit: list[float] = []
    where: list[int] = []  # direction index per ray
    head_ray: list[bool] = []  # ray of the tip (near the head): the fastener's hosts are exempt
    angles = np.linspace(0.0, 2.0 * np.pi, corridor.samples, endpoint=False)
    for f, g in sorted(geometry.items()):
        u = -np.asarray(g.axis, dtype=float)
        d = int(np.argmax(directions @ u))
        if float(directions[d] @ u) < cos_tol:
            continue
        # two unit vectors across the axis
        a = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(u, a)
        ring = np.cos(angles)[:, None] * a + np.sin(angles)[:, None] * b
        head_top = np.asarray(g.center, dtype=float) + g.t_top * np.asarray(g.axis, dtype=float)
        start = head_top + 1e-4 * u  # just off the head's face
        hex_head = fastener_types[f] in CLOSED_SOCKET
        r_tip = socket_radius(g.r_head, hex_head, corridor.max_tip_radius_m)
        pieces = []  # (start, radius, length, near the head)
        if corridor.tip_length_m > 0:
            pieces += [(start, r, corridor.tip_length_m, True) for r in (r_tip, 0.6 * r_tip)]
        body_start = start + corridor.tip_length_m * u
        rb = corridor.body_radius_m
        near = corridor.tip_length_m <= 0
        pieces += [(body_start, k * rb, corridor.body_length_m, near) for k in (1.0, 0.7, 0.4)]
        for p0, r, length, at_head in pieces:
            origins.append(p0 + r * ring)
            dirs.append(np.broadcast_to(u, ring.shape))
            owner += [f] * len(ring)
            limit += [length] * len(ring)
            where += [d] * len(ring)
            head_ray += [at_head] * len(ring)
    if not origins:
        return []
    # unlimited rays: a ring point inside a part (a post beside the axis that runs past the
    # corridor's end) is seen by that part's first hit being an exit, wherever it lies
    hits = scenes.cast(
        np.concatenate(origins), np.concatenate(dirs), np.asarray(owner, dtype=np.int64), graze_cos
    )
    within = hits.t <= np.asarray(limit, dtype=float)[hits.ray]
    # the first non-grazing hit of each (ray, part)
    solid = np.flatnonzero(hits.sense != 0)
    order = solid[np.lexsort((hits.t[solid], hits.part[solid], hits.ray[solid]))]
    first = np.zeros(len(hits.ray), dtype=bool)
    if len(order):
        r_o, p_o = hits.ray[order], hits.part[order]
        first[order] = np.r_[True, (r_o[1:] != r_o[:-1]) | (p_o[1:] != p_o[:-1])]
    inside = first & (hits.sense < 0)
    own = np.asarray(owner, dtype=np.int64)[hits.ray]
    d_of = np.asarray(where, dtype=np.int64)[hits.ray]
    near_head = np.asarray(head_ray, dtype=bool)[hits.ray]
    keep = (
        ~(connection[own, hits.part] & near_head) & (own != hits.part) & (hits.sense != 0) & (within | inside)
    )
    out = {(int(d), int(f), int(j)) for d, f, j in zip(d_of[keep], own[keep], hits.part[keep], strict=True)}
    return sorted(out)
