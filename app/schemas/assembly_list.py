"""The assembly list (``GET /v1/assemblies``), newest first."""

from __future__ import annotations

from pydantic import BaseModel

from app.schemas.assemblies import AssemblyOut


class AssemblyPage(BaseModel):
    items: list[AssemblyOut]
    total: int
    limit: int
    offset: int
