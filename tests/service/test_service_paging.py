"""List pages are capped by ``DISASM_PAGE_SIZE_MAX`` on every list route, with a problem that
names ``limit`` (one check, ``app.api.v1.common.check_page_limit``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.db.migrate import upgrade
from app.main import create_app
from app.settings import Settings

KEY = "paging-key"


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = Settings(data_dir=tmp_path_factory.mktemp("paging"), api_key=KEY, page_size_max=5)
    upgrade(settings.resolved_database_url)
    with TestClient(create_app(settings), headers={"X-API-Key": KEY}) as c:
        yield c


@pytest.mark.parametrize("path", ["/v1/jobs", "/v1/assemblies"])
def test_a_page_above_the_server_cap_is_refused_naming_limit(client: TestClient, path: str) -> None:
    ok = client.get(path, params={"limit": 5})
    assert ok.status_code == 200 and ok.json()["limit"] == 5
    r = client.get(path, params={"limit": 6})
    assert r.status_code == 422
    body = r.json()
    assert body["type"].endswith("/page-too-large") and "at most 5" in body["detail"]
    assert [(e["field"], e["code"]) for e in body["errors"]] == [("limit", "page-too-large")]
