"""The schedule as CSV for spreadsheets: one row per task, start order, RFC 4180 (CRLF).

Columns: ``job_id, external_id, task_id, step, part, part_name, kind, resource, equipment``
(``class:id`` of every arm, stage, tool or operator the task occupies, ``;``-separated),
``start, end`` (ISO 8601 UTC from the job's ``planned_start``), ``start_s, end_s,
duration_s`` (seconds after it, millisecond precision), ``manual`` (true: done by the operator).
"""

from __future__ import annotations

import csv
import io
from typing import Any

from app.exports.schedule_rows import ExportJob, export_rows, iso_utc

__all__ = ["CSV_COLUMNS", "schedule_csv"]

CSV_COLUMNS = (
    "job_id",
    "external_id",
    "task_id",
    "step",
    "part",
    "part_name",
    "kind",
    "resource",
    "equipment",
    "start",
    "end",
    "start_s",
    "end_s",
    "duration_s",
    "manual",
)


def schedule_csv(job: ExportJob, schedule: dict[str, Any], plan: dict[str, Any] | None) -> str:
    """The CSV text (header first) of one job's schedule."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\r\n")
    w.writerow(CSV_COLUMNS)
    for r in export_rows(job, schedule, plan):
        w.writerow(
            [
                job.job_id,
                job.external_id or "",
                r.task_id,
                r.step,
                r.part,
                r.part_name,
                r.kind,
                r.resource,
                ";".join(f"{e.class_id}:{e.equipment_id}" for e in r.equipment),
                iso_utc(r.start),
                iso_utc(r.end),
                f"{r.start_s:.3f}",
                f"{r.end_s:.3f}",
                f"{r.duration_s:.3f}",
                "true" if r.manual else "false",
            ]
        )
    return out.getvalue()
