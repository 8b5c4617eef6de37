"""``/v1/assemblies``: upload a CAD assembly (multipart), read it, patch labels/base/targets."""

from __future__ import annotations

import json
import logging
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Header, Response, UploadFile
from pydantic import ValidationError
from sqlalchemy.exc import IntegrityError

from app import idempotency
from app.api.v1.common import problems
from app.auth import Ctx, TenantId
from app.db.models import AssemblyRow, new_id, utcnow
from app.limits import too_large
from app.problems import ProblemError, ProblemItem, from_validation_error
from app.schemas.assemblies import AssemblyOut, AssemblyPatch
from app.services import assemblies as service
from app.services import work_orders
from app.storage import Staged, TooLarge
from planning_core.assembly.manifest import Manifest

log = logging.getLogger(__name__)
router = APIRouter(prefix="/assemblies", tags=["assemblies"])
ENDPOINT = "POST /v1/assemblies"


def _parse_manifest(ctx: Ctx, text: str | None) -> dict[str, Any] | None:
    if text is None or not text.strip():
        return None
    if len(text.encode()) > ctx.settings.max_manifest_bytes:
        raise ProblemError(
            413,
            "manifest-too-large",
            f"The manifest is larger than {ctx.settings.max_manifest_bytes} bytes.",
            [ProblemItem(field="manifest", code="manifest-too-large", message="too large")],
        )
    try:
        data = json.loads(text)
    except RecursionError:
        raise ProblemError(
            422,
            "invalid-manifest",
            "The manifest is nested too deeply to read.",
            [ProblemItem(field="manifest", code="too-deep", message="nested too deeply")],
        ) from None
    except json.JSONDecodeError as err:
        raise ProblemError(
            422,
            "invalid-manifest",
            f"The manifest is not valid JSON: {err.msg} (line {err.lineno}, column {err.colno}).",
            [ProblemItem(field="manifest", code="invalid-json", message=err.msg)],
        ) from None
    if not isinstance(data, dict):
        raise ProblemError(
            422,
            "invalid-manifest",
            "The manifest must be a JSON object.",
            [ProblemItem(field="manifest", code="invalid-manifest", message="not an object")],
        )
    try:
        Manifest.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(err, field_prefix="manifest") from None
    return data


@router.post(
    "",
    status_code=201,
    response_model=AssemblyOut,
    responses=problems(409, 413),
    summary="Upload an assembly (CAD file or ZIP of per-part files, optional manifest JSON)",
)
def create_assembly(
    ctx: Ctx,
    tenant: TenantId,
    response: Response,
    file: Annotated[
        UploadFile, File(description="STEP/STP, GLB/glTF, OBJ, or a ZIP of per-part STL/OBJ/PLY")
    ],
    manifest: Annotated[
        str | None, Form(description="manifest JSON (units, up_axis, base, labels, ...)")
    ] = None,
    name: Annotated[str | None, Form(max_length=300, description="display name; default: file name")] = None,
    flat: Annotated[
        bool, Form(description="ZIP of per-part files: read only its top level (sub-folders are skipped)")
    ] = False,
    external_id: Annotated[
        str | None,
        Form(
            min_length=1,
            max_length=200,
            pattern=r"^[!-~]([ -~]*[!-~])?$",
            description="the MES's reference of this product (unique per tenant: 409 naming the "
            "assembly that has it)",
        ),
    ] = None,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key")] = None,
) -> AssemblyOut:
    key = idempotency.check_key(idempotency_key)
    manifest_data = _parse_manifest(ctx, manifest)
    if key is None:  # a replay answers as the first request did, so only a new upload is refused
        with ctx.sessions() as s:
            work_orders.check_assembly_free(s, tenant, external_id)
    file_name = service.safe_file_name(file.filename)
    try:
        staged = ctx.store.stage_fileobj(file.file, ctx.settings.max_upload_bytes)
    except TooLarge:
        raise too_large(ctx.settings.max_upload_bytes) from None
    try:
        return _create_from_staged(
            ctx, tenant, response, staged, file_name, manifest_data, name, flat, key, external_id
        )
    finally:
        ctx.store.discard(staged)  # committed uploads were moved into the store; the rest goes


def _create_from_staged(
    ctx: Ctx,
    tenant: str,
    response: Response,
    staged: Staged,
    file_name: str,
    manifest_data: dict[str, Any] | None,
    name: str | None,
    flat: bool,
    key: str | None,
    external_id: str | None = None,
) -> AssemblyOut:
    """Validate (import) a staged upload; store it and its row only when it is accepted."""
    sha, size = staged.sha256, staged.size
    body: dict[str, Any] = {"file": sha, "file_name": file_name, "manifest": manifest_data, "name": name}
    if flat:  # only when set: digests of earlier requests stay valid
        body["flat"] = True
    if external_id is not None:
        body["external_id"] = external_id
    digest = idempotency.body_hash(body)
    if key is not None:
        with ctx.sessions() as s:
            rec = idempotency.lookup(s, tenant, ENDPOINT, key, digest)
            if rec is not None:
                return service.replay(ctx, tenant, rec.resource_id, rec.status_code, response)
            work_orders.check_assembly_free(s, tenant, external_id)

    overrides: dict[str, Any] = {"flat": True} if flat else {}
    summary = service.run_import(ctx, sha, file_name, manifest_data, overrides, blob=staged.path)
    ctx.store.commit(staged)
    row = AssemblyRow(
        id=new_id("asm"),
        tenant_id=tenant,
        name=name or summary["name"] or file_name,
        file_name=file_name,
        file_sha256=sha,
        file_bytes=size,
        manifest=manifest_data,
        overrides=overrides,
        summary=summary,
        external_id=external_id,
    )
    try:
        rec = idempotency.insert_once(ctx.sessions, row, tenant, ENDPOINT, key, digest, 201)
    except IntegrityError:  # another upload took the external_id meanwhile
        with ctx.sessions() as s:
            work_orders.check_assembly_free(s, tenant, external_id)
        raise
    if rec is not None:  # a concurrent request with the same Idempotency-Key won
        return service.replay(ctx, tenant, rec.resource_id, rec.status_code, response)
    response.headers["Location"] = f"/v1/assemblies/{row.id}"
    log.info("assembly %s stored for tenant %s (%d parts)", row.id, tenant, len(summary["parts"]))
    return service.to_out(row)


@router.get("/{assembly_id}", response_model=AssemblyOut, responses=problems(404))
def get_assembly(ctx: Ctx, tenant: TenantId, assembly_id: str) -> AssemblyOut:
    with ctx.sessions() as s:
        row = service.get_owned(s, tenant, assembly_id)
        return service.to_out(row)


@router.patch(
    "/{assembly_id}",
    response_model=AssemblyOut,
    responses=problems(404),
    summary="Override part labels, the base part or the target parts",
)
def patch_assembly(ctx: Ctx, tenant: TenantId, assembly_id: str, body: AssemblyPatch) -> AssemblyOut:
    with ctx.sessions() as s:
        row = service.get_owned(s, tenant, assembly_id)
        overrides = service.merge_overrides(row.overrides or {}, body)
        sha, file_name, manifest_data = row.file_sha256, row.file_name, row.manifest
    summary = service.run_import(ctx, sha, file_name, manifest_data, overrides, field_prefix=None)
    with ctx.sessions() as s, s.begin():
        row = service.get_owned(s, tenant, assembly_id)
        row.overrides = overrides
        row.summary = summary
        row.updated_at = utcnow()
    return service.to_out(row)
