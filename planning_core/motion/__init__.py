"""planning_core.motion: stage angles & cameras, grasps, IK, RRT-Connect, timing, reachability.

Public API::

    reachability(assembly, structure, cell, options=None) -> Reachability
    plan_motions(assembly, structure, steps, allocation, cell, options, progress=None, cancel=None)
        -> MotionPlan
    recheck_plan(assembly, structure, steps, plan, cell, options=None) -> list[str]

Frames: cell frame (origin on the stage axis at the stage top, +z up), metres, radians,
seconds; see :mod:`planning_core.motion.model`.
"""

from planning_core.motion.grasps import AnalyticGraspSampler, Grasp, GraspSampler, GraspTarget
from planning_core.motion.model import JointWaypoint, MotionPlan, PoseAdjustment, TaskMotion, ToolChange
from planning_core.motion.motions import plan_motions
from planning_core.motion.options import MotionOptions
from planning_core.motion.reach import Reachability, reachability
from planning_core.motion.recheck import recheck_plan

__all__ = [
    "AnalyticGraspSampler",
    "Grasp",
    "GraspSampler",
    "GraspTarget",
    "JointWaypoint",
    "MotionOptions",
    "MotionPlan",
    "PoseAdjustment",
    "Reachability",
    "TaskMotion",
    "ToolChange",
    "plan_motions",
    "reachability",
    "recheck_plan",
]
