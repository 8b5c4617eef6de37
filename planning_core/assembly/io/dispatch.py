"""Choose the reader for an input path (by extension; folders and ZIPs by type)."""

from __future__ import annotations

from pathlib import Path

from planning_core.assembly.io.archive import extracted_zip
from planning_core.assembly.io.folder import part_files, read_folder
from planning_core.assembly.io.manifest_file import MANIFEST_FILENAME, load_manifest
from planning_core.assembly.io.meshfile import read_mesh_file
from planning_core.assembly.io.raw import RawAssembly, RawPart
from planning_core.assembly.io.scene import SCENE_SUFFIXES, read_scene
from planning_core.assembly.limits import ImportLimits
from planning_core.errors import InputError

SINGLE_MESH_SUFFIXES = (".stl", ".ply")
ZIP_SUFFIXES = (".zip",)
SUPPORTED = tuple(sorted({*SCENE_SUFFIXES, *SINGLE_MESH_SUFFIXES, *ZIP_SUFFIXES}))


def read_raw(path: Path, limits: ImportLimits, recursive: bool = True) -> RawAssembly:
    """Read ``path`` (file, folder or ZIP) into a :class:`RawAssembly` in file units.

    A ZIP holds either per-part mesh files or one scene file (STEP, GLB/glTF, OBJ),
    optionally with a ``manifest.json``; it is extracted to a temporary folder that
    is removed before this returns (the meshes are in memory by then). Folders and
    ZIPs of per-part files are read with their sub-folders unless ``recursive`` is
    False (see :mod:`planning_core.assembly.io.folder`); it does not affect scenes.

    Raises ``unsupported-format`` for unknown extensions, ``corrupt-file`` when parsing
    fails, and the limit errors of :class:`ImportLimits`.
    """
    if path.is_dir():
        return read_folder(path, limits, recursive=recursive)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED and (path.exists() or suffix):
        raise InputError(
            f"{path.name}: unsupported format {suffix or '(no extension)'!r}; supported: "
            f"{', '.join(SUPPORTED)} or a folder of per-part files.",
            code="unsupported-format",
            file=path.name,
        )
    if not path.is_file():
        raise InputError(f"{path} does not exist.", code="file-not-found", file=path.name)
    if suffix in ZIP_SUFFIXES:
        zip_notes: list[str] = []
        with extracted_zip(path, limits, notes=zip_notes) as folder:
            raw = _read_extracted(folder, limits, source=str(path), recursive=recursive)
        raw.name = path.stem
        raw.notes[:0] = zip_notes
        return raw
    limits.check_file_size(path)
    if suffix in SCENE_SUFFIXES:
        return read_scene(path, limits)
    mesh = read_mesh_file(path, part=path.stem)
    limits.check_face_count(len(mesh.faces), file=path.name)
    return RawAssembly(name=path.stem, source=str(path), parts=[RawPart(path.stem, mesh, file=path.name)])


def _read_extracted(folder: Path, limits: ImportLimits, source: str, recursive: bool) -> RawAssembly:
    """A ZIP holds per-part files, or a single scene file (STEP, GLB, ...) plus a manifest.

    The scene case is decided on the top level alone: no part file there and exactly one
    scene file (sub-folders are then not read).
    """
    if not part_files(folder):
        scenes = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in SCENE_SUFFIXES)
        if len(scenes) == 1:
            limits.check_file_size(scenes[0])
            raw = read_scene(scenes[0], limits)
            manifest_path = folder / MANIFEST_FILENAME
            raw.folder_manifest = load_manifest(manifest_path) if manifest_path.is_file() else None
            raw.source = f"{source}!{scenes[0].name}"
            return raw
    return read_folder(folder, limits, source=source, recursive=recursive)
