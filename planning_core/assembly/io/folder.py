"""Read a folder of per-part mesh files (one STL/OBJ/PLY per part), sub-folders included.

CAD tools export an assembly as one folder per sub-assembly, so by default the folder
is read recursively: a part's name is its path below the folder, ``/``-separated and
without suffix (``Slide_Plate/V_Wheel/Bearing``; a top-level part keeps its plain
file stem), and its ``group`` is the sub-folder path (``("Slide_Plate", "V_Wheel")``).
Parts are sorted by that path (folder by folder, then stem, then suffix). With
``recursive=False`` only the top-level files are read (the flat behaviour).

Every entry that is not read is reported in the assembly's notes: hidden files and
folders (``.name``, ``__MACOSX``), unsupported suffixes, names that are not valid
UTF-8, unreadable folders, symbolic links to folders (never followed) and, in flat
mode, every sub-folder. A ``manifest.json`` in a sub-folder applies to that
sub-tree (see :func:`planning_core.assembly.manifest.merge_sub_manifests`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

from planning_core.assembly.io.manifest_file import MANIFEST_FILENAME, load_manifest
from planning_core.assembly.io.meshfile import PART_MESH_SUFFIXES, binary_stl_face_count, read_mesh_file
from planning_core.assembly.io.raw import RawAssembly, RawPart, SubManifest, unique_names
from planning_core.assembly.limits import ImportLimits
from planning_core.assembly.manifest import Manifest
from planning_core.errors import InputError

log = logging.getLogger(__name__)

_MAC_JUNK = "__MACOSX"


@dataclass
class FolderScan:
    """What :func:`scan_folder` found below a folder.

    ``files``: (sub-folder path, file) of every per-part file, sorted by part path;
    ``manifests``: (sub-folder path, file) of every ``manifest.json`` below the top
    level; ``notes``: one line per entry that is not read.
    """

    files: list[tuple[tuple[str, ...], Path]] = field(default_factory=list)
    manifests: list[tuple[tuple[str, ...], Path]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def printable_name(name: str) -> str:
    """``name`` with bytes that are not UTF-8 shown as ``\\xNN`` (safe to log and to JSON)."""
    return os.fsencode(name).decode("utf-8", "backslashreplace")


def _is_utf8(name: str) -> bool:
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:  # undecodable bytes arrive as lone surrogates
        return False
    return True


def scan_folder(folder: Path, recursive: bool = True) -> FolderScan:
    """List the per-part files below ``folder`` (only its top level when not ``recursive``).

    Symbolic links to files are followed, symbolic links to folders are not (no cycles).
    The top-level ``manifest.json`` is not listed (the caller reads it); entries not
    read are noted with their path relative to ``folder``.
    """
    scan = FolderScan()
    found: list[tuple[tuple[str, ...], str, str, Path]] = []
    stack: list[tuple[tuple[str, ...], Path]] = [((), folder)]
    while stack:
        group, current = stack.pop()
        try:
            entries = sorted(current.iterdir(), key=lambda p: p.name)
        except OSError as exc:
            if not group:
                raise InputError(
                    f"Could not read folder {folder.name}: {exc.strerror or exc}.",
                    code="corrupt-file",
                    file=folder.name,
                ) from exc
            scan.notes.append(f"skipped unreadable folder {'/'.join(group)!r}: {exc.strerror or exc}")
            continue
        subdirs: list[tuple[tuple[str, ...], Path]] = []
        for entry in entries:
            rel = "/".join((*group, printable_name(entry.name)))
            if not _is_utf8(entry.name):
                # Not repr(): it would double the backslash of the \xNN escapes.
                scan.notes.append(f"skipped '{rel}': the name is not valid UTF-8 (bytes shown as \\xNN)")
                continue
            try:
                is_dir = entry.is_dir()
                is_file = entry.is_file()
                is_link = entry.is_symlink()
            except OSError as exc:
                scan.notes.append(f"skipped unreadable entry {rel!r}: {exc.strerror or exc}")
                continue
            if is_dir:
                if entry.name.startswith(".") or entry.name == _MAC_JUNK:
                    scan.notes.append(f"skipped hidden folder {rel!r}")
                elif is_link:
                    scan.notes.append(f"skipped {rel!r}: symbolic links to folders are not followed")
                elif not recursive:
                    scan.notes.append(f"skipped sub-folder {rel!r}: flat import reads only top-level files")
                else:
                    subdirs.append(((*group, entry.name), entry))
                continue
            if entry.name.startswith("."):
                scan.notes.append(f"skipped hidden file {rel!r}")
            elif not is_file:
                scan.notes.append(f"skipped {rel!r}: not a regular file")
            elif entry.name == MANIFEST_FILENAME:
                if group:
                    scan.manifests.append((group, entry))
            elif entry.suffix.lower() not in PART_MESH_SUFFIXES:
                scan.notes.append(
                    f"skipped {rel!r}: unsupported suffix {entry.suffix or '(none)'!r} "
                    f"(part files are {', '.join(PART_MESH_SUFFIXES)})"
                )
            else:
                found.append((group, entry.stem, entry.suffix.lower(), entry))
        # Depth first in name order: pushed reversed so the first name is popped first.
        stack.extend(reversed(subdirs))
    found.sort(key=lambda f: ((*f[0], f[1]), f[2], f[3].name))
    scan.files = [(g, p) for g, _, _, p in found]
    scan.manifests.sort(key=lambda m: m[0])
    return scan


def part_files(folder: Path, recursive: bool = False) -> list[Path]:
    """Per-part mesh files of ``folder`` (top level only unless ``recursive``), sorted by part path.

    Hidden files (``.name``) and unsupported suffixes are ignored; see :func:`scan_folder`.
    """
    return [p for _, p in scan_folder(folder, recursive=recursive).files]


def part_name(group: tuple[str, ...], file: Path) -> str:
    """Part name of ``file`` in sub-folder ``group``: ``Sub/Folder/stem`` (plain stem at the top)."""
    return "/".join((*group, file.stem))


def read_folder(
    folder: Path, limits: ImportLimits, source: str | None = None, recursive: bool = True
) -> RawAssembly:
    """Load every per-part file below ``folder`` and the ``manifest.json`` files.

    The top-level ``manifest.json`` becomes ``folder_manifest``; those of sub-folders
    (recursive only) become ``sub_manifests``. Limits (file size, part count, face
    total) are checked for the whole tree before / while reading.
    """
    scan = scan_folder(folder, recursive=recursive)
    files = scan.files
    if not files:
        raise InputError(
            f"Folder {folder.name} holds no per-part mesh files ({', '.join(PART_MESH_SUFFIXES)})"
            + ("" if recursive else " at its top level")
            + ".",
            code="empty-geometry",
            file=folder.name,
            details={"skipped": scan.notes[:50]},
        )
    limits.check_part_count(len(files), file=folder.name)
    for _, f in files:
        limits.check_file_size(f)
    names = unique_names([part_name(g, f) for g, f in files])
    parts: list[RawPart] = []
    faces = 0
    for (group, f), name in zip(files, names, strict=True):
        rel = "/".join((*group, f.name))
        declared = binary_stl_face_count(f)
        if declared is not None:
            # Refuse before parsing: a binary STL states its triangle count up front.
            limits.check_face_count(faces + declared, file=rel)
        mesh = read_mesh_file(f, part=name)
        faces += len(mesh.faces)
        limits.check_face_count(faces, file=rel)
        parts.append(RawPart(name=name, mesh=mesh, file=rel, group=group))
    manifest_path = folder / MANIFEST_FILENAME
    manifest = load_manifest(manifest_path) if manifest_path.is_file() else None
    subs = [
        SubManifest(
            group=g, manifest=_load_sub_manifest(m, "/".join((*g, m.name))), file="/".join((*g, m.name))
        )
        for g, m in scan.manifests
    ]
    n_groups = len({p.group for p in parts if p.group})
    log.info(
        "read %d parts (%d faces, %d sub-folders with parts) from folder %s",
        len(parts),
        faces,
        n_groups,
        folder,
    )
    return RawAssembly(
        name=folder.name,
        source=source or str(folder),
        parts=parts,
        units="guess",
        folder_manifest=manifest,
        notes=list(scan.notes),
        sub_manifests=subs,
    )


def _load_sub_manifest(path: Path, rel: str) -> Manifest:
    """Load a sub-folder manifest; errors name its path below the import root."""
    try:
        return load_manifest(path)
    except InputError as err:
        err.file = rel
        err.message = err.message.replace(f"Manifest {path.name}", f"Manifest {rel}")
        raise
