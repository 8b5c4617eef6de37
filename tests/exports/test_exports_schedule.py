"""Schedule exports (issue 14): B2MML XML validated against the shipped XSD subset, and CSV.

The real schedule is the golden step_as1 plan's (a planned job of the default cell); a small
hand-made schedule adds the task kinds that plan lacks (manual re-fixture, robot flip, hold).
"""

from __future__ import annotations

import csv
import io
import json
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
from lxml import etree

from app.exports.b2mml import B2MML_NS, XSD_PATH, schedule_xml
from app.exports.csv_table import CSV_COLUMNS, schedule_csv
from app.exports.schedule_rows import ExportJob, export_rows, iso_utc, xs_duration

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden" / "step_as1.json"
START = datetime(2026, 3, 2, 6, 0, 0, tzinfo=UTC)
PUBLISHED = datetime(2026, 3, 1, 22, 15, 0, tzinfo=UTC)
NS = {"b": B2MML_NS}


def _plan() -> dict[str, Any]:
    return dict(json.loads(GOLDEN.read_text()))


def _job(external_id: str | None = "WO-4711", priority: int = 5) -> ExportJob:
    return ExportJob("job_abc", external_id, priority, START, "as1", "default")


def _at(seconds: float) -> str:
    return iso_utc(START + timedelta(seconds=seconds))


def _equipment_ids(seg: Any) -> list[str | None]:
    return [e.findtext("b:EquipmentID", namespaces=NS) for e in seg.findall("b:EquipmentRequirement", NS)]


def _schema() -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(XSD_PATH)))


MIXED: dict[str, Any] = {  # every kind of task the scheduler emits, times in seconds
    "makespan_s": 80.0,
    "tasks": [
        {"id": "J0_S1", "job": 0, "part": 3, "name": "screw", "stage": 1, "kind": "tool_change",
         "resource": "Arm1_S1", "start_s": 0.0, "end_s": 11.018, "manual": False},
        {"id": "J0_S3", "job": 0, "part": 3, "name": "screw", "stage": 3, "kind": "disassembly",
         "resource": "Arm1_S3", "start_s": 11.018, "end_s": 18.5, "manual": False},
        {"id": "J0_S4", "job": 0, "part": 3, "name": "screw", "stage": 4, "kind": "hold",
         "resource": "Arm2_S3", "start_s": 11.018, "end_s": 18.5, "manual": False},
        {"id": "J1_S0", "job": 1, "part": 4, "name": "cover", "stage": 0, "kind": "refixture",
         "resource": "Operator", "start_s": 18.5, "end_s": 63.5, "manual": True},
        {"id": "J1_S2", "job": 1, "part": 4, "name": "cover", "stage": 2, "kind": "pose_adjustment",
         "resource": "ExternalAxis_S2", "start_s": 63.5, "end_s": 65.5, "manual": False},
        {"id": "J2_S0", "job": 2, "part": 5, "name": "base", "stage": 0, "kind": "refixture",
         "resource": "Arm1+Arm2", "start_s": 65.5, "end_s": 80.0, "manual": False},
    ],
}  # fmt: skip
MIXED_PLAN = {"cell": {"arms": ["left", "right"]}, "motions": [{"step": 0, "tool_name": "a_driver"}]}


def test_b2mml_of_a_real_plan_validates_against_the_shipped_xsd() -> None:
    plan = _plan()
    doc = schedule_xml(_job(), plan["schedule"], plan, PUBLISHED)
    root = etree.fromstring(doc)
    schema = _schema()
    assert schema.validate(root), schema.error_log
    assert root.tag == f"{{{B2MML_NS}}}OperationsSchedule"
    req = root.findall("b:OperationsRequest", NS)
    assert len(req) == 1
    assert req[0].findtext("b:ID", namespaces=NS) == "WO-4711"
    assert req[0].findtext("b:Priority", namespaces=NS) == "5"
    segs = req[0].findall("b:SegmentRequirement", NS)
    tasks = plan["schedule"]["tasks"]
    assert sorted(s.findtext("b:ID", namespaces=NS) for s in segs) == sorted(t["id"] for t in tasks)
    makespan = plan["schedule"]["makespan_s"]
    assert root.findtext("b:EndTime", namespaces=NS) == iso_utc(START + timedelta(seconds=makespan))
    by_id = {t["id"]: t for t in tasks}
    for seg in segs:
        t = by_id[seg.findtext("b:ID", namespaces=NS)]
        assert seg.findtext("b:ProcessSegmentID", namespaces=NS) == t["kind"]
        assert seg.findtext("b:EarliestStartTime", namespaces=NS) == iso_utc(
            START + timedelta(seconds=t["start_s"])
        )
        assert seg.findtext("b:LatestEndTime", namespaces=NS) == iso_utc(
            START + timedelta(seconds=t["end_s"])
        )
        assert seg.findtext("b:Duration", namespaces=NS) == xs_duration(t["end_s"] - t["start_s"])
        params = {p.findtext("b:ID", namespaces=NS): p.findtext("b:Value/b:ValueString", namespaces=NS)
                  for p in seg.findall("b:SegmentParameter", NS)}  # fmt: skip
        assert params["resource"] == t["resource"] and params["part"] == t["name"]
        equipment = [
            (e.findtext("b:EquipmentClassID", namespaces=NS), e.findtext("b:EquipmentID", namespaces=NS))
            for e in seg.findall("b:EquipmentRequirement", NS)
        ]
        if t["resource"] == "ExternalAxis_S2":
            assert equipment == [("RotaryStage", "rotary_stage")]
        elif t["resource"] == "Operator":  # a manual re-fixture: personnel, no equipment
            assert equipment == []
            assert seg.findtext("b:PersonnelRequirement/b:PersonnelClassID", namespaces=NS) == "Operator"
        else:  # the arm by its cell name, and the tool of the step where one is used
            arm = plan["cell"]["arms"][int(t["resource"][3]) - 1]
            assert equipment[0] == ("RobotArm", arm)
            if t["stage"] in (1, 3):
                motions = plan["motions"] + [m for ph in plan["fixture_phases"] for m in ph["motions"]]
                tool = next(m["tool_name"] for m in motions if m["step"] == t["job"])
                assert equipment[1] == ("Tool", tool)


