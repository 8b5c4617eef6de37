"""Fixture poses: what is left of a product, turned onto another face, and the rules of the fixture.

A real cell re-fixtures a product when what is left cannot be reached in the current pose:
heads facing down never face a camera (the stage turns only about its vertical axis) and
nothing leaves downwards through the fixture. This module holds the geometry of that
**(ours, issue 10)**:

* :data:`ORIENTATIONS`: the six "which face is down" orientations of the product on the
  fixture, as rotations of the *assembly frame* (metres, +z up, gravity -z) about the
  origin. Turning about the vertical axis is the rotary stage's job, so six are all there
  are.
* :func:`posed_subassembly`: the parts still present, rotated into an orientation, as a new
  :class:`~planning_core.assembly.model.Assembly` (its own part indices; ``part_map`` maps
  them back). The pipeline centres it on the fixture like any product.
* :func:`posed_structure`: the structural analysis of that sub-assembly, derived from the
  analysis of the whole product without casting a ray again. Blocking, contact and
  fastening are relations between two parts in the product's own frame: turning the product
  turns the direction vectors, not the relations, and a subset keeps the pairwise relations
  (the sequence level already uses them that way). What depends on gravity is recomputed:
  ``gravity_blocking`` (blocking along the new "down", read off the direction set, which
  holds all six axis directions) and ``grounded`` (parts on the new lowest plane).
* :func:`with_fixture_below`: nothing leaves downwards: a direction pointing more than 45 deg
  below the horizontal counts as blocked by the base (the fixture holding it) for every
  other part. The motion level would reject such a removal anyway; saying so to the
  sequence level lets it plan the rest instead of a step that cannot be executed.
* :func:`flip_drops`: parts that would fall when the product is turned into a pose (not
  held against the new gravity by support or fastening), so such a flip is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly, Part
from planning_core.structure.model import StructureAnalysis

FloatArray = npt.NDArray[np.float64]

DOWN_COS = float(np.cos(np.deg2rad(45.0)))
"""A direction whose angle to -z is below 45 deg points into the fixture."""


def _rx(deg: float) -> FloatArray:
    a = np.deg2rad(deg)
    c, s = round(float(np.cos(a)), 12), round(float(np.sin(a)), 12)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(deg: float) -> FloatArray:
    a = np.deg2rad(deg)
    c, s = round(float(np.cos(a)), 12), round(float(np.sin(a)), 12)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


ORIENTATIONS: dict[str, FloatArray] = {
    "upright": np.eye(3),  # as imported: the assembly frame's -z face down
    "flipped": _rx(180.0),  # turned over about x: the +z face down
    "on_+x": _ry(90.0),  # the +x face down
    "on_-x": _ry(-90.0),  # the -x face down
    "on_+y": _rx(-90.0),  # the +y face down
    "on_-y": _rx(90.0),  # the -y face down
}
"""Rotation (3x3, assembly frame of the imported product -> frame of the pose) per orientation."""


@dataclass(frozen=True)
class PosedParts:
    """Parts of a product in one fixture orientation: the sub-assembly and its index map."""

    orientation: str
    rotation: FloatArray  # 3x3, imported assembly frame -> posed frame
    assembly: Assembly
    part_map: list[int]  # sub-assembly part index -> index in the imported product


def _transform(R: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = R
    return T


def posed_subassembly(product: Assembly, keep: list[int], orientation: str) -> PosedParts:
    """``keep`` (part indices of ``product``, base included) turned into ``orientation``.

    The result is a new assembly (the product is not changed): parts renumbered in the
    order of ``keep``, meshes rotated about the origin, labels shared, base and targets mapped.
    """
    if product.base not in keep:
        raise ValueError("the base stays on the fixture: it must be kept")
    R = ORIENTATIONS[orientation]
    T = _transform(R)
    parts: list[Part] = []
    new_index = {old: i for i, old in enumerate(keep)}
    for i, old in enumerate(keep):
        src = product.parts[old]
        mesh = src.mesh.copy()
        mesh.apply_transform(T)
        parts.append(replace(src, index=i, mesh=mesh, transform=T @ src.transform))
    sub = Assembly(
        name=product.name if orientation == "upright" else f"{product.name} ({orientation})",
        parts=parts,
        base=new_index[product.base],
        targets=[new_index[t] for t in product.targets if t in new_index],
        source=product.source,
        unit_scale=product.unit_scale,
        up_axis=product.up_axis,
        notes=[],
    )
    return PosedParts(orientation, R, sub, list(keep))


def _direction_index(directions: FloatArray, v: FloatArray) -> int | None:
    cos = directions @ v
    d = int(np.argmax(cos))
    return d if cos[d] > 1.0 - 1e-6 else None


def posed_structure(full: StructureAnalysis, posed: PosedParts) -> StructureAnalysis | None:
    """The analysis of ``posed`` derived from ``full`` (the whole imported product).

    None when the direction set lacks the new "down" direction (then the caller analyses
    the sub-assembly afresh).
    """
    R = posed.rotation
    idx = np.asarray(posed.part_map, dtype=np.int64)
    down_body = R.T @ np.array([0.0, 0.0, -1.0])
    d_down = _direction_index(np.asarray(full.directions, dtype=float), down_body)
    if d_down is None:
        return None
    blocking = full.blocking[np.ix_(np.arange(full.blocking.shape[0]), idx, idx)].copy()
    sub = posed.assembly
    lows = np.array([float(p.mesh.bounds[0, 2]) for p in sub.parts])
    from planning_core.structure.options import StructureOptions, resolve_tolerances

    tol = resolve_tolerances(StructureOptions(), sub.scale).contact
    grounded = lows <= lows.min() + tol
    grounded[sub.base] = False
    axes = np.asarray(full.fastener_axes, dtype=float)[idx] @ R.T
    name = posed.orientation
    return StructureAnalysis(
        part_names=[full.part_names[i] for i in idx],
        kinds=[full.kinds[i] for i in idx],
        tools=[full.tools[i] for i in idx],
        base=sub.base,
        targets=list(sub.targets),
        directions=np.asarray(full.directions, dtype=float) @ R.T,
        contact=full.contact[np.ix_(idx, idx)].copy(),
        blocking=blocking,
        gravity_blocking=blocking[d_down].copy(),
        connection=full.connection[np.ix_(idx, idx)].copy(),
        constraint_edges=[],
        centroids=np.asarray(full.centroids, dtype=float)[idx] @ R.T,
        fastener_axes=axes,
        stuck=[],
        timings={},
        notes=[f"derived from the analysis of the whole product, turned {name} (no new ray casts)"],
        grounded=grounded,
    )


def downward_directions(structure: StructureAnalysis) -> list[int]:
    """Direction indices pointing into the fixture (more than 45 deg below horizontal)."""
    dirs = np.asarray(structure.directions, dtype=float)
    return [int(d) for d in np.flatnonzero(dirs[:, 2] < -DOWN_COS)]


def with_fixture_below(structure: StructureAnalysis) -> StructureAnalysis:
    """A copy in which no part leaves downwards: the base (on its fixture) blocks them."""
    down = downward_directions(structure)
    if not down:
        return structure
    blocking = structure.blocking.copy()
    movers = np.ones(structure.n, dtype=bool)
    movers[structure.base] = False
    for d in down:
        blocking[d, movers, structure.base] = True
    note = (
        "the fixture is below the product: no part leaves downwards (directions more than 45 deg "
        f"below the horizontal count as blocked by the base {structure.part_names[structure.base]})"
    )
    return replace(structure, blocking=blocking, notes=[*structure.notes, note])


def with_precedences(structure: StructureAnalysis, pairs: list[tuple[int, int]]) -> StructureAnalysis:
    """A copy in which each ``(first, then)`` pair holds: ``then`` cannot leave in any direction
    while ``first`` is present (a precedence learned from the motion level)."""
    if not pairs:
        return structure
    blocking = structure.blocking.copy()
    for first, then in pairs:
        blocking[:, then, first] = True
    return replace(structure, blocking=blocking)


def unheld_parts(structure: StructureAnalysis) -> list[int]:
    """Non-base parts with no chain of holds to the fixture in this pose, all parts present.

    A part is held when it rests on the fixture plane (``grounded``), or is supported against
    gravity by a held part, or is fastened to / by a held part; the base is held by the
    fixture. Unlike the sequence level's local rule (some holder present), the chain must
    reach the fixture: a bracket and a rod holding each other under a plate both fall.
    """
    from planning_core.sequence.state import SequenceModel

    # the sequence level's holds (support along -z, fastening, the fixture plane for grounded
    # parts, which it ties to the base)
    holders = SequenceModel.build(structure).holders
    held = np.zeros(structure.n, dtype=bool)
    held[structure.base] = True
    while True:
        nxt = held | (holders & held[None, :]).any(axis=1)
        if (nxt == held).all():
            break
        held = nxt
    return [int(i) for i in np.flatnonzero(~held)]


def flip_drops(posed: StructureAnalysis, exempt: set[str]) -> list[str]:
    """Names of the parts that would fall when the product is turned into ``posed``'s pose.

    ``exempt`` names parts that were not held in the assembled state already (modelling
    gaps the sequence level's stability rule exempts too).
    """
    return [posed.part_names[i] for i in unheld_parts(posed) if posed.part_names[i] not in exempt]
