"""Running one job: claim (compare-and-set), heartbeat, progress, cancellation, result.

Exactly one run owns a job at a time: :meth:`JobRunner.claim` flips the row to ``running``
with a fresh ``claim_token`` in a single conditional UPDATE, and every later write is
conditional on that token. A run whose heartbeat went stale (worker died) is taken over by
the reconciler; if the old run was merely slow, its writes no longer match and are dropped.
The result row is replaced inside the same transaction that ends the job, so re-runs
overwrite and never duplicate (``results.job_id`` is unique).
"""

from __future__ import annotations

import logging
import os
import socket
import tempfile
import threading
import time
import uuid
from datetime import timedelta
from pathlib import Path
from typing import Any

from sqlalchemy import delete, or_, select, update

from app.context import ServiceContext
from app.db.models import AssemblyRow, JobEvent, JobRow, ResultRow, utcnow
from app.importer import limits_from, load_for_planning
from app.webhooks import outbox
from planning_core.errors import InputError, PlanningCancelled
from worker.documents import dumps, problem_to_json

log = logging.getLogger(__name__)


class ClaimLost(Exception):
    """Another run took this job over (our heartbeat was considered stale)."""


class JobRunner:
    def __init__(self, ctx: ServiceContext, job_id: str) -> None:
        self.ctx = ctx
        self.settings = ctx.settings
        self.job_id = job_id
        self.token = uuid.uuid4().hex
        self.worker_name = f"{socket.gethostname()}:{os.getpid()}"
        self._stop = threading.Event()
        self._lost = threading.Event()
        self._cancel_seen = False
        self._last_cancel_poll = 0.0
        self._last_progress_write = 0.0
        self._last_level: str | None = None

    # ---------------------------------------------------------------- claim / release
    def claim(self) -> bool:
        """Atomically take the job: queued, or running with a stale heartbeat. False: not ours."""
        now = utcnow()
        stale = now - timedelta(seconds=self.settings.heartbeat_stale_s)
        with self.ctx.sessions() as s, s.begin():
            claimed = s.execute(
                update(JobRow)
                .where(
                    JobRow.id == self.job_id,
                    JobRow.cancel_requested.is_(False),
                    JobRow.attempts < self.settings.job_max_attempts,
                    or_(
                        JobRow.status == "queued",
                        (JobRow.status == "running")
                        & or_(JobRow.heartbeat_at.is_(None), JobRow.heartbeat_at < stale),
                    ),
                )
                .values(
                    status="running",
                    claim_token=self.token,
                    worker=self.worker_name,
                    attempts=JobRow.attempts + 1,
                    heartbeat_at=now,
                    started_at=now,
                    error=None,
                    message="starting",
                )
                .execution_options(synchronize_session=False)
            ).rowcount  # type: ignore[attr-defined]
            if claimed:
                s.add(JobEvent(job_id=self.job_id, at=now, kind="claimed", message=self.worker_name))
                outbox.record(s, self.job_id)
                return True
            row = s.get(JobRow, self.job_id)
            if row is None:
                log.warning("job %s does not exist (deleted?); message dropped", self.job_id)
            elif row.status in ("queued", "running") and row.attempts >= self.settings.job_max_attempts:
                self._end(
                    s,
                    row,
                    "failed",
                    {"code": "too-many-attempts", "message": f"gave up after {row.attempts} attempts"},
                )
            elif row.status in ("queued", "running") and row.cancel_requested:
                self._end(s, row, "cancelled", {"code": "cancelled", "message": "cancelled by the user"})
            else:
                log.info("job %s is %s (claimed by %s); nothing to do", self.job_id, row.status, row.worker)
            return False

    def _end(self, s: Any, row: JobRow, status: str, error: dict[str, Any]) -> None:
        row.status = status
        row.error = error
        row.claim_token = None
        row.finished_at = utcnow()
        s.add(JobEvent(job_id=row.id, kind=status, message=error.get("message")))
        outbox.record(s, row.id)

    def release(self) -> None:
        """Give the job back to the queue (transient failure before a retry)."""
        with self.ctx.sessions() as s, s.begin():
            n = s.execute(
                update(JobRow)
                .where(JobRow.id == self.job_id, JobRow.claim_token == self.token)
                .values(status="queued", claim_token=None, enqueued_at=utcnow(), message="retrying")
            ).rowcount  # type: ignore[attr-defined]
            if n:
                outbox.record(s, self.job_id)

    # ---------------------------------------------------------------- heartbeat
    def _heartbeat_loop(self) -> None:
        interval = self.settings.heartbeat_interval_s
        while not self._stop.wait(interval):
            try:
                with self.ctx.sessions() as s, s.begin():
                    n = s.execute(
                        update(JobRow)
                        .where(JobRow.id == self.job_id, JobRow.claim_token == self.token)
                        .values(heartbeat_at=utcnow())
                    ).rowcount  # type: ignore[attr-defined]
                if not n:
                    log.warning("job %s: claim lost (taken over or ended elsewhere)", self.job_id)
                    self._lost.set()
                    return
            except Exception:  # a DB hiccup must not kill the run; the next beat retries
                log.warning("job %s: heartbeat failed", self.job_id, exc_info=True)

    # ---------------------------------------------------------------- callbacks
    def cancel_requested(self) -> bool:
        """Planning's cancel callback: re-reads the row at most every ``cancel_poll_s``."""
        if self._lost.is_set() or self._cancel_seen:
            return True
        now = time.monotonic()
        if now - self._last_cancel_poll < self.settings.cancel_poll_s:
            return False
        self._last_cancel_poll = now
        try:
            with self.ctx.sessions() as s:
                row = s.execute(
                    select(JobRow.cancel_requested, JobRow.claim_token).where(JobRow.id == self.job_id)
                ).first()
        except Exception:
            log.warning("job %s: cancel poll failed", self.job_id, exc_info=True)
            return False
        if row is None or row.claim_token != self.token:
            self._lost.set()
            return True
        self._cancel_seen = bool(row.cancel_requested)
        return self._cancel_seen

    def progress(self, event: Any) -> None:
        """Planning's progress callback: mirrored into the job row and the events table."""
        now = time.monotonic()
        level_changed = event.level != self._last_level
        if not level_changed and now - self._last_progress_write < self.settings.progress_write_s:
            return
        self._last_progress_write = now
        self._last_level = event.level
        figures = {k: v for k, v in (event.figures or {}).items() if isinstance(v, int | float | str | bool)}
        try:
            with self.ctx.sessions() as s, s.begin():
                n = s.execute(
                    update(JobRow)
                    .where(JobRow.id == self.job_id, JobRow.claim_token == self.token)
                    .values(
                        level=event.level,
                        percent=float(event.percent),
                        level_percent=float(event.level_percent),
                        message=str(event.message)[:500],
                    )
                ).rowcount  # type: ignore[attr-defined]
                if n and level_changed:  # "running, at level X": one event per level
                    outbox.record(s, self.job_id)
                s.add(
                    JobEvent(
                        job_id=self.job_id,
                        kind="progress",
                        level=event.level,
                        percent=float(event.percent),
                        message=str(event.message)[:500],
                        figures=figures or None,
                    )
                )
        except Exception:
            log.warning("job %s: progress write failed", self.job_id, exc_info=True)

    # ---------------------------------------------------------------- the run
    def run(self) -> str:
        """Run the claimed job to its end; returns the final status (or 'lost')."""
        beat = threading.Thread(target=self._heartbeat_loop, name=f"heartbeat-{self.job_id}", daemon=True)
        beat.start()
        try:
            return self._run()
        finally:
            self._stop.set()
            beat.join(timeout=5)

    def _load_inputs(self) -> tuple[Any, Any, Any]:
        from planning_core.cell import load_cell
        from planning_core.options import PlanOptions

        with self.ctx.sessions() as s:
            job = s.get(JobRow, self.job_id)
            assert job is not None
            asm = s.get(AssemblyRow, job.assembly_id)
            if asm is None:
                raise InputError("the job's assembly no longer exists", code="not-found", field="assembly_id")
            cell_config, options = dict(job.cell_config), dict(job.options)
            sha, file_name, manifest, overrides = asm.file_sha256, asm.file_name, asm.manifest, asm.overrides
        st = self.settings
        with tempfile.TemporaryDirectory(prefix="disasm-job-") as tmp:
            path = self.ctx.store.materialise(sha, file_name, Path(tmp))
            try:
                assembly = load_for_planning(
                    path,
                    manifest,
                    overrides or {},
                    limits_from(st.max_parts, st.max_faces, st.max_upload_bytes),
                )
            except InputError as err:  # the job's error names the file, not the server's folder
                raise err.without_prefix(str(tmp) + "/") from None
        return assembly, load_cell(cell_config), PlanOptions.model_validate(options)

    def _run(self) -> str:
        from celery.exceptions import SoftTimeLimitExceeded

        from planning_core.pipeline import plan as run_plan

        try:
            assembly, cell, options = self._load_inputs()
            self.cancel_requested()
            if self._cancel_seen or self._lost.is_set():
                raise PlanningCancelled("cancelled before planning started")
            plan = run_plan(
                assembly,
                cell,
                options,
                progress=self.progress,
                cancel=self.cancel_requested,
                processes=self.settings.plan_processes,
            )
        except PlanningCancelled:
            if self._lost.is_set() and not self._cancel_seen:
                log.warning("job %s: stopped, another run owns it now", self.job_id)
                return "lost"
            return self.finish("cancelled", {"code": "cancelled", "message": "cancelled by the user"})
        except InputError as err:
            return self.finish("failed", {**err.to_dict(), "details": None})
        except SoftTimeLimitExceeded:
            limit = self.settings.job_soft_time_limit_s
            return self.finish(
                "failed", {"code": "time-limit", "message": f"planning took more than {limit} s"}
            )
        return self._finish_plan(plan)

    def finish(
        self,
        status: str,
        error: dict[str, Any] | None,
        result: ResultRow | None = None,
        versions: dict[str, Any] | None = None,
    ) -> str:
        """End the job (only if this run still owns it); stores ``result`` replacing any earlier one."""
        now = utcnow()
        values: dict[str, Any] = {"status": status, "error": error, "finished_at": now, "claim_token": None}
        if status == "succeeded":
            values.update(percent=100.0, level_percent=100.0, message="done")
        if versions is not None:
            values["versions"] = versions
        with self.ctx.sessions() as s, s.begin():
            n = s.execute(
                update(JobRow)
                .where(JobRow.id == self.job_id, JobRow.claim_token == self.token, JobRow.status == "running")
                .values(**values)
            ).rowcount  # type: ignore[attr-defined]
            if not n:
                # Nothing was changed by this transaction: committing it is a no-op.
                log.warning("job %s: not ours any more; result of this run dropped", self.job_id)
                return "lost"
            if result is not None:
                # Overwrite, never duplicate: delete + insert in the transaction that ends the job.
                s.execute(delete(ResultRow).where(ResultRow.job_id == self.job_id))
                s.add(result)
            s.add(JobEvent(job_id=self.job_id, at=now, kind=status, message=(error or {}).get("message")))
            outbox.record(s, self.job_id)
        log.info("job %s %s", self.job_id, status)
        return status

    def _finish_plan(self, plan: Any) -> str:
        plan_text, plan_sha = dumps(plan.to_json())
        result = ResultRow(job_id=self.job_id, plan=plan_text, plan_sha256=plan_sha)
        if plan.schedule is not None:
            result.schedule, result.schedule_sha256 = dumps(plan.schedule_json())
            if plan.schedule_problem is not None:
                result.schedule_problem, _ = dumps(problem_to_json(plan.schedule_problem))
                result.schedule_violations = self._check(plan)
            result.gantt_svg, result.gantt_png = self._gantt(plan)
        if plan.status == "succeeded":
            return self.finish("succeeded", None, result, plan.versions)
        error = {
            "code": "level-failed",
            "level": plan.failed_level,
            "message": f"{plan.failed_level}: {plan.failure_reason}",
        }
        return self.finish("failed", error, result, plan.versions)

    def _check(self, plan: Any) -> list[str] | None:
        try:
            from planning_core.schedule import check_schedule

            return list(check_schedule(plan.schedule_problem, plan.schedule))
        except Exception:
            log.warning("job %s: schedule check unavailable", self.job_id, exc_info=True)
            return None

    def _gantt(self, plan: Any) -> tuple[str | None, bytes | None]:
        try:
            from planning_core.schedule import render_gantt

            with tempfile.TemporaryDirectory(prefix="disasm-gantt-") as tmp:
                svg, png = Path(tmp) / "gantt.svg", Path(tmp) / "gantt.png"
                render_gantt(
                    plan.schedule,
                    svg_path=svg,
                    png_path=png,
                    title=f"{plan.assembly.name} — {plan.cell.name}",
                    n_arms=len(plan.cell.arms),
                )
                return svg.read_text(), png.read_bytes()
        except Exception:
            log.warning("job %s: Gantt chart could not be drawn", self.job_id, exc_info=True)
            return None, None
