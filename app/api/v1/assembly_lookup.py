"""``GET /v1/assemblies``: the tenant's assemblies, newest first, filterable by the MES's
``external_id`` (issue 14). Its own module so the upload routes stay as they were."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from pydantic import BaseModel
from sqlalchemy import func, select

from app.api.v1.common import check_page_limit, problems
from app.auth import Ctx, TenantId
from app.db.models import AssemblyRow
from app.schemas.assemblies import AssemblyOut
from app.services import assemblies as service

router = APIRouter(prefix="/assemblies", tags=["assemblies"])


class AssemblyPage(BaseModel):
    items: list[AssemblyOut]
    total: int
    limit: int
    offset: int


@router.get("", response_model=AssemblyPage, responses=problems())
def list_assemblies(
    ctx: Ctx,
    tenant: TenantId,
    external_id: Annotated[
        str | None, Query(min_length=1, max_length=200, description="only the assembly with this reference")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> AssemblyPage:
    check_page_limit(limit, ctx.settings.page_size_max)
    where = [AssemblyRow.tenant_id == tenant]
    if external_id is not None:
        where.append(AssemblyRow.external_id == external_id)
    with ctx.sessions() as s:
        total = s.scalar(select(func.count()).select_from(AssemblyRow).where(*where))
        rows = s.scalars(
            select(AssemblyRow)
            .where(*where)
            .order_by(AssemblyRow.created_at.desc(), AssemblyRow.id)
            .limit(limit)
            .offset(offset)
        )
        items = [service.to_out(r) for r in rows]
    return AssemblyPage(items=items, total=int(total or 0), limit=limit, offset=offset)
