"""The worker's database protocol on SQLite with the real embedded (filesystem) broker:
the compare-and-set claim, the reconciler's re-sends, and result overwrite (no duplicates)."""

from __future__ import annotations

import base64
import json
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import func, select

from app.context import ServiceContext
from app.db.migrate import upgrade
from app.db.models import AssemblyRow, JobRow, ResultRow, Tenant, utcnow
from app.publish import publish_job
from app.settings import Settings
from worker.reconciler import reconcile_once
from worker.runner import JobRunner


@pytest.fixture
def ctx(tmp_path: Path) -> Iterator[ServiceContext]:
    settings = Settings(data_dir=tmp_path, heartbeat_stale_s=5, requeue_queued_after_s=10, job_max_attempts=3)
    upgrade(settings.resolved_database_url)
    c = ServiceContext.build(settings)
    with c.sessions() as s, s.begin():
        s.add(Tenant(id="ten_1", name="t"))
        s.flush()
        s.add(
            AssemblyRow(
                id="asm_1",
                tenant_id="ten_1",
                name="a",
                file_name="a.stp",
                file_sha256="0" * 64,
                file_bytes=1,
                summary={"parts": []},
            )
        )
    yield c
    c.close()


def add_job(ctx: ServiceContext, job_id: str, **values: object) -> None:
    with ctx.sessions() as s, s.begin():
        s.add(
            JobRow(
                id=job_id,
                tenant_id="ten_1",
                assembly_id="asm_1",
                cell_id="default",
                cell_config={},
                options={},
                seed=0,
                **values,
            )
        )


def job(ctx: ServiceContext, job_id: str) -> JobRow:
    with ctx.sessions() as s:
        row = s.get(JobRow, job_id)
        assert row is not None
        return row


def sent_job_ids(ctx: ServiceContext) -> list[str]:
    """Job ids of the messages waiting in the embedded broker's folder."""
    folder = Path(str(ctx.settings.broker_transport_options["data_folder_out"]))
    ids = []
    for f in sorted(folder.glob("*.msg")):
        msg = json.loads(f.read_text())
        body = json.loads(base64.b64decode(msg["body"]))
        ids.append(body[0][0])
    return ids


def publish(ctx: ServiceContext) -> object:
    return lambda job_id: publish_job(ctx.celery, ctx.settings, job_id)


def test_claim_is_exclusive_and_a_finished_job_is_not_rerun(ctx: ServiceContext) -> None:
    add_job(ctx, "job_a")
    first, second = JobRunner(ctx, "job_a"), JobRunner(ctx, "job_a")
    assert first.claim() is True
    assert second.claim() is False  # running with a fresh heartbeat: not taken twice
    row = job(ctx, "job_a")
    assert row.status == "running" and row.attempts == 1 and row.claim_token == first.token
    assert (
        first.finish("succeeded", None, ResultRow(job_id="job_a", plan="{}", plan_sha256="1" * 64))
        == "succeeded"
    )
    assert JobRunner(ctx, "job_a").claim() is False  # a redelivered message does nothing
    assert job(ctx, "job_a").status == "succeeded"


def test_stale_run_is_taken_over_and_its_late_result_is_dropped(ctx: ServiceContext) -> None:
    add_job(ctx, "job_b")
    old = JobRunner(ctx, "job_b")
    assert old.claim()
    with ctx.sessions() as s, s.begin():
        row = s.get(JobRow, "job_b")
        assert row is not None
        row.heartbeat_at = utcnow() - timedelta(seconds=60)  # its worker stopped beating
    new = JobRunner(ctx, "job_b")
    assert new.claim() is True and job(ctx, "job_b").attempts == 2
    # the old run wakes up and tries to finish: its claim is gone, nothing is written
    assert old.finish("succeeded", None, ResultRow(job_id="job_b", plan="{}", plan_sha256="2" * 64)) == "lost"
    assert (
        new.finish("succeeded", None, ResultRow(job_id="job_b", plan="{}", plan_sha256="3" * 64))
        == "succeeded"
    )
    with ctx.sessions() as s:
        rows = s.scalars(select(ResultRow).where(ResultRow.job_id == "job_b")).all()
    assert [r.plan_sha256 for r in rows] == ["3" * 64]


def test_rerun_overwrites_the_result_row(ctx: ServiceContext) -> None:
    add_job(ctx, "job_c")
    for digest in ("4", "5"):
        r = JobRunner(ctx, "job_c")
        with ctx.sessions() as s, s.begin():
            row = s.get(JobRow, "job_c")
            assert row is not None
            row.status = "queued"  # e.g. requeued by an operator
        assert r.claim()
        r.finish("succeeded", None, ResultRow(job_id="job_c", plan="{}", plan_sha256=digest * 64))
    with ctx.sessions() as s:
        n = s.scalar(select(func.count()).select_from(ResultRow).where(ResultRow.job_id == "job_c"))
        last = s.scalars(select(ResultRow.plan_sha256).where(ResultRow.job_id == "job_c")).one()
    assert n == 1 and last == "5" * 64


def test_reconciler_requeues_dead_runs_and_resends_lost_messages_once(ctx: ServiceContext) -> None:
    now = utcnow()
    add_job(ctx, "job_dead", status="running", heartbeat_at=now - timedelta(seconds=30), attempts=1)
    add_job(ctx, "job_alive", status="running", heartbeat_at=now, attempts=1)
    add_job(ctx, "job_lost", status="queued", enqueued_at=now - timedelta(seconds=60))
    add_job(ctx, "job_fresh", status="queued", enqueued_at=now)
    add_job(
        ctx, "job_cancel", status="running", heartbeat_at=now - timedelta(seconds=30), cancel_requested=True
    )
    add_job(ctx, "job_spent", status="running", heartbeat_at=now - timedelta(seconds=30), attempts=3)
    counts = reconcile_once(ctx, publish(ctx))  # type: ignore[arg-type]
    assert counts == {"requeued_stale": 1, "resent_queued": 1, "cancelled_stale": 1, "failed_stale": 1}
    assert sorted(sent_job_ids(ctx)) == ["job_dead", "job_lost"]
    assert job(ctx, "job_dead").status == "queued" and job(ctx, "job_dead").claim_token is None
    assert job(ctx, "job_alive").status == "running"
    assert job(ctx, "job_cancel").status == "cancelled"
    assert job(ctx, "job_spent").status == "failed"
    assert job(ctx, "job_spent").error["code"] == "too-many-attempts"  # type: ignore[index]
    # a second pass right after sends nothing more (compare-and-set on enqueued_at)
    assert sum(reconcile_once(ctx, publish(ctx)).values()) == 0  # type: ignore[arg-type]
    assert len(sent_job_ids(ctx)) == 2
