"""The reachability pre-check on shared product worlds equals the per-part-world reference.

``reachability`` answers "does the tool / the arm hit the cell or a part other than p and its
blockers along d" against the product posed once per stage angle
(:mod:`planning_core.motion.reach_worlds`); ``_reachability_reference`` builds a new fcl world
of those parts for every question, as the motion level always did. Both must give the same
matrix, angle masks, reasons and witnessing angles (the grasp sampler and IK draw from one
shared generator, so any differing verdict would also shift every later draw), and the worlds
must give the same verdicts question by question.
"""

from __future__ import annotations

import numpy as np
import pytest
from motion_fixtures import demo_product

from planning_core.assembly.model import Assembly
from planning_core.cell import Cell, default_cell
from planning_core.motion import MotionOptions
from planning_core.motion.context import MotionContext
from planning_core.motion.reach import _reachability_reference, reachability
from planning_core.motion.reach_worlds import BoundedTool, PosedProduct, mover_bounds
from planning_core.motion.scene import CollisionWorld, SceneWorlds, product_objects
from planning_core.motion.scene_fast import MovingBoxes
from planning_core.samples import SAMPLES
from planning_core.structure import analyze
from planning_core.structure.model import StructureAnalysis


@pytest.fixture(scope="module")
def condenser() -> tuple[Assembly, StructureAnalysis, Cell]:
    asm = SAMPLES["condenser"]()
    return asm, analyze(asm), Cell.build(default_cell())


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    assert np.array_equal(a.matrix, b.matrix)
    assert np.array_equal(a.angle_masks, b.angle_masks)
    assert a.reasons == b.reasons
    assert a.angles == b.angles


def test_reachability_equals_the_per_part_reference_on_the_condenser(condenser) -> None:  # type: ignore[no-untyped-def]
    asm, s, cell = condenser
    fast = reachability(asm, s, cell)
    ref = _reachability_reference(asm, s, cell)
    _same(fast, ref)
    assert fast.matrix.any() and fast.reasons  # both kinds of answer occur


@pytest.mark.parametrize("seed", [0, 3])
def test_reachability_equals_the_reference_on_the_demo_product(stage_cell: Cell, seed: int) -> None:
    asm, s = demo_product()
    o = MotionOptions(seed=seed)
    _same(reachability(asm, s, stage_cell, o), _reachability_reference(asm, s, stage_cell, o))


def _questions(s: StructureAnalysis, count: int) -> list[tuple[int, set[int]]]:
    """(part, excluded) of parts with blockers along their least-blocked non-empty direction."""
    out = []
    for p in range(s.n):
        for d in range(len(s.directions)):
            blockers = set(np.flatnonzero(s.blocking[d, p]).tolist()) - {p}
            if blockers and s.base not in blockers:
                out.append((p, blockers | {p}))
                break
    return out[:count]


@pytest.fixture(scope="module")
def posed(condenser) -> tuple[MotionContext, np.ndarray, PosedProduct]:  # type: ignore[no-untyped-def]
    """The condenser's motion context and its product posed at stage angle 0."""
    asm, s, cell = condenser
    ctx = MotionContext.build(asm, s, cell, MotionOptions())
    T = cell.product_transform(0.0)
    names = [p.name for p in asm.parts]
    return ctx, T, PosedProduct(list(cell.static_objects), list(cell.static_names), ctx.parts, names, T)


def test_excluding_world_answers_like_the_per_part_world(condenser, posed) -> None:  # type: ignore[no-untyped-def]
    """Random tool poses around parts with blockers: the shared world's ``collides`` and
    ``hits`` equal those of a world built of the static cell and the kept parts, for the
    bounded tool pieces and for plain (unbounded) fcl objects alike."""
    asm, s, cell = condenser
    ctx, T, product = posed
    rng = np.random.default_rng(7)
    names = [t.name for t in cell.config.tools]
    hits = misses = 0
    for p, excluded in _questions(s, 25):
        others = [j for j in range(s.n) if j not in excluded]
        per_part = CollisionWorld(
            list(cell.static_objects) + product_objects(ctx.parts, others, T),
            list(cell.static_names) + [asm.parts[j].name for j in others],
        )
        shared = product.excluding(excluded)
        assert shared.labels == per_part.labels
        centre = T[:3, :3] @ s.centroids[p] + T[:3, 3]
        for _ in range(12):
            spec = ctx.tool(names[int(rng.integers(len(names)))], p)
            bounded = BoundedTool.of_spec(spec)
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            w, x, y, z = q
            tcp = np.eye(4)
            tcp[:3, :3] = [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
            tcp[:3, 3] = centre + rng.normal(scale=0.02, size=3)
            for obj, plain in zip(bounded.objects_at_tcp(tcp), spec.objects_at_tcp(tcp), strict=True):
                want = per_part.collides(plain)
                assert shared.collides(obj) == want
                assert shared.collides(plain) == want
                assert shared.hits(obj) == per_part.hits(plain)
                hits += want
                misses += not want
    assert hits > 20 and misses > 20  # both verdicts exercised


def test_near_world_gives_the_arm_check_the_full_worlds_verdict(condenser, posed) -> None:  # type: ignore[no-untyped-def]
    """Random arm configurations: the arm (with a tool) checked against the static cell and
    only the kept parts near it is valid exactly when it is against every kept part."""
    _, s, cell = condenser
    ctx, T, product = posed
    rng = np.random.default_rng(11)
    valid = invalid = 0
    for p, excluded in _questions(s, 10):
        others = [j for j in range(s.n) if j not in excluded]
        for a, arm in enumerate(cell.arms):
            tool = cell.hand_tools_for(a, s.tools[p])[1] or [cell.config.tools[0].name]
            spec = ctx.tool(tool[0], p)
            full_worlds = ctx.worlds(others, T, a, None)
            full = ctx.scene(a, tool[0], full_worlds, part=p)
            kept = set(full_worlds.world.labels or [])
            col = ctx.colliders[a]
            boxes = MovingBoxes([*col.boxes, *spec.boxes])
            for _ in range(15):
                # near home, where the arm reaches over the product
                q = arm.home_q + rng.normal(scale=0.6, size=len(arm.home_q))
                q = np.clip(q, arm.lower, arm.upper)
                flange, poses = col.chain.poses(q)
                lo, hi = mover_bounds(boxes, np.asarray([*poses, *(flange @ P for _, P in spec.pieces)]))
                world = product.near_world(excluded, lo, hi)
                assert world.labels is not None and set(world.labels) <= kept
                near = ctx.scene(a, tool[0], SceneWorlds(world), part=p)
                want = full.valid(q)
                assert near.valid(q) == want
                valid += want
                invalid += not want
    assert valid > 5 and invalid > 5
