"""The `disasm` command line, run in-process (and once through the console script)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from disasm_cli.main import main


@pytest.fixture()
def small_options_file(tmp_path: Path) -> str:
    path = tmp_path / "options.json"
    path.write_text(
        json.dumps(
            {
                "sequence": {"population": 16, "generations": 6},
                "task": {"population": 12, "generations": 5},
                "motion": {"rrt_time_s": 0.3},
            }
        )
    )
    return str(path)


def test_analyze_json_lists_parts_with_labels(
    real_assemblies: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["analyze", str(real_assemblies / "step_as1" / "as1-oc-214.stp"), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    names = {p["name"]: p for p in doc["parts"]}
    assert len(names) == 18
    assert names["bolt_1_4"]["kind"] == "fastener" and names["bolt_1_4"]["tool"] == "driver"
    assert sum(p["kind"] == "base" for p in doc["parts"]) == 1
    assert doc["contact"] and doc["connection"] and "constraint_edges" in doc


def test_analyze_summary_text(
    real_assemblies: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = real_assemblies / "cr10" / "Y_limit_components"
    manifest = tmp_path / "m.json"
    manifest.write_text(json.dumps({"units": "mm", "up_axis": "-y"}))
    rc = main(["analyze", str(folder), "--manifest", str(manifest)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "fastener" in out and "removable" in out


def test_sequence_json_has_named_steps_with_directions(
    small_options_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["sequence", "sample:fig3", "--options", small_options_file, "--seed", "2", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    steps = doc["sequence"]
    assert [s["name"] for s in steps][-1] in {"P5", "P7"}  # the plates come out last, screws first
    assert all(len(s["direction"]) == 3 for s in steps)
    assert doc["history"]


def test_motion_json_has_trajectories_or_reasons(
    small_options_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["motion", "sample:fig3", "--options", small_options_file, "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert doc["motions"]
    for m in doc["motions"]:
        assert (m["reason"] is None) == bool(m["trajectory"])


def test_plan_writes_outputs(
    tmp_path: Path, small_options_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["plan", "sample:fig3", "--options", small_options_file, "--out", str(out)])
    assert rc == 0
    for name in ("plan.json", "schedule.json", "gantt.svg", "gantt.png"):
        assert (out / name).stat().st_size > 0
    schedule = json.loads((out / "schedule.json").read_text())
    assert schedule["makespan_s"] > 0 and schedule["tasks"]
    assert "makespan" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["analyze", "/nonexistent/thing.stp"], "thing.stp"),
        (["analyze", "sample:nope"], "nope"),
        (["plan", "sample:fig3", "--target", "P99"], "P99"),
        (["analyze", "sample:fig3", "--processes", "0"], "--processes must be at least 1"),
    ],
)
def test_bad_input_exits_2_with_a_named_problem(
    args: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_console_script_is_installed() -> None:
    exe = shutil.which("disasm")
    assert exe is not None
    res = subprocess.run([exe, "samples"], capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 0
    assert "sample:condenser" in res.stdout and "sample:fig3" in res.stdout


def test_compare_prints_both_cells_side_by_side(
    small_options_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["compare", "sample:fig3", "--options", small_options_file])
    out = capsys.readouterr().out
    assert rc == 0
    lines = {line.split("  ")[0].strip(): line for line in out.splitlines() if "rotary stage" in line}
    assert set(lines) == {"without rotary stage", "with rotary stage"}
    for line in lines.values():
        makespan = float(line.split()[3])
        assert makespan > 0 and "succeeded" in line


def test_compare_json_has_both_cases_and_like_for_like_cuts(
    small_options_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["compare", "sample:fig3", "--options", small_options_file, "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    for case in ("with_stage", "without_stage"):
        fig = doc[case]
        assert fig["makespan_s"] > 0 and fig["planned"] >= 1 and fig["tool_changes"] >= 0
        assert fig["time_per_removal_s"] == pytest.approx(fig["makespan_s"] / fig["planned"])
        assert doc["like_for_like"][case]["planned"] == doc["common_removals"] <= fig["planned"]
    lfl = doc["like_for_like"]
    assert doc["cut"]["makespan"] == pytest.approx(
        1 - lfl["with_stage"]["makespan_s"] / lfl["without_stage"]["makespan_s"]
    )
    assert doc["cut_full"]["makespan"] == pytest.approx(
        1 - doc["with_stage"]["makespan_s"] / doc["without_stage"]["makespan_s"]
    )


def test_analyze_reads_sub_folders_unless_flat(
    real_assemblies: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "ylimit"
    (folder / "Switch").mkdir(parents=True)
    for f in sorted((real_assemblies / "cr10" / "Y_limit_components").glob("*.stl")):
        shutil.copyfile(f, folder / ("Switch" if f.name.startswith(("limit", "M3X6")) else "") / f.name)
    manifest = tmp_path / "m.json"
    manifest.write_text(json.dumps({"units": "mm", "up_axis": "-y"}))
    assert main(["analyze", str(folder), "--manifest", str(manifest), "--json"]) == 0
    names = {p["name"] for p in json.loads(capsys.readouterr().out)["parts"]}
    assert len(names) == 6 and "Switch/limit_switch" in names
    assert main(["analyze", str(folder), "--manifest", str(manifest), "--json", "--flat"]) == 0
    names = {p["name"] for p in json.loads(capsys.readouterr().out)["parts"]}
    assert names == {"M4X10_Pan_Head_Screw", "M4_T-Slot_Nut", "Y_limit_switch_bracket___Y"}


def test_refixture_on_a_cell_without_it_exits_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planning_core.cell import default_cell

    cell = default_cell()
    cell.refixture.operator = False
    cell_file = tmp_path / "cell.json"
    cell_file.write_text(cell.model_dump_json())
    options = tmp_path / "options.json"
    options.write_text(json.dumps({"fixture": {"refixture": True}}))
    assert main(["plan", "sample:fig3", "--cell", str(cell_file), "--options", str(options)]) == 2
    err = capsys.readouterr().err
    assert "options.fixture.refixture" in err and "Traceback" not in err
    # an unknown orientation in the cell is a bad cell config, named too
    bad = json.loads(cell.model_dump_json())
    bad["refixture"]["orientations"] = ["upright", "sideways"]
    cell_file.write_text(json.dumps(bad))
    assert main(["plan", "sample:fig3", "--cell", str(cell_file)]) == 2
    err = capsys.readouterr().err
    assert "refixture" in err and "orientations" in err and "Traceback" not in err
