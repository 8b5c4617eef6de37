"""Mesh primitives and ISO fastener geometry for the generated sample products.

Everything here works in **metres**, in the assembly frame (+z up). Meshes are built
directly from numpy arrays (no per-face Python loops) and are closed, consistently
wound solids, so downstream volume / containment / ray tests behave.

Modelling convention (a decision, documented for every consumer): holes in *host*
parts are **not** modelled. A screw or bolt shank overlaps the plate it passes through
and the part it threads into, exactly like most real CAD exports (see the ``cr10``
shared assemblies). Nuts and washers are the exception: they are modelled as rings
around the bolt shank, because a nut without its bore would overlap another fastener.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import manifold3d
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import FastenerType

FloatArray = npt.NDArray[np.float64]

MM = 1e-3
"""One millimetre in metres: dimensions below are written in mm and scaled once."""

AXES: dict[str, FloatArray] = {
    "+x": np.array([1.0, 0.0, 0.0]),
    "-x": np.array([-1.0, 0.0, 0.0]),
    "+y": np.array([0.0, 1.0, 0.0]),
    "-y": np.array([0.0, -1.0, 0.0]),
    "+z": np.array([0.0, 0.0, 1.0]),
    "-z": np.array([0.0, 0.0, -1.0]),
}
"""The six axis directions, keyed like the rest of the project (``"+x"`` ...)."""

# Box triangles (outward winding) for corners ordered by bit pattern (x, y, z) = (i&1, i&2, i&4).
_BOX_FACES = np.array(
    [
        [0, 2, 1], [1, 2, 3],  # -z
        [4, 5, 6], [5, 7, 6],  # +z
        [0, 1, 4], [1, 5, 4],  # -y
        [2, 6, 3], [3, 6, 7],  # +y
        [0, 4, 2], [2, 4, 6],  # -x
        [1, 3, 5], [3, 7, 5],  # +x
    ],
    dtype=np.int64,
)  # fmt: skip
_BOX_BITS = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=float)


def _mesh(vertices: FloatArray, faces: npt.NDArray[np.int64]) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=np.asarray(vertices, dtype=float), faces=faces, process=False)


def box_mesh(lo: npt.ArrayLike, hi: npt.ArrayLike) -> trimesh.Trimesh:
    """Axis-aligned box between corners ``lo`` and ``hi`` (metres)."""
    lo_a = np.asarray(lo, dtype=float)
    hi_a = np.asarray(hi, dtype=float)
    if np.any(hi_a <= lo_a):
        raise ValueError(f"degenerate box {lo_a} .. {hi_a}")
    return _mesh(lo_a + _BOX_BITS * (hi_a - lo_a), _BOX_FACES.copy())


def revolve_mesh(profile: npt.ArrayLike, segments: int, phase: float = 0.0) -> trimesh.Trimesh:
    """Solid of revolution about the local +z axis.

    ``profile`` is a closed polygon of ``(r, z)`` points (metres) in the half plane
    ``r >= 0``; points with ``r == 0`` lie on the axis and become single poles. The
    polygon may be given in either orientation (the winding is fixed from its signed
    area). ``segments`` facets the circle (6 gives a hexagon, as for nuts); ``phase``
    rotates the facets (radians).
    """
    verts, faces = _revolve_arrays(_profile_key(profile), segments, phase)
    return _mesh(verts.copy(), faces.copy())


def revolve_placed(
    profile: npt.ArrayLike, segments: int, axis: str, origin: npt.ArrayLike, phase: float = 0.0
) -> trimesh.Trimesh:
    """:func:`revolve_mesh` followed by :func:`place`, building a single mesh object."""
    verts, faces = _revolve_arrays(_profile_key(profile), segments, phase)
    R = axis_rotation(axis)
    return _mesh(verts @ R.T + np.asarray(origin, dtype=float), faces.copy())


def _profile_key(profile: npt.ArrayLike) -> tuple[tuple[float, float], ...]:
    return tuple((float(r), float(z)) for r, z in np.asarray(profile, dtype=float))


@lru_cache(maxsize=512)
def _revolve_arrays(
    profile: tuple[tuple[float, float], ...], segments: int, phase: float
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Vertices and faces of a revolved profile; cached because products repeat the same
    screw many times (callers must not modify the returned arrays)."""
    prof = np.asarray(profile, dtype=float)
    m = len(prof)
    on_axis = prof[:, 0] <= 0.0
    # Vertex ids: a ring of `segments` vertices per off-axis point, one vertex per pole.
    counts = np.where(on_axis, 1, segments)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ang = phase + 2.0 * np.pi * np.arange(segments) / segments
    cos, sin = np.cos(ang), np.sin(ang)
    verts = []
    for k in range(m):  # m is a handful of profile points; the rings themselves are vectorised
        r, z = prof[k]
        if on_axis[k]:
            verts.append(np.array([[0.0, 0.0, z]]))
        else:
            verts.append(np.column_stack([r * cos, r * sin, np.full(segments, z)]))
    vertices = np.vstack(verts)
    j = np.arange(segments)
    jn = (j + 1) % segments
    faces = []
    for k in range(m):
        a, b = k, (k + 1) % m
        if on_axis[a] and on_axis[b]:
            continue
        sa, sb = starts[a], starts[b]
        if on_axis[a]:
            faces.append(np.column_stack([np.full(segments, sa), sb + j, sb + jn]))
        elif on_axis[b]:
            faces.append(np.column_stack([sa + j, sb + np.zeros_like(j), sa + jn]))
        else:
            faces.append(np.column_stack([sa + j, sb + j, sa + jn]))
            faces.append(np.column_stack([sa + jn, sb + j, sb + jn]))
    tris = np.vstack(faces).astype(np.int64)
    # The winding above is outward for a clockwise profile in the (r, z) plane; flip it for
    # a counter-clockwise one (shoelace sign) instead of paying for a volume computation.
    area2 = float(np.sum(prof[:, 0] * np.roll(prof[:, 1], -1) - np.roll(prof[:, 0], -1) * prof[:, 1]))
    if area2 > 0:
        tris = tris[:, ::-1]
    vertices.setflags(write=False)
    tris = np.ascontiguousarray(tris)
    tris.setflags(write=False)
    return vertices, tris


