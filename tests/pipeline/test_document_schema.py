"""The exported plan JSON Schema matches the code that produces plan documents."""

from __future__ import annotations

import json
from pathlib import Path

from planning_core.document import PlanDocument

SCHEMA = Path(__file__).resolve().parents[2] / "openapi" / "plan.schema.json"


def test_plan_schema_file_is_current() -> None:
    on_disk = json.loads(SCHEMA.read_text())
    assert on_disk == PlanDocument.model_json_schema(), (
        "openapi/plan.schema.json drifted: run `python -m planning_core.document`"
    )


def test_schema_requires_the_documented_sections() -> None:
    required = set(PlanDocument.model_json_schema()["required"])
    for key in (
        "sequence",
        "allocation",
        "motions",
        "schedule",
        "pareto_front",
        "structure",
        "timings",
        "versions",
    ):
        assert key in required
