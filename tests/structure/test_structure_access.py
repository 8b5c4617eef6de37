"""Driver access (opt-in): a part in the nut-runner's corridor blocks the fastener."""

from __future__ import annotations

import numpy as np
import pytest
from structure_builders import box, cylinder, drilled, make_assembly, screw

from planning_core.assembly.model import Assembly
from planning_core.cell import default_cell
from planning_core.levels import driver_corridor_of
from planning_core.options import PlanOptions
from planning_core.pipeline import plan
from planning_core.structure import StructureOptions, analyze
from planning_core.structure.access import BIT_MIN_RADIUS_M, socket_radius
from planning_core.structure.model import StructureAnalysis
from planning_core.structure.options import DriverCorridor


def _assembly(wall_gap_m: float, wall_height_m: float) -> Assembly:
    """Screw through a plate into the base, and a post standing ``wall_gap_m`` beside the
    screw's axis, ``wall_height_m`` tall above the plate."""
    r, rh = 0.0015, 0.00275
    base = box((0.12, 0.12, 0.02), (0, 0, 0.01))
    plate = drilled(box((0.06, 0.06, 0.004), (0, 0, 0.022)), [cylinder(r, 0.0, 0.03)])
    sc = screw((0.0, 0.0), z_tip=0.01, z_head_bottom=0.024, head_h=0.002, r=r, r_head=rh)
    post = box((0.01, 0.02, wall_height_m), (wall_gap_m + 0.005, 0.0, 0.024 + wall_height_m / 2))
    items = [
        ("base", base, "base"),
        ("plate", plate, "regular"),
        ("screw", sc, "screw"),
        ("post", post, "regular"),
    ]
    return make_assembly(items, "base")


def _product(wall_gap_m: float, wall_height_m: float) -> StructureAnalysis:
    return analyze(_assembly(wall_gap_m, wall_height_m), StructureOptions(driver_corridor=DriverCorridor()))


def _blocked_up_by(s: StructureAnalysis, name: str) -> bool:
    up = int(np.argmax(s.directions @ [0.0, 0.0, 1.0]))
    i_s, i_w = s.part_names.index("screw"), s.part_names.index(name)
    return bool(s.blocking[up, i_s, i_w])


@pytest.mark.parametrize(
    ("gap", "height", "blocked"),
    [
        (0.010, 0.15, True),  # 10 mm beside the axis, up to where the 25 mm body runs (80 mm up)
        (0.003, 0.02, True),  # 3 mm beside the axis: the 3.5 mm bit holder itself hits it
        (0.010, 0.05, False),  # the same post, only 50 mm tall: the slim socket passes it
        (0.040, 0.30, False),  # 40 mm away: the driver passes
        (0.010, 0.005, False),  # a low step 10 mm away: the socket clears it, the body starts 80 mm up
    ],
)
def test_parts_in_the_driver_corridor_block_the_fastener(gap: float, height: float, blocked: bool) -> None:
    s = _product(gap, height)
    assert _blocked_up_by(s, "post") is blocked
    assert not _blocked_up_by(s, "plate")  # the part the screw fixes never blocks its driver
    notes = [n for n in s.notes if n.startswith("driver access")]
    assert bool(notes) is blocked


def test_corridor_is_off_for_the_bare_analysis_and_sized_per_head() -> None:
    assert StructureOptions().driver_corridor is None  # analyze() alone: the geometry only
    assert socket_radius(0.00275, False, 0.0175) == BIT_MIN_RADIUS_M  # small screw: the bit holder
    assert socket_radius(0.0046, True, 0.0175) == pytest.approx(0.0070)  # M5 hex: head + wall, 0.5 mm steps
    assert socket_radius(0.05, True, 0.0175) == 0.0175  # never above the set's largest socket
    c = DriverCorridor.of_tool(0.03, 0.2, None, 0.0)
    assert (c.tip_length_m, c.body_radius_m, c.body_length_m) == (0.0, 0.03, 0.2)


def test_plans_use_it_by_default_with_the_cells_driver() -> None:
    plain = default_cell()
    others = {f"{a}_{k}_driver" for a in "ab" for k in ("compact", "angle")}
    plain.tools = [t for t in plain.tools if t.name not in others]
    for t in plain.tools:
        t.library = None
    assert driver_corridor_of(plain) == (DriverCorridor(),)  # the default nut-runner, no library
    # with the tool library: what every fitting of each driver needs (the shortest bit /
    # socket, then the slimmest bar up to the shortest fitting's body end; an angle head's
    # housing across the axis), one corridor per distinct driver
    inline, compact, angle = driver_corridor_of(default_cell())
    assert inline.tip_length_m == 0.05 and inline.body_radius_m == 0.005 and inline.max_tip_radius_m > 0.02
    assert (compact.body_radius_m, compact.body_length_m) == (0.02, 0.09)
    assert angle.tip_length_m == 0.03 and (angle.body_radius_m, angle.body_length_m) == (0.0125, 0.025)
    # a post 4 mm beside the screw's axis, above the head, is in every fitting's way; one 10 mm
    # away only in the wide nut-runner body's (the motion level tries the fittings for that)
    on = plan(_assembly(0.004, 0.15), default_cell(), stop_after="structure").structure  # default: on
    opts = PlanOptions.model_validate({"structure": {"driver_access": False}})
    off = plan(_assembly(0.004, 0.15), default_cell(), opts, stop_after="structure").structure
    assert off is not None and on is not None
    assert not _blocked_up_by(off, "post") and _blocked_up_by(on, "post")
    wide = plan(_assembly(0.010, 0.15), default_cell(), stop_after="structure").structure
    assert wide is not None and not _blocked_up_by(wide, "post")
