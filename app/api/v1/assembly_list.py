"""``GET /v1/assemblies``: the tenant's assemblies, newest first (the UI's list).

The same contract as main's ``app/api/v1/assembly_lookup.py`` (issue 14: items are
``AssemblyOut``, ``limit`` / ``offset`` paging), so that on a merge that module replaces this
one and the UI keeps working (it adds the ``external_id`` filter)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from sqlalchemy import func, select

from app.api.v1.common import problems
from app.auth import Ctx, TenantId
from app.db.models import AssemblyRow
from app.problems import ProblemError, ProblemItem
from app.schemas.assembly_list import AssemblyPage
from app.services import assemblies as service

router = APIRouter(prefix="/assemblies", tags=["assemblies"])


@router.get("", response_model=AssemblyPage, responses=problems(), summary="List the tenant's assemblies")
def list_assemblies(
    ctx: Ctx,
    tenant: TenantId,
    limit: Annotated[int, Query(ge=1, le=1000)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> AssemblyPage:
    if limit > ctx.settings.page_size_max:
        raise ProblemError(
            422,
            "page-too-large",
            f"limit may be at most {ctx.settings.page_size_max}.",
            [ProblemItem(field="limit", code="page-too-large", message="too large")],
        )
    with ctx.sessions() as s:
        q = (
            select(AssemblyRow)
            .where(AssemblyRow.tenant_id == tenant)
            .order_by(AssemblyRow.created_at.desc(), AssemblyRow.id)
            .limit(limit)
            .offset(offset)
        )
        items = [service.to_out(r) for r in s.scalars(q)]
        total = s.scalar(select(func.count()).select_from(AssemblyRow).where(AssemblyRow.tenant_id == tenant))
    return AssemblyPage(items=items, total=int(total or 0), limit=limit, offset=offset)
