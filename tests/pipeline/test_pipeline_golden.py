"""Same input and seed, same plan: stored plan documents of the paper's Fig. 3 example and of
step_as1 (bundled real CAD) are reproduced exactly, wall-clock figures aside.

A refactoring that changes no behaviour keeps these files; a change that is meant to alter
plans regenerates them (``DISASM_UPDATE_GOLDEN=1 pytest tests/pipeline/test_pipeline_golden.py``)
and says why in its commit. The RRT's wall-clock budget is a safety net these small products
never reach, so their trajectories are a function of the seed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from planning_core.assembly import load_assembly
from planning_core.cell import default_cell
from planning_core.options import PlanOptions
from planning_core.parallel import can_fork
from planning_core.pipeline import plan
from planning_core.samples import fig3_example

REPO = Path(__file__).resolve().parents[2]
GOLDEN = REPO / "tests" / "data" / "golden"
# wall-clock figures and library versions: everything else must match
VOLATILE = {
    "timings",
    "timings_s",
    "versions",
    "elapsed_s",
    "solve_time_s",
    "planning_time_s",
    "motion_stats",
}


def _stable(doc: Any) -> Any:
    """The document without wall-clock fields, floats rounded to 1e-9 (JSON round trip), file
    paths relative to the checkout (a clone elsewhere plans the same)."""
    if isinstance(doc, dict):
        return {k: _stable(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [_stable(v) for v in doc]
    if isinstance(doc, float):
        return round(doc, 9)
    if isinstance(doc, str):
        return doc.replace(str(REPO) + "/", "")
    return doc


def _options() -> PlanOptions:
    o = PlanOptions(seed=7)
    o.sequence.population = 24
    o.sequence.generations = 15
    o.task.population = 16
    o.task.generations = 10
    o.schedule.time_limit_s = 5.0
    return o


def _check(name: str, assembly_factory: Any) -> None:
    p = plan(assembly_factory(), default_cell(), _options())
    assert p.status == "succeeded", p.failure_reason
    got = _stable(json.loads(json.dumps(p.to_json())))
    path = GOLDEN / f"{name}.json"
    if os.environ.get("DISASM_UPDATE_GOLDEN") == "1":
        path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    want = json.loads(path.read_text())
    assert got == want, f"plan of {name} differs from {path} (same input and seed)"


def test_fig3_plan_is_reproduced() -> None:
    _check("fig3", fig3_example)


def test_step_as1_plan_is_reproduced(real_assemblies: Path) -> None:
    _check("step_as1", lambda: load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp"))


@pytest.mark.skipif(not can_fork(), reason="no fork start method on this platform")
def test_the_plan_is_the_same_with_one_or_two_worker_processes(real_assemblies: Path) -> None:
    """The issue's determinism contract: processes change how long a plan takes, not what it is
    (Sprinkler: real CAD with a stage turn, fasteners and several feedback rounds)."""
    from planning_core.assembly import load_assembly as load

    asm = load(real_assemblies / "cr10" / "Sprinkler_assembly")
    docs = [
        _stable(json.loads(json.dumps(plan(asm, default_cell(), _options(), processes=n).to_json())))
        for n in (1, 2)
    ]
    assert docs[0]["coverage"]["planned"] > 5  # type: ignore[index]
    assert docs[0] == docs[1]


def test_level_options_take_every_shared_field_from_the_section() -> None:
    """One source of truth: each job-options section reaches its level without a hand copy."""
    import dataclasses

    from planning_core.motion import MotionOptions
    from planning_core.options import MotionSection, SequenceSection, TaskSection, level_options
    from planning_core.sequence import SequenceOptions
    from planning_core.task import TaskOptions

    cases = [
        (SequenceSection(population=40, init="cc", stability=False, targets_only=True), SequenceOptions),
        (TaskSection(population=24, generations=7, choice="fewest_changes"), TaskOptions),
        (MotionSection(rrt_time_s=1.5, offset_attempts=2, grasp_candidates=9), MotionOptions),
    ]
    for section, cls in cases:
        built = level_options(section, cls, seed=5)
        shared = {f.name for f in dataclasses.fields(cls)} & set(type(section).model_fields)  # type: ignore[arg-type]
        assert shared, cls
        for name in shared:
            assert getattr(built, name) == getattr(section, name), (cls.__name__, name)
        assert built.seed == 5  # type: ignore[attr-defined]
