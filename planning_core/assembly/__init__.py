"""planning_core.assembly: the product model, CAD import, manifest and part labels.

Entry point: :func:`load_assembly` (see :mod:`planning_core.assembly.io.load`).
"""

from planning_core.assembly.io import load_assembly, load_manifest
from planning_core.assembly.labels import (
    InferredLabels,
    LabelOptions,
    apply_labels,
    infer_labels,
    relabel,
)
from planning_core.assembly.limits import ImportLimits
from planning_core.assembly.manifest import LabelOverride, Manifest
from planning_core.assembly.model import Assembly, FastenerType, Label, Part, PartKind, SubAssembly, Tool

__all__ = [
    "Assembly",
    "FastenerType",
    "ImportLimits",
    "InferredLabels",
    "Label",
    "LabelOptions",
    "LabelOverride",
    "Manifest",
    "Part",
    "PartKind",
    "SubAssembly",
    "Tool",
    "apply_labels",
    "infer_labels",
    "load_assembly",
    "load_manifest",
    "relabel",
]
