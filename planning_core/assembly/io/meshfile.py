"""Read one mesh file (STL, OBJ, PLY) as a single triangle mesh."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from planning_core.errors import InputError

log = logging.getLogger(__name__)

PART_MESH_SUFFIXES = (".stl", ".obj", ".ply")
"""Per-part mesh formats accepted in a folder or ZIP (one part per file)."""


def binary_stl_face_count(path: Path) -> int | None:
    """Triangle count declared by a well-formed binary STL, else None (not STL / ASCII)."""
    if path.suffix.lower() != ".stl":
        return None
    size = path.stat().st_size
    if size < 84:
        return None
    with open(path, "rb") as fh:
        head = fh.read(84)
    count = int(np.frombuffer(head[80:84], dtype="<u4")[0])
    return count if size == 84 + 50 * count else None


def stl_problem(path: Path) -> str | None:
    """Why ``path`` is not a well-formed STL (None when it is).

    trimesh silently returns an empty mesh for many malformed STL files, so the
    structure is checked first: a binary STL is exactly 84 + 50 x (triangle count)
    bytes; an ASCII STL starts with ``solid`` and ends with ``endsolid``.
    """
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(84)
        if size >= 84:
            count = int(np.frombuffer(head[80:84], dtype="<u4")[0])
            if size == 84 + 50 * count:
                return None
        fh.seek(max(0, size - 512))
        tail = fh.read()
    if head.lstrip().lower().startswith(b"solid") and b"endsolid" in tail.lower():
        return None
    return "neither a binary STL (size does not match the triangle count) nor an ASCII STL"


def read_mesh_file(path: Path, part: str | None = None) -> trimesh.Trimesh:
    """Load ``path`` as one mesh (multi-object OBJ files are concatenated).

    Raises ``corrupt-file`` when the parser fails and ``empty-geometry`` when the file
    holds no triangles. Loaded with ``process=False`` so that NaN vertices are still
    there to be reported by normalisation instead of being silently dropped.
    """
    if path.suffix.lower() == ".stl":
        problem = stl_problem(path)
        if problem:
            raise InputError(
                f"Could not read {path.name}: {problem}.", code="corrupt-file", file=path.name, part=part
            )
    try:
        loaded = trimesh.load(
            str(path), file_type=path.suffix.lower().lstrip("."), force="mesh", process=False
        )
    except Exception as exc:  # trimesh raises many types (ValueError, struct.error, ...)
        raise InputError(
            f"Could not read {path.name}: {type(exc).__name__}: {exc}",
            code="corrupt-file",
            file=path.name,
            part=part,
        ) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError(
            f"{path.name} holds no triangle mesh (got {type(loaded).__name__}).",
            code="empty-geometry",
            file=path.name,
            part=part,
        )
    if len(loaded.faces) == 0:
        with open(path, "rb") as fh:
            start = fh.read(4096).lower()
        if path.suffix.lower() == ".stl" and b"facet" in start:
            raise InputError(
                f"Could not read {path.name}: it declares facets but none could be parsed.",
                code="corrupt-file",
                file=path.name,
                part=part,
            )
        raise InputError(f"{path.name} holds no faces.", code="empty-geometry", file=path.name, part=part)
    faces = np.asarray(loaded.faces)
    if faces.min() < 0 or faces.max() >= len(loaded.vertices):
        raise InputError(
            f"Could not read {path.name}: faces reference missing vertices.",
            code="corrupt-file",
            file=path.name,
            part=part,
        )
    return loaded
