"""The fast arm collision check (issue 12) against the reference path, configuration by
configuration: the same verdict everywhere, and the same number of checks on batches.

Scenes of several products (a generated one and bundled real CAD) at several product states
(parts removed at random), both arms, every tool kind, free and carrying (with the extraction's
sliding worlds); configurations uniform in the joint limits (self-collisions, the floor, the
stage) and near the product (IK onto points around the remaining parts, and the segments
between them), where most pairs are close and verdicts flip. The last test breaks the fast
path's bounds on purpose and checks the comparison notices.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import Assembly, load_assembly
from planning_core.assembly.model import Tool
from planning_core.cell import Cell, default_cell, product_on_stage
from planning_core.motion import MotionOptions, scene_fast
from planning_core.motion import scene as scene_mod
from planning_core.motion.context import MotionContext
from planning_core.motion.scene import TaskScene
from planning_core.samples import generate_product
from planning_core.structure import analyze

REPO = Path(__file__).resolve().parents[2]
CR10 = REPO / "examples" / "assemblies" / "cr10"


def _product(name: str) -> Assembly:
    if name == "generated-40":
        return generate_product(40, seed=3)
    return load_assembly(CR10 / name, manifest={"units": "mm", "up_axis": "-y"})


@pytest.fixture(scope="module", params=["generated-40", "Controller_Box"])
def context(request: pytest.FixtureRequest) -> MotionContext:
    asm = _product(request.param)
    cell = Cell.build(product_on_stage(default_cell(True), asm.bounds))
    return MotionContext.build(asm, analyze(asm), cell, MotionOptions(seed=0))


def _near_configs(
    ctx: MotionContext, arm: int, tool: str, parts: list[int], T: np.ndarray, rng: np.random.Generator
) -> list[np.ndarray]:
    """IK solutions with the tool's TCP on points around the given parts (cell frame)."""
    a = ctx.cell.arms[arm]
    spec = ctx.tool(tool)
    out: list[np.ndarray] = []
    for p in rng.choice(parts, size=min(len(parts), 8), replace=False):
        c = T[:3, :3] @ ctx.structure.centroids[int(p)] + T[:3, 3]
        for _ in range(2):
            tcp = np.eye(4)
            z = rng.normal(size=3) + np.array([0.0, 0.0, -1.5])  # mostly from above
            z /= np.linalg.norm(z)
            x = np.cross(z, rng.normal(size=3))
            x /= np.linalg.norm(x)
            tcp[:3, 0], tcp[:3, 1], tcp[:3, 2] = x, np.cross(z, x), z
            tcp[:3, 3] = c + rng.uniform(-0.03, 0.03, size=3)
            q = a.ik(spec.flange_from_tcp(tcp), seed=a.home_q, rng=rng)
            if q is not None:
                out.append(q)
    return out


def _scenes(
    ctx: MotionContext, rng: np.random.Generator
) -> Iterator[tuple[TaskScene, np.ndarray, dict[str, bool]]]:
    """(scene, configurations (N, J), phase flags) over states, arms, tools and phases."""
    n = ctx.structure.n
    base = ctx.structure.base
    cell = ctx.cell
    for state in range(2):
        present = rng.random(n) < (1.0, 0.4)[state]
        present[base] = True
        remaining = [int(j) for j in np.flatnonzero(present)]
        angle = cell.allowed_angles[state % len(cell.allowed_angles)]
        T = cell.product_transform(angle)
        arm_q = [np.asarray(a.home_q, dtype=float) for a in cell.arms]
        for arm in range(len(cell.arms)):
            for kind in (Tool.GRIPPER, Tool.DRIVER, Tool.SUCTION):
                tools = cell.tools_for(arm, kind)
                if not tools:
                    continue
                movable = [j for j in remaining if j != base]
                if not movable:
                    continue
                part = int(rng.choice(movable))
                others = [j for j in remaining if j != part]
                neighbours = ctx.sliding_neighbours(part, 0, others)
                worlds = ctx.worlds(others, T, arm, arm_q, sliding=neighbours)
                a = cell.arms[arm]
                near = _near_configs(ctx, arm, tools[0], remaining, T, rng)
                uniform = rng.uniform(a.lower, a.upper, size=(20, len(a.lower)))
                segs = [
                    near[i] + s * (near[i + 1] - near[i])
                    for i in range(len(near) - 1)
                    for s in np.linspace(0.0, 1.0, 6)
                ]
                Q = np.array([*near, *segs, *uniform])
                free = ctx.scene(arm, tools[0], worlds, part=part)
                yield free, Q, {"carrying": False}
                if near:
                    # the part held as it sits in the product at the first near configuration
                    in_flange = np.linalg.inv(a.fk(near[0])) @ T
                    carry = ctx.scene(arm, tools[0], worlds, carried=(part, in_flange))
                    for flags in (
                        {"carrying": True},
                        {"carrying": True, "ignore_neighbours": True},
                        {"carrying": True, "ignore_neighbours": True, "ignore_static": True},
                    ):
                        yield carry, Q, flags


