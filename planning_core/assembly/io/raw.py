"""What a format reader hands to the import pipeline, before any normalisation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.manifest import Manifest, UpAxis

UnitsHint = Literal["step-metres", "metres", "guess"]
"""``step-metres``: STEP, converted to metres by cascadio from the file's own unit
declaration (a manifest cannot change it); ``metres``: glTF, metres by specification
(a manifest may override a mis-scaled export); ``guess``: plain mesh formats carry no
unit, guessed from size unless the manifest says."""


@dataclass
class RawPart:
    """One part as read: geometry in its own file coordinates plus the file's placement.

    ``mesh`` is owned by this part (never shared between parts); ``transform`` (4x4,
    file units) places it in the file's assembly frame. ``group`` is the sub-assembly
    path above the part, outermost first (sub-folder names of a per-part folder,
    product node names of a STEP scene); ``()`` for a top-level part.
    """

    name: str
    mesh: trimesh.Trimesh
    transform: npt.NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    file: str | None = None
    group: tuple[str, ...] = ()


@dataclass
class SubManifest:
    """A ``manifest.json`` found in a sub-folder: it applies to that folder's sub-tree.

    ``group`` is the sub-folder's path below the import root (its part names are
    relative to it); ``file`` is the manifest's relative path, for messages.
    """

    group: tuple[str, ...]
    manifest: Manifest
    file: str


@dataclass
class RawAssembly:
    """All parts of one input, in the file's units and axes."""

    name: str
    source: str
    parts: list[RawPart]
    units: UnitsHint = "guess"
    default_up_axis: UpAxis = "+z"
    folder_manifest: Manifest | None = None
    notes: list[str] = field(default_factory=list)
    sub_manifests: list[SubManifest] = field(default_factory=list)


def unique_names(names: list[str]) -> list[str]:
    """De-duplicate names deterministically: later repeats get ``_2``, ``_3``, ...

    An empty name becomes ``part``; a generated name never collides with a name that
    occurs anywhere in the input.
    """
    taken = set(names)
    seen: set[str] = set()
    out: list[str] = []
    for raw in names:
        name = raw.strip() or "part"
        if name in seen:
            k = 2
            while f"{name}_{k}" in taken or f"{name}_{k}" in seen:
                k += 1
            name = f"{name}_{k}"
        seen.add(name)
        out.append(name)
    return out
