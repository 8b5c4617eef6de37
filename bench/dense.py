"""The ~1 M-face structure case: Controller_Box with its parts' triangles subdivided.

Real CAD of a million faces is not bundled; this one has Controller_Box's exact surfaces
(``trimesh.remesh.subdivide`` splits each triangle into four coplanar ones, vertices on the
original edges), so its structure must equal Controller_Box's, while every stage that scales
with the face count (BVH and ray-scene builds, surface sampling, clipping) sees ~10x more.
Every part is subdivided once, then the parts with the most faces once more until the total
reaches ``faces`` (deterministic: ties broken by part index).
"""

from __future__ import annotations

from pathlib import Path

import trimesh

from planning_core.assembly import Assembly, load_assembly

HERE = Path(__file__).resolve().parent
CONTROLLER_BOX = HERE.parent / "examples" / "assemblies" / "cr10" / "Controller_Box"


def _subdivided(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    vertices, faces = trimesh.remesh.subdivide(mesh.vertices, mesh.faces)
    return trimesh.Trimesh(vertices, faces, process=False)


def dense_controller_box(faces: int = 1_000_000) -> Assembly:
    """Controller_Box (as ``disasm analyze`` loads it, no manifest) with >= ``faces`` triangles."""
    asm = load_assembly(CONTROLLER_BOX)
    for part in asm.parts:
        part.mesh = _subdivided(part.mesh)
    total = sum(len(p.mesh.faces) for p in asm.parts)
    for i in sorted(range(len(asm.parts)), key=lambda k: (-len(asm.parts[k].mesh.faces), k)):
        if total >= faces:
            break
        part = asm.parts[i]
        total -= len(part.mesh.faces)
        part.mesh = _subdivided(part.mesh)
        total += len(part.mesh.faces)
    return asm
