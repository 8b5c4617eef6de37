"""Checked-in service artefacts stay in step with the code: the exported OpenAPI document,
docker-compose.yml (structure validated with PyYAML: ``docker compose config`` needs a
Docker engine, which CI machines do not have), the Dockerfile and the settings docs."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from app.openapi_export import DEFAULT_PATH, render
from app.settings import Settings, settings_table

REPO = Path(__file__).resolve().parents[2]


def test_openapi_document_has_not_drifted() -> None:
    assert DEFAULT_PATH.is_file(), "run: python -m app.openapi_export"
    current = render()
    assert json.loads(DEFAULT_PATH.read_text()) == json.loads(current), (
        "openapi/openapi.json is stale: run `python -m app.openapi_export`"
    )
    doc = json.loads(current)
    assert {"/v1/assemblies", "/v1/cells", "/v1/jobs", "/v1/jobs/{job_id}/schedule", "/readyz"} <= set(
        doc["paths"]
    )
    assert doc["paths"]["/v1/jobs"]["post"]["responses"]["202"]
    assert "application/problem+json" in doc["paths"]["/v1/jobs"]["post"]["responses"]["422"]["content"]
    assert doc["components"]["securitySchemes"]["APIKeyHeader"]["name"] == "X-API-Key"


def test_docker_compose_structure() -> None:
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    services = compose["services"]
    assert {"api", "worker", "redis", "postgres", "migrate"} <= set(services)
    # migrations run before the API and the workers start
    assert services["migrate"]["command"] == ["alembic", "upgrade", "head"]
    for name in ("api", "worker"):
        deps = services[name]["depends_on"]
        assert deps["migrate"]["condition"] == "service_completed_successfully"
        env = services[name]["environment"]
        assert env["DISASM_DATABASE_URL"].startswith("postgresql+psycopg://")
        assert env["DISASM_BROKER_URL"].startswith("redis://redis:")
        # every DISASM_ variable is a real setting
        for var in env:
            assert var.removeprefix("DISASM_").lower() in Settings.model_fields, var
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["worker"]["deploy"]["replicas"] >= 2  # scalable, also with --scale
    assert "ports" not in services["worker"]  # replicas must not fight for a host port
    assert services["api"]["volumes"] == services["worker"]["volumes"]  # shared file store
    assert set(compose["volumes"]) >= {"pgdata", "files"}
    assert "--appendonly" in services["redis"]["command"]


def test_dockerfile_copies_what_the_services_import() -> None:
    text = (REPO / "Dockerfile").read_text()
    for part in ("planning_core", "app", "worker", "migrations", "alembic.ini"):
        assert f"COPY {part}" in text, part
    # the browser UI is built from the lock file in the image, not taken from the build context
    assert "npm ci" in text and "COPY --from=ui /src/app/ui_dist ./app/ui_dist" in text
    assert "app/ui_dist" in (REPO / ".dockerignore").read_text().split()
    # the numba kernels are compiled at build time into a cache the runtime user may write
    # (numba ignores a cache directory it cannot write; tests/cli checks the warm-up covers all)
    lines = text.splitlines()
    warm = next(i for i, line in enumerate(lines) if "disasm sequence sample:fig3" in line)
    user = next(i for i, line in enumerate(lines) if line.startswith("USER "))
    assert "ENV NUMBA_CACHE_DIR=/var/cache/disasm/numba" in text and warm < user
    assert "chown -R disasm /var/cache/disasm" in text


def test_every_setting_is_documented() -> None:
    table = settings_table()
    for name, info in Settings.model_fields.items():
        assert info.description, name
        assert f"DISASM_{name.upper()}" in table
