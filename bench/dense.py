"""The ~1 M-face structure case: Controller_Box with its parts' triangles subdivided.

Real CAD of a million faces is not bundled; this one has Controller_Box's exact surfaces
(``trimesh.remesh.subdivide`` splits each triangle into four coplanar ones, vertices on the
original edges), so its structure should be Controller_Box's, while every stage that scales
with the face count (import, BVH and ray-scene builds, surface sampling, clipping) sees ~10x
more. Every part's STL is subdivided once, then the parts with the most faces once more
until the total reaches ``faces`` (deterministic: ties broken by name). The STLs are written
to a folder (default ``$TMPDIR/disasm-dense-<faces>``, reused when present), so the case is
loaded like any per-part folder, by ``load_assembly`` or ``disasm analyze FOLDER``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import trimesh

from planning_core.assembly import Assembly, load_assembly

HERE = Path(__file__).resolve().parent
CONTROLLER_BOX = HERE.parent / "examples" / "assemblies" / "cr10" / "Controller_Box"


def _subdivided(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    vertices, faces = trimesh.remesh.subdivide(mesh.vertices, mesh.faces)
    return trimesh.Trimesh(vertices, faces, process=False)


def dense_folder(faces: int = 1_000_000, folder: Path | None = None) -> Path:
    """The folder of subdivided Controller_Box STLs (file units and frame as the original)."""
    out = folder or Path(tempfile.gettempdir()) / f"disasm-dense-{faces}"
    done = out / ".complete"
    if done.exists():
        return out
    out.mkdir(parents=True, exist_ok=True)
    meshes: dict[str, trimesh.Trimesh] = {}
    for path in sorted(CONTROLLER_BOX.glob("*.stl")):
        raw = trimesh.load(path, force="mesh", process=True)  # merged vertices: shared midpoints
        assert isinstance(raw, trimesh.Trimesh)
        meshes[path.name] = _subdivided(raw)
    total = sum(len(m.faces) for m in meshes.values())
    for name in sorted(meshes, key=lambda k: (-len(meshes[k].faces), k)):
        if total >= faces:
            break
        total -= len(meshes[name].faces)
        meshes[name] = _subdivided(meshes[name])
        total += len(meshes[name].faces)
    for name, mesh in meshes.items():
        mesh.export(out / name)
    done.write_text(f"{total}\n")
    return out


def dense_controller_box(faces: int = 1_000_000) -> Assembly:
    """The dense case loaded as ``disasm analyze FOLDER`` loads it (no manifest)."""
    return load_assembly(dense_folder(faces))
