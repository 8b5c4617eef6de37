"""The contact stage's triangle clipping is conservative: it never drops a triangle that
could be within the tolerance of the other part (so contacts equal whole-mesh fcl)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import load_assembly
from planning_core.parallel import can_fork
from planning_core.structure.contact import _near_cells


def _boxes(rng: np.random.Generator, m: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    lo = rng.random((3, m))
    return lo, lo + rng.random((3, m)) * size


def test_near_cells_keeps_every_box_within_tol_of_the_other_side() -> None:
    rng = np.random.default_rng(3)
    for trial in range(30):
        tol = 10.0 ** rng.uniform(-4, -1)
        a_lo, a_hi = _boxes(rng, 400, 0.05)
        b_lo, b_hi = _boxes(rng, 300, 0.02 if trial % 2 else 0.3)
        keep = _near_cells(a_lo, a_hi, b_lo, b_hi, tol)
        # brute force: boxes of a meeting a box of b grown by tol
        meet = np.all(
            (a_lo[:, :, None] <= b_hi[:, None, :] + tol) & (a_hi[:, :, None] >= b_lo[:, None, :] - tol),
            axis=0,
        ).any(axis=1)
        assert not np.any(meet & ~keep)
        assert keep.sum() < len(keep) or meet.all()  # and it does drop far ones


def test_near_cells_flat_and_disjoint_regions() -> None:
    a_lo = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    a_hi = np.array([[0.5, 1.5], [1.0, 1.0], [0.0, 0.0]])  # flat in z
    b_lo = np.array([[0.6], [0.0], [0.0]])
    b_hi = np.array([[0.7], [1.0], [0.0]])
    assert _near_cells(a_lo, a_hi, b_lo, b_hi, 0.2).tolist() == [True, False]
    assert _near_cells(a_lo, a_hi, b_lo + 5.0, b_hi + 5.0, 0.2).tolist() == [False, False]


@pytest.mark.skipif(not can_fork(), reason="no fork start method on this platform")
def test_contacts_in_two_processes_equal_those_in_one(real_assemblies: Path) -> None:
    """Controller_Box (real CAD: screws inside their hosts, 81 contacts): the pairs' fcl tests
    in worker processes give the contact, overlap and distance matrices of the serial run."""
    from planning_core.structure.analyze import analyze

    asm = load_assembly(real_assemblies / "cr10" / "Controller_Box")
    one, two = analyze(asm, processes=1), analyze(asm, processes=2)
    assert one.contact.sum() // 2 > 50
    assert np.array_equal(one.contact, two.contact)
    assert np.array_equal(one.blocking, two.blocking)
    assert np.array_equal(one.connection, two.connection)
    assert one.constraint_edges == two.constraint_edges
