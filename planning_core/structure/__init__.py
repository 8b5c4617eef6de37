"""planning_core.structure: contact, blocking, connection and constraint relations (CCC graph).

Entry point :func:`analyze` (``Assembly -> StructureAnalysis``); :func:`summary` /
:func:`summary_text` report it, :func:`ccc_graph` builds the paper's CCC graph and
:func:`greedy_peel` is the reference removability check.
"""

from planning_core.structure.analyze import analyze, direction_name
from planning_core.structure.constraints import greedy_peel
from planning_core.structure.graph import CCCGraph, ccc_graph
from planning_core.structure.model import InterlockedUnit, StructureAnalysis, StuckPart
from planning_core.structure.options import StructureOptions
from planning_core.structure.summary import removable_now, summary, summary_text

__all__ = [
    "CCCGraph",
    "InterlockedUnit",
    "StructureAnalysis",
    "StructureOptions",
    "StuckPart",
    "analyze",
    "ccc_graph",
    "direction_name",
    "greedy_peel",
    "removable_now",
    "summary",
    "summary_text",
]
