"""Read a cell configuration from JSON / YAML (file, text or an already parsed dict).

Every problem becomes an :class:`planning_core.errors.InputError` whose ``field`` is the
dotted path of the offending entry (``arms.1.tools.0``), so the CLI and the REST service can
point at it. Relative URDF paths in a file are resolved against the file's folder.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from planning_core.cell.config import CellConfig
from planning_core.errors import InputError

_SUFFIXES = {".json", ".yaml", ".yml"}


def _parse_text(text: str, file: str | None) -> Any:
    try:
        return yaml.safe_load(text)  # YAML is a superset of JSON
    except yaml.YAMLError as exc:
        raise InputError(
            f"cell configuration is neither valid JSON nor YAML: {exc}", code="bad-cell", file=file
        ) from exc


def _reference_field(data: Any) -> str | None:
    """Dotted path of the first dangling tool reference (the model-level check has no location)."""
    if not isinstance(data, dict):
        return None
    tools = data.get("tools")
    names = {t.get("name") for t in tools if isinstance(t, dict)} if isinstance(tools, list) else set()
    arms = data.get("arms")
    if not isinstance(arms, list):
        return None
    for i, arm in enumerate(arms):
        if not isinstance(arm, dict):
            continue
        arm_tools = arm.get("tools")
        if isinstance(arm_tools, list):
            for j, t in enumerate(arm_tools):
                if t not in names:
                    return f"arms.{i}.tools.{j}"
        init = arm.get("initial_tool")
        if init is not None and (not isinstance(arm_tools, list) or init not in arm_tools):
            return f"arms.{i}.initial_tool"
    return None


def _wrap_validation(exc: ValidationError, data: Any, file: str | None) -> InputError:
    errs = exc.errors()
    first = errs[0]
    loc = ".".join(str(p) for p in first.get("loc", ()))
    msg = str(first.get("msg", "invalid value"))
    if not loc:
        if "tool names must be unique" in msg:
            loc = "tools"
        elif "arm names must be unique" in msg:
            loc = "arms"
        else:
            loc = _reference_field(data) or ""
    details = {
        "errors": [
            {"field": ".".join(str(p) for p in e.get("loc", ())), "message": e.get("msg")} for e in errs
        ]
    }
    where = f" at {loc!r}" if loc else ""
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    code = "unknown-tool" if "unknown tool" in msg else "bad-cell"
    return InputError(
        f"invalid cell configuration{where}: {msg}{more}",
        code=code,
        file=file,
        field=loc or None,
        details=details,
    )


def _exists(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):  # e.g. a one-line JSON text too long for a file name
        return False


def load_cell(src: Path | str | dict[str, Any]) -> CellConfig:
    """Parse and validate (schema level) a cell configuration.

    ``src`` is a path to a ``.json`` / ``.yaml`` / ``.yml`` file, JSON/YAML text, or a dict.
    Geometry checks (reachability, bases clear of the stage) are ``validate_cell``'s job.
    """
    file: str | None = None
    base_dir: Path | None = None
    if isinstance(src, dict):
        data: Any = src
    else:
        text: str
        as_path = Path(src) if isinstance(src, Path) or "\n" not in src else None
        if as_path is not None and (
            isinstance(src, Path) or as_path.suffix.lower() in _SUFFIXES or _exists(as_path)
        ):
            file = str(as_path)
            if not as_path.is_file():
                raise InputError(f"cell file {file!r} does not exist", code="missing-file", file=file)
            try:
                text = as_path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise InputError(
                    f"cannot read cell file {file!r}: {exc}", code="bad-cell", file=file
                ) from exc
            base_dir = as_path.resolve().parent
        else:
            text = str(src)
        data = _parse_text(text, file)
    if not isinstance(data, dict):
        raise InputError(
            "a cell configuration must be a mapping at the top level", code="bad-cell", file=file
        )
    if base_dir is not None:
        data = _absolutise_urdfs(data, base_dir)
    try:
        return CellConfig.model_validate(data)
    except ValidationError as exc:
        raise _wrap_validation(exc, data, file) from None


def _absolutise_urdfs(data: dict[str, Any], base_dir: Path) -> dict[str, Any]:
    arms = data.get("arms")
    if not isinstance(arms, list):
        return data
    out = dict(data)
    new_arms = []
    for arm in arms:
        if isinstance(arm, dict) and isinstance(arm.get("urdf"), str):
            u = arm["urdf"]
            if not u.startswith("builtin:") and not Path(u).expanduser().is_absolute():
                arm = {**arm, "urdf": str(base_dir / u)}
        new_arms.append(arm)
    out["arms"] = new_arms
    return out


def dump_cell(config: CellConfig) -> str:
    """JSON text of a cell configuration (round-trips through :func:`load_cell`)."""
    return json.dumps(config.model_dump(mode="json"), indent=2)
