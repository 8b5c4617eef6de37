"""The import pipeline: read -> manifest -> placements -> metres / +z up -> clean -> labels."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planning_core.assembly.io.dispatch import read_raw
from planning_core.assembly.io.manifest_file import MANIFEST_FILENAME, load_manifest, merge_sub_manifests
from planning_core.assembly.io.raw import RawAssembly, RawPart
from planning_core.assembly.labels import apply_labels, check_names, fully_given, infer_labels
from planning_core.assembly.limits import ImportLimits
from planning_core.assembly.manifest import Manifest
from planning_core.assembly.model import Assembly, Part, PartKind
from planning_core.assembly.normalise import (
    check_finite,
    clean_mesh,
    guess_unit_scale,
    placement_matrix,
    scale_matrix,
    up_axis_rotation,
)
from planning_core.errors import InputError

log = logging.getLogger(__name__)


def load_assembly(
    path: str | Path,
    manifest: str | Path | Manifest | dict[str, Any] | None = None,
    limits: ImportLimits | None = None,
    recursive: bool = True,
) -> Assembly:
    """Load a CAD assembly into the assembly frame (metres, +z up) with labelled parts.

    ``path``: a STEP/STP, GLB/glTF or OBJ scene (one part per geometry node / object /
    group; ``Part.group`` = the assembly nodes above it), a folder or ZIP of per-part
    STL/OBJ/PLY files read with its sub-folders (part name = path below the folder
    without suffix, e.g. ``Fans/Left/Fan``, a top-level part keeps its file stem;
    ``Part.group`` = the sub-folders; parts sorted by that path), or a single STL/PLY
    (rejected: an assembly needs >= 2 parts). ``recursive=False`` reads only the top
    level of a folder / ZIP (sub-folders are skipped and noted). Every file that is not
    read is noted in ``Assembly.notes``.
    ``manifest``: see :mod:`planning_core.assembly.manifest`; when None, a
    ``manifest.json`` inside the folder / ZIP is used. A ``manifest.json`` in a
    sub-folder applies to its sub-tree and is merged into the root one (or into
    ``manifest``), see :func:`~planning_core.assembly.io.manifest_file.merge_sub_manifests`.
    Units: the manifest's, else
    metres for STEP (cascadio converts) and glTF (spec), else guessed from size and
    recorded in ``Assembly.notes`` (a STEP file's own unit declaration always wins:
    the manifest's ``units`` is ignored for STEP, with a note). Up axis: the
    manifest's, else +z (+y for glTF, by specification). Placements replace the file
    placement of the named parts (file units, i.e. metres for STEP; applied before
    scaling and rotating). CAD coordinates are kept (no re-centring).

    Raises :class:`~planning_core.errors.InputError` with a stable ``code``.
    """
    lim = limits or ImportLimits()
    p = Path(path)
    raw = read_raw(p, lim, recursive=recursive)
    man = load_manifest(manifest) if manifest is not None else (raw.folder_manifest or Manifest())
    names = [rp.name for rp in raw.parts]
    notes = list(raw.notes)
    if raw.sub_manifests:
        root_file: str | None = _manifest_label(manifest) if manifest is not None else MANIFEST_FILENAME
        if manifest is None and raw.folder_manifest is None:
            root_file = None
        man, merge_notes = merge_sub_manifests(man, root_file, raw.sub_manifests, names=names)
        notes.extend(merge_notes)
    if len(names) < 2:
        raise InputError(
            f"{p.name} holds {len(names)} part; an assembly needs at least 2.",
            code="empty-geometry",
            file=p.name,
        )
    lim.check_part_count(len(names), file=p.name)
    # Every name the manifest mentions must exist (first field that names it is reported).
    wanted: dict[str, str] = {}
    if man.base is not None:
        wanted[man.base] = "base"
    for n in man.targets:
        wanted.setdefault(n, "targets")
    for key, entries in (("labels", man.labels), ("tools", man.tools), ("placements", man.placements)):
        for n in entries:
            wanted.setdefault(n, f"{key}.{n}")
    check_names(names, wanted, file=p.name)

    # Placement in file units, then one global scale + rotation for everything.
    file_transforms = []
    for rp in raw.parts:
        if rp.name in man.placements:
            file_transforms.append(placement_matrix(man.placements[rp.name], part=rp.name))
        else:
            file_transforms.append(rp.transform)
    scale = _unit_scale(raw, man, file_transforms, notes)
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"Unit scale must be positive, got {scale}.", code="invalid-manifest", field="units")
    up = man.up_axis if "up_axis" in man.model_fields_set else raw.default_up_axis
    if up != man.up_axis:
        notes.append(f"up axis {up} taken from the format's specification (set 'up_axis' to override)")
    R = up_axis_rotation(up)
    S = scale_matrix(scale)
    S_inv = scale_matrix(1.0 / scale)

    meshes = []
    transforms = []
    for rp, T in zip(raw.parts, file_transforms, strict=True):
        mesh = rp.mesh
        # Check NaNs on the file's coordinates, before a transform spreads them.
        check_finite(mesh, rp.name, rp.file)
        mesh.apply_transform(R @ S @ T)
        clean_mesh(mesh, rp.name, rp.file)
        meshes.append(mesh)
        # Placement of the part's own geometry (scaled to metres) in the assembly frame.
        transforms.append(R @ S @ T @ S_inv)

    # Parts the manifest labels completely (e.g. re-imported exports) skip inference.
    skip, named_base = fully_given(names, man)
    index = {n: i for i, n in enumerate(names)}
    not_base = {index[n] for n, ov in man.labels.items() if ov.kind not in (None, PartKind.BASE)}
    # Names are inferred from the part's own name: the sub-assembly path says nothing about it.
    leaves = [_leaf(rp) for rp in raw.parts]
    inferred = infer_labels(leaves, meshes, base_exclude=not_base, skip=skip, base=named_base)
    labels, base = apply_labels(inferred, names, man, meshes=meshes)
    n_name = sum(1 for lab in labels if lab.source == "inferred" and lab.reason.startswith("name "))
    n_geo = sum(1 for lab in labels if lab.source == "inferred" and lab.reason.startswith("geometry"))
    notes.append(
        f"labels: {len(names) - len(skip)} parts inferred ({n_name} fasteners by name, {n_geo} by geometry), "
        f"{sum(1 for lab in labels if lab.source == 'manifest')} set by the manifest"
    )
    parts = [
        Part(index=i, name=n, mesh=m, label=lab, transform=t, group=rp.group)
        for i, (n, m, lab, t, rp) in enumerate(zip(names, meshes, labels, transforms, raw.parts, strict=True))
    ]
    targets = list(dict.fromkeys(index[n] for n in man.targets))
    n_fast = sum(1 for lab in labels if lab.kind is PartKind.FASTENER)
    log.info("loaded %s: %d parts (%d fasteners), base %s", p.name, len(parts), n_fast, names[base])
    return Assembly(
        name=man.name or raw.name,
        parts=parts,
        base=base,
        targets=targets,
        source=raw.source,
        unit_scale=float(scale),
        up_axis=up,
        notes=notes,
    )


def _leaf(rp: RawPart) -> str:
    """The part's own name: a per-part file's name without its sub-folder prefix."""
    prefix = "/".join(rp.group) + "/"
    return rp.name[len(prefix) :] if rp.group and rp.name.startswith(prefix) else rp.name


def _manifest_label(manifest: str | Path | Manifest | dict[str, Any]) -> str:
    """How messages name a manifest the caller passed."""
    if isinstance(manifest, Path) or (isinstance(manifest, str) and not manifest.lstrip().startswith("{")):
        return Path(manifest).name
    return "the given manifest"


def _unit_scale(
    raw: RawAssembly, man: Manifest, file_transforms: list[npt.NDArray[np.float64]], notes: list[str]
) -> float:
    """Metres per file unit: manifest, else the format's, else guessed from the placed bounds."""
    scale = man.unit_scale()
    if raw.units == "step-metres":
        # A STEP file declares its own units and cascadio already converted them.
        if scale is not None and scale != 1.0:
            notes.append(
                f"manifest units {man.units!r} ignored: STEP declares its units (converted to metres)"
            )
        return 1.0
    if scale is not None:
        return scale
    if raw.units == "metres":
        return 1.0
    corners = []
    for rp, T in zip(raw.parts, file_transforms, strict=True):
        b = np.asarray(rp.mesh.bounds, dtype=float)
        # Bounds of the placed part: transform the 8 corners of its own box.
        box = np.array([[b[i, 0], b[j, 1], b[k, 2], 1.0] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        corners.append((box @ T.T)[:, :3])
    allc = np.vstack(corners)
    allc = allc[np.isfinite(allc).all(axis=1)]
    if not len(allc):
        notes.append("units: no finite coordinates to guess from; metres assumed")
        return 1.0
    guessed, note = guess_unit_scale(np.array([allc.min(axis=0), allc.max(axis=0)]))
    notes.append(note)
    return guessed
