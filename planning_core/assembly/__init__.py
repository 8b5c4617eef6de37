"""planning_core.assembly: the product model, CAD import, manifest and part labels.

Entry point: :func:`load_assembly` (see :mod:`planning_core.assembly.io.load`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from planning_core.lazy import lazy_names

if TYPE_CHECKING:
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

# Each name is imported from its module on first use (planning_core.lazy).
_WHERE: dict[str, str] = {
    "load_assembly": "planning_core.assembly.io",
    "load_manifest": "planning_core.assembly.io",
    "InferredLabels": "planning_core.assembly.labels",
    "LabelOptions": "planning_core.assembly.labels",
    "apply_labels": "planning_core.assembly.labels",
    "infer_labels": "planning_core.assembly.labels",
    "relabel": "planning_core.assembly.labels",
    "ImportLimits": "planning_core.assembly.limits",
    "LabelOverride": "planning_core.assembly.manifest",
    "Manifest": "planning_core.assembly.manifest",
    "Assembly": "planning_core.assembly.model",
    "FastenerType": "planning_core.assembly.model",
    "Label": "planning_core.assembly.model",
    "Part": "planning_core.assembly.model",
    "PartKind": "planning_core.assembly.model",
    "SubAssembly": "planning_core.assembly.model",
    "Tool": "planning_core.assembly.model",
}


__getattr__ = lazy_names(__name__, _WHERE)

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
