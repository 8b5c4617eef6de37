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


def _over(field: str, value: float, cap: float, setting: str) -> ProblemItem:
    return ProblemItem(
        field=field,
        code="over-server-cap",
        message=f"{value:g} is above this server's cap {cap:g} ({setting})",
    )


def check_job_cost(settings: Settings, options: PlanOptions) -> None:
    """Raise 422 when an option asks for more work than the server allows."""
    o = options
    items: list[ProblemItem] = []
    for section in ("sequence", "task"):
        sec = getattr(o, section)
        if sec.population > settings.max_population:
            items.append(
                _over(
                    f"options.{section}.population",
                    sec.population,
                    settings.max_population,
                    "DISASM_MAX_POPULATION",
                )
            )
        if sec.generations > settings.max_generations:
            items.append(
                _over(
                    f"options.{section}.generations",
                    sec.generations,
                    settings.max_generations,
                    "DISASM_MAX_GENERATIONS",
                )
            )
        if sec.time_budget_s is not None and sec.time_budget_s > settings.max_time_budget_s:
            items.append(
                _over(
                    f"options.{section}.time_budget_s",
                    sec.time_budget_s,
                    settings.max_time_budget_s,
                    "DISASM_MAX_TIME_BUDGET_S",
                )
            )
    if o.motion.rrt_time_s > settings.max_rrt_time_s:
        items.append(
            _over(
                "options.motion.rrt_time_s",
                o.motion.rrt_time_s,
                settings.max_rrt_time_s,
                "DISASM_MAX_RRT_TIME_S",
            )
        )
    if o.motion.grasp_candidates > settings.max_grasp_candidates:
        items.append(
            _over(
                "options.motion.grasp_candidates",
                o.motion.grasp_candidates,
                settings.max_grasp_candidates,
                "DISASM_MAX_GRASP_CANDIDATES",
            )
        )
    cp = o.schedule.time_limit_s + o.schedule.second_pass_time_limit_s
    if cp > settings.max_schedule_time_s:
        items.append(
            _over(
                "options.schedule.time_limit_s",
                cp,
                settings.max_schedule_time_s,
                "DISASM_MAX_SCHEDULE_TIME_S",
            )
        )
    if o.feedback.rounds > settings.max_feedback_rounds:
        items.append(
            _over(
                "options.feedback.rounds",
                o.feedback.rounds,
                settings.max_feedback_rounds,
                "DISASM_MAX_FEEDBACK_ROUNDS",
            )
        )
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
