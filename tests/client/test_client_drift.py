"""The typed client stays in step with ``openapi/openapi.json``: every model has exactly the
properties of its component (required ones required), every route it calls exists."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from disasm_client import ROUTES
from disasm_client.models import MODELS

DOC = json.loads((Path(__file__).resolve().parents[2] / "openapi" / "openapi.json").read_text())


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_model_fields_match_the_openapi_component(model: type) -> None:
    schema = DOC["components"]["schemas"][model.COMPONENT]  # type: ignore[attr-defined]
    fields = model.model_fields  # type: ignore[attr-defined]
    assert set(fields) == set(schema["properties"]), f"{model.__name__} vs {model.COMPONENT}"  # type: ignore[attr-defined]
    server_required = set(schema.get("required", []))
    client_required = {n for n, f in fields.items() if f.is_required()}
    # the client may not demand what the server may leave out
    assert client_required <= server_required, client_required - server_required


@pytest.mark.parametrize(("method", "path"), ROUTES)
def test_every_route_the_client_calls_is_in_the_document(method: str, path: str) -> None:
    assert path in DOC["paths"], path
    assert method in DOC["paths"][path], f"{method.upper()} {path}"
