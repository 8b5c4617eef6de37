"""Read a folder of per-part mesh files (one STL/OBJ/PLY per part; name = file stem)."""

from __future__ import annotations

import logging
from pathlib import Path

from planning_core.assembly.io.manifest_file import MANIFEST_FILENAME, load_manifest
from planning_core.assembly.io.meshfile import PART_MESH_SUFFIXES, binary_stl_face_count, read_mesh_file
from planning_core.assembly.io.raw import RawAssembly, RawPart, unique_names
from planning_core.assembly.limits import ImportLimits
from planning_core.errors import InputError

log = logging.getLogger(__name__)


def part_files(folder: Path) -> list[Path]:
    """Per-part mesh files directly inside ``folder``, sorted by (stem, suffix).

    Hidden files (``.name``) are ignored; sub-folders are not searched (a per-part
    folder is flat; nested folders usually hold unrelated variants).
    """
    files = [
        p
        for p in folder.iterdir()
        if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in PART_MESH_SUFFIXES
    ]
    return sorted(files, key=lambda p: (p.stem, p.suffix.lower(), p.name))


def read_folder(folder: Path, limits: ImportLimits, source: str | None = None) -> RawAssembly:
    """Load every per-part file of ``folder`` and its ``manifest.json`` if present.

    Parts are sorted by name for determinism. Limits (file size, part count, face
    total) are checked before / while reading.
    """
    files = part_files(folder)
    if not files:
        raise InputError(
            f"Folder {folder.name} holds no per-part mesh files ({', '.join(PART_MESH_SUFFIXES)}).",
            code="empty-geometry",
            file=folder.name,
        )
    limits.check_part_count(len(files), file=folder.name)
    for f in files:
        limits.check_file_size(f)
    names = unique_names([f.stem for f in files])
    parts: list[RawPart] = []
    faces = 0
    for f, name in zip(files, names, strict=True):
        declared = binary_stl_face_count(f)
        if declared is not None:
            # Refuse before parsing: a binary STL states its triangle count up front.
            limits.check_face_count(faces + declared, file=f.name)
        mesh = read_mesh_file(f, part=name)
        faces += len(mesh.faces)
        limits.check_face_count(faces, file=f.name)
        parts.append(RawPart(name=name, mesh=mesh, file=f.name))
    manifest_path = folder / MANIFEST_FILENAME
    manifest = load_manifest(manifest_path) if manifest_path.is_file() else None
    log.info("read %d parts (%d faces) from folder %s", len(parts), faces, folder)
    return RawAssembly(
        name=folder.name,
        source=source or str(folder),
        parts=parts,
        units="guess",
        folder_manifest=manifest,
    )
