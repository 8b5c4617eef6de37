"""The fast parallel-S3 check (issue 12) against the reference, call by call.

``sweeps_collide`` takes its candidate pairs from the pairs of samples whose time windows
meet and decides most of them by oriented boxes; ``_sweeps_collide_reference`` (the code as
first written) asks a k-d tree for the sphere pairs and fcl for every one of them. Both must
return the same verdict (True / False / None) and the same count of narrow-phase checks, the
schedule level's budget and statistic, for every input: here the sweeps of two planned motion
plans (the demo product's and a generated product's) at many offsets and budgets, and
synthetic sweeps built to hit the edge cases (sphere distances exactly at the radius sum,
time windows out of order, unknown extents, random boxes in contact and apart).
"""

from __future__ import annotations

import itertools
from collections import Counter

import fcl
import numpy as np
import pytest
from motion_fixtures import PX, PZ, demo_product

from planning_core.cell import Cell, default_cell
from planning_core.collision import LocalBox
from planning_core.motion import MotionOptions, plan_motions
from planning_core.motion import concurrency as conc
from planning_core.motion.concurrency import BodyBoxes, Sweep, SweepCache, sweeps_collide
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.samples import generate_product
from planning_core.sequence.result import RemovalStep
from planning_core.task.model import Allocation, TaskObjectives

reference = conc._sweeps_collide_reference
Outcome = tuple[bool | None, int]

ORDER = [("screw_a", PZ), ("screw_b", PZ), ("cover", PZ), ("knob", PZ), ("slider", PX)]


def _demo_sweeps(stage_cell: Cell) -> tuple[SweepCache, list[int]]:
    asm, s = demo_product()
    steps = [RemovalStep(asm.index_of(n), d) for n, d in ORDER]
    alloc = Allocation(
        arms=[0, 1, 0, 0, 1],
        tools=[s.tools[st.part] for st in steps],
        objectives=TaskObjectives(0, 0, 0),
        tool_changes=0,
    )
    motion = plan_motions(asm, s, steps, alloc, stage_cell, MotionOptions(seed=3))
    tasks = [k for k, t in enumerate(motion.tasks) if t.planned]
    return SweepCache(asm, s, motion, stage_cell, MotionOptions(seed=3)), tasks


def _generated_sweeps() -> tuple[SweepCache, list[int]]:
    o = PlanOptions(seed=0)
    o.sequence.population, o.sequence.generations = 24, 12
    o.task.population, o.task.generations = 16, 10
    o.motion.rrt_time_s = 0.3
    p = plan(generate_product(40, seed=3), default_cell(), o, stop_after="motion")
    assert p.status == "succeeded" and p.motion is not None and p.structure is not None
    tasks = [k for k, t in enumerate(p.motion.tasks) if t.planned]
    return SweepCache(p.assembly, p.structure, p.motion, p.cell_runtime, MotionOptions(seed=0)), tasks


@pytest.fixture(scope="module", params=["demo", "generated-40"])
def sweeps(request: pytest.FixtureRequest, stage_cell: Cell) -> tuple[SweepCache, list[int]]:
    return _demo_sweeps(stage_cell) if request.param == "demo" else _generated_sweeps()


def _compare(a: Sweep, b: Sweep, offset: float | None, budget: int = 50_000) -> Outcome:
    want = reference(a, b, offset, budget)
    got = sweeps_collide(a, b, offset, budget)
    assert got == want, (a.step, b.step, offset, budget, got, want)
    return want


