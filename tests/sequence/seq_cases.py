"""The shared assemblies the sequence tests analyse, with their manifests."""

from __future__ import annotations

CR10 = {"units": "mm", "up_axis": "-y"}
IKEA = {"units": "m", "up_axis": "+y"}
SHARED_CASES: dict[str, tuple[str, dict[str, str] | None]] = {
    "step_as1": ("step_as1/as1-oc-214.stp", None),
    "sprinkler": ("cr10/Sprinkler_assembly", CR10),
    "y_limit": ("cr10/Y_limit_components", CR10),
    "controller_box": ("cr10/Controller_Box", CR10),
    "ikea_bench": ("ikea/Bench/hemnes_2", IKEA),
    "ikea_chair": ("ikea/Chair/agam", IKEA),
    "ikea_desk": ("ikea/Desk/pahl", IKEA),
    "ikea_misc": ("ikea/Misc/olivblad", IKEA),
    "ikea_shelf": ("ikea/Shelf/laiva", IKEA),
    "ikea_table": ("ikea/Table/lunnarp", IKEA),
}
