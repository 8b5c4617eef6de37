"""The plan document names every removed part's sub-assembly and carries the assembly's tree."""

from __future__ import annotations

import shutil
from pathlib import Path

from planning_core.assembly import load_assembly
from planning_core.cell import default_cell
from planning_core.document import PlanDocument, plan_document
from planning_core.options import PlanOptions
from planning_core.pipeline import plan


def test_plan_document_lists_sub_assemblies(real_assemblies: Path, tmp_path: Path) -> None:
    folder = tmp_path / "ylimit"
    (folder / "Switch").mkdir(parents=True)
    for f in sorted((real_assemblies / "cr10" / "Y_limit_components").glob("*.stl")):
        shutil.copyfile(f, folder / ("Switch" if f.name.startswith("limit") else "") / f.name)
    assembly = load_assembly(folder, {"units": "mm", "up_axis": "-y"})
    opts = PlanOptions.model_validate({"sequence": {"population": 12, "generations": 4}})
    result = plan(assembly, default_cell(), opts, stop_after="sequence")
    doc = plan_document(result)
    PlanDocument.model_validate(doc)
    tree = doc["assembly"]["subassemblies"]
    assert tree == assembly.subassembly_tree().to_dict()
    assert [c["path"] for c in tree["children"]] == ["Switch"]
    assert doc["sequence"], doc["failure"]
    for step in doc["sequence"]:
        assert step["subassembly"] == ("Switch" if step["name"] == "Switch/limit_switch" else "")
