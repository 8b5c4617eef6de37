"""Setup codes (planning_core.task.setups): a driver's bit change counts as a tool change."""

from __future__ import annotations

import numpy as np

from planning_core.assembly.model import Tool
from planning_core.cell import default_cell
from planning_core.cell.library import fitting_candidates
from planning_core.motion.stage import fastener_head
from planning_core.samples import condenser_unit
from planning_core.structure import analyze
from planning_core.task.objectives import TOOL_CODES, TaskContext, greedy_scored, raw_counts
from planning_core.task.setups import FIRST_FITTING_CODE, setup_codes


def test_codes_follow_kind_and_the_first_fitting() -> None:
    asm = condenser_unit()
    s = analyze(asm)
    cell = default_cell()
    codes = setup_codes(asm, s, cell)
    driver = cell.tools_of_kind(0, Tool.DRIVER)[0]
    by_fitting: dict[tuple[str, int, int | None], set[int]] = {}
    for p in asm.parts:
        tool = s.tools[p.index]
        if tool is not Tool.DRIVER:
            assert codes[p.index] == TOOL_CODES[tool], p.name
            continue
        head = fastener_head(np.asarray(p.mesh.vertices, dtype=float), s.fastener_axes[p.index])
        f = fitting_candidates(driver, p.name, p.label.fastener_type, 2 * head.radius).fittings[0]
        by_fitting.setdefault((f.kind, f.index, f.extension), set()).add(codes[p.index])
    # one code per fitting, a different one for each: the product has several screw sizes
    assert all(len(c) == 1 for c in by_fitting.values())
    assert len({next(iter(c)) for c in by_fitting.values()}) == len(by_fitting) >= 2
    assert min(next(iter(c)) for c in by_fitting.values()) >= FIRST_FITTING_CODE


def _ctx(codes: list[int]) -> TaskContext:
    n = len(codes)
    return TaskContext.build(
        range(n),
        [Tool.DRIVER] * n,
        np.zeros((n, 3)) + np.arange(n)[:, None] * 0.01,
        n_arms=2,
        initial_tools=[Tool.DRIVER, Tool.DRIVER],
        setups=codes,
    )


def test_a_bit_change_is_counted_and_avoided_by_the_greedy_allocation() -> None:
    ph1, ph2 = FIRST_FITTING_CODE, FIRST_FITTING_CODE + 1
    ctx = _ctx([ph1, ph2, ph1, ph2])
    one_arm = np.zeros(4, dtype=np.int64)
    assert raw_counts(ctx, one_arm)[1] == 1 + 3  # the first bit mounted, then three swaps
    arms, (_, changes, _), _ = greedy_scored(ctx)
    # each bit stays on one arm: two first mounts, no swap
    assert changes == 2
    assert len({int(a) for a, c in zip(arms, ctx.tools, strict=True) if c == ph1}) == 1
    kinds_only = TaskContext.build(range(4), [Tool.DRIVER] * 4, ctx.centroids, n_arms=2)
    assert raw_counts(kinds_only, one_arm)[1] == 0  # by kind alone the swaps are invisible