def _verdicts(scene: TaskScene, Q: np.ndarray, flags: dict[str, bool], fast: bool) -> list[bool]:
    scene.fast = scene.fast_always = fast  # one configuration at a time, on either path
    try:
        return [scene.valid(q, **flags) for q in Q]
    finally:
        scene.fast, scene.fast_always = True, False


def _batch(scene: TaskScene, Q: np.ndarray, flags: dict[str, bool], fast: bool) -> tuple[bool, int]:
    scene.fast = fast
    try:
        before = scene.checks
        ok = scene.valid_many(Q, **flags)
        return ok, scene.checks - before
    finally:
        scene.fast = True


@pytest.mark.parametrize("pretest", ["kernel", "numpy"])
def test_fast_check_gives_the_reference_verdicts(
    context: MotionContext, monkeypatch: pytest.MonkeyPatch, pretest: str
) -> None:
    """With the compiled pre-test (:mod:`planning_core.motion.scene_kernels`) and with the
    numpy one it replaces (its reference, and its fallback at a sphere threshold)."""
    monkeypatch.setattr(scene_mod, "KERNEL_PRETEST", pretest == "kernel")
    rng = np.random.default_rng(12)
    valid = invalid = 0
    for scene, Q, flags in _scenes(context, rng):
        ref = _verdicts(scene, Q, flags, fast=False)
        assert _verdicts(scene, Q, flags, fast=True) == ref, flags
        valid += sum(ref)
        invalid += len(ref) - sum(ref)
        # batches (bisection order, first failure ends the batch): verdict and checks counted
        for lo in range(0, len(Q), 25):
            chunk = Q[lo : lo + 60]
            assert _batch(scene, chunk, flags, True) == _batch(scene, chunk, flags, False)
    # both answers occur often: the comparison is not vacuous
    assert valid > 150 and invalid > 150


@pytest.mark.parametrize("broken", ["bounds", "boxes"])
def test_a_broken_fast_path_is_caught(
    context: MotionContext, monkeypatch: pytest.MonkeyPatch, broken: str
) -> None:
    """Movers' k-DOP bounds shrunk to 60 % (world pairs that touch are skipped), or every box
    pair declared apart (self, tool-link and carried-link pairs skipped), in the numpy
    pre-test: the comparison must notice (the compiled one's breaks:
    ``tests/motion/test_motion_scene_kernels.py``)."""
    monkeypatch.setattr(scene_mod, "KERNEL_PRETEST", False)
    bounds = scene_fast.MovingBoxes.bounds

    def shrunk(self: scene_fast.MovingBoxes, T: np.ndarray) -> tuple[np.ndarray, ...]:
        lo, hi, centre, axes = bounds(self, T)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return mid - 0.6 * half, mid + 0.6 * half, centre, axes

    def apart(
        self: scene_fast.MovingBoxes, c: np.ndarray, RA: np.ndarray, k: np.ndarray, *_: object
    ) -> np.ndarray:
        return np.ones(len(k), dtype=bool)

    if broken == "bounds":
        monkeypatch.setattr(scene_fast.MovingBoxes, "bounds", shrunk)
    else:
        monkeypatch.setattr(scene_fast.MovingBoxes, "separated", apart)
    rng = np.random.default_rng(12)
    differ = False
    for scene, Q, flags in _scenes(context, rng):
        if _verdicts(scene, Q, flags, fast=True) != _verdicts(scene, Q, flags, fast=False):
            differ = True
            break
    assert differ