def test_same_verdicts_and_counts_on_planned_sweeps(sweeps: tuple[SweepCache, list[int]]) -> None:
    """Pairs of tasks (cross-arm as the scheduler asks, same-arm too: they overlap in space
    more), offsets across the whole range, then budgets just below, at and above the
    reference's count: every outcome equal; colliding, free and undecided ones all seen."""
    cache, tasks = sweeps
    rng = np.random.default_rng(5)
    pairs = [(a, b) for a, b in itertools.permutations(tasks, 2) if abs(a - b) <= 3]
    picked = [pairs[k] for k in sorted(rng.choice(len(pairs), size=min(len(pairs), 10), replace=False))]
    seen: Counter[bool | None] = Counter()
    for a, b in picked:
        sa, sb = cache[a], cache[b]
        for offset in np.linspace(-sb.duration_s - 0.5, sa.duration_s + 0.5, 6):
            hit, calls = _compare(sa, sb, float(offset))
            seen[hit] += 1
            # budgets just below and at the count, and one at random (the reference stops at
            # the budget, so these are cheap)
            for budget in {calls - 1, calls, int(rng.integers(0, calls + 1))}:
                seen[_compare(sa, sb, float(offset), max(budget, 0))[0]] += 1
    a, b = picked[0]
    seen[_compare(cache[a], cache[b], None)[0]] += 1  # any offset: the k-d tree path
    assert seen[True] > 0 and seen[False] > 0 and seen[None] > 0, seen


def test_the_k_d_tree_path_gives_the_same_pairs(
    sweeps: tuple[SweepCache, list[int]], monkeypatch: pytest.MonkeyPatch
) -> None:
    """With every check on the k-d tree's candidates (as above ``MAX_TIME_PAIRS``)."""
    cache, tasks = sweeps
    monkeypatch.setattr(conc, "MAX_TIME_PAIRS", -1)
    for a, b in list(itertools.pairwise(tasks))[:6]:
        for offset in np.linspace(-cache[b].duration_s, cache[a].duration_s, 4):
            _compare(cache[a], cache[b], float(offset))


def _synthetic(
    rng: np.random.Generator, n: int, centres: np.ndarray, half: float, t_lo: np.ndarray, t_hi: np.ndarray
) -> Sweep:
    """A sweep of boxes (half extent ``half``, random orientations) with sphere centres at
    ``centres`` (B, N, 3); radii the boxes' bounding spheres."""
    bodies = len(centres)
    poses = []
    for k in range(bodies):
        P = np.tile(np.eye(4), (n, 1, 1))
        q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
        P[:, :3, :3] = q
        P[:, :3, 3] = centres[k]
        poses.append(P)
    r = half * np.sqrt(3.0)
    box = LocalBox(np.zeros(3), np.eye(3), np.full(3, half))
    return Sweep(
        step=0,
        arm=0,
        geometries=[fcl.Box(2 * half, 2 * half, 2 * half) for _ in range(bodies)],
        poses=poses,
        centres=np.asarray(centres, dtype=float),
        radii=np.full(bodies, r),
        t_lo=t_lo,
        t_hi=t_hi,
        duration_s=float(np.max(t_lo[np.isfinite(t_lo)], initial=0.0)),
        boxes=BodyBoxes.of([box] * bodies),
    )


