"""``/v1/jobs/{id}/schedule.xml`` and ``/schedule.csv``: the schedule for a factory MES.

B2MML ``OperationsSchedule`` XML (validated by ``app/exports/b2mml_subset.xsd`` in the tests) and
CSV, with absolute ISO 8601 times from the job's ``planned_start`` (default: its finish time).
The conversions are :mod:`app.exports`; these handlers only read the stored documents.
"""

from __future__ import annotations

import hashlib
from datetime import datetime
from typing import Any

import orjson
from fastapi import APIRouter, Request, Response

from app.api.v1.common import document_response, problems
from app.auth import Ctx, TenantId
from app.db.models import AssemblyRow
from app.exports.b2mml import schedule_xml
from app.exports.csv_table import schedule_csv
from app.exports.schedule_rows import ExportJob, iso_utc
from app.problems import ProblemError
from app.services import jobs as service

router = APIRouter(prefix="/jobs", tags=["jobs"])
XML = "application/xml"
CSV = "text/csv; charset=utf-8"


def _inputs(
    ctx: Ctx, tenant: str, job_id: str
) -> tuple[ExportJob, dict[str, Any], dict[str, Any], str, datetime]:
    """The export's job facts, schedule and plan JSON, an ETag and the time the schedule was made."""
    with ctx.sessions() as s:
        res = service.result_of(s, tenant, job_id, "schedule")
        job = service.get_owned(s, tenant, job_id)
        asm = s.get(AssemblyRow, job.assembly_id)
        start = job.planned_start or job.finished_at
        if start is None:  # a stored schedule belongs to an ended job; a re-run clears nothing
            raise ProblemError(409, "not-ready", f"Job {job_id} has not finished; give planned_start.")
        facts = ExportJob(
            job_id=job.id,
            external_id=job.external_id,
            priority=job.priority,
            planned_start=start,
            assembly=asm.name if asm is not None else job.assembly_id,
            cell=job.cell_id,
        )
        assert res.schedule is not None and res.schedule_sha256 is not None
        schedule, plan = orjson.loads(res.schedule), orjson.loads(res.plan)
        seed = f"{res.schedule_sha256}|{iso_utc(start)}|{job.external_id}|{job.priority}"
        made = job.finished_at or res.created_at
    return facts, schedule, plan, hashlib.sha256(seed.encode()).hexdigest(), made


@router.get(
    "/{job_id}/schedule.xml",
    responses={200: {"content": {XML: {}}}, 304: {}, **problems(404, 409)},
    response_class=Response,
    summary="The schedule as a B2MML (ISA-95) OperationsSchedule",
)
def job_schedule_xml(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    """One OperationsRequest (ID: the job's external_id, else its id; Priority) with a
    SegmentRequirement per task: EarliestStartTime, LatestEndTime, Duration and an
    EquipmentRequirement for each arm, stage or tool it occupies (PersonnelRequirement for
    the operator's manual re-fixture). Times are UTC from the job's planned_start."""
    facts, schedule, plan, tag, made = _inputs(ctx, tenant, job_id)
    body = schedule_xml(facts, schedule, plan, made)  # PublishedDate: when planned (same bytes each time)
    return document_response(request, body, f"{tag}-xml", XML, filename=f"{job_id}-schedule.xml")


@router.get(
    "/{job_id}/schedule.csv",
    responses={200: {"content": {"text/csv": {}}}, 304: {}, **problems(404, 409)},
    response_class=Response,
    summary="The schedule as CSV (one row per task, ISO 8601 times)",
)
def job_schedule_csv(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    facts, schedule, plan, tag, _ = _inputs(ctx, tenant, job_id)
    body = schedule_csv(facts, schedule, plan)
    return document_response(request, body, f"{tag}-csv", CSV, filename=f"{job_id}-schedule.csv")
