"""Fair ordering between tenants (issue 13): a worker taking a message runs the queued job of
the tenant with the fewest running jobs, so one tenant's queue does not starve another's job."""

from __future__ import annotations

import json
from pathlib import Path

from fastapi.testclient import TestClient
from service_support import zip_folder
from sqlalchemy import update

from app.auth import create_tenant
from app.db.migrate import upgrade
from app.db.models import JobRow
from app.main import create_app
from app.settings import Settings
from worker.fairness import fair_pick, fairest_queued

KEY_A = "fairness-test-key-a"


def test_the_other_tenants_job_goes_first(tmp_path: Path, real_assemblies: Path) -> None:
    settings = Settings(data_dir=tmp_path, api_key=KEY_A)
    upgrade(settings.resolved_database_url)
    zipped = zip_folder(real_assemblies / "cr10" / "Y_limit_components", tmp_path / "y.zip").read_bytes()
    manifest = {"manifest": json.dumps({"units": "mm", "up_axis": "-y"})}
    with TestClient(create_app(settings)) as c:
        sessions = c.app.state.ctx.sessions  # type: ignore[attr-defined]
        _, key_b = create_tenant(sessions, "tenant-b")

        def post_job(key: str) -> str:
            asm = c.post(
                "/v1/assemblies", files={"file": ("y.zip", zipped)}, data=manifest, headers={"X-API-Key": key}
            ).json()
            r = c.post("/v1/jobs", json={"assembly_id": asm["id"]}, headers={"X-API-Key": key})
            assert r.status_code == 202, r.text
            return str(r.json()["id"])

        a_jobs = [post_job(KEY_A) for _ in range(3)]
        b_job = post_job(key_b)  # the newest job
        with sessions() as s, s.begin():
            s.execute(update(JobRow).where(JobRow.id == a_jobs[0]).values(status="running"))
        # A runs one job, B none: the message of A's next job runs B's
        assert fair_pick(sessions, a_jobs[1], 3) == b_job
        # once B runs one too, the oldest queued job (A's) goes first again
        with sessions() as s, s.begin():
            s.execute(update(JobRow).where(JobRow.id == b_job).values(status="running"))
        assert fair_pick(sessions, a_jobs[2], 3) == a_jobs[1]
        # a message whose job is not queued (a stale run being taken over) keeps it
        assert fair_pick(sessions, a_jobs[0], 3) == a_jobs[0]
        # a message whose own job another message already ran still runs the fairest queued one
        with sessions() as s, s.begin():
            s.execute(update(JobRow).where(JobRow.id == a_jobs[1]).values(status="running"))
        assert fair_pick(sessions, a_jobs[1], 3) == a_jobs[1]  # not queued: kept (claim will fail)
        assert fairest_queued(sessions, 3) == a_jobs[2]
        with sessions() as s, s.begin():
            s.execute(update(JobRow).where(JobRow.id == a_jobs[2]).values(status="succeeded"))
        assert fairest_queued(sessions, 3) is None
