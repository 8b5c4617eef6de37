"""The paper's Fig. 3 example: names, labels and the geometry behind every CCC edge."""

from __future__ import annotations

import numpy as np
import pytest
from samples_checks import first_hits, overlap_volume, solid

from planning_core.assembly.model import FastenerType, PartKind, Tool
from planning_core.samples import fig3_example, fig3_product

NAMES = ["P1", "P2", "P3", "P4", "P5", "P6", "P7"]
SCREW_HOSTS = {"P1": {"P7", "P6"}, "P2": {"P7", "P6"}, "P3": {"P5", "P6"}, "P4": {"P5", "P6"}}


@pytest.fixture(scope="module")
def fig3():
    return fig3_example()


def part(a, name):
    return a.parts[a.index_of(name)]


def gap(a, n1, n2) -> float:
    """Smallest distance between two parts (m), 0 when touching."""
    return float(solid(part(a, n1).mesh).min_gap(solid(part(a, n2).mesh), 0.05))


def test_names_labels_and_base(fig3):
    assert fig3.names == NAMES
    assert [p.index for p in fig3.parts] == list(range(7))
    assert fig3.base == fig3.index_of("P6")
    for p in fig3.parts:
        assert p.label.source == "manifest" and p.label.reason == "generated"
        assert p.mesh.is_watertight and p.mesh.volume > 0
    for name in ("P1", "P2", "P3", "P4"):
        lab = part(fig3, name).label
        assert (lab.kind, lab.fastener_type, lab.tool) == (PartKind.FASTENER, FastenerType.SCREW, Tool.DRIVER)
    assert part(fig3, "P6").label.kind is PartKind.BASE
    assert part(fig3, "P5").label.kind is PartKind.REGULAR and part(fig3, "P7").label.kind is PartKind.REGULAR


def test_contacts_are_exactly_p6p5_and_p6p7(fig3):
    assert gap(fig3, "P5", "P6") < 1e-7
    assert gap(fig3, "P6", "P7") < 1e-7
    assert overlap_volume(part(fig3, "P5").mesh, part(fig3, "P6").mesh) < 1e-12
    assert overlap_volume(part(fig3, "P7").mesh, part(fig3, "P6").mesh) < 1e-12
    # P5 covers P7 and the heads of P1, P2 without touching them.
    assert gap(fig3, "P5", "P7") > 5e-3
    assert gap(fig3, "P5", "P1") > 3e-3 and gap(fig3, "P5", "P2") > 3e-3
    for s in ("P3", "P4"):
        for other in ("P1", "P2", "P7"):
            assert gap(fig3, s, other) > 5e-3


def test_each_screw_overlaps_exactly_its_plate_and_the_base(fig3):
    for screw, hosts in SCREW_HOSTS.items():
        s = part(fig3, screw).mesh
        touched = {n for n in NAMES if n != screw and overlap_volume(s, part(fig3, n).mesh) > 1e-11}
        assert touched == hosts, screw
        # The head is wider than the shank and rests on the plate it clamps.
        r = np.linalg.norm(np.asarray(s.vertices)[:, :2] - np.asarray(s.vertices)[:, :2].mean(axis=0), axis=1)
        assert r.max() > 1.5 * r[r > 0].min()


def test_p5_overlaps_p7_and_its_screws_in_plan_view(fig3):
    lo5, hi5 = part(fig3, "P5").bounds
    for name in ("P7", "P1", "P2"):
        lo, hi = part(fig3, name).bounds
        assert np.all(lo[:2] >= lo5[:2]) and np.all(hi[:2] <= hi5[:2]), name
        assert hi[2] < lo5[2]  # below P5


def test_blocking_behind_the_constraint_edges(fig3):
    others = {n: part(fig3, n).mesh for n in NAMES}

    def hits(name, d, verts_above=None):
        m = others[name]
        if verts_above is not None:  # cast from the head only (the shank starts inside its hosts)
            keep = np.asarray(m.vertices)[:, 2] >= verts_above - 1e-9
            m = m.submesh([np.flatnonzero(keep[m.faces].all(axis=1))], append=True)
        names = [n for n in NAMES if n != name]
        return {names[k] for k in first_hits(m, [others[n] for n in names], d)}

    # P1, P2: heads below P5 and inside the pocket walls of the base.
    for screw in ("P1", "P2"):
        head_z = part(fig3, screw).bounds[1][2] - 3e-3
        assert hits(screw, (0, 0, 1), head_z) == {"P5"}
        for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)):
            assert "P6" in hits(screw, d, head_z)
    # P7: in the pocket (base around and below), P5 and its screw heads above.
    assert {"P5", "P1", "P2"} <= hits("P7", (0, 0, 1))
    for d in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, -1)):
        assert hits("P7", d) - {"P1", "P2"} == {"P6"}
    # P5: only its own screws are in the way upward.
    assert hits("P5", (0, 0, 1)) == {"P3", "P4"}


def test_ground_truth_plan_removes_p5_before_what_it_covers():
    product = fig3_product()
    order = [product.assembly.names[i] for i, _ in product.removal_plan]
    assert sorted(order) == sorted(set(NAMES) - {"P6"})
    assert all(d == "+z" for _, d in product.removal_plan)
    for covered in ("P1", "P2", "P7"):
        assert order.index("P5") < order.index(covered)
    for screw, hosts in SCREW_HOSTS.items():
        plate = (hosts - {"P6"}).pop()
        assert order.index(screw) < order.index(plate)
