"""Per-run caches shared by the reachability check and the motion planner.

Built once per (assembly, cell) and reused across steps: part BVHs, the static world, the
arm colliders, the per-arm RRT-Connect planners, fastener heads and part extents.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import fcl
import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Assembly, FastenerType, PartKind, Tool
from planning_core.cell.config import ToolConfig
from planning_core.cell.library import HEAD_TOLERANCE, Choice, Fitting, fitting_candidates
from planning_core.motion.grasps import AnalyticGraspSampler, GraspSampler, GraspTarget
from planning_core.motion.options import MotionOptions
from planning_core.motion.planner import RRTConnect
from planning_core.motion.scene import (
    ArmCollider,
    Carried,
    CollisionWorld,
    PartGeometries,
    SceneWorlds,
    TaskScene,
    ToolSpec,
    product_objects,
    set_pose,
)
from planning_core.motion.stage import CAMERA_FASTENERS, FastenerHead, fastener_head
from planning_core.structure.access import BIT_MIN_RADIUS_M, CLOSED_SOCKET, SOCKET_WALL_M, socket_radius

if TYPE_CHECKING:
    from planning_core.cell.runtime import Cell
    from planning_core.structure.model import StructureAnalysis

FloatArray = npt.NDArray[np.float64]

__all__ = ["BIT_MIN_RADIUS_M", "CLOSED_SOCKET", "SOCKET_WALL_M", "MotionContext", "socket_radius"]


@dataclass
class MotionContext:
    assembly: Assembly
    structure: StructureAnalysis
    cell: Cell
    options: MotionOptions
    sampler: GraspSampler
    parts: PartGeometries
    static: CollisionWorld
    colliders: list[ArmCollider]
    rrt: list[RRTConnect]
    heads: dict[int, FastenerHead] = field(default_factory=dict)
    tools: dict[str, ToolSpec] = field(default_factory=dict)
    margin: float = 0.0
    checks: list[int] = field(default_factory=lambda: [0])  # validity checks of all scenes
    _choices: dict[tuple[str, int], Choice] = field(default_factory=dict)

    @staticmethod
    def build(
        assembly: Assembly,
        structure: StructureAnalysis,
        cell: Cell,
        options: MotionOptions,
        sampler: GraspSampler | None = None,
        margin: float | None = None,
    ) -> MotionContext:
        """Caches for one run; ``margin`` (default ``options.clearance_m``) grows the moving
        arm's links and tools; the re-check passes 0 to use the nominal geometry."""
        margin = options.clearance_m if margin is None else margin
        static = CollisionWorld(list(cell.static_objects))
        ctx = MotionContext(
            assembly=assembly,
            structure=structure,
            cell=cell,
            options=options,
            sampler=sampler
            or AnalyticGraspSampler(
                surface_samples=options.surface_samples,
                antipodal_cone_rad=options.antipodal_cone_rad,
                suction_flatness_m=options.suction_flatness_m,
                approach_rotations=options.approach_rotations,
            ),
            parts=PartGeometries(assembly),
            static=static,
            colliders=[ArmCollider(a, margin) for a in cell.arms],
            rrt=[RRTConnect(a.lower, a.upper) for a in cell.arms],
            margin=margin,
        )
        for p in assembly.parts:
            axis = structure.fastener_axes[p.index]
            if (
                p.label.kind is PartKind.FASTENER
                and np.all(np.isfinite(axis))
                and (structure.tools[p.index] is Tool.DRIVER or p.label.fastener_type in CAMERA_FASTENERS)
            ):
                ctx.heads[p.index] = fastener_head(np.asarray(p.mesh.vertices, dtype=float), axis)
        return ctx

    def placement_note(self) -> str | None:
        """A warning when the product (stage angle 0) does not sit on the stage top.

        Imported CAD keeps its own coordinates; ``CellConfig.product_pose`` must place the
        assembly frame on the stage. A product floating away from the stage or sunk into it is
        planned as given, but the result is unlikely to be what the user meant.
        """
        T = self.cell.product_transform(0.0)
        b = self.assembly.bounds
        corners = np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])
        c = corners @ T[:3, :3].T + T[:3, 3]
        centre = 0.5 * (c.min(axis=0) + c.max(axis=0))
        radius = self.cell.config.stage.radius_m
        problems = []
        if float(np.hypot(centre[0], centre[1])) > radius:
            problems.append(
                f"its footprint centre is {np.hypot(centre[0], centre[1]):.3f} m from the stage axis"
            )
        z0 = self.cell.config.stage.fixture_height_m
        if abs(float(c[:, 2].min()) - z0) > 0.01:
            problems.append(
                f"its lowest point is at z = {c[:, 2].min():.3f} m instead of the fixture top ({z0:.3f})"
            )
        if not problems:
            return None
        return (
            "product is not placed on the stage (" + "; ".join(problems) + "): check the cell's product_pose"
        )

    def fittings(self, name: str, part: int) -> Choice | None:
        """The library fittings of driver ``name`` to try on ``part``'s head, best first (see
        :func:`planning_core.cell.library.fitting_candidates`); None when the tool has no
        library or the part no fastener head (the tool is then used as configured)."""
        cfg = self.cell.config.tool(name)
        if cfg.library is None or part not in self.heads:
            return None
        key = (name, part)
        if key not in self._choices:
            p = self.assembly.parts[part]
            self._choices[key] = fitting_candidates(
                cfg, p.name, p.label.fastener_type, 2.0 * self.heads[part].radius
            )
        return self._choices[key]

    def grasp_config(self, name: str, fitting: Fitting | None) -> ToolConfig:
        """The tool's configuration as the grasp sampler sees it: with a library fitting the
        fit to the head is already decided, so its opening is the fitting's largest head."""
        cfg = self.cell.config.tool(name)
        if fitting is None:
            return cfg
        widest = fitting.piece.head_max_m * (1.0 + HEAD_TOLERANCE)
        return cfg.model_copy(update={"max_opening_m": max(cfg.max_opening_m, widest)})

    def tool(self, name: str, part: int | None = None, fitting: Fitting | None = None) -> ToolSpec:
        """The tool ``name`` as used on ``part``: a driver's socket is fitted to the part's
        fastener head (:func:`socket_radius`), other tools are the same for every part; with
        ``fitting`` the driver carries that library bit / socket and extension."""
        if fitting is not None:
            fkey = f"{name}#{fitting.kind}{fitting.index}/{fitting.extension}@{fitting.head_m}"
            if fkey not in self.tools:
                self.tools[fkey] = ToolSpec.of(
                    self.cell, name, self.margin, tip_bore_m=fitting.bore_m, fitting=fitting
                )
            return self.tools[fkey]
        tip: float | None = None
        bore: float | None = None
        cfg = self.cell.config.tool(name).geometry
        if part is not None and part in self.heads and cfg.tip_radius_m is not None:
            ftype = self.assembly.parts[part].label.fastener_type
            hex_head = ftype in CLOSED_SOCKET
            tip = socket_radius(self.heads[part].radius, hex_head, cfg.tip_radius_m)
            if ftype in (FastenerType.NUT, FastenerType.WASHER):
                # a deep socket: its hex bore (across flats / 2 = cos 30 deg x across corners
                # / 2) takes the bolt end / threaded rod that protrudes from the nut; a
                # washer is slid off the same bolt end in a (magnetic) tube of that bore
                bore = float(np.cos(np.pi / 6)) * self.heads[part].radius
        key = name if tip is None else f"{name}@{tip:.4f}/{bore or 0.0:.4f}"
        if key not in self.tools:
            self.tools[key] = ToolSpec.of(self.cell, name, self.margin, tip, bore)
        return self.tools[key]

    def needs_camera(self, part: int) -> bool:
        """Must the part's head face a camera before it is removed (screws, bolts, nuts; not
        on a fixed stage whose cell says so: ``RotaryStageConfig.inspect_when_fixed``)?"""
        if not self.cell.stage_enabled and not self.cell.config.stage.inspect_when_fixed:
            return False
        label = self.assembly.parts[part].label
        return part in self.heads and label.fastener_type in CAMERA_FASTENERS

    def extent_along(self, part: int, direction: FloatArray) -> float:
        """Length (m) of the part along a unit direction (assembly frame)."""
        v = np.asarray(self.assembly.parts[part].mesh.vertices, dtype=float) @ direction
        return float(v.max() - v.min())

    def slide_clearance(self, part: int, direction: FloatArray, neighbours: list[int]) -> float:
        """How far (m) the part must travel along a unit direction (assembly frame) before all
        of it lies beyond every one of ``neighbours`` (the parts it slides along): past that
        it cannot touch them. 0 without neighbours."""
        if not neighbours:
            return 0.0
        lo = float((np.asarray(self.assembly.parts[part].mesh.vertices, dtype=float) @ direction).min())
        hi = max(
            float((np.asarray(self.assembly.parts[j].mesh.vertices, dtype=float) @ direction).max())
            for j in neighbours
        )
        return max(0.0, hi - lo)

    def part_mesh(self, part: int, T: FloatArray) -> trimesh.Trimesh:
        """The part's mesh placed in the cell frame by the product transform ``T``."""
        m = self.assembly.parts[part].mesh.copy()
        m.apply_transform(T)
        return m

    def target(self, part: int, direction: int, T: FloatArray) -> GraspTarget:
        R, t = T[:3, :3], T[:3, 3]
        head = self.heads.get(part)
        axis = self.structure.fastener_axes[part]
        return GraspTarget(
            index=part,
            name=self.assembly.parts[part].name,
            tool=self.structure.tools[part],
            removal_dir=R @ self.structure.directions[direction],
            fastener_axis=None if head is None else R @ axis,
            head_point=None if head is None else R @ head.point + t,
            head_radius=0.0 if head is None else head.radius,
        )

    def worlds(
        self,
        remaining: list[int],
        T: FloatArray,
        arm: int,
        arm_q: list[FloatArray] | None,
        sliding: list[int] | None = None,
    ) -> SceneWorlds:
        """The fixed worlds of a step: static cell + remaining parts (placed by ``T``) + the
        other arms frozen at ``arm_q`` (None: no other arms); with ``sliding`` also the worlds
        without those parts (and without the static cell) used during the extraction."""
        others = (
            []
            if arm_q is None
            else [
                ob for b, col in enumerate(self.colliders) if b != arm for ob in col.frozen_objects(arm_q[b])
            ]
        )
        static = list(self.cell.static_objects)
        labels = (
            list(self.cell.static_names)
            + [self.assembly.parts[j].name for j in remaining]
            + [
                f"arm {self.cell.arms[b].name}"
                for b, col in enumerate(self.colliders)
                if b != arm and arm_q is not None
                for _ in col.arm.collision_geometries
            ]
        )
        world = CollisionWorld(static + product_objects(self.parts, remaining, T) + others, labels)
        if sliding is None:
            return SceneWorlds(world)
        keep = [j for j in remaining if j not in set(sliding)]
        rest = product_objects(self.parts, keep, T) + others
        return SceneWorlds(world, CollisionWorld(static + rest), CollisionWorld(rest))

    def scene(
        self,
        arm: int,
        tool: str,
        worlds: SceneWorlds,
        carried: tuple[int, FloatArray] | None = None,
        part: int | None = None,
        fitting: Fitting | None = None,
    ) -> TaskScene:
        """Validity checker of ``arm`` with ``tool``; ``carried`` = (part, flange -> assembly);
        ``part`` (or the carried part) is the part worked on: it sizes a driver's socket;
        ``fitting``: the driver's library bit / socket + extension."""
        c = None
        if carried is not None:
            part, in_flange = carried
            c = Carried(
                part=part,
                geometry=self.parts.bvh(part),
                in_flange=in_flange,
                sphere=self.parts.sphere(part),
                box=self.parts.box(part),
            )
        worked = carried[0] if carried is not None else part
        spec = self.tool(tool, worked, fitting)
        return TaskScene(self.colliders[arm], worlds, spec, c, counter=self.checks)

    def clearance_distance(
        self,
        part: int,
        direction: int,
        T: FloatArray,
        world: CollisionWorld,
        start: float,
        stop: float,
        step: float,
    ) -> float | None:
        """Shortest extraction (m, from ``start`` in ``step`` s up to ``stop``) after which the
        part, translated along the removal direction, touches nothing in ``world``; None if
        it never gets clear (e.g. it slides along a support longer than ``stop``)."""
        d = T[:3, :3] @ self.structure.directions[direction]
        obj = fcl.CollisionObject(self.parts.bvh(part), fcl.Transform())
        for dist in np.arange(start, stop + 1e-9, step):
            P = T.copy()
            P[:3, 3] += dist * d
            set_pose(obj, P)
            if not world.collides(obj):
                return float(dist)
        return None

    def sliding_neighbours(self, part: int, direction: int, remaining: list[int]) -> list[int]:
        """Remaining parts touching ``part`` that do not block it along ``direction``: it may
        slide along them during the extraction (see :mod:`planning_core.motion.scene`)."""
        s = self.structure
        return [j for j in remaining if s.contact[part, j] and not s.blocking[direction, part, j]]
