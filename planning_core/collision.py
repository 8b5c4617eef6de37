"""python-fcl helpers shared by the cell model and the motion level (no planning here)."""

from __future__ import annotations

import fcl
import numpy as np
import numpy.typing as npt


def fcl_transform(T: npt.NDArray[np.float64]) -> fcl.Transform:
    """The fcl transform of a 4x4 homogeneous pose (rotation and translation, metres)."""
    return fcl.Transform(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))
