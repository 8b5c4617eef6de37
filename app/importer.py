"""Reading an uploaded assembly into its part summary, in a separate process.

CAD import is CPU-heavy (mesh parsing, cleaning, label inference), so the API runs it in a
small process pool instead of its own threads; only JSON-able dicts cross the process
boundary (``InputError`` is returned as its ``to_dict()`` so no field is lost in pickling).
The worker calls :func:`load_for_planning` with the same inputs, so what the API shows is
what gets planned.
"""

from __future__ import annotations

import multiprocessing
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from planning_core.assembly.limits import ImportLimits
from planning_core.assembly.manifest import LabelOverride
from planning_core.assembly.model import Assembly, PartKind
from planning_core.errors import InputError


def limits_from(max_parts: int, max_faces: int, max_file_bytes: int) -> ImportLimits:
    return ImportLimits(max_parts=max_parts, max_faces_total=max_faces, max_file_bytes=max_file_bytes)


def load_for_planning(
    file_path: Path,
    manifest: dict[str, Any] | None,
    overrides: dict[str, Any],
    limits: ImportLimits,
) -> Assembly:
    """Load the stored file with its manifest, then apply the user's overrides.

    ``overrides``: ``{"labels": {part: {kind, tool, fastener_type}}, "base": part,
    "targets": [part, ...], "flat": bool}`` (each optional; ``flat``: read only the
    top level of a ZIP of per-part files, set at upload). Raises :class:`InputError`.
    """
    from planning_core.assembly.io.load import load_assembly
    from planning_core.assembly.labels import relabel

    flat = bool(overrides.get("flat", False))
    assembly = load_assembly(file_path, manifest=manifest, limits=limits, recursive=not flat)
    label_ov: dict[str, LabelOverride] = {
        name: LabelOverride.model_validate(v) for name, v in (overrides.get("labels") or {}).items()
    }
    base = overrides.get("base")
    if base is not None:
        label_ov[base] = label_ov.get(base, LabelOverride()).model_copy(update={"kind": PartKind.BASE})
    if label_ov:
        assembly = relabel(assembly, label_ov)
    targets = overrides.get("targets")
    if targets is not None:
        assembly.targets = assembly.indices_of(targets, field="targets")
    return assembly


def summarise(assembly: Assembly) -> dict[str, Any]:
    """The part list the API shows: names, sub-assemblies, labels, face counts and bounds (metres, +z up)."""
    parts = []
    for p in assembly.parts:
        b = p.bounds
        parts.append(
            {
                "index": p.index,
                "name": p.name,
                "subassembly": p.subassembly,
                "label": p.label.to_dict(),
                "faces": len(p.mesh.faces),
                "bounds_m": [[float(x) for x in b[0]], [float(x) for x in b[1]]],
            }
        )
    return {
        "name": assembly.name,
        "parts": parts,
        "base": assembly.parts[assembly.base].name,
        "targets": [assembly.parts[t].name for t in assembly.targets],
        "unit_scale": float(assembly.unit_scale),
        "up_axis": assembly.up_axis,
        "notes": list(assembly.notes),
        "subassemblies": assembly.subassembly_tree().to_dict(),
    }


def import_summary(
    blob: str,
    file_name: str,
    manifest: dict[str, Any] | None,
    overrides: dict[str, Any],
    limits: tuple[int, int, int],
) -> dict[str, Any]:
    """Process-pool entry point: ``{"summary": ...}`` or ``{"error": InputError.to_dict()}``."""
    with tempfile.TemporaryDirectory(prefix="disasm-import-") as tmp:
        link = Path(tmp) / (Path(file_name).name or "upload.bin")
        link.symlink_to(blob)
        try:
            assembly = load_for_planning(link, manifest, overrides, limits_from(*limits))
            return {"summary": summarise(assembly)}
        except InputError as err:
            # the reader's temporary folder is not the user's business: name the file only
            return {"error": err.without_prefix(str(tmp) + "/").to_dict()}


def make_pool(processes: int) -> ProcessPoolExecutor:
    # spawn: never fork the API process (threads, DB connections); children import lazily.
    return ProcessPoolExecutor(max_workers=processes, mp_context=multiprocessing.get_context("spawn"))
