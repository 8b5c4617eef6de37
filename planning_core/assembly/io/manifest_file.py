"""Read and validate the JSON manifest that may accompany a CAD file."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from planning_core.assembly.io.raw import SubManifest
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


def merge_sub_manifests(
    root: Manifest,
    root_file: str | None,
    subs: Sequence[SubManifest],
    names: Collection[str] | None = None,
) -> tuple[Manifest, list[str]]:
    """Fold the ``manifest.json`` files of sub-folders into the root manifest.

    A sub-folder manifest applies to its sub-tree: the part names it gives (``base``,
    ``targets``, ``labels``, ``tools``, ``placements``) are relative to its folder and are
    resolved to full part names (``Fans/manifest.json`` naming ``Left/Fan`` means
    ``Fans/Left/Fan``). ``subs`` come outermost first; for a part named by two manifests
    the outer one (the root first) wins and the other entry is noted, and so does an outer
    ``base``. ``units`` and ``up_axis`` hold for the whole assembly: the first manifest
    that sets one (root first) decides and a sub-manifest that sets a different value is
    an ``invalid-manifest`` :class:`InputError` naming both files. A sub-manifest's
    ``name`` is ignored (noted). When ``names`` is given, every resolved name must be one
    of them (``unknown-part``, naming the sub-manifest file and its relative name).

    Returns the merged manifest and the notes.
    """
    if not subs:
        return root, []
    notes: list[str] = []
    data: dict[str, Any] = root.model_dump(mode="json", exclude_unset=True)
    labels: dict[str, Any] = dict(data.get("labels") or {})
    tools: dict[str, Any] = dict(data.get("tools") or {})
    placements: dict[str, Any] = dict(data.get("placements") or {})
    targets: list[str] = list(data.get("targets") or [])
    root_name = root_file or "the root manifest"
    setter: dict[str, tuple[str, Any]] = {
        key: (root_name, getattr(root, key)) for key in ("units", "up_axis") if key in root.model_fields_set
    }
    for sub in subs:
        man = sub.manifest
        prefix = "/".join(sub.group) + "/"
        for key in ("units", "up_axis"):
            if key not in man.model_fields_set:
                continue
            value = getattr(man, key)
            if key not in setter:
                setter[key] = (sub.file, value)
                data[key] = value
                continue
            first_file, first = setter[key]
            same = _same_scale(first, value) if key == "units" else first == value
            if not same:
                raise InputError(
                    f"Manifest {sub.file} sets {key} {value!r} but {first_file} sets {first!r}; "
                    f"{key} must be the same for the whole assembly.",
                    code="invalid-manifest",
                    file=sub.file,
                    field=key,
                    details={"files": [first_file, sub.file], "values": [first, value]},
                )
        if man.name is not None:
            notes.append(f"manifest {sub.file}: 'name' ignored (only the root manifest names the assembly)")
        if names is not None:
            wanted: dict[str, str] = {}
            if man.base is not None:
                wanted[prefix + man.base] = "base"
            for n in man.targets:
                wanted.setdefault(prefix + n, "targets")
            for key, entries in (
                ("labels", man.labels),
                ("tools", man.tools),
                ("placements", man.placements),
            ):
                for n in entries:
                    wanted.setdefault(prefix + n, f"{key}.{n}")
            known = set(names)
            missing = [(n, f) for n, f in wanted.items() if n not in known]
            if missing:
                full, fld = missing[0]
                raise InputError(
                    f"Part {full[len(prefix) :]!r} named in {fld} of {sub.file} is not in its sub-folder "
                    f"(looked for {full!r}).",
                    code="unknown-part",
                    part=full,
                    field=fld,
                    file=sub.file,
                    details={"missing": [n for n, _ in missing]},
                )
        if man.base is not None:
            base = prefix + man.base
            if data.get("base") is None:
                data["base"] = base
            elif data["base"] != base:
                notes.append(
                    f"manifest {sub.file}: base {base!r} ignored, an outer manifest names {data['base']!r}"
                )
        targets.extend(prefix + n for n in man.targets)
        given: dict[str, Any]
        for key, merged, given in (
            (
                "labels",
                labels,
                {n: ov.model_dump(mode="json", exclude_unset=True) for n, ov in man.labels.items()},
            ),
            ("tools", tools, {n: t.value for n, t in man.tools.items()}),
            ("placements", placements, dict(man.placements)),
        ):
            for n, value in given.items():
                full = prefix + n
                if full in merged:
                    notes.append(
                        f"manifest {sub.file}: {key} of {full!r} ignored, an outer manifest sets them"
                    )
                else:
                    merged[full] = value
    data.update(labels=labels, tools=tools, placements=placements, targets=list(dict.fromkeys(targets)))
    merged_manifest = Manifest.model_validate(data)
    notes.append(f"manifests: {len(subs)} sub-folder manifest(s) merged ({', '.join(s.file for s in subs)})")
    return merged_manifest, notes


def _same_scale(a: object, b: object) -> bool:
    """Whether two ``units`` values mean the same scale (``"mm"`` equals ``0.001``)."""
    sa = Manifest(units=a).unit_scale()  # type: ignore[arg-type]
    sb = Manifest(units=b).unit_scale()  # type: ignore[arg-type]
    return sa is not None and sb is not None and math.isclose(sa, sb, rel_tol=1e-12)
