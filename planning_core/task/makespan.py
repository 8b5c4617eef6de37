"""A quick makespan estimate of an arm assignment (ours, issue 11): the task level's choice rule.

The three task objectives (paper §IV-C) are proxies: ``f_parallel`` rewards alternating arms
(one arm's tool change can overlap the other arm's work), ``f_change`` rewards few changes.
Their sum picked strict alternation on the condenser with the paper's cell (seed 1: 37 tool
changes where the fewest-changes member of the same front had 24). The ``min_makespan``
choice rule (:func:`planning_core.task.ga.choose`) returns the front member whose
*estimated* schedule is shortest, with the schedule level's rules applied to nominal times:

* the disassembly tasks (S3) run one after the other in removal order (the CP model
  serialises them; parallel S3 is not assumed, so the estimate is an upper bound of that);
* an arm's tool change (S1) starts after its previous S3 ends and must end before its next
  S3 starts; it may overlap the other arm's S3 (that is what alternation buys);
* a stage turn (S2) overlaps no S3 and no S1: it adds its time to the chain. Turns sit where
  :func:`planning_core.task.objectives.stage_turns` puts them (the running intersection of
  the steps' angle masks).

Times in seconds, nominal (the motion level has not run yet): a step's S3 is its tool
kind's operation time plus ``motion_s``; a change of tool at the station ``station_s``
(change time plus travel), of a driver's fitting only ``fitting_s``, a turn ``turn_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planning_core.task.objectives import FIRST_FITTING_CODE, TaskContext

__all__ = ["DEFAULT_TIMES", "StepTimes", "estimated_makespan"]


@dataclass(frozen=True)
class StepTimes:
    """Nominal times (s) of the estimate (see the module doc).

    ``operation_s[c]`` is the operation time of tool kind ``c`` (0 gripper, 1 suction,
    2 driver; setup codes of fittings count as drivers); ``motion_s`` the approach, retreat
    and drop-off travel of one removal; ``station_s`` a tool change at the station including
    the travel to it and back; ``fitting_s`` a change of bit / socket / extension only
    (also at the station, so with the travel); ``turn_s`` one pose adjustment of the stage.
    """

    operation_s: tuple[float, float, float]
    motion_s: float
    station_s: float
    fitting_s: float
    turn_s: float

    def change_s(self, held: int, code: int) -> float:
        """Time to go from setup ``held`` (-1: unknown, a free first mount) to ``code``."""
        if held < 0 or held == code:
            return 0.0
        if held >= FIRST_FITTING_CODE and code >= FIRST_FITTING_CODE:
            return self.fitting_s  # same driver, another fitting
        return self.station_s


DEFAULT_TIMES = StepTimes(
    operation_s=(1.5, 1.0, 4.0), motion_s=4.6, station_s=10.5, fitting_s=5.5, turn_s=2.0
)
"""The built-in cells' times at rated speed (measured on the condenser with the paper cell:
a removal's motion took 4.6 s besides the operation, a station change 10.6 s with travel)."""


def estimated_makespan(
    ctx: TaskContext, arms: npt.NDArray[np.int64], times: StepTimes | None = None, overlap: bool = True
) -> float:
    """The estimated makespan (s) of assignment ``arms`` for the order of ``ctx`` (``times``:
    ``ctx.times``, else :data:`DEFAULT_TIMES`). ``overlap=False``: no tool change overlaps
    the other arm's work (every change on the chain: the upper bound the choice rule uses)."""
    times = times or ctx.times or DEFAULT_TIMES
    arms_l = [int(a) for a in np.asarray(arms, dtype=np.int64)]
    codes = ctx.tools.tolist()
    held = ctx.initial_tools.tolist()
    free = [0.0] * ctx.n_arms  # when each arm's previous S3 ended
    masks = (
        None
        if ctx.angle_masks is None
        else ctx.angle_masks[np.arange(ctx.n), np.asarray(arms_l, dtype=np.int64)].tolist()
    )
    current = ctx.start_mask
    t = 0.0  # end of the chain so far (the last S3 or stage turn)
    for k, a in enumerate(arms_l):
        code = int(codes[k])
        if masks is not None and masks[k]:
            both = current & masks[k]
            if both:
                current = both
            else:  # a turn: after the previous S3 (S2 overlaps no S3)
                current = masks[k]
                t += times.turn_s
        change = times.change_s(int(held[a]), code)
        start = max(t, free[a] + change) if overlap else t + change
        t = start + times.operation_s[min(code, 2)] + times.motion_s
        free[a] = t
        held[a] = code
    return t
