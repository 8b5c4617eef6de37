"""Assembly resources. Bounds are metres in the assembly frame (+z up)."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from planning_core.assembly.manifest import LabelOverride


class LabelOut(BaseModel):
    kind: str = Field(description="base | fastener | regular")
    tool: str = Field(description="gripper | suction | driver")
    fastener_type: str | None = None
    reason: str = Field(description="why this label was chosen")
    source: str = Field(description="manifest | inferred | override")


class PartOut(BaseModel):
    index: int = Field(description="part id used in plans")
    name: str
    subassembly: str = Field(
        "",
        description="'/'-separated sub-assembly path (sub-folders, STEP products); '' = top level",
    )
    label: LabelOut
    faces: int
    bounds_m: list[list[float]] = Field(description="[[xmin,ymin,zmin],[xmax,ymax,zmax]], metres, +z up")


class SubAssemblyOut(BaseModel):
    name: str = Field(description="the sub-assembly's own name; '' for the product itself")
    path: str = Field(description="'/'-separated path from the product; '' for the product itself")
    parts: list[int] = Field(description="indices of the parts directly in this sub-assembly")
    children: list[SubAssemblyOut] = Field(default_factory=list)


class AssemblyOut(BaseModel):
    id: str
    name: str
    file_name: str
    file_sha256: str
    file_bytes: int
    base: str = Field(description="name of the fixture-held base part")
    targets: list[str] = Field(description="parts to recover (selective disassembly)")
    unit_scale: float = Field(description="metres per file unit applied on import")
    up_axis: str
    notes: list[str]
    parts: list[PartOut]
    subassemblies: SubAssemblyOut | None = Field(
        None,
        description="sub-assembly tree (root = the product; null for assemblies imported before it existed)",
    )
    manifest: dict[str, object] | None
    overrides: dict[str, object] = Field(
        description="label/base/target overrides; 'flat': true when the upload was read without sub-folders"
    )
    created_at: datetime
    updated_at: datetime
    external_id: str | None = Field(None, description="the MES's reference of this product, if given")


class AssemblyPatch(BaseModel):
    """Label, base and target overrides; each given field replaces the stored one
    (``labels`` merges per part; ``null`` for a part removes its override)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    labels: dict[str, LabelOverride | None] | None = Field(None, description="part name -> label override")
    base: str | None = Field(None, description="part name of the new base")
    targets: list[str] | None = Field(None, description="part names to recover; [] for full disassembly")