def union_boxes(boxes: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]) -> trimesh.Trimesh:
    """Watertight union of axis-aligned boxes (brackets, clamps, the chassis) via manifold3d."""
    solid: manifold3d.Manifold | None = None
    for lo, hi in boxes:
        lo_a = np.asarray(lo, dtype=float)
        size = np.asarray(hi, dtype=float) - lo_a
        cube = manifold3d.Manifold.cube(size.tolist()).translate(lo_a.tolist())
        solid = cube if solid is None else solid + cube
    if solid is None:
        raise ValueError("union of no boxes")
    return manifold_to_trimesh(solid)


def box_minus_boxes(
    outer: tuple[npt.ArrayLike, npt.ArrayLike], cuts: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]
) -> trimesh.Trimesh:
    """A box with box-shaped pockets / notches removed (manifold3d difference)."""
    lo = np.asarray(outer[0], dtype=float)
    solid = manifold3d.Manifold.cube((np.asarray(outer[1], dtype=float) - lo).tolist()).translate(lo.tolist())
    for clo, chi in cuts:
        clo_a = np.asarray(clo, dtype=float)
        cut = manifold3d.Manifold.cube((np.asarray(chi, dtype=float) - clo_a).tolist()).translate(
            clo_a.tolist()
        )
        solid = solid - cut
    return manifold_to_trimesh(solid)


def manifold_to_trimesh(solid: manifold3d.Manifold) -> trimesh.Trimesh:
    out = solid.to_mesh64() if hasattr(solid, "to_mesh64") else solid.to_mesh()
    verts = np.asarray(out.vert_properties, dtype=float)[:, :3]
    return _mesh(verts, np.asarray(out.tri_verts, dtype=np.int64))


