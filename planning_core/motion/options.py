"""Options of the motion level (all lengths metres, angles radians, times seconds)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MotionOptions:
    """Knobs of :func:`planning_core.motion.plan_motions` and :func:`reachability`.

    Randomness (grasp sampling, stage offsets, RRT-Connect sampling) is drawn from
    ``numpy.random.default_rng(seed)`` only, so the same input and seed give the same plan.
    """

    seed: int = 0
    # --- grasps -------------------------------------------------------------------------
    grasp_candidates: int = 12  # grasp candidates kept per part (collision-free, best first)
    grasp_tries: int = 6  # of those, how many go through IK / paths per stage choice
    surface_samples: int = 160  # surface points drawn per part to look for grasps
    antipodal_cone_rad: float = 0.26  # ~15 deg: normals anti-parallel within this cone
    suction_flatness_m: float = 0.0015  # max deviation of the patch from the tangent plane
    approach_rotations: int = 7  # gripper: 0, +-30, +-60, +-90 deg about the closing axis
    # --- IK and Cartesian segments --------------------------------------------------------
    pregrasp_backoff_m: float = 0.06  # pre-grasp = grasp moved back along the approach axis
    extraction_margin_m: float = 0.03  # lift = part extent along the removal direction + this
    max_extraction_m: float = 0.35
    cartesian_step_m: float = 0.01  # IK every this much along straight approach / extraction
    max_joint_step_rad: float = 0.25  # a bigger jump between Cartesian IK samples = wrist flip
    contact_ignore_m: float = 0.004  # carried part may touch its neighbours for this long
    ik_attempts: int = 6
    # --- RRT-Connect (OMPL) ---------------------------------------------------------------
    # wall-clock cap per query, a safety net only: at 0.5 s it ended queries before their check
    # budget on a loaded machine, so the same seed gave different plans (quickstart: 64 vs 66
    # of 73 removals planned in two runs); 2500 checks take 0.1-0.4 s here when idle
    rrt_time_s: float = 5.0
    rrt_max_checks: int = 2500  # deterministic budget: validity checks per query
    step_max_checks: int = 25000  # deterministic budget of one step over all its attempts
    extraction_step_m: float = 0.01  # lift grows by this until the part is clear
    validity_resolution_rad: float = 0.01  # joint-space collision-check step along edges
    clearance_m: float = 0.005  # planning margin: link hulls and tool radius grown by this
    # --- arms -----------------------------------------------------------------------------
    # a step its assigned arm cannot do is tried on the other arms (their tools, a tool change
    # as needed) before it is left in place; the allocation is updated and noted
    arm_failover: bool = True
    # --- rotary stage ---------------------------------------------------------------------
    offset_attempts: int = 3  # random stage offsets tried when the nominal pose fails
    facing_min: float = -0.2  # cos of the angle between removal direction and arm direction
    # --- reachability ---------------------------------------------------------------------
    reach_grasp_candidates: int = 6
    reach_directions: int = 2  # least-blocked directions tried per part
    reach_ik_attempts: int = 3  # IK restarts per pose (a failing IK costs its full timeout)
    # --- dense re-check (tests / validation) ----------------------------------------------
    recheck_step_rad: float = 0.01
