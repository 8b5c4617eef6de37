"""Read and validate the JSON manifest that may accompany a CAD file."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from planning_core.assembly.manifest import Manifest
from planning_core.errors import InputError

MANIFEST_FILENAME = "manifest.json"
MAX_MANIFEST_BYTES = 16 * 1024 * 1024


# pydantic appends the union member it tried to an error location ("units.float",
# "units.literal['m','mm']"): strip those so the user sees the field they wrote.
_UNION_TAG = re.compile(r"^(?:float|int|str|bool|none|[a-z][a-z_-]*\[.*\])$")


def _field_path(loc: tuple[int | str, ...]) -> str:
    parts = [str(x) for i, x in enumerate(loc) if not (i > 0 and isinstance(x, str) and _UNION_TAG.match(x))]
    return ".".join(parts)


def load_manifest(src: str | Path | Manifest | dict[str, Any]) -> Manifest:
    """Return a validated :class:`Manifest`.

    ``src`` may be a Manifest (returned as is), a dict, a path to a JSON file, or a
    string holding either a path or JSON text (text starting with ``{``). Raises
    ``invalid-manifest`` naming the file and the offending field on JSON syntax errors
    and schema violations.
    """
    if isinstance(src, Manifest):
        return src
    file: str | None = None
    if isinstance(src, dict):
        data: Any = src
    else:
        text: str
        if isinstance(src, str) and src.lstrip().startswith("{"):
            text = src
        else:
            path = Path(src)
            file = path.name
            if not path.is_file():
                raise InputError(f"Manifest file {path} does not exist.", code="invalid-manifest", file=file)
            if path.stat().st_size > MAX_MANIFEST_BYTES:
                raise InputError(
                    f"Manifest {file} is larger than {MAX_MANIFEST_BYTES} bytes.",
                    code="invalid-manifest",
                    file=file,
                )
            try:
                text = path.read_text(encoding="utf-8-sig")
            except UnicodeDecodeError as exc:
                raise InputError(
                    f"Manifest {file} is not UTF-8 text: {exc}", code="invalid-manifest", file=file
                ) from exc
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(
                f"Manifest is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}.",
                code="invalid-manifest",
                file=file,
                details={"line": exc.lineno, "column": exc.colno},
            ) from exc
    if not isinstance(data, dict):
        raise InputError(
            f"Manifest must be a JSON object, got {type(data).__name__}.", code="invalid-manifest", file=file
        )
    try:
        return Manifest.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = _field_path(first["loc"]) or None
        problems = [{"field": _field_path(e["loc"]), "message": e["msg"]} for e in exc.errors()]
        raise InputError(
            f"Manifest field {loc!r} is invalid: {first['msg']}.",
            code="invalid-manifest",
            file=file,
            field=loc,
            details={"errors": problems},
        ) from exc
