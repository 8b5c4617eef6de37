"""Cell resources: a validated cell configuration (see planning_core.cell.config)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field


class CellOut(BaseModel):
    id: str = Field(
        description="a built-in cell ('default', 'default-no-stage', 'paper', 'paper-no-stage') "
        "or a cell_... id"
    )
    name: str
    builtin: bool
    config: dict[str, Any] = Field(description="the cell configuration (metres, radians, seconds)")
    created_at: datetime | None = None