def _windows(rng: np.random.Generator, n: int, ordered: bool) -> tuple[np.ndarray, np.ndarray]:
    """Time windows: growing along the sweep (with rounding-sized dips) or in any order."""
    if ordered:
        t = np.cumsum(rng.uniform(0.0, 0.2, n))
        lo = np.concatenate([[-np.inf], t[:-1]])
        hi = np.concatenate([t[1:], [np.inf]])
        dips = rng.choice(np.arange(1, n - 1), size=n // 8, replace=False)
        hi[dips] = hi[dips - 1] - 1e-9  # below the previous sample's latest time
    else:
        lo = rng.uniform(0.0, 10.0, n)
        hi = lo + rng.uniform(0.0, 2.0, n)
    return lo, hi


@pytest.mark.parametrize("ordered", [True, False])
def test_synthetic_sweeps_random_boxes(ordered: bool) -> None:
    """Random boxes along random walks, random windows (in order and not), random offsets
    and budgets: outcomes equal; the boxes rule pairs out and fcl finds contacts."""
    rng = np.random.default_rng(11 if ordered else 12)
    seen: Counter[bool | None] = Counter()

    def walk(n: int) -> np.ndarray:  # three bodies moving a few centimetres a sample
        return np.cumsum(rng.normal(scale=0.02, size=(3, n, 3)), axis=1)

    for _ in range(30):
        n_a, n_b = (int(x) for x in rng.integers(20, 120, 2))
        ca, cb = walk(n_a), walk(n_b) + rng.normal(scale=0.1, size=3)
        half = float(rng.uniform(0.01, 0.05))
        a = _synthetic(rng, n_a, ca, half, *_windows(rng, n_a, ordered))
        b = _synthetic(rng, n_b, cb, half, *_windows(rng, n_b, ordered))
        for offset in [*(float(x) for x in rng.uniform(-5.0, 15.0, 3)), None]:
            hit, calls = _compare(a, b, offset)
            seen[hit] += 1
            seen[_compare(a, b, offset, int(rng.integers(0, calls + 2)))[0]] += 1
    assert seen[True] > 0 and seen[False] > 0 and seen[None] > 0, seen


def test_sphere_distances_at_the_radius_sum(monkeypatch: pytest.MonkeyPatch) -> None:
    """Centres on a grid of binary fractions, so many centre distances equal the radius sum
    exactly or within a rounding of it: those pairs are the k-d tree's to decide."""
    asked = [0]
    tree = conc._TreeOf.tree

    def counted(self: conc._TreeOf) -> object:
        asked[0] += 1
        return tree(self)

    monkeypatch.setattr(conc._TreeOf, "tree", counted)
    rng = np.random.default_rng(3)
    n = 64
    half = 0.125
    r = half * np.sqrt(3.0)
    grid = rng.integers(-4, 5, size=(2, n, 3)) * 0.25
    # b's centres: at exactly 2 r from a's along x, or a rounding nearer / farther
    nudge = rng.choice([0.0, -(2.0**-50), 2.0**-50, 0.3], size=n)
    cb = grid[0].copy()
    cb[:, 0] += 2 * r + nudge
    lo, hi = _windows(rng, n, True)
    a = _synthetic(rng, n, grid[:1], half, lo, hi)
    b = _synthetic(rng, n, cb[None], half, lo, hi)
    d = np.linalg.norm(a.centres[0][:, None] - b.centres[0][None], axis=2)
    assert np.sum(np.abs(d - 2 * r) < 1e-12) >= 10  # the boundary is really hit
    for offset in [-1.0, 0.0, 0.5, 2.0, None]:
        for budget in (0, 3, 50_000):
            _compare(a, b, offset, budget)
    assert asked[0] > 0  # the boundary pairs went to the tree


def test_unknown_extents_always_go_to_fcl() -> None:
    """A body without a box (unknown extent) and one with an infinite sphere: still equal."""
    rng = np.random.default_rng(8)
    n = 40
    lo, hi = _windows(rng, n, True)
    c = np.cumsum(rng.normal(scale=0.03, size=(2, n, 3)), axis=1)
    a = _synthetic(rng, n, c, 0.02, lo, hi)
    b = _synthetic(rng, n, c[::-1] + 0.05, 0.02, lo, hi)
    a.boxes = BodyBoxes.of([None, LocalBox(np.zeros(3), np.eye(3), np.full(3, 0.02))])
    b.radii = np.array([np.inf, b.radii[1]])
    for offset in [-0.5, 0.0, 1.0, None]:
        _compare(a, b, offset)


def test_time_windows_that_just_meet() -> None:
    """Window ends and offsets on a grid of binary fractions, so that many windows of two
    nearby motions meet exactly at one instant: those pairs are checked, as by the reference."""
    rng = np.random.default_rng(21)
    n = 80
    t = np.cumsum(rng.integers(1, 4, n)) * 0.125
    lo, hi = np.concatenate([[-np.inf], t[:-1]]), np.concatenate([t[1:], [np.inf]])
    c = np.cumsum(rng.normal(scale=0.01, size=(2, n, 3)), axis=1)
    a = _synthetic(rng, n, c, 0.02, lo, hi)
    b = _synthetic(rng, n, c + 0.03, 0.02, lo.copy(), hi.copy())
    met = 0
    for offset in np.arange(-8, 9) * 0.125:
        meet = b.t_lo[:, None] + offset == a.t_hi[None, :]
        met += int(meet.sum())
        for budget in (50_000, 7):
            _compare(a, b, float(offset), budget)
    assert met > 100
