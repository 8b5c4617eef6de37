"""The reachability pre-check's reason names every stage angle's failure, not the last one's."""

from __future__ import annotations

import numpy as np

from planning_core.motion.reach import angle_failures

A = [float(np.deg2rad(d)) for d in (0, 90, 180, 270)]


def test_alike_failures_at_every_angle_read_as_one() -> None:
    why = angle_failures({a: "fastener head faces no camera" for a in A}, len(A))
    assert why == "fastener head faces no camera at every allowed stage angle"


def test_different_failures_are_listed_with_their_angles() -> None:
    failures = {
        A[0]: "fastener head faces no camera",
        A[1]: "IK: no solution at the grasp",
        A[2]: "fastener head faces no camera",
        A[3]: "fastener head faces no camera",
    }
    why = angle_failures(failures, len(A))
    # the real obstacle at 90 deg is not hidden behind the camera rule of the last angle
    assert (
        why
        == "angle 0, 180, 270 deg: fastener head faces no camera; angle 90 deg: IK: no solution at the grasp"
    )


def test_a_fixed_stage_gives_the_bare_reason() -> None:
    assert angle_failures({0.0: "removal direction faces away from the arm"}, 1) == (
        "removal direction faces away from the arm"
    )
