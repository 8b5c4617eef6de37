"""Setup codes: what an arm must have mounted to do a step (ours, issue 11).

The task objectives count a tool change between two consecutive steps of an arm whose
codes differ. By tool kind alone (gripper 0, suction 1, driver 2) a change of a driver's bit,
socket or extension is invisible, yet the motion level records it and the schedule spends a
tool-change task on it (on a product with M3, M4 and M5 screws about half of all changes).
Here every driver step gets the code of the fitting the motion level will try first on its
head (:func:`planning_core.cell.library.fitting_candidates`: the bit or socket made for that
head, the shortest extension), so the allocation counts changes as the schedule incurs them
and keeps screws of one bit on one arm. A step whose first fitting then collides uses
another one: the prediction is the common case, not a promise.

Codes: 0 gripper, 1 suction, 2 driver with no library (or a head that fits nothing), 3 + k
the k-th distinct (bit / socket, extension) of the product. The library is that of the first
driver of the first arm that has one with a library (the built-in cells give both arms the
same library).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planning_core.assembly.model import Tool
from planning_core.task.objectives import FIRST_FITTING_CODE, TOOL_CODES

if TYPE_CHECKING:
    from planning_core.assembly.model import Assembly
    from planning_core.cell.config import CellConfig, ToolConfig
    from planning_core.structure.model import StructureAnalysis

__all__ = ["FIRST_FITTING_CODE", "setup_codes"]


def _library_driver(cell: CellConfig) -> ToolConfig | None:
    for arm in range(len(cell.arms)):
        for tool in cell.tools_of_kind(arm, Tool.DRIVER):
            if tool.library is not None:
                return tool
    return None


def setup_codes(assembly: Assembly, structure: StructureAnalysis, cell: CellConfig) -> list[int]:
    """Setup code per part (see the module doc), indexed like ``assembly.parts``."""
    from planning_core.cell.library import fitting_candidates
    from planning_core.motion.stage import fastener_head

    codes = [TOOL_CODES[t] for t in structure.tools]
    driver = _library_driver(cell)
    if driver is None:
        return codes
    seen: dict[tuple[str, int, int | None], int] = {}
    for p in assembly.parts:
        axis = structure.fastener_axes[p.index]
        if structure.tools[p.index] is not Tool.DRIVER or not np.all(np.isfinite(axis)):
            continue
        head = fastener_head(np.asarray(p.mesh.vertices, dtype=float), axis)
        choice = fitting_candidates(driver, p.name, p.label.fastener_type, 2.0 * head.radius)
        if choice.fittings:
            f = choice.fittings[0]
            key = (f.kind, f.index, f.extension)
            codes[p.index] = FIRST_FITTING_CODE + seen.setdefault(key, len(seen))
    return codes
