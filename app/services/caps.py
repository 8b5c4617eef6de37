"""What one job may cost: server-wide caps on the options that scale work, and a per-tenant
quota of open (queued + running) jobs.

Every cap is a setting (``DISASM_MAX_POPULATION``, ...); a job above one is refused with 422,
one problem item per option over its cap, naming the option and the setting. The quota
answers 429 with ``Retry-After``. Non-finite numbers never reach here: the option models
refuse ``Infinity`` / ``NaN`` (422).
"""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.models import JobRow
from app.problems import ProblemError, ProblemItem
from app.settings import Settings
from planning_core.options import PlanOptions


def _costs(o: PlanOptions) -> list[tuple[str, float | None, str]]:
    """(option path, requested value, the setting that caps it) for every option that scales work."""
    out: list[tuple[str, float | None, str]] = []
    for name in ("sequence", "task"):
        sec = getattr(o, name)
        out += [
            (f"options.{name}.population", sec.population, "max_population"),
            (f"options.{name}.generations", sec.generations, "max_generations"),
            (f"options.{name}.time_budget_s", sec.time_budget_s, "max_time_budget_s"),
        ]
    return [
        *out,
        ("options.motion.rrt_time_s", o.motion.rrt_time_s, "max_rrt_time_s"),
        ("options.motion.grasp_candidates", o.motion.grasp_candidates, "max_grasp_candidates"),
        # both CP-SAT passes together
        (
            "options.schedule.time_limit_s",
            o.schedule.time_limit_s + o.schedule.second_pass_time_limit_s,
            "max_schedule_time_s",
        ),
        ("options.feedback.rounds", o.feedback.rounds, "max_feedback_rounds"),
    ]


def check_job_cost(settings: Settings, options: PlanOptions) -> None:
    """Raise 422 when an option asks for more work than the server allows."""
    items = [
        ProblemItem(
            field=path,
            code="over-server-cap",
            message=f"{value:g} is above this server's cap {getattr(settings, cap):g} (DISASM_{cap.upper()})",
        )
        for path, value, cap in _costs(options)
        if value is not None
        and value > getattr(settings, cap)  # None: no budget asked (generations bound it)
    ]
    if items:
        raise ProblemError(
            422,
            "over-server-cap",
            f"The job asks for more work than this server allows ({len(items)} option(s) over a cap).",
            items,
        )


def check_open_jobs(s: Session, settings: Settings, tenant_id: str) -> None:
    """Raise 429 when the tenant already has ``max_open_jobs_per_tenant`` queued or running jobs."""
    q = (
        select(func.count())
        .select_from(JobRow)
        .where(JobRow.tenant_id == tenant_id, JobRow.status.in_(("queued", "running")))
    )
    open_jobs = int(s.scalar(q) or 0)
    if open_jobs >= settings.max_open_jobs_per_tenant:
        raise ProblemError(
            429,
            "too-many-open-jobs",
            f"This tenant has {open_jobs} queued or running jobs, the most allowed "
            f"(DISASM_MAX_OPEN_JOBS_PER_TENANT = {settings.max_open_jobs_per_tenant}); "
            "retry when one finishes.",
            [ProblemItem(field="assembly_id", code="too-many-open-jobs", message=f"{open_jobs} open jobs")],
            headers={"Retry-After": "30"},
        )
