"""Assembly logic: importing uploads (in the import process pool), ownership, overrides."""

from __future__ import annotations

import logging
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from fastapi import Response
from sqlalchemy.orm import Session

from app.context import ServiceContext
from app.db.models import AssemblyRow
from app.importer import import_summary
from app.problems import ProblemError, ProblemItem, not_found
from app.schemas.assemblies import AssemblyOut, AssemblyPatch

log = logging.getLogger(__name__)


def safe_file_name(name: str | None) -> str:
    """The last path component of a client-supplied file name (never a path)."""
    raw = name or "upload.bin"
    base = PureWindowsPath(PurePosixPath(raw).name).name.strip()
    return base[:300] or "upload.bin"


def get_owned(s: Session, tenant_id: str, assembly_id: str, field: str | None = None) -> AssemblyRow:
    """The tenant's assembly; 404 for unknown ids and for other tenants' ids alike."""
    row = s.get(AssemblyRow, assembly_id)
    if row is None or row.tenant_id != tenant_id:
        raise not_found("assembly", assembly_id, field=field)
    return row


def to_out(row: AssemblyRow) -> AssemblyOut:
    summ = row.summary
    return AssemblyOut(
        id=row.id,
        name=row.name,
        file_name=row.file_name,
        file_sha256=row.file_sha256,
        file_bytes=row.file_bytes,
        base=summ["base"],
        targets=summ["targets"],
        unit_scale=summ["unit_scale"],
        up_axis=summ["up_axis"],
        notes=summ["notes"],
        parts=summ["parts"],
        subassemblies=summ.get("subassemblies"),
        manifest=row.manifest,
        overrides=row.overrides or {},
        created_at=row.created_at,
        updated_at=row.updated_at,
        external_id=row.external_id,
    )


def replay(
    ctx: ServiceContext, tenant_id: str, assembly_id: str, status: int, response: Response
) -> AssemblyOut:
    with ctx.sessions() as s:
        row = get_owned(s, tenant_id, assembly_id)
    response.status_code = status
    response.headers["Location"] = f"/v1/assemblies/{row.id}"
    return to_out(row)


def merge_overrides(current: dict[str, Any], patch: AssemblyPatch) -> dict[str, Any]:
    out = dict(current)
    if patch.labels is not None:
        labels = dict(out.get("labels") or {})
        for name, ov in patch.labels.items():
            if ov is None:
                labels.pop(name, None)
            else:
                labels[name] = ov.model_dump(mode="json", exclude_none=True)
        out["labels"] = labels
    if "base" in patch.model_fields_set:
        if patch.base is None:
            out.pop("base", None)
        else:
            out["base"] = patch.base
    if "targets" in patch.model_fields_set:
        if patch.targets is None:
            out.pop("targets", None)
        else:
            out["targets"] = list(patch.targets)
    return out


def run_import(
    ctx: ServiceContext,
    sha: str,
    file_name: str,
    manifest: dict[str, Any] | None,
    overrides: dict[str, Any],
    field_prefix: str | None = "manifest",
    blob: Path | None = None,
) -> dict[str, Any]:
    """Read the file in the import pool (the stored blob ``sha``, or ``blob``: a staged upload
    not yet in the store); the part summary, or a 4xx problem."""
    st = ctx.settings
    limits = (st.max_parts, st.max_faces, st.max_upload_bytes)
    blob_path = str(blob if blob is not None else ctx.store.path(sha))
    lane = "small" if Path(blob_path).stat().st_size <= st.import_small_bytes else "large"
    try:
        future = ctx.import_pool(lane).submit(
            import_summary, blob_path, file_name, manifest, overrides, limits
        )
        result = future.result(timeout=st.import_timeout_s)
    except FutureTimeout:
        ctx.reset_import_pool(lane, kill=True)  # the reader is ended, not left running
        log.warning("import of %s (%s) passed %.0f s: reader ended", file_name, sha, st.import_timeout_s)
        raise ProblemError(
            422,
            "import-timeout",
            f"Reading {file_name} took longer than {st.import_timeout_s:.0f} s.",
            [ProblemItem(field="file", file=file_name, code="import-timeout", message="too slow to read")],
        ) from None
    except BrokenProcessPool:
        # The reader process died (e.g. a native CAD library crashed on this file).
        ctx.reset_import_pool(lane)
        log.warning("import process died reading %s (%s)", file_name, sha)
        raise ProblemError(
            422,
            "unreadable-file",
            f"{file_name} could not be read (the CAD reader crashed on it).",
            [ProblemItem(field="file", file=file_name, code="unreadable-file", message="reader crashed")],
        ) from None
    if "error" in result:
        err = result["error"]
        fld = err.get("field")
        if field_prefix is not None:
            fld = f"{field_prefix}.{fld}" if fld else "file"
        status = 413 if err["code"] in {"file-too-large", "too-many-parts", "too-many-faces"} else 422
        raise ProblemError(
            status,
            err["code"],
            err["message"],
            [
                ProblemItem(
                    field=fld,
                    part=err.get("part"),
                    file=err.get("file"),
                    code=err["code"],
                    message=err["message"],
                )
            ],
        )
    summary: dict[str, Any] = result["summary"]
    return summary
