"""``/v1/cells``: cell configurations (two built-ins plus the tenant's own)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Response

from app import idempotency
from app.api.v1.common import problems
from app.auth import Ctx, TenantId
from app.db.models import CellRow, new_id
from app.schemas.cells import CellOut
from app.services import cells as service
from planning_core.cell.config import CellConfig

router = APIRouter(prefix="/cells", tags=["cells"])
ENDPOINT = "POST /v1/cells"


def _replay(ctx: Ctx, tenant: str, cell_id: str, status: int, response: Response) -> CellOut:
    with ctx.sessions() as s:
        service.resolve(s, tenant, cell_id)  # 404 unless it is the tenant's
        row = s.get(CellRow, cell_id)
        assert row is not None
        response.status_code = status
        response.headers["Location"] = f"/v1/cells/{row.id}"
        return service.row_out(row)


@router.post("", status_code=201, response_model=CellOut, responses=problems(413))
def create_cell(
    ctx: Ctx,
    tenant: TenantId,
    response: Response,
    body: CellConfig,
    idempotency_key: Annotated[str | None, Header(alias="Idempotency-Key")] = None,
) -> CellOut:
    key = idempotency.check_key(idempotency_key)
    data = body.model_dump(mode="json")
    digest = idempotency.body_hash(data)
    if key is not None:
        with ctx.sessions() as s:
            rec = idempotency.lookup(s, tenant, ENDPOINT, key, digest)
        if rec is not None:
            return _replay(ctx, tenant, rec.resource_id, rec.status_code, response)
    config = service.validate_config(data)
    row = CellRow(id=new_id("cell"), tenant_id=tenant, name=body.name, config=config)
    rec = idempotency.insert_once(ctx.sessions, row, tenant, ENDPOINT, key, digest, 201)
    if rec is not None:  # a concurrent request with the same Idempotency-Key won
        return _replay(ctx, tenant, rec.resource_id, rec.status_code, response)
    response.headers["Location"] = f"/v1/cells/{row.id}"
    return service.row_out(row)


@router.get("/{cell_id}", response_model=CellOut, responses=problems(404))
def get_cell(ctx: Ctx, tenant: TenantId, cell_id: str) -> CellOut:
    if cell_id in service.BUILTIN_CELLS:
        return service.builtin_out(cell_id)
    with ctx.sessions() as s:
        service.resolve(s, tenant, cell_id)
        row = s.get(CellRow, cell_id)
        assert row is not None
        return service.row_out(row)
