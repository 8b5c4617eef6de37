"""The assembly list (``GET /v1/assemblies``): one line per assembly, newest first."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, Field


class AssemblyBrief(BaseModel):
    id: str
    name: str
    file_name: str
    parts: int = Field(description="parts as imported")
    base: str
    targets: list[str]
    created_at: datetime
    updated_at: datetime


class AssemblyPage(BaseModel):
    items: list[AssemblyBrief]
    total: int
    limit: int
    offset: int
