"""Builders for the structure tests: hand-made assemblies and an independent peeling."""

from __future__ import annotations

import trimesh

from planning_core.assembly.model import Assembly, FastenerType, Label, Part, PartKind, Tool
from planning_core.structure.model import StructureAnalysis


def make_assembly(items: list[tuple[str, trimesh.Trimesh, str]], base: str) -> Assembly:
    """Assembly from (name, mesh in metres, kind) with kind 'base' | 'regular' | 'screw' | 'nut'."""
    parts = []
    for i, (name, mesh, kind) in enumerate(items):
        if kind in ("screw", "nut", "washer", "bolt"):
            label = Label(
                PartKind.FASTENER, Tool.DRIVER, FastenerType(kind), reason="test", source="manifest"
            )
        elif name == base:
            label = Label(PartKind.BASE, Tool.GRIPPER, reason="test", source="manifest")
        else:
            label = Label(PartKind.REGULAR, Tool.GRIPPER, reason="test", source="manifest")
        parts.append(Part(i, name, mesh, label))
    return Assembly("test", parts, base=[n for n, _, _ in items].index(base))


def box(extents: tuple[float, float, float], center: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


def cylinder(radius: float, z0: float, z1: float, xy: tuple[float, float] = (0.0, 0.0), sections: int = 32):
    mesh = trimesh.creation.cylinder(radius=radius, height=z1 - z0, sections=sections)
    mesh.apply_translation([xy[0], xy[1], (z0 + z1) / 2])
    return mesh


def screw(
    xy: tuple[float, float], z_tip: float, z_head_bottom: float, head_h: float, r: float, r_head: float
) -> trimesh.Trimesh:
    """A pan-head screw pointing down (-z): shank from z_tip to the head, head above."""
    shank = cylinder(r, z_tip, z_head_bottom, xy)
    head = cylinder(r_head, z_head_bottom, z_head_bottom + head_h, xy)
    return trimesh.boolean.union([shank, head], engine="manifold")


def drilled(block: trimesh.Trimesh, holes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.difference([block, *holes], engine="manifold")


def independent_peel(s: StructureAnalysis) -> int:
    """Greedy peeling written independently of the library: fasteners first, then any part
    with a free direction and no fastener still attached; the base never leaves."""
    present = set(range(s.n))
    present.discard(s.base)
    removed = 0

    def free(i: int) -> bool:
        others = [j for j in present | {s.base} if j != i]
        attached = [f for f in others if s.connection[f, i]]
        if attached:
            return False
        return any(not s.blocking[d, i, others].any() for d in range(len(s.directions)))

    while True:
        fast = sorted(i for i in present if s.is_fastener[i] and free(i))
        pick = fast[0] if fast else next((i for i in sorted(present) if free(i)), None)
        if pick is None:
            return removed
        present.discard(pick)
        removed += 1
