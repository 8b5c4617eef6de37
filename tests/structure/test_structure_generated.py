"""Structural analysis of a generated product against the generator's own ground truth."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning_core.samples import build_product
from planning_core.structure import StructureAnalysis, analyze, direction_name


def test_condenser_matches_generator_ground_truth(peel: Callable[[StructureAnalysis], int]) -> None:
    gp = build_product(74, 0, "condenser")
    asm = gp.assembly
    s = analyze(asm)
    for i, rec in enumerate(gp.records):
        if not asm.parts[i].is_fastener:
            continue
        linked = set(np.flatnonzero(s.connection[i] | s.connection[:, i]).tolist())
        assert {h for h in rec.hosts if not s.is_fastener[h]} <= linked, rec.name
        # A washer under a nut is tied to the bolt through the nut (nut -> bolt, nut -> washer).
        via = {int(g) for f in linked if s.is_fastener[f] for g in np.flatnonzero(s.connection[f])}
        assert {h for h in rec.hosts if s.is_fastener[h]} <= linked | via, rec.name
        if rec.axis is not None:
            assert direction_name(-s.fastener_axes[i]) == rec.axis, rec.name
    # The generator guarantees a complete straight-line disassembly.
    assert peel(s) == s.n - 1
    assert s.stuck == []
    # Its plan is consistent with our blocking: every step leaves along a free direction.
    present = np.ones(s.n, dtype=bool)
    names = [direction_name(d) for d in s.directions]
    for part, key in gp.removal_plan:
        d = names.index(key)
        others = present.copy()
        others[part] = False
        assert not (s.blocking[d, part] & others).any(), (asm.parts[part].name, key)
        present[part] = False