def test_every_task_kind_is_carried_and_validates() -> None:
    doc = schedule_xml(_job(external_id=None, priority=0), MIXED, MIXED_PLAN, PUBLISHED)
    root = etree.fromstring(doc)
    assert _schema().validate(root), _schema().error_log
    assert root.findtext("b:OperationsRequest/b:ID", namespaces=NS) == "job_abc"  # no work order: the job id
    segs = {s.findtext("b:ID", namespaces=NS): s for s in root.iter(f"{{{B2MML_NS}}}SegmentRequirement")}
    assert set(segs) == {t["id"] for t in MIXED["tasks"]}
    operator = segs["J1_S0"]
    assert operator.findtext("b:PersonnelRequirement/b:PersonnelClassID", namespaces=NS) == "Operator"
    assert operator.find("b:EquipmentRequirement", NS) is None
    assert operator.findtext("b:Duration", namespaces=NS) == "PT45S"
    flip = [
        e.findtext("b:EquipmentID", namespaces=NS)
        for e in segs["J2_S0"].findall("b:EquipmentRequirement", NS)
    ]
    assert flip == ["left", "right"]
    hold = [
        e.findtext("b:EquipmentID", namespaces=NS)
        for e in segs["J0_S4"].findall("b:EquipmentRequirement", NS)
    ]
    assert hold == ["right"]  # the holding arm only: its gripper is not named per step
    use = [
        e.findtext("b:EquipmentID", namespaces=NS)
        for e in segs["J0_S3"].findall("b:EquipmentRequirement", NS)
    ]
    assert use == ["left", "a_driver"]
    assert segs["J0_S1"].findtext("b:Duration", namespaces=NS) == "PT11.018S"


def test_the_xsd_refuses_what_the_standard_would_not_take() -> None:
    """The subset is not a rubber stamp: a segment without its times, or a local time, fails."""
    schema = _schema()
    root = etree.fromstring(schedule_xml(_job(), MIXED, MIXED_PLAN, PUBLISHED))
    seg = root.find(".//b:SegmentRequirement", NS)
    assert seg is not None
    broken = etree.fromstring(etree.tostring(root))
    bseg = broken.find(".//b:SegmentRequirement", NS)
    assert bseg is not None
    el = bseg.find("b:LatestEndTime", NS)
    assert el is not None
    bseg.remove(el)
    assert not schema.validate(broken)
    local = etree.fromstring(etree.tostring(root))
    start = local.find(".//b:EarliestStartTime", NS)
    assert start is not None
    start.text = "2026-03-02T07:00:00"  # no zone
    assert not schema.validate(local)


def test_csv_has_every_task_with_the_same_times_as_the_xml() -> None:
    plan = _plan()
    text = schedule_csv(_job(), plan["schedule"], plan)
    assert text.startswith(",".join(CSV_COLUMNS) + "\r\n")
    rows = list(csv.DictReader(io.StringIO(text)))
    tasks = {t["id"]: t for t in plan["schedule"]["tasks"]}
    assert len(rows) == len(tasks)
    starts = [float(r["start_s"]) for r in rows]
    assert starts == sorted(starts)  # start order
    for r in rows:
        t = tasks[r["task_id"]]
        assert r["job_id"] == "job_abc" and r["external_id"] == "WO-4711"
        assert (r["kind"], r["resource"], int(r["step"]), r["part_name"]) == (
            t["kind"],
            t["resource"],
            t["job"],
            t["name"],
        )
        assert r["start"] == _at(t["start_s"])
        assert r["end"] == _at(t["end_s"])
        assert abs(float(r["duration_s"]) - (t["end_s"] - t["start_s"])) < 1e-3
    manual = list(csv.DictReader(io.StringIO(schedule_csv(_job(), MIXED, MIXED_PLAN))))
    by_id = {r["task_id"]: r for r in manual}
    assert by_id["J1_S0"]["manual"] == "true" and by_id["J1_S0"]["equipment"] == "Operator:operator"
    assert by_id["J0_S3"]["equipment"] == "RobotArm:left;Tool:a_driver"


def test_times_need_a_zone_and_durations_keep_milliseconds() -> None:
    naive = ExportJob("job_x", None, 0, datetime(2026, 1, 1), "a", "c")  # no zone: refused
    with pytest.raises(ValueError, match="timezone-aware"):
        export_rows(naive, MIXED, None)
    assert (
        xs_duration(0.0) == "PT0S" and xs_duration(2.0005) == "PT2.001S" and xs_duration(61.25) == "PT61.250S"
    )
    assert (
        iso_utc(datetime(2026, 1, 1, 1, tzinfo=UTC) + timedelta(seconds=0.0004)) == "2026-01-01T01:00:00.000Z"
    )
