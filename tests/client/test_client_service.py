"""The client against the real app served by uvicorn on loopback (SQLite), the job planned by
the real runner: upload, submit with external_id, wait with back-off, download."""

from __future__ import annotations

import threading
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import uvicorn
from lxml import etree

from app.context import ServiceContext
from app.db.migrate import upgrade
from app.exports.b2mml import XSD_PATH
from app.main import create_app
from app.settings import Settings
from disasm_client import ApiError, DisasmClient
from worker.runner import JobRunner

KEY = "client-test-key"
OPTIONS: dict[str, Any] = {
    "seed": 7,
    "sequence": {"population": 12, "generations": 3},
    "task": {"population": 8, "generations": 3},
    "motion": {"rrt_time_s": 0.5, "offset_attempts": 2, "grasp_candidates": 4},
    "schedule": {"time_limit_s": 3, "second_pass_time_limit_s": 1},
}


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, ServiceContext]]:
    settings = Settings(data_dir=tmp_path_factory.mktemp("client"), api_key=KEY)
    upgrade(settings.resolved_database_url)
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not (server.started and server.servers) and time.monotonic() < deadline:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    yield f"http://127.0.0.1:{port}", app.state.ctx
    server.should_exit = True
    thread.join(timeout=10)


def test_upload_submit_wait_download(
    served: tuple[str, ServiceContext], real_assemblies: Path, tmp_path: Path
) -> None:
    url, ctx = served
    folder = real_assemblies / "cr10" / "Y_limit_components"
    zipped = tmp_path / "y.zip"
    with zipfile.ZipFile(zipped, "w") as z:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(folder).as_posix())
    pauses: list[float] = []

    def sleep(s: float) -> None:  # the job runs while the client waits its third pause
        pauses.append(s)
        if len(pauses) == 3:
            runner = JobRunner(ctx, job.id)
            assert runner.claim()
            runner.run()

    with DisasmClient(url, api_key=KEY, sleep=sleep) as api:
        asm = api.upload_assembly(zipped, {"units": "mm", "up_axis": "-y"}, external_id="PRODUCT-C1")
        assert asm.external_id == "PRODUCT-C1" and len(asm.parts) > 0
        found = api.find_assembly("PRODUCT-C1")
        assert found is not None and found.id == asm.id and api.find_assembly("PRODUCT-none") is None
        job = api.submit_job(
            asm.id, options=OPTIONS, external_id="WO-C1", priority=2, planned_start="2026-03-02T06:00:00Z"
        )
        assert (job.status, job.external_id, job.priority) == ("queued", "WO-C1", 2)
        with pytest.raises(ApiError) as dup:
            api.submit_job(asm.id, external_id="WO-C1")
        assert dup.value.status == 409 and dup.value.code == "external-id-open" and job.id in dup.value.detail
        done = api.wait(job.id, initial_interval=0.5, max_interval=1.5)
        assert done.status == "succeeded", done.error
        assert pauses == [0.5, 1.0, 1.5]  # doubling, capped
        assert [j.id for j in api.list_jobs(external_id="WO-C1").items] == [job.id]
        xml = api.schedule_xml(job.id)
        schema = etree.XMLSchema(etree.parse(str(XSD_PATH)))
        assert schema.validate(etree.fromstring(xml)), schema.error_log
        assert api.schedule_csv(job.id).count("\r\n") == len(api.schedule(job.id)["tasks"]) + 1
        with pytest.raises(ApiError) as missing:
            api.get_job("job_nope")
        assert missing.value.status == 404
        with pytest.raises(TimeoutError):
            queued = api.submit_job(asm.id, options=OPTIONS)
            api.wait(queued.id, timeout=0.2, initial_interval=0.05)
        api.cancel_job(queued.id)
