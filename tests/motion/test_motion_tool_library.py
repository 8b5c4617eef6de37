"""The driver's bit / socket / extension library in the motion level (issue 10, item 4).

Real CAD (``examples/assemblies``, loaded as the CLI does): a Sprinkler screw the plain
driver cannot reach collision-free takes a slim bit, the Controller_Box's M30 plastic nuts
(40 mm across corners, wider than the plain driver's 30 mm socket set) a 40+ mm socket. On a
box product: the smallest fitting is chosen, a bit change between two steps of an arm is a
tool change with the library's time (and an S1 job of the schedule), and a driver without a
library plans as before.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from motion_fixtures import PZ, Spec, build, on_stage_top, plate_with_holes

from planning_core.assembly import load_assembly
from planning_core.assembly.model import FastenerType, PartKind, Tool
from planning_core.cell import Cell, CellConfig, default_cell
from planning_core.cell.placement import product_on_stage
from planning_core.levels import driver_corridor_of
from planning_core.motion import MotionOptions, plan_motions, recheck_plan
from planning_core.motion.context import MotionContext
from planning_core.motion.model import MotionPlan
from planning_core.schedule.build import problem_from_motion
from planning_core.sequence.result import RemovalStep
from planning_core.structure import StructureOptions, analyze
from planning_core.task.model import Allocation, TaskObjectives

OPTIONS = MotionOptions(seed=3)


def _without_library(cfg: CellConfig) -> CellConfig:
    """The cell as before the library (and the angle nut-runner, whose head takes its bits)."""
    out = cfg.model_copy(deep=True)
    out.tools = [t for t in out.tools if t.geometry.angle_head is None]
    for arm in out.arms:
        arm.tools = [n for n in arm.tools if any(t.name == n for t in out.tools)]
    for t in out.tools:
        t.library = None
    return out


def _real(path: Path) -> tuple[Any, Any, Cell, MotionContext]:
    """Assembly, structure, cell and motion context as the pipeline builds them (CLI defaults)."""
    asm = load_assembly(path)
    cfg = product_on_stage(default_cell(), asm.bounds)
    s = analyze(asm, StructureOptions(driver_corridor=driver_corridor_of(cfg)))
    cell = Cell.build(cfg)
    return asm, s, cell, MotionContext.build(asm, s, cell, MotionOptions(seed=1))


def _grasps(ctx: MotionContext, part: int, remaining: list[int], angle: float, fitting: Any) -> int:
    """Collision-free coaxial grasps of ``a_driver`` (plain when ``fitting`` is False)."""
    s, cell = ctx.structure, ctx.cell
    d = int(np.argmax(s.directions @ -s.fastener_axes[part]))  # out along the head side
    T = cell.product_transform(angle)
    world = ctx.worlds(remaining, T, 0, None).world
    if fitting is False:
        tool = (cell.config.tool("a_driver").model_copy(update={"library": None}), ctx.tool("a_driver", part))
    else:
        tool = (ctx.grasp_config("a_driver", fitting), ctx.tool("a_driver", part, fitting))
    rng = np.random.default_rng(0)
    return len(ctx.sampler.sample(ctx.target(part, d, T), ctx.part_mesh(part, T), [world], tool, rng, 4))


@pytest.fixture(scope="module")
def sprinkler(real_assemblies: Path) -> tuple[Any, Any, Cell, MotionContext]:
    return _real(real_assemblies / "cr10" / "Sprinkler_assembly")


@pytest.mark.parametrize("name", ["M3__18_Flush_Head_Screw", "M3X4_Screw"])
def test_sprinkler_screw_takes_a_slim_bit_where_the_plain_driver_collided(sprinkler, name: str) -> None:  # type: ignore[no-untyped-def]
    asm, _, _, ctx = sprinkler
    p = asm.index_of(name)
    gone = {asm.index_of(n) for n in ("D4_Teflon_tube", "Pneumatic_joint")}  # removed first
    remaining = [j for j in range(len(asm.parts)) if j != p and j not in gone]
    choice = ctx.fittings("a_driver", p)
    assert choice is not None and choice.fittings
    first = choice.fittings[0]
    assert first.kind == "bit" and first.extension_m == 0.0 and first.radius_m <= 0.003
    # the plain driver's bit holder (as wide as the head, at least 3.5 mm) hits a neighbour
    assert _grasps(ctx, p, remaining, 0.0, False) == 0
    assert _grasps(ctx, p, remaining, 0.0, first) > 0


def test_controller_box_m30_nut_gets_a_40mm_socket(real_assemblies: Path) -> None:
    asm, _, cell, ctx = _real(real_assemblies / "cr10" / "Controller_Box")
    nut = asm.index_of("M30_Plastic_nut")
    assert 2 * ctx.heads[nut].radius > cell.config.tool("a_driver").max_opening_m  # > 30 mm
    choice = ctx.fittings("a_driver", nut)
    assert choice is not None and choice.fittings
    f = choice.fittings[0]
    assert f.kind == "socket" and f.piece.head_max_m >= 0.040 and f.bore_m is not None
    assert f.piece.head_min_m <= 2 * ctx.heads[nut].radius <= f.piece.head_max_m
    # the plain driver refuses the head; the socket has collision-free grasps once the
    # support tube's neighbours are out (at some stage angle)
    remaining = [j for j in range(len(asm.parts)) if j != nut]
    assert all(_grasps(ctx, nut, remaining, a, False) == 0 for a in cell.allowed_angles)
    assert "head 40 mm wider than the driver's 30 mm" in ctx.sampler.last_reason  # type: ignore[attr-defined]
    assert any(_grasps(ctx, nut, remaining, a, g) > 0 for a in cell.allowed_angles for g in choice.fittings)


def _tool_grasps(ctx: MotionContext, tool: str, part: int, remaining: list[int], angle: float) -> int:
    """Collision-free coaxial grasps of ``tool`` over its fittings for ``part``."""
    choice = ctx.fittings(tool, part)
    assert choice is not None
    s, cell = ctx.structure, ctx.cell
    d = int(np.argmax(s.directions @ -s.fastener_axes[part]))
    T = cell.product_transform(angle)
    world = ctx.worlds(remaining, T, 0, None).world
    n = 0
    for f in choice.fittings:
        spec = (ctx.grasp_config(tool, f), ctx.tool(tool, part, f))
        rng = np.random.default_rng(0)
        n += len(ctx.sampler.sample(ctx.target(part, d, T), ctx.part_mesh(part, T), [world], spec, rng, 4))
    return n


def test_controller_box_board_screw_inside_the_casing_takes_the_angle_driver(real_assemblies: Path) -> None:
    """The hot-bed board's screw faces sideways inside the casing, 6 mm from the wall it
    faces away from and 10 mm below the open bottom: an inline driver would have to pass
    through the opposite wall (or every part between), the angle nut-runner's body leaves
    through the opening while its bit drives the head."""
    asm, _, cell, ctx = _real(real_assemblies / "cr10" / "Controller_Box")
    screw = asm.index_of("M3X4_Pan_Head_Screw008")
    # what the sequence removes first: the bottom cover and what stands on the screw's axis
    gone = {asm.index_of(n) for n in ("Bottom_cover", "Power_Supply", "Power_supply_socket", "Switch")}
    remaining = [j for j in range(len(asm.parts)) if j != screw and j not in gone]
    angles = cell.allowed_angles
    for inline in ("a_driver", "a_compact_driver"):
        assert all(_tool_grasps(ctx, inline, screw, remaining, a) == 0 for a in angles), inline
    assert any(_tool_grasps(ctx, "a_angle_driver", screw, remaining, a) > 0 for a in angles)


def _open_box() -> tuple[Any, Any]:
    """An open-top box (200 mm, walls 120 mm high) with a board against its -x wall, held by a
    screw whose head faces +x, 22 mm below the rim: sideways, inside the box."""
    w, h, t = 0.1, 0.12, 0.005
    box = [
        ((-w, -w, 0.0), (w, w, t)),
        ((-w, -w, t), (-w + t, w, h)),
        ((w - t, -w, t), (w, w, h)),
        ((-w + t, -w, t), (w - t, -w + t, h)),
        ((-w + t, w - t, t), (w - t, w, h)),
    ]
    x0, x1 = -w + t, -w + t + 0.004  # the board, 4 mm thick, with a 3.4 mm hole for the screw
    board = [
        ((x0, -0.04, 0.03), (x1, 0.04, 0.0933)),
        ((x0, -0.04, 0.0967), (x1, 0.04, 0.11)),
        ((x0, -0.04, 0.0933), (x1, -0.0017, 0.0967)),
        ((x0, 0.0017, 0.0933), (x1, 0.04, 0.0967)),
    ]
    head = ((x1, -0.003, 0.092), (x1 + 0.003, 0.003, 0.098))
    shank = ((x0 + 0.0005, -0.0015, 0.0935), (x1, 0.0015, 0.0965))
    specs = [
        Spec("box", box, PartKind.BASE, Tool.GRIPPER),
        Spec("board", board, PartKind.REGULAR, Tool.GRIPPER),
        Spec("screw", [head, shank], PartKind.FASTENER, Tool.DRIVER, FastenerType.SCREW, (-1.0, 0.0, 0.0)),
    ]
    return build(specs, "open-box")


def test_sideways_screw_inside_an_open_box_is_driven_by_the_angle_head() -> None:
    """The inline drivers' bodies would pass through the opposite wall; the arm changes to the
    angle nut-runner, whose body leaves through the open top. The plan names the tool, and the
    independent re-check of the trajectory (with that tool's geometry) finds nothing."""
    asm, s = _open_box()
    cell = Cell.build(on_stage_top())
    screw = asm.index_of("screw")
    steps = [RemovalStep(screw, 0)]  # +x, out of the head
    alloc = Allocation(arms=[0], tools=[Tool.DRIVER], objectives=TaskObjectives(0, 0, 0), tool_changes=0)
    mp = plan_motions(asm, s, steps, alloc, cell, OPTIONS)
    task = mp.tasks[0]
    assert task.planned, task.reason
    assert task.tool_name == "a_angle_driver" and task.tool_detail == "a_angle_driver + PH2 bit"
    assert task.to_dict()["tool_name"] == "a_angle_driver"
    assert recheck_plan(asm, s, steps, mp, cell, OPTIONS) == []
    # without the angle head the step is not planned, and the reason names the inline tools' hits
    inline = on_stage_top()
    inline.tools = [t for t in inline.tools if t.geometry.angle_head is None]
    for arm in inline.arms:
        arm.tools = [n for n in arm.tools if "angle" not in n]
    alone = plan_motions(asm, s, steps, alloc, Cell.build(inline), OPTIONS).tasks[0]
    assert not alone.planned and "collides" in (alone.reason or "")


# ---- a box product: two screws of different heads on one plate -------------------------
def _two_screws(r_small: float = 0.0028) -> tuple[Any, Any]:
    t = 0.02
    base = plate_with_holes(0.34, t, [(-0.1, 0.0), (0.1, 0.0)])

    def screw(name: str, x: float, r_head: float) -> Spec:
        return Spec(
            name,
            [],
            PartKind.FASTENER,
            Tool.DRIVER,
            FastenerType.SCREW,
            (0.0, 0.0, -1.0),
            cylinders=[((x, 0.0, t), r_head, 0.004, 0.0), ((x, 0.0, t - 0.016), r_head / 2, 0.016, 0.0)],
        )

    specs = [
        Spec("base", base, PartKind.BASE, Tool.GRIPPER),
        screw("pan_head_small", -0.1, r_small),  # 5.6 mm head: PH1
        screw("pan_head_large", 0.1, 0.006),  # 12 mm head: PH3
    ]
    return build(specs, "two-screws")


def _plan(cfg: CellConfig) -> tuple[Any, Any, list[RemovalStep], Allocation, MotionPlan, Cell]:
    asm, s = _two_screws()
    steps = [RemovalStep(asm.index_of("pan_head_small"), PZ), RemovalStep(asm.index_of("pan_head_large"), PZ)]
    alloc = Allocation(
        arms=[0, 0], tools=[Tool.DRIVER, Tool.DRIVER], objectives=TaskObjectives(0, 0, 0), tool_changes=1
    )
    cell = Cell.build(cfg)
    return asm, s, steps, alloc, plan_motions(asm, s, steps, alloc, cell, OPTIONS), cell


@pytest.fixture(scope="module")
def library_plan() -> tuple[Any, Any, list[RemovalStep], Allocation, MotionPlan, Cell]:
    return _plan(on_stage_top(True))


def test_smallest_fitting_is_chosen_and_recorded(library_plan) -> None:  # type: ignore[no-untyped-def]
    asm, s, steps, _, plan, cell = library_plan
    assert [t.reason for t in plan.tasks] == [None, None]
    small, large = plan.tasks
    # open heads on a flat plate: no extension needed, the bit made for the head
    assert small.tool_detail == "a_driver + PH1 bit"
    assert large.tool_detail == "a_driver + PH3 bit"
    assert small.fitting is not None and small.fitting.extension_m == 0.0
    assert small.to_dict()["tool_detail"] == "a_driver + PH1 bit"
    # the trajectory reaches the grasp with the fitted driver's TCP (body + bit: 0.19 m)
    spec_tcp = 0.14 + 0.05
    arm = cell.arms[0]
    Q = np.array([w.q for w in small.trajectory])
    from planning_core.cell.library import fitting_tcp

    tcp = fitting_tcp(cell.config.tool("a_driver"), small.fitting)
    assert tcp[2, 3] == pytest.approx(spec_tcp)
    pts = (arm.fk(Q) @ tcp)[:, :3, 3]
    assert np.min(np.linalg.norm(pts - np.asarray(small.grasp_pose)[:3, 3], axis=1)) < 1e-4
    assert recheck_plan(asm, s, steps, plan, cell) == []


def test_bit_change_between_two_steps_is_a_tool_change(library_plan) -> None:  # type: ignore[no-untyped-def]
    asm, _, steps, alloc, plan, cell = library_plan
    lib = cell.config.tool("a_driver").library
    assert lib is not None
    by_step = {c.step: c for c in plan.tool_changes}
    # step 0: gripper -> driver at the station (the first bit is mounted with it, no extra)
    assert by_step[0].from_tool is Tool.GRIPPER and by_step[0].fitting_s == 0.0
    # step 1: PH1 -> PH3 on the same driver: the library's change time on S1
    c = by_step[1]
    assert (c.from_tool, c.to_tool) == (Tool.DRIVER, Tool.DRIVER)
    assert c.duration_s == pytest.approx(lib.change_time_s) and c.fitting_s == pytest.approx(
        lib.change_time_s
    )
    assert c.detail == "a_driver: PH1 bit -> PH3 bit"
    assert plan.to_json()["tool_changes"][1]["fitting_s"] == pytest.approx(lib.change_time_s)
    names = [p.name for p in asm.parts]
    problem = problem_from_motion(steps, alloc, plan, names)
    assert [j.tool_change_s for j in problem.jobs][1] == pytest.approx(lib.change_time_s)


def test_driver_without_library_behaves_as_before() -> None:
    asm, s, _, _, plan, cell = _plan(_without_library(on_stage_top(True)))
    assert [t.reason for t in plan.tasks] == [None, None]
    assert all(t.tool_detail is None and t.fitting is None for t in plan.tasks)
    # one station change, no fitting change; the configured TCP and the head-sized tip
    assert [(c.step, c.fitting_s) for c in plan.tool_changes] == [(0, 0.0)]
    ctx = MotionContext.build(asm, s, cell, OPTIONS)
    part = asm.index_of("pan_head_large")
    assert ctx.fittings("a_driver", part) is None
    spec = ctx.tool("a_driver", part)
    assert np.allclose(spec.tcp, cell.tool_tcp("a_driver"))
    assert spec.extra[0][0].radius == pytest.approx(0.006 + min(ctx.margin, 0.0005))


def test_fittings_follow_the_collisions_shortest_extension_first(library_plan) -> None:  # type: ignore[no-untyped-def]
    """A bridge 60-70 mm above the small screw's head, with a hole just wide enough for the
    extension bar and bit: the body (r 25 mm) meets it without an extension (it starts 50 mm
    above the head, behind the bit), and clears it with the 75 mm one."""
    t = 0.02
    hole = 0.018  # half-width: the bar (5 mm) passes with room, the body (25 mm) does not
    top = t + 0.004 + 0.06  # 60 mm above the head's top
    x = -0.1
    wall = [
        ((x - 0.08, -0.08, top), (x - hole, 0.08, top + 0.01)),
        ((x + hole, -0.08, top), (x + 0.08, 0.08, top + 0.01)),
        ((x - hole, -0.08, top), (x + hole, -hole, top + 0.01)),
        ((x - hole, hole, top), (x + hole, 0.08, top + 0.01)),
    ]
    asm2, s2 = build(
        [
            Spec("base", plate_with_holes(0.34, t, [(-0.1, 0.0), (0.1, 0.0)]), PartKind.BASE, Tool.GRIPPER),
            Spec(
                "pan_head_small",
                [],
                PartKind.FASTENER,
                Tool.DRIVER,
                FastenerType.SCREW,
                (0.0, 0.0, -1.0),
                cylinders=[((x, 0.0, t), 0.0028, 0.004, 0.0), ((x, 0.0, t - 0.016), 0.0014, 0.016, 0.0)],
            ),
            Spec("bridge", wall, PartKind.REGULAR, Tool.GRIPPER),
        ],
        "screw-under-bridge",
    )
    cell = library_plan[5]
    ctx = MotionContext.build(asm2, s2, cell, OPTIONS)
    p = asm2.index_of("pan_head_small")
    choice = ctx.fittings("a_driver", p)
    assert choice is not None
    labels = [f.label for f in choice.fittings]
    assert labels == ["PH1 bit", "PH1 bit + 75 mm extension", "PH1 bit + 150 mm extension"]
    remaining = [asm2.index_of("base"), asm2.index_of("bridge")]
    hits = [_grasps(ctx, p, remaining, 0.0, f) for f in choice.fittings]
    assert hits[0] == 0 and hits[1] > 0
    # the motion level takes the first fitting that is collision-free
    steps = [RemovalStep(p, PZ)]
    alloc = Allocation(arms=[0], tools=[Tool.DRIVER], objectives=TaskObjectives(0, 0, 0), tool_changes=1)
    plan = plan_motions(asm2, s2, steps, alloc, cell, OPTIONS)
    assert plan.tasks[0].reason is None, plan.tasks[0].reason
    assert plan.tasks[0].tool_detail == "a_driver + PH1 bit + 75 mm extension"
    lib = cell.config.tool("a_driver").library
    assert lib is not None
    ext = lib.extensions[1]
    assert plan.tasks[0].operation_s == pytest.approx(
        cell.config.tool("a_driver").operation_time_s + ext.extra_time_s
    )


def _task(step: int, part: int, tool: Tool, reason: str | None = None) -> Any:
    from planning_core.motion.model import TaskMotion

    return TaskMotion(
        step=step,
        part=part,
        name=f"part{part}",
        arm=0,
        tool=tool,
        stage_angle_rad=0.0,
        stage_offset_m=(0.0, 0.0, 0.0),
        grasp_pose=None,
        trajectory=[],
        duration_s=5.0 if reason is None else 0.0,
        operation_s=1.0,
        reason=reason,
    )


def test_schedule_keeps_a_bit_change_after_excluded_steps() -> None:
    """Excluded steps' station changes are merged as before; a fitting change stays."""
    from planning_core.motion.model import ToolChange

    names = [f"part{i}" for i in range(4)]
    steps = [RemovalStep(part=p, direction=0) for p in (1, 2, 3)]
    tools = [Tool.GRIPPER, Tool.DRIVER, Tool.DRIVER]
    alloc = Allocation(arms=[0, 0, 0], tools=tools, objectives=TaskObjectives(0, 0, 0), tool_changes=0)
    # driver -> gripper for a failed step, then back to the driver with a bit change: the arm
    # still holds the driver, so only the bit change (3 s) remains
    plan = MotionPlan(
        tasks=[_task(0, 1, Tool.GRIPPER, "no grasp"), _task(1, 2, Tool.DRIVER), _task(2, 3, Tool.DRIVER)],
        tool_changes=[
            ToolChange(0, 0, Tool.DRIVER, Tool.GRIPPER, 9.0),
            ToolChange(1, 0, Tool.GRIPPER, Tool.DRIVER, 12.0, fitting_s=3.0, detail="x"),
            ToolChange(2, 0, Tool.DRIVER, Tool.DRIVER, 3.0, fitting_s=3.0, detail="y"),
        ],
        pose_adjustments=[],
    )
    jobs = problem_from_motion(steps, alloc, plan, names).jobs
    assert [j.tool_change_s for j in jobs] == [3.0, 3.0]
    # gripper held, a failed driver step changed to the driver; the next planned driver step
    # has only a bit change of its own: it needs the station change too
    plan = MotionPlan(
        tasks=[_task(0, 1, Tool.DRIVER, "no path"), _task(1, 2, Tool.DRIVER)],
        tool_changes=[
            ToolChange(0, 0, Tool.GRIPPER, Tool.DRIVER, 12.0),
            ToolChange(1, 0, Tool.DRIVER, Tool.DRIVER, 3.0, fitting_s=3.0),
        ],
        pose_adjustments=[],
    )
    alloc2 = Allocation(
        arms=[0, 0], tools=[Tool.DRIVER, Tool.DRIVER], objectives=TaskObjectives(0, 0, 0), tool_changes=0
    )
    jobs = problem_from_motion(steps[:2], alloc2, plan, names).jobs
    assert [j.tool_change_s for j in jobs] == [15.0]
