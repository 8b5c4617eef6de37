"""The schedule as a B2MML ``OperationsSchedule`` (ISA-95 / IEC 62264-2, B2MML V0600).

One ``OperationsSchedule`` holding one ``OperationsRequest`` (the job: ``ID`` its
``external_id`` when the MES gave one, else the job id; ``Priority`` the job's priority) with
one ``SegmentRequirement`` per scheduled task: ``ProcessSegmentID`` the task kind
(``tool_change``, ``pose_adjustment``, ``disassembly``, ``refixture``, ``hold``),
``EarliestStartTime`` / ``LatestEndTime`` its scheduled start and end, ``Duration`` the
difference, ``SegmentParameter``s for the removal step, the part and the schedule resource, an
``EquipmentRequirement`` for each arm, stage or tool it occupies and a
``PersonnelRequirement`` for the operator of a manual re-fixture. The schedule is a plan, so
the earliest start and latest end of a segment are its planned start and end.

``app/exports/b2mml_subset.xsd`` is the schema of exactly what this module emits (a test
validates every document against it), with the standard's element names cited.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from app.exports.schedule_rows import ExportJob, ExportRow, export_rows, iso_utc, xs_duration

__all__ = ["B2MML_NS", "XSD_PATH", "schedule_xml"]

B2MML_NS = "http://www.mesa.org/xml/B2MML-V0600"
XSD_PATH = Path(__file__).with_name("b2mml_subset.xsd")
OPERATIONS_TYPE = "Production"  # ISA-95 has no "disassembly" category; it is production work here

_KIND_TEXT = {
    "tool_change": "tool change",
    "pose_adjustment": "rotary stage pose adjustment",
    "disassembly": "disassembly",
    "refixture": "re-fixture",
    "hold": "hold (supported removal)",
}


def _q(tag: str) -> str:
    return f"{{{B2MML_NS}}}{tag}"


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    el = ET.SubElement(parent, _q(tag))
    if text is not None:
        el.text = text
    return el


def _value(parent: ET.Element, tag: str, value: str, data_type: str, unit: str = "") -> None:
    v = _sub(parent, tag)
    _sub(v, "ValueString" if tag == "Value" else "QuantityString", value)
    _sub(v, "DataType", data_type)
    _sub(v, "UnitOfMeasure", unit)


def _parameter(parent: ET.Element, pid: str, value: str, data_type: str, unit: str = "") -> None:
    p = _sub(parent, "SegmentParameter")
    _sub(p, "ID", pid)
    _value(p, "Value", value, data_type, unit)


def _segment(parent: ET.Element, row: ExportRow) -> None:
    seg = _sub(parent, "SegmentRequirement")
    _sub(seg, "ID", row.task_id)
    _sub(seg, "Description", f"{_KIND_TEXT.get(row.kind, row.kind)}: {row.part_name} (step {row.step})")
    _sub(seg, "OperationsType", OPERATIONS_TYPE)
    _sub(seg, "ProcessSegmentID", row.kind)
    _sub(seg, "EarliestStartTime", iso_utc(row.start))
    _sub(seg, "LatestEndTime", iso_utc(row.end))
    _sub(seg, "Duration", xs_duration(row.duration_s))
    _parameter(seg, "step", str(row.step), "integer")
    _parameter(seg, "part", row.part_name, "string")
    _parameter(seg, "resource", row.resource, "string")
    _parameter(seg, "start_s", f"{row.start_s:.3f}", "double", "s")
    for need in row.equipment:  # B2MML orders PersonnelRequirement before EquipmentRequirement
        if need.personnel:
            p = _sub(seg, "PersonnelRequirement")
            _sub(p, "PersonnelClassID", need.class_id)
            _sub(p, "Description", need.description)
            _value(p, "Quantity", "1", "integer")
    for need in row.equipment:
        if not need.personnel:
            e = _sub(seg, "EquipmentRequirement")
            _sub(e, "EquipmentClassID", need.class_id)
            _sub(e, "EquipmentID", need.equipment_id)
            _sub(e, "Description", need.description)
            _value(e, "Quantity", "1", "integer")


def schedule_xml(
    job: ExportJob, schedule: dict[str, Any], plan: dict[str, Any] | None, published: datetime
) -> bytes:
    """The B2MML document (UTF-8 bytes with an XML declaration) of one job's schedule."""
    rows = export_rows(job, schedule, plan)
    end = job.planned_start + timedelta(seconds=float(schedule.get("makespan_s") or 0.0))
    request_id = job.external_id or job.job_id
    root = ET.Element(_q("OperationsSchedule"))
    _sub(root, "ID", f"{job.job_id}-schedule")
    _sub(root, "Description", f"disassembly of {job.assembly} in cell {job.cell}")
    _sub(root, "OperationsType", OPERATIONS_TYPE)
    _sub(root, "StartTime", iso_utc(job.planned_start))
    _sub(root, "EndTime", iso_utc(end))
    _sub(root, "PublishedDate", iso_utc(published))
    req = _sub(root, "OperationsRequest")
    _sub(req, "ID", request_id)
    _sub(req, "Description", f"disasm job {job.job_id}")
    _sub(req, "OperationsType", OPERATIONS_TYPE)
    _sub(req, "StartTime", iso_utc(job.planned_start))
    _sub(req, "EndTime", iso_utc(end))
    _sub(req, "Priority", str(job.priority))
    for row in rows:
        _segment(req, row)
    ET.register_namespace("", B2MML_NS)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
