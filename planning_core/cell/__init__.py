"""planning_core.cell: the disassembly cell -- configuration, default cells, arm kinematics and collision.

Typical use::

    from planning_core.cell import Cell, default_cell, load_cell, product_on_stage

    config = default_cell()                 # or load_cell("my_cell.yaml"); both validate the schema
    config = product_on_stage(config, assembly.bounds)   # CAD products are not centred on import
    cell = Cell.build(config)               # loads URDFs (cached), validates geometry, InputError
    arm = cell.arms[0]
    T = arm.fk(arm.home_q)                  # 4x4 flange pose, cell frame
    q = arm.ik(T, seed=arm.home_q)          # closest solution to the seed, or None
    qs = arm.ik_all(T)                      # every branch, closest first

Frames: cell frame origin on the rotary-stage axis at the stage top, +z up; metres, radians, s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from planning_core.lazy import lazy_names

if TYPE_CHECKING:
    from planning_core.cell.config import CellConfig
    from planning_core.cell.defaults import default_cell, paper_cell
    from planning_core.cell.load import dump_cell, load_cell
    from planning_core.cell.placement import product_on_stage
    from planning_core.cell.runtime import ArmModel, Cell
    from planning_core.cell.validate import validate_cell

# Each name is imported from its module on first use (planning_core.lazy).
_WHERE: dict[str, str] = {
    "CellConfig": "planning_core.cell.config",
    "default_cell": "planning_core.cell.defaults",
    "paper_cell": "planning_core.cell.defaults",
    "dump_cell": "planning_core.cell.load",
    "load_cell": "planning_core.cell.load",
    "product_on_stage": "planning_core.cell.placement",
    "ArmModel": "planning_core.cell.runtime",
    "Cell": "planning_core.cell.runtime",
    "validate_cell": "planning_core.cell.validate",
}


__getattr__ = lazy_names(__name__, _WHERE)

__all__ = [
    "ArmModel",
    "Cell",
    "CellConfig",
    "default_cell",
    "dump_cell",
    "load_cell",
    "paper_cell",
    "product_on_stage",
    "validate_cell",
]
