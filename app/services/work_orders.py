"""The MES's references (issue 14): ``external_id`` on jobs and assemblies.

A work order is planned by one open job at a time: a second job with the ``external_id`` of a
queued or running job of the tenant is refused with 409 naming that job (a partial unique
index makes the database refuse it too, when two submissions race). Once the job ended, the
same reference may be planned again (a re-plan after a failure). An assembly's
``external_id`` is unique per tenant outright.
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import AssemblyRow, JobRow
from app.problems import ProblemError, ProblemItem


def open_job_with(s: Session, tenant_id: str, external_id: str) -> JobRow | None:
    return s.scalars(
        select(JobRow).where(
            JobRow.tenant_id == tenant_id,
            JobRow.external_id == external_id,
            JobRow.status.in_(("queued", "running")),
        )
    ).first()


def assembly_with(s: Session, tenant_id: str, external_id: str) -> AssemblyRow | None:
    return s.scalars(
        select(AssemblyRow).where(AssemblyRow.tenant_id == tenant_id, AssemblyRow.external_id == external_id)
    ).first()


def job_conflict(job: JobRow) -> ProblemError:
    return ProblemError(
        409,
        "external-id-open",
        f"Job {job.id} is {job.status} for external_id {job.external_id!r}; cancel it or wait for it "
        "to end before submitting the work order again.",
        [ProblemItem(field="external_id", code="external-id-open", message=job.id)],
    )


def assembly_conflict(asm: AssemblyRow) -> ProblemError:
    return ProblemError(
        409,
        "external-id-taken",
        f"Assembly {asm.id} already has external_id {asm.external_id!r}.",
        [ProblemItem(field="external_id", code="external-id-taken", message=asm.id)],
    )


def check_job_free(s: Session, tenant_id: str, external_id: str | None) -> None:
    """409 when an open job of the tenant carries ``external_id``."""
    if external_id is not None:
        job = open_job_with(s, tenant_id, external_id)
        if job is not None:
            raise job_conflict(job)


def check_assembly_free(s: Session, tenant_id: str, external_id: str | None) -> None:
    if external_id is not None:
        asm = assembly_with(s, tenant_id, external_id)
        if asm is not None:
            raise assembly_conflict(asm)
