"""Export the OpenAPI document: ``python -m app.openapi_export [path]`` (default openapi/openapi.json)."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PATH = REPO_ROOT / "openapi" / "openapi.json"


def openapi_document() -> dict[str, Any]:
    """The document as the app serves it (independent of the local settings)."""
    from app.main import create_app
    from app.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        app = create_app(Settings(data_dir=Path(tmp)))
        doc: dict[str, Any] = app.openapi()
        app.state.ctx.close()
    return doc


def render() -> str:
    return json.dumps(openapi_document(), indent=2, sort_keys=True) + "\n"


def export(path: str | Path = DEFAULT_PATH) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render())
    return out


if __name__ == "__main__":
    print(export(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_PATH))
