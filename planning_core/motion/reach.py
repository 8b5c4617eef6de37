"""Reachability matrix: which arm can remove which part (fast: IK only, no RRT).

Arm ``a`` can remove part ``p`` when, for SOME allowed stage angle (only 0 without the
stage) and one of the part's least-blocked removal directions:

* the arm has a tool of the part's kind (``structure.tools[p]``; for a hand tool, the other
  hand tool stands in: ``Cell.hand_tools_for``);
* for screws, bolts and nuts the head faces a camera at that angle;
* the removal direction does not face away from the arm (``MotionOptions.facing_min``):
  with the stage disabled, parts whose removal side faces away from an arm are unreachable
  for it;
* a grasp of that tool is collision-free against the cell and the assembly *minus the parts
  that must leave before p can leave along that direction* (the parts blocking p along it);
* IK exists at the pre-grasp and at the grasp, and the arm at the grasp configuration hits
  neither the cell nor those parts.

Grasps are sampled once per (part, direction, tool) in the product at angle 0 and carried
along with the stage rotation; only the cell check is redone per angle.

Besides the matrix, ``angle_masks[p, a]`` holds, as bits over :func:`allowed_angles`, the
stage angles at which arm a *may* work on p by the cheap rules the motion level applies
before any IK (head facing a camera, a removal direction not facing away from the arm, the
part on the arm's own half of the stage): the task level counts the stage turns an arm
assignment will need from them (:mod:`planning_core.task.objectives`). The witnessing angle
of a reachable pair is always among its bits.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly
from planning_core.cell.library import Fitting
from planning_core.errors import PlanningCancelled
from planning_core.motion.context import MotionContext
from planning_core.motion.grasps import Grasp, GraspSampler
from planning_core.motion.options import MotionOptions
from planning_core.motion.reach_worlds import BoundedTool, PosedProduct, mover_bounds
from planning_core.motion.scene import CollisionWorld, SceneWorlds, ToolSpec
from planning_core.motion.scene_fast import MovingBoxes
from planning_core.motion.stage import allowed_angles, arm_facing, facing_camera

if TYPE_CHECKING:
    from planning_core.cell.runtime import Cell
    from planning_core.structure.model import StructureAnalysis

log = logging.getLogger(__name__)


@dataclass
class Reachability:
    """``matrix[p, a]``: arm a can remove part p; ``reasons[(p, a)]`` says why not."""

    matrix: npt.NDArray[np.bool_]
    reasons: dict[tuple[int, int], str] = field(default_factory=dict)
    angles: dict[tuple[int, int], float] = field(default_factory=dict)  # a witnessing stage angle
    elapsed_s: float = 0.0
    # bit i: allowed_angles(cell)[i] passes the cheap rules (module doc); 0 where unreachable
    angle_masks: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))

    def to_json(self, part_names: list[str]) -> dict[str, Any]:
        return {
            "matrix": self.matrix.astype(int).tolist(),
            "unreachable": [
                {"part": p, "name": part_names[p], "arm": a, "reason": r}
                for (p, a), r in sorted(self.reasons.items())
            ],
            "elapsed_s": self.elapsed_s,
        }


def _least_blocked(structure: StructureAnalysis, part: int, k: int) -> list[int]:
    """Up to ``k`` directions with the fewest blockers, never one the base blocks (the base
    stays: a part it blocks cannot leave that way); ties go to the more upward direction
    (top access is the common case and the one the cell's tools reach best)."""
    block = structure.blocking[:, part, :].copy()
    block[:, part] = False
    counts = block.sum(axis=1)
    order = np.lexsort((-structure.directions[:, 2], counts))  # primary: count; then upward
    open_dirs = [int(d) for d in order if not block[d, structure.base]]
    return open_dirs[:k]


def reachability(
    assembly: Assembly,
    structure: StructureAnalysis,
    cell: Cell,
    options: MotionOptions | None = None,
    progress: Callable[[float, dict[str, Any]], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    sampler: GraspSampler | None = None,
    memo: ReachMemo | None = None,
) -> Reachability:
    """Reachability of every part by every arm (see the module docstring).

    The worlds "cell + every part but p and its blockers along d" are views of the product
    posed once per stage angle (:mod:`planning_core.motion.reach_worlds`): the same verdicts
    as one world built per question (:func:`_reachability_reference`), without the O(n^2)
    building. Grasp sampling and IK restarts draw from one generator seeded by
    ``options.seed``, part after part. ``memo`` keeps rows across calls (the motion feedback
    rounds): a part whose inputs and generator state equal an earlier call's gets that row
    and that call's state after it, so the result equals a fresh call's (:class:`ReachMemo`)."""
    return _reachability(assembly, structure, cell, options, progress, cancel, sampler, True, memo)


def _reachability_reference(
    assembly: Assembly,
    structure: StructureAnalysis,
    cell: Cell,
    options: MotionOptions | None = None,
    progress: Callable[[float, dict[str, Any]], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    sampler: GraspSampler | None = None,
) -> Reachability:
    """:func:`reachability` with a new fcl world of the remaining parts built for every
    question (``MotionContext.worlds``): the plain way, kept as the shared worlds' reference
    (``tests/motion/test_motion_reach_fast.py``)."""
    return _reachability(assembly, structure, cell, options, progress, cancel, sampler, shared=False)


class _Worlds:
    """The obstacles of one (part, removal direction) question at a product transform: the
    static cell and every part except ``excluded`` (the part and its blockers along the
    direction). ``shared``: views of a :class:`PosedProduct` per transform; otherwise a
    world built per question (the reference)."""

    def __init__(self, ctx: MotionContext, shared: bool) -> None:
        self.ctx = ctx
        self.shared = shared
        self._products: dict[bytes, PosedProduct] = {}
        self._bounded: dict[int, tuple[ToolSpec, BoundedTool]] = {}
        self._movers: dict[tuple[int, int], MovingBoxes] = {}
        self._names = [p.name for p in ctx.assembly.parts]

    def product(self, T: npt.NDArray[np.float64]) -> PosedProduct:
        """The static cell and every part posed by ``T``, built on the first question at it."""
        key = np.asarray(T, dtype=float).tobytes()
        if key not in self._products:
            c = self.ctx.cell
            self._products[key] = PosedProduct(
                list(c.static_objects), list(c.static_names), self.ctx.parts, self._names, T
            )
        return self._products[key]

    def tool_world(self, others: list[int], excluded: set[int], T: npt.NDArray[np.float64]) -> CollisionWorld:
        """The world the grasp sampler tests the tool against."""
        if not self.shared:
            return self.ctx.worlds(others, T, 0, None).world
        return self.product(T).excluding(excluded)

    def sampler_tool(self, spec: ToolSpec) -> ToolSpec:
        """The tool as handed to the grasp sampler: with bounds on its pieces when shared."""
        if not self.shared:
            return spec
        hit = self._bounded.get(id(spec))
        if hit is None or hit[0] is not spec:
            hit = (spec, BoundedTool.of_spec(spec))
            self._bounded[id(spec)] = hit
        return hit[1]

    def arm_worlds(
        self, others: list[int], excluded: set[int], T: npt.NDArray[np.float64], arm: int
    ) -> Callable[[npt.NDArray[np.float64], ToolSpec], SceneWorlds]:
        """``f(q, tool)``: the worlds the arm at ``q`` with ``tool`` is checked against. When
        shared, only the parts whose bounds overlap some link's or tool piece's bounds at
        ``q`` (the others are apart from every moving object: the same verdict); otherwise
        one world of ``others`` built on the first call (the reference)."""
        if self.shared:
            return lambda q, spec: self._near(excluded, T, arm, spec, q)
        built: list[SceneWorlds] = []

        def per_part(q: npt.NDArray[np.float64], spec: ToolSpec) -> SceneWorlds:
            if not built:
                built.append(self.ctx.worlds(others, T, arm, None))
            return built[0]

        return per_part

    def _near(
        self,
        excluded: set[int],
        T: npt.NDArray[np.float64],
        arm: int,
        spec: ToolSpec,
        q: npt.NDArray[np.float64],
    ) -> SceneWorlds:
        """The static cell and the kept parts near the arm's links and tool pieces at ``q``
        (their boxes' bounds, every link: a superset of the ones ``TaskScene`` checks)."""
        col = self.ctx.colliders[arm]
        flange, poses = col.chain.poses(q)
        tool_poses = [flange @ P for _, P in spec.pieces]
        key = (arm, id(spec))
        boxes = self._movers.get(key)
        if boxes is None:
            k = len(spec.pieces)
            tool_boxes = list(spec.boxes) if len(spec.boxes) == k else [None] * k
            boxes = MovingBoxes([*col.boxes, *tool_boxes])
            self._movers[key] = boxes
        lo, hi = mover_bounds(boxes, np.asarray([*poses, *tool_poses], dtype=float))
        return SceneWorlds(self.product(T).near_world(excluded, lo, hi))


@dataclass(frozen=True)
class PartReach:
    """One part's row of the reachability: per arm, whether it can remove the part, why not
    (``None`` where it can), a witnessing stage angle (radians, ``None`` where it cannot) and
    the cheap-rule angle mask (:attr:`Reachability.angle_masks`)."""

    reachable: tuple[bool, ...]
    reasons: tuple[str | None, ...]
    angles: tuple[float | None, ...]
    masks: tuple[int, ...]


class ReachMemo:
    """Rows of :func:`reachability` kept across the calls of one fixture pose.

    The motion feedback rounds re-run the sequence level with a few learned precedences,
    which change the blocking of a few parts only. The parts draw from one generator in part
    order, so part p's row depends on its own inputs (its blocking in every direction, its
    tool kind, the base part) and on the generator's state when p's turn comes. A row is
    reused when both equal an earlier call's, and the generator is then set to the state that
    call left after p: every part before the first changed one is reused and the result is
    the fresh call's, bit for bit. The assembly and cell must be the same objects and the
    options equal, otherwise the memo starts empty."""

    def __init__(self) -> None:
        self._scope: tuple[Assembly, Cell, str] | None = None
        self._rows: dict[tuple[object, ...], tuple[PartReach, Mapping[str, Any]]] = {}
        self.hits = 0

    def scoped(self, assembly: Assembly, cell: Cell, options: str) -> ReachMemo:
        s = self._scope
        if s is None or s[0] is not assembly or s[1] is not cell or s[2] != options:
            self._scope, self._rows = (assembly, cell, options), {}
        return self

    def get(self, key: tuple[object, ...]) -> tuple[PartReach, Mapping[str, Any]] | None:
        hit = self._rows.get(key)
        self.hits += hit is not None
        return hit

    def put(self, key: tuple[object, ...], row: PartReach, state_after: Mapping[str, Any]) -> None:
        self._rows[key] = (row, state_after)


def _reachability(
    assembly: Assembly,
    structure: StructureAnalysis,
    cell: Cell,
    options: MotionOptions | None,
    progress: Callable[[float, dict[str, Any]], None] | None,
    cancel: Callable[[], bool] | None,
    sampler: GraspSampler | None,
    shared: bool,
    memo: ReachMemo | None = None,
) -> Reachability:
    o = options or MotionOptions()
    t0 = time.perf_counter()
    n, m = structure.n, len(cell.arms)
    if memo is not None:
        memo = memo.scoped(assembly, cell, f"{shared}:{o!r}")
    job: _PartJob | None = None  # built on the first part the memo does not hold
    rng = np.random.default_rng(o.seed)
    rows: list[PartReach] = []
    kept = pairs = 0  # rows this call took from the memo; reachable pairs so far
    for p in range(n):
        if cancel is not None and cancel():
            raise PlanningCancelled()
        # the part's own inputs and the generator's state at its turn (module: ReachMemo)
        key: tuple[object, ...] = (
            p,
            structure.base,
            structure.tools[p].value,
            structure.blocking[:, p, :].tobytes(),
            repr(rng.bit_generator.state),
        )
        hit = None if memo is None else memo.get(key)
        if hit is not None:
            row, after = hit
            rng.bit_generator.state = after
            kept += 1
        else:
            if job is None:
                ctx = MotionContext.build(assembly, structure, cell, o, sampler)
                job = _PartJob(ctx, structure, cell, o, shared)
            row = job(p, rng)
            if memo is not None:
                memo.put(key, row, rng.bit_generator.state)
        rows.append(row)
        pairs += sum(row.reachable)
        if progress is not None:
            progress((p + 1) / n, {"part": p, "reachable_pairs": pairs})
    matrix = np.zeros((n, m), dtype=bool)
    reasons: dict[tuple[int, int], str] = {}
    witness: dict[tuple[int, int], float] = {}
    masks = np.zeros((n, m), dtype=np.int64)
    for p in range(n):
        row = rows[p]
        matrix[p] = row.reachable
        masks[p] = row.masks
        for a in range(m):
            why, angle = row.reasons[a], row.angles[a]
            if why is not None:
                reasons[(p, a)] = why
            if angle is not None:
                witness[(p, a)] = angle
    elapsed = time.perf_counter() - t0
    log.info(
        "reachability: %d/%d pairs in %.2f s (%d rows kept)",
        *(int(matrix.sum()), n * m, elapsed, kept),
    )
    return Reachability(matrix=matrix, reasons=reasons, angles=witness, elapsed_s=elapsed, angle_masks=masks)


class _PartJob:
    """The question "which arms can remove part p" for the parts of one product: ``job(p,
    rng) -> PartReach``, drawing from ``rng`` (the call's one generator, in part order)."""

    def __init__(
        self, ctx: MotionContext, structure: StructureAnalysis, cell: Cell, o: MotionOptions, shared: bool
    ) -> None:
        self.ctx, self.structure, self.cell, self.o, self.shared = ctx, structure, cell, o, shared
        self.worlds = _Worlds(ctx, shared)
        self.angles = allowed_angles(cell)
        self.T0 = cell.product_transform(0.0)
        self.T0_inv = np.linalg.inv(self.T0)
        self.transforms = {a: cell.product_transform(a) for a in self.angles}

    def __call__(self, p: int, rng: np.random.Generator) -> PartReach:
        structure, cell, o, ctx, worlds = self.structure, self.cell, self.o, self.ctx, self.worlds
        n, m = structure.n, len(cell.arms)
        angles, transforms, T0, T0_inv = self.angles, self.transforms, self.T0, self.T0_inv
        reachable = [False] * m
        reasons: list[str | None] = [None] * m
        witness: list[float | None] = [None] * m
        masks = [0] * m
        if p == structure.base:
            return PartReach(
                tuple(reachable),
                ("base part: held by the fixture, not removed",) * m,
                tuple(witness),
                tuple(masks),
            )
        kind = structure.tools[p]
        dirs = _least_blocked(structure, p, o.reach_directions)
        if not dirs:
            return PartReach(
                tuple(reachable),
                ("blocked by the base part in every direction",) * m,
                tuple(witness),
                tuple(masks),
            )
        grasp_cache: dict[tuple[int, str, object], tuple[list[Grasp], str]] = {}
        head = ctx.heads.get(p) if ctx.needs_camera(p) else None
        point = structure.centroids[p] if head is None else head.point
        for a in range(m):
            hand, tools = cell.hand_tools_for(a, kind)
            if not tools:
                reasons[a] = f"arm {cell.arms[a].name!r} has no {kind.value} tool"
                continue
            arm = cell.arms[a]
            masks[a] = _cheap_angle_mask(structure, cell, o, a, dirs, point, head, transforms, angles)
            failures: dict[float, str] = {}  # per stage angle: why the arm cannot do it there
            for angle in angles:
                T = transforms[angle]
                R, t = T[:3, :3], T[:3, 3]
                if (
                    head is not None
                    and facing_camera(R @ head.point + t, R @ head.normal, list(cell.config.cameras)) is None
                ):
                    failures[angle] = "fastener head faces no camera"
                    continue
                why = "removal direction faces away from the arm"
                for d in dirs:
                    if (
                        arm_facing(R @ structure.directions[d], R @ point + t, arm.base_transform[:3, 3])
                        < o.facing_min
                    ):
                        continue
                    blockers = set(np.flatnonzero(structure.blocking[d, p]).tolist())
                    excluded = blockers | {p}  # the shared worlds' exclusion
                    # the reference's own list, as the motion level always built it
                    others = [] if self.shared else [j for j in range(n) if j != p and j not in blockers]
                    tool = tools[0]
                    tc = cell.config.tool(tool)
                    # a library driver: its fittings for the head, first that reaches wins
                    choice = ctx.fittings(tool, p)
                    if choice is not None and not choice.fittings:
                        why = "grasp: " + choice.reason
                        continue
                    for fit in [None] if choice is None else choice.fittings:
                        # arms with identical tools (other names) share the sampled grasps
                        fkey = None if fit is None else (fit.kind, fit.index, fit.extension)
                        gkey = (d, tc.model_dump_json(exclude={"name"}), fkey)
                        if gkey not in grasp_cache:
                            # sampled once at angle 0 against the product and the cell (the
                            # stage body is rotation-symmetric); the cell check is redone per angle
                            world0 = worlds.tool_world(others, excluded, T0)
                            found = ctx.sampler.sample(
                                ctx.target(p, d, T0),
                                ctx.part_mesh(p, T0),
                                [world0],
                                (ctx.grasp_config(tool, fit), worlds.sampler_tool(ctx.tool(tool, p, fit))),
                                rng,
                                o.reach_grasp_candidates,
                            )
                            grasp_cache[gkey] = (found, getattr(ctx.sampler, "last_reason", ""))
                        grasps, none_reason = grasp_cache[gkey]
                        if not grasps:
                            why = "grasp: " + (none_reason or f"no collision-free {hand.value} grasp")
                            continue
                        arm_worlds = worlds.arm_worlds(others, excluded, T, a)
                        ok, why_g = _any_reachable(ctx, a, tool, p, grasps, T @ T0_inv, rng, fit, arm_worlds)
                        if ok:
                            reachable[a] = True
                            witness[a] = angle
                            masks[a] |= 1 << angles.index(angle)
                            break
                        why = why_g
                    if reachable[a]:
                        break
                if reachable[a]:
                    break
                failures[angle] = why
            if not reachable[a]:
                reasons[a] = angle_failures(failures, len(angles))
                masks[a] = 0
        return PartReach(tuple(reachable), tuple(reasons), tuple(witness), tuple(masks))


def angle_failures(failures: dict[float, str], n_angles: int) -> str:
    """One reason from the failure at each stage angle (radians): angles that failed alike are
    listed together, so a part that faces no camera at most angles and collides at the others
    says both (the last angle's failure alone misled)."""
    by_reason: dict[str, list[float]] = {}
    for angle, why in failures.items():
        by_reason.setdefault(why, []).append(angle)
    if len(by_reason) == 1 and n_angles > 1 and len(failures) == n_angles:
        return f"{next(iter(by_reason))} at every allowed stage angle"
    if len(by_reason) == 1 and n_angles == 1:
        return next(iter(by_reason))
    return "; ".join(
        "angle " + ", ".join(f"{np.rad2deg(x):.0f}" for x in sorted(group)) + f" deg: {why}"
        for why, group in by_reason.items()
    )


def _cheap_angle_mask(
    structure: StructureAnalysis,
    cell: Cell,
    o: MotionOptions,
    arm_index: int,
    dirs: list[int],
    point: npt.NDArray[np.float64],
    head: Any,
    transforms: dict[float, npt.NDArray[np.float64]],
    angles: list[float],
) -> int:
    """Bits of the allowed angles at which arm ``arm_index`` may work on a part by the rules
    checked before IK: the fastener head (if any) faces a camera, one of ``dirs`` does not
    face away from the arm, and the part's point lies on the arm's own half of the stage."""
    arm = cell.arms[arm_index]
    base = arm.base_transform[:3, 3]
    cameras = list(cell.config.cameras)
    mask = 0
    for i, angle in enumerate(angles):
        T = transforms[angle]
        R, t = T[:3, :3], T[:3, 3]
        if head is not None and facing_camera(R @ head.point + t, R @ head.normal, cameras) is None:
            continue
        pc = R @ point + t
        if not arm.on_own_side(pc):
            continue
        if any(arm_facing(R @ structure.directions[d], pc, base) >= o.facing_min for d in dirs):
            mask |= 1 << i
    return mask


def _any_reachable(
    ctx: MotionContext,
    arm: int,
    tool: str,
    part: int,
    grasps: list[Grasp],
    rotate: npt.NDArray[np.float64],
    rng: np.random.Generator,
    fitting: Fitting | None,
    arm_worlds: Callable[[npt.NDArray[np.float64], ToolSpec], SceneWorlds],
) -> tuple[bool, str]:
    """First grasp (carried to the stage angle by ``rotate``) the arm reaches collision-free;
    ``arm_worlds(q, tool)``: the fixed worlds to check the arm at ``q`` with ``tool`` against."""
    o = ctx.options
    a = ctx.cell.arms[arm]
    spec = ctx.tool(tool, part, fitting)
    why = "IK: no solution at the grasp"
    for g in grasps:
        tcp = rotate @ g.tcp
        if spec.collides_at_tcp(tcp, [ctx.static]):
            why = "grasp: tool hits the cell"
            continue
        q = a.ik(spec.flange_from_tcp(tcp), seed=a.home_q, rng=rng, attempts=o.reach_ik_attempts)
        if q is None:
            why = a.no_ik_reason(spec.flange_from_tcp(tcp), "grasp")
            continue
        pre = tcp.copy()
        pre[:3, 3] -= o.pregrasp_backoff_m * tcp[:3, 2]
        if a.ik(spec.flange_from_tcp(pre), seed=q, rng=rng, attempts=o.reach_ik_attempts) is None:
            why = a.no_ik_reason(spec.flange_from_tcp(pre), "pre-grasp")
            continue
        worlds = arm_worlds(q, spec)
        scene = ctx.scene(arm, tool, worlds, part=part, fitting=fitting)
        if not scene.valid(q):
            why = "collision: arm at the grasp configuration"
            continue
        return True, "ok"
    return False, why
