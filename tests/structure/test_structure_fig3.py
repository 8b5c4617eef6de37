"""The paper's Fig. 3 example (P1-P7, built by planning_core.samples) gives exactly its edges."""

from __future__ import annotations

import numpy as np
import pytest

from planning_core.samples import fig3_example
from planning_core.structure import StructureAnalysis, analyze, ccc_graph


@pytest.fixture(scope="module")
def fig3() -> StructureAnalysis:
    return analyze(fig3_example())


def named(s: StructureAnalysis, pairs) -> set[tuple[str, str]]:
    return {(s.part_names[int(a)], s.part_names[int(b)]) for a, b in pairs}


def test_fig3_connections_are_exactly_the_papers(fig3: StructureAnalysis) -> None:
    got = named(fig3, zip(*np.nonzero(fig3.connection), strict=True))
    want = {
        ("P1", "P7"), ("P1", "P6"), ("P2", "P7"), ("P2", "P6"),
        ("P3", "P5"), ("P3", "P6"), ("P4", "P5"), ("P4", "P6"),
    }  # fmt: skip
    assert got == want


def test_fig3_contacts_between_regular_parts(fig3: StructureAnalysis) -> None:
    got = named(fig3, zip(*np.nonzero(np.triu(fig3.contact, 1)), strict=True))
    regular = {(a, b) for a, b in got if a in ("P5", "P6", "P7") and b in ("P5", "P6", "P7")}
    assert regular == {("P5", "P6"), ("P6", "P7")}
    # Every screw touches what it fastens.
    for f, p in zip(*np.nonzero(fig3.connection), strict=True):
        assert fig3.contact[f, p]


def test_fig3_constraint_edges_are_the_papers_plus_fastener_edges(fig3: StructureAnalysis) -> None:
    got = named(fig3, fig3.constraint_edges)
    fastener_edges = named(fig3, zip(*np.nonzero(fig3.connection), strict=True))
    assert got - fastener_edges == {("P5", "P1"), ("P5", "P2"), ("P5", "P7")}
    assert fastener_edges <= got


def test_fig3_screws_point_down_and_only_p3_p4_leave_first(fig3: StructureAnalysis) -> None:
    for name in ("P1", "P2", "P3", "P4"):
        i = fig3.part_names.index(name)
        assert np.allclose(fig3.fastener_axes[i], [0, 0, -1], atol=1e-3)
    up = next(d for d in range(len(fig3.directions)) if fig3.directions[d, 2] > 0.99)
    free_now = {fig3.part_names[i] for i in range(fig3.n) if fig3.free_directions(i) and i != fig3.base}
    assert free_now == {"P3", "P4"}
    assert all(up in fig3.free_directions(fig3.part_names.index(p)) for p in ("P3", "P4"))
    assert fig3.stuck == []
    g = ccc_graph(fig3)
    assert g.constraints.has_edge(fig3.part_names.index("P5"), fig3.part_names.index("P7"))