def axis_rotation(axis: str) -> FloatArray:
    """3x3 rotation taking local +z to the named axis direction (exact, no round-off)."""
    return {
        "+z": np.eye(3),
        "-z": np.diag([1.0, -1.0, -1.0]),
        "+x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
        "-x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
        "+y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
        "-y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    }[axis]


def place(mesh: trimesh.Trimesh, axis: str, origin: npt.ArrayLike) -> trimesh.Trimesh:
    """Rotate a mesh built along local +z onto ``axis`` and move its local origin to ``origin``."""
    R = axis_rotation(axis)
    verts = np.asarray(mesh.vertices) @ R.T + np.asarray(origin, dtype=float)
    return _mesh(verts, np.asarray(mesh.faces, dtype=np.int64))


# --- ISO fastener dimensions (mm) -----------------------------------------------------------


@dataclass(frozen=True)
class MetricSize:
    """Nominal dimensions of one metric thread size (mm): ISO 4762 socket head cap screw,
    ISO 4017 hex bolt head, ISO 4032 hex nut, ISO 7089 plain washer."""

    d: float  # nominal (shank) diameter
    cap_head_d: float
    cap_head_h: float
    hex_af: float  # across flats (bolt head and nut)
    hex_head_h: float
    nut_h: float
    washer_d_in: float
    washer_d_out: float
    washer_h: float


METRIC: dict[str, MetricSize] = {
    "M3": MetricSize(3.0, 5.5, 3.0, 5.5, 2.0, 2.4, 3.2, 7.0, 0.5),
    "M4": MetricSize(4.0, 7.0, 4.0, 7.0, 2.8, 3.2, 4.3, 9.0, 0.8),
    "M5": MetricSize(5.0, 8.5, 5.0, 8.0, 3.5, 4.7, 5.3, 10.0, 1.0),
}

STANDARD_LENGTHS_MM = (
    6, 8, 10, 12, 16, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 80, 90, 100, 110, 120, 130, 140, 150,
    160, 180, 200,
)  # fmt: skip
"""Preferred ISO 4762 / 4017 lengths (mm); the long ones exist for M5 and up."""

SHANK_SEGMENTS = 16
HEAD_SEGMENTS = 16


@dataclass(frozen=True)
class FastenerGeometry:
    """A fastener mesh with the facts the generator's bookkeeping needs.

    ``axis`` is the removal direction (head -> away from the host, i.e. tip -> head);
    ``head_box`` / ``bore_box`` are conservative axis-aligned boxes (metres) of the part
    of the fastener that must stay clear of its hosts (the head) and of the part that
    is allowed to overlap them (the shank, or a nut's bore region).
    """

    mesh: trimesh.Trimesh
    fastener_type: FastenerType
    size: str
    length_mm: float
    axis: str
    head_box: tuple[FloatArray, FloatArray] | None
    bore_box: tuple[FloatArray, FloatArray]


def _aabb(
    local_lo: npt.ArrayLike, local_hi: npt.ArrayLike, axis: str, origin: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Axis-aligned box of a local box after :func:`place`."""
    corners = np.asarray(local_lo, dtype=float) + _BOX_BITS * (
        np.asarray(local_hi, dtype=float) - np.asarray(local_lo, dtype=float)
    )
    world = corners @ axis_rotation(axis).T + np.asarray(origin, dtype=float)
    return world.min(axis=0), world.max(axis=0)


def cap_screw(size: str, length_mm: float, axis: str, seat: npt.ArrayLike) -> FastenerGeometry:
    """ISO 4762 socket head cap screw.

    ``seat`` is the point on the axis where the underside of the head rests (the
    clamped face, metres); ``axis`` the direction from tip to head. The shank of
    ``length_mm`` extends from ``seat`` against ``axis``.
    """
    s = METRIC[size]
    r, L, R, H = s.d / 2 * MM, length_mm * MM, s.cap_head_d / 2 * MM, s.cap_head_h * MM
    profile = [(0.0, -L), (r, -L), (r, 0.0), (R, 0.0), (R, H), (0.0, H)]
    mesh = revolve_placed(profile, HEAD_SEGMENTS, axis, seat)
    return FastenerGeometry(
        mesh=mesh,
        fastener_type=FastenerType.SCREW,
        size=size,
        length_mm=length_mm,
        axis=axis,
        head_box=_aabb((-R, -R, 0.0), (R, R, H), axis, seat),
        bore_box=_aabb((-r, -r, -L), (r, r, 0.0), axis, seat),
    )


def hex_bolt(size: str, length_mm: float, axis: str, seat: npt.ArrayLike) -> FastenerGeometry:
    """ISO 4017 hex head bolt (hexagonal head on a round shank), same placement rule as
    :func:`cap_screw`."""
    s = METRIC[size]
    r, L, H = s.d / 2 * MM, length_mm * MM, s.hex_head_h * MM
    R = s.hex_af / 2 / np.cos(np.pi / 6) * MM  # hexagon circumradius
    verts, faces = _hex_bolt_arrays(r, L, R, H)
    mesh = _mesh(verts @ axis_rotation(axis).T + np.asarray(seat, dtype=float), faces.copy())
    return FastenerGeometry(
        mesh=mesh,
        fastener_type=FastenerType.BOLT,
        size=size,
        length_mm=length_mm,
        axis=axis,
        head_box=_aabb((-R, -R, 0.0), (R, R, H), axis, seat),
        bore_box=_aabb((-r, -r, -L), (r, r, 0.0), axis, seat),
    )


@lru_cache(maxsize=64)
def _hex_bolt_arrays(r: float, L: float, R: float, H: float) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Local hex bolt (head on z = 0 .. H, shank down to -L), fused by manifold3d; cached."""
    eps = 1e-9  # a hair of overlap so manifold3d fuses head and shank into one shell
    shank = manifold3d.Manifold.cylinder(L + eps, r, r, SHANK_SEGMENTS).translate([0.0, 0.0, -L])
    head = manifold3d.Manifold.cylinder(H, R, R, 6)
    mesh = manifold_to_trimesh(shank + head)
    verts, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces, dtype=np.int64)
    verts.setflags(write=False)
    faces.setflags(write=False)
    return verts, faces


def hex_nut(size: str, axis: str, seat: npt.ArrayLike) -> FastenerGeometry:
    """ISO 4032 hex nut with its bore (hexagonal, apothem = nominal radius, so the bolt's
    shank polygon fits inside it). ``seat`` is the centre of the nut face that clamps;
    ``axis`` points from that face out of the joint (the direction the nut comes off)."""
    s = METRIC[size]
    R_out = s.hex_af / 2 / np.cos(np.pi / 6) * MM
    R_in = s.d / 2 / np.cos(np.pi / 6) * MM
    H = s.nut_h * MM
    profile = [(R_in, 0.0), (R_out, 0.0), (R_out, H), (R_in, H)]
    mesh = revolve_placed(profile, 6, axis, seat)
    box = _aabb((-R_out, -R_out, 0.0), (R_out, R_out, H), axis, seat)
    return FastenerGeometry(
        mesh=mesh, fastener_type=FastenerType.NUT, size=size, length_mm=s.nut_h, axis=axis,
        head_box=None, bore_box=box,
    )  # fmt: skip


def plain_washer(size: str, axis: str, seat: npt.ArrayLike) -> FastenerGeometry:
    """ISO 7089 plain washer; placement as :func:`hex_nut`. Its bore (d1) is larger than
    the bolt, so the washer never touches the shank, only the faces it is clamped between."""
    s = METRIC[size]
    R_out, R_in, H = s.washer_d_out / 2 * MM, s.washer_d_in / 2 * MM, s.washer_h * MM
    profile = [(R_in, 0.0), (R_out, 0.0), (R_out, H), (R_in, H)]
    mesh = revolve_placed(profile, HEAD_SEGMENTS, axis, seat)
    box = _aabb((-R_out, -R_out, 0.0), (R_out, R_out, H), axis, seat)
    return FastenerGeometry(
        mesh=mesh, fastener_type=FastenerType.WASHER, size=size, length_mm=s.washer_h, axis=axis,
        head_box=None, bore_box=box,
    )  # fmt: skip


def standard_length(min_mm: float) -> int:
    """Smallest preferred ISO length >= ``min_mm``."""
    for L in STANDARD_LENGTHS_MM:
        if min_mm - 1e-9 <= L:
            return L
    raise ValueError(f"no standard fastener length >= {min_mm} mm")
