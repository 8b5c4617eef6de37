"""Reading uploads (issue 13): a small upload never waits behind a large one, an import past
its timeout ends its reader process, and error messages name the file, not server paths."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.db.migrate import upgrade
from app.main import create_app
from app.settings import Settings

KEY = "import-lanes-test-key"


def _client(tmp_path: Path, **settings: object) -> Iterator[TestClient]:
    st = Settings(data_dir=tmp_path, api_key=KEY, **settings)  # type: ignore[arg-type]
    upgrade(st.resolved_database_url)
    with TestClient(create_app(st), headers={"X-API-Key": KEY}) as c:
        yield c


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    yield from _client(tmp_path, import_timeout_s=3.0, import_small_bytes=1_000_000)


def _state(pid: int) -> str:
    """'gone', or the process state letter (Z: ended, not yet reaped)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("State:"):
                return line.split()[1]
    except FileNotFoundError:
        return "gone"
    return "?"


def _two_cubes() -> bytes:
    """A ZIP of two touching 10 mm cubes (STL each): the smallest assembly."""
    import io
    import zipfile

    import trimesh

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for i in range(2):
            box = trimesh.creation.box([0.01, 0.01, 0.01])
            box.apply_translation([0.0, 0.0, 0.01 * i])
            z.writestr(f"cube{i}.stl", box.export(file_type="stl"))
    return buf.getvalue()


def test_small_upload_is_read_while_the_large_lane_is_busy(client: TestClient) -> None:
    ctx = client.app.state.ctx  # type: ignore[attr-defined]
    busy = ctx.import_pool("large").submit(time.sleep, 20)
    t0 = time.perf_counter()
    r = client.post("/v1/assemblies", files={"file": ("cubes.zip", _two_cubes())})
    waited = time.perf_counter() - t0
    assert r.status_code == 201, r.text
    assert waited < 15, f"the small upload waited {waited:.1f} s behind the large lane"
    assert not busy.done()


def test_an_import_past_its_timeout_ends_its_reader(client: TestClient) -> None:
    ctx = client.app.state.ctx  # type: ignore[attr-defined]
    lane = ctx.import_pool("small")
    pid = lane.submit(os.getpid).result(timeout=60)
    lane.submit(time.sleep, 60)  # the lane's one reader is busy: the next import times out
    r = client.post("/v1/assemblies", files={"file": ("cubes.zip", _two_cubes())})
    assert r.status_code == 422 and r.json()["type"].endswith("import-timeout"), r.text
    deadline = time.time() + 10
    while _state(pid) not in ("gone", "Z") and time.time() < deadline:
        time.sleep(0.1)
    assert _state(pid) in ("gone", "Z"), "the reader process still runs after the timeout"
    # the lane is made again for the next upload
    assert client.post("/v1/assemblies", files={"file": ("cubes.zip", _two_cubes())}).status_code == 201


def test_errors_name_the_file_not_the_servers_paths(client: TestClient, tmp_path: Path) -> None:
    from app.importer import import_summary

    # a reader that cannot find its file reports the path it was given: the user sees the name
    out = import_summary(str(tmp_path / "gone.stl"), "part.stl", None, {}, (10, 10**6, 10**8))
    err = out["error"]
    assert "part.stl" in err["message"], err
    assert "disasm-import-" not in str(err) and str(tmp_path) not in err["message"], err
    for name, data in (("broken.stl", b"solid x\nfacet normal 0 0\n"), ("empty.obj", b"# nothing\n")):
        r = client.post("/v1/assemblies", files={"file": (name, data)})
        assert r.status_code == 422, r.text
        assert "disasm-import-" not in r.text and "/tmp/" not in r.text, r.text
