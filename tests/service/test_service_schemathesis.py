"""Property-based fuzzing of every operation in the OpenAPI document (schemathesis, ASGI):
no generated request — valid or not — may get a 5xx. Bounded examples per operation."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, given, settings

from app.db.migrate import upgrade
from app.main import create_app
from app.settings import Settings

KEY = "schemathesis-key"


@pytest.fixture(scope="module")
def fuzz_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    data: Path = tmp_path_factory.mktemp("fuzz")
    # no worker runs here: /readyz's documented 503 for that is not a server error
    st = Settings(
        data_dir=data,
        api_key=KEY,
        max_upload_bytes=2 * 1024 * 1024,
        import_timeout_s=60,
        readyz_require_worker=False,
    )
    upgrade(st.resolved_database_url)
    app = create_app(st)
    with TestClient(app):  # runs the lifespan (first tenant and its key)
        yield app


def test_no_server_error(fuzz_app: Any) -> None:
    # Driven by hand rather than with schemathesis' pytest plugin, which does not support
    # pytest 9 yet: one Hypothesis run per operation, every response checked.
    api = schemathesis.openapi.from_asgi("/openapi.json", fuzz_app)
    failures: list[str] = []
    operations = 0
    calls = 0
    for result in api.get_all_operations():
        op = result.ok()  # type: ignore[union-attr]  # an invalid operation raises here
        operations += 1

        @given(case=op.as_strategy())
        @settings(
            max_examples=12,
            deadline=None,
            derandomize=True,
            database=None,
            phases=[Phase.explicit, Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        def run(case: Any) -> None:
            nonlocal calls
            calls += 1
            response = case.call(headers={"X-API-Key": KEY})
            if response.status_code >= 500:
                failures.append(
                    f"{case.method} {case.formatted_path} -> {response.status_code}: {response.text[:300]}"
                )

        run()
    assert operations >= 14  # every documented operation was fuzzed
    assert calls >= operations
    assert failures == []
