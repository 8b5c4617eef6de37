"""The contact-connection-constraint (CCC) graph of the paper's Section IV-B.

Nodes are part indices (attributes: name, kind, tool). Links carry a ``kind``:
``contact`` and ``connection`` are undirected relations (stored once per pair, in
``undirected``), ``constraint`` links are directed ``a -> b`` (a leaves before b).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from planning_core.structure.model import StructureAnalysis


@dataclass(frozen=True)
class CCCGraph:
    """``undirected``: contact/connection links; ``constraints``: directed constraint links."""

    undirected: nx.Graph
    constraints: nx.DiGraph

    def distance_from(self, base: int) -> dict[int, int]:
        """Shortest-path hop counts from ``base`` over contact and connection links."""
        return dict(nx.single_source_shortest_path_length(self.undirected, base))


def ccc_graph(analysis: StructureAnalysis) -> CCCGraph:
    """Build the CCC graph from the relation matrices of ``analysis``."""
    und = nx.Graph()
    dig = nx.DiGraph()
    for i in range(analysis.n):
        attrs = {
            "name": analysis.part_names[i],
            "kind": analysis.kinds[i].value,
            "tool": analysis.tools[i].value,
        }
        und.add_node(i, **attrs)
        dig.add_node(i, **attrs)
    for i, j in zip(*np.nonzero(np.triu(analysis.contact, 1)), strict=True):
        und.add_edge(int(i), int(j), contact=True)
    for f, p in zip(*np.nonzero(analysis.connection), strict=True):
        a, b = int(f), int(p)
        if und.has_edge(a, b):
            und.edges[a, b]["connection"] = True
        else:
            und.add_edge(a, b, connection=True)
    for a, b in analysis.constraint_edges:
        dig.add_edge(a, b, kind="constraint")
    return CCCGraph(und, dig)
