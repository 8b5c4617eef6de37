"""Optional JSON manifest that accompanies a CAD file.

Example::

    {
      "units": "mm",                 # m | mm | cm | in | a number (metres per file unit)
      "up_axis": "-y",               # +x -x +y -y +z -z: the file's up direction
      "base": "Casing",              # part name (as in the CAD file)
      "targets": ["Power_Supply"],   # parts to recover (selective disassembly)
      "labels": {"M3X25-P": {"kind": "fastener", "fastener_type": "screw"}},
      "tools": {"Bottom_cover": "suction"},
      "placements": {"0": [0, 0, 0.1, 0, 0, 1.57]}   # part -> [x,y,z,rx,ry,rz] (file units, xyz Euler rad)
    }

Part names are matched exactly against the names the importer gives the parts (path
below the folder without suffix for per-part files, e.g. ``Fans/Left/Fan`` or the plain
stem at the top level; node/object name for scenes). A name that matches no part is
an :class:`~planning_core.errors.InputError` naming it. A ``manifest.json`` in a
sub-folder of a per-part folder / ZIP names parts relative to that sub-folder and is
merged into the root manifest (outer entries win; ``units`` / ``up_axis`` must agree),
see :func:`planning_core.assembly.io.manifest_file.merge_sub_manifests`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from planning_core.assembly.model import FastenerType, PartKind, Tool

UpAxis = Literal["+x", "-x", "+y", "-y", "+z", "-z"]
UNIT_SCALES: dict[str, float] = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254}


class LabelOverride(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    kind: PartKind | None = None
    fastener_type: FastenerType | None = None
    tool: Tool | None = None


class Manifest(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    schema_version: Literal[1] = 1
    name: str | None = None
    units: Literal["m", "mm", "cm", "in"] | float | None = Field(
        None, description="file units; None: STEP gives metres, meshes are guessed from size"
    )
    up_axis: UpAxis = "+z"
    base: str | None = None
    targets: list[str] = Field(default_factory=list)
    labels: dict[str, LabelOverride] = Field(default_factory=dict)
    tools: dict[str, Tool] = Field(default_factory=dict)
    placements: dict[str, list[float]] = Field(
        default_factory=dict, description="part -> [x, y, z, rx, ry, rz] in file units / radians"
    )

    def unit_scale(self) -> float | None:
        if self.units is None:
            return None
        if isinstance(self.units, str):
            return UNIT_SCALES[self.units]
        return float(self.units)
