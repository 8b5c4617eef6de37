"""Write a product as one binary STL per part plus ``manifest.json`` (folder or ZIP).

The files are what :func:`planning_core.assembly.load_assembly` reads back: part name =
file stem, metres (``"units": "m"``), ``"up_axis": "+z"``, and the manifest carries the
base, the targets and every part's label and tool so a reload reproduces them.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

from planning_core.assembly.manifest import LabelOverride, Manifest
from planning_core.assembly.model import Assembly

MANIFEST_NAME = "manifest.json"


def assembly_manifest(assembly: Assembly) -> Manifest:
    """The manifest describing ``assembly`` (labels and tools of every part)."""
    return Manifest(
        name=assembly.name,
        units="m",
        up_axis="+z",
        base=assembly.parts[assembly.base].name,
        targets=[assembly.parts[i].name for i in assembly.targets],
        labels={
            p.name: LabelOverride(kind=p.label.kind, fastener_type=p.label.fastener_type)
            for p in assembly.parts
        },
        tools={p.name: p.label.tool for p in assembly.parts},
    )


def _files(assembly: Assembly) -> dict[str, bytes]:
    names = assembly.names
    if len(set(names)) != len(names):
        raise ValueError("part names must be unique to be written as files")
    out: dict[str, bytes] = {}
    for p in assembly.parts:
        data = p.mesh.export(file_type="stl")  # trimesh writes binary STL
        if not isinstance(data, bytes):
            raise TypeError(f"STL export of {p.name} returned {type(data).__name__}")
        out[f"{p.name}.stl"] = data
    manifest = assembly_manifest(assembly).model_dump(mode="json", exclude_defaults=False)
    out[MANIFEST_NAME] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return out


def export_assembly(assembly: Assembly, folder: Path) -> Path:
    """Write ``<part name>.stl`` (binary, metres) for every part and ``manifest.json``
    into ``folder`` (created if needed); returns ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in _files(assembly).items():
        (folder / name).write_bytes(data)
    return folder


def export_zip(assembly: Assembly, zip_path: Path) -> Path:
    """The same files as :func:`export_assembly`, at the root of the ZIP ``zip_path``."""
    zip_path = Path(zip_path)
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(zip_path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in sorted(_files(assembly).items()):
            zf.writestr(name, data)
    return zip_path
