"""Cell logic: the built-in cells, validation of user cells, ownership."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from pydantic import ValidationError
from sqlalchemy.orm import Session

from app.db.models import CellRow
from app.problems import ProblemError, ProblemItem, from_input_error, from_validation_error, not_found
from app.schemas.cells import CellOut
from planning_core.cell.config import CellConfig
from planning_core.errors import InputError

BUILTIN_CELLS = ("default", "default-no-stage", "paper", "paper-no-stage")  # planning_core.cell.defaults


@lru_cache(maxsize=len(BUILTIN_CELLS))
def _builtin_config(cell_id: str) -> dict[str, Any]:
    from planning_core.cell.defaults import builtin_cell

    cell: CellConfig = builtin_cell(cell_id)
    return cell.model_dump(mode="json")


def builtin_out(cell_id: str) -> CellOut:
    cfg = _builtin_config(cell_id)
    return CellOut(id=cell_id, name=str(cfg["name"]), builtin=True, config=cfg)


def row_out(row: CellRow) -> CellOut:
    return CellOut(id=row.id, name=row.name, builtin=False, config=row.config, created_at=row.created_at)


def validate_config(data: dict[str, Any]) -> dict[str, Any]:
    """Full validation (schema, references, built-in robots only); the normalised config."""
    from planning_core.cell import load_cell

    for i, arm in enumerate(data.get("arms") or []):
        urdf = arm.get("urdf", "builtin:") if isinstance(arm, dict) else "builtin:"
        if not str(urdf).startswith("builtin:"):
            # The service never opens server-side paths named by a client.
            raise ProblemError(
                422,
                "urdf-not-allowed",
                "Only built-in robot models ('builtin:...') can be used through the API.",
                [
                    ProblemItem(
                        field=f"arms.{i}.urdf", code="urdf-not-allowed", message="not a built-in model"
                    )
                ],
            )
    try:
        cell: CellConfig = load_cell(data)
    except InputError as err:
        raise from_input_error(err) from None
    except ValidationError as err:
        raise from_validation_error(err) from None
    return cell.model_dump(mode="json")


def resolve(s: Session, tenant_id: str, cell_id: str, field: str | None = None) -> tuple[str, dict[str, Any]]:
    """(cell id, config) of a built-in or of the tenant's own cell; 404 otherwise."""
    if cell_id in BUILTIN_CELLS:
        return cell_id, _builtin_config(cell_id)
    row = s.get(CellRow, cell_id)
    if row is None or row.tenant_id != tenant_id:
        raise not_found("cell", cell_id, field=field)
    return row.id, row.config
