"""Bring imported geometry into the assembly frame: metres, +z up, welded, finite.

The product is never re-centred: CAD coordinates are kept, only scaled to metres and
rotated so that the file's up direction becomes +z (gravity -z).
"""

from __future__ import annotations

import logging

import numpy as np
import numpy.typing as npt
import trimesh
from scipy.spatial.transform import Rotation

from planning_core.assembly.manifest import UpAxis
from planning_core.errors import InputError

log = logging.getLogger(__name__)

Matrix4 = npt.NDArray[np.float64]

# Proper rotations (det +1) taking the file's up direction onto +z. For +-x and +-y we
# use a single 90 degree turn about the other horizontal axis; for -z a half turn about x.
_UP_ROTATIONS: dict[str, npt.NDArray[np.float64]] = {
    "+z": np.eye(3),
    "-z": np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),  # Rx(180)
    "+y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),  # Rx(+90): +y -> +z
    "-y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # Rx(-90): -y -> +z
    "+x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),  # Ry(-90): +x -> +z
    "-x": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),  # Ry(+90): -x -> +z
}

# A mesh whose bounding-box diagonal exceeds this many file units is taken to be in
# millimetres (no real product is 20 m across); anything smaller is taken as metres.
MM_GUESS_DIAGONAL = 20.0


def up_axis_rotation(up_axis: UpAxis | str) -> Matrix4:
    """4x4 rotation mapping the file's ``up_axis`` (e.g. ``"-y"``) onto +z."""
    try:
        r = _UP_ROTATIONS[up_axis]
    except KeyError:
        raise InputError(
            f"Unknown up axis {up_axis!r}; use one of {sorted(_UP_ROTATIONS)}.",
            code="invalid-manifest",
            field="up_axis",
        ) from None
    out = np.eye(4)
    out[:3, :3] = r
    return out


def scale_matrix(scale: float) -> Matrix4:
    """4x4 uniform scale."""
    out = np.eye(4)
    out[:3, :3] *= scale
    return out


def placement_matrix(values: list[float], part: str | None = None) -> Matrix4:
    """4x4 placement from ``[x, y, z, rx, ry, rz]`` (file units; radians).

    The angles are extrinsic x-y-z Euler angles (scipy ``"xyz"``: rotate about the fixed
    x, then y, then z axis), i.e. ``R = Rz(rz) @ Ry(ry) @ Rx(rx)``; the rotation is
    applied first, then the translation.
    """
    vals = np.asarray(values, dtype=float)
    if vals.shape != (6,) or not np.all(np.isfinite(vals)):
        raise InputError(
            f"Placement of part {part!r} must be 6 finite numbers [x, y, z, rx, ry, rz].",
            code="invalid-manifest",
            part=part,
            field=f"placements.{part}",
        )
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("xyz", vals[3:]).as_matrix()
    out[:3, 3] = vals[:3]
    return out


def guess_unit_scale(bounds: npt.NDArray[np.float64]) -> tuple[float, str]:
    """Guess metres per file unit from the product's (2, 3) bounds in file units.

    Returns the scale and a human note saying what was guessed and why.
    """
    diag = float(np.linalg.norm(bounds[1] - bounds[0]))
    if diag > MM_GUESS_DIAGONAL:
        return 1e-3, (
            f"units guessed as millimetres: bounding-box diagonal is {diag:.4g} file units "
            f"(> {MM_GUESS_DIAGONAL:g}); give 'units' in the manifest to override"
        )
    return 1.0, (
        f"units guessed as metres: bounding-box diagonal is {diag:.4g} file units "
        f"(<= {MM_GUESS_DIAGONAL:g}); give 'units' in the manifest to override"
    )


def check_finite(mesh: trimesh.Trimesh, part: str, file: str | None) -> None:
    """Raise ``nan-geometry`` when a vertex coordinate is NaN or infinite."""
    v = np.asarray(mesh.vertices)
    if v.size and not np.all(np.isfinite(v)):
        bad = int((~np.isfinite(v).all(axis=1)).sum())
        raise InputError(
            f"Part {part!r} has {bad} vertices with NaN or infinite coordinates.",
            code="nan-geometry",
            part=part,
            file=file,
            details={"bad_vertices": bad},
        )


def clean_mesh(mesh: trimesh.Trimesh, part: str, file: str | None) -> trimesh.Trimesh:
    """Weld, drop degenerate faces and unreferenced vertices; reject empty parts.

    Non-watertight meshes are kept as they are (downstream uses hulls when it needs a
    volume). Operates in place and returns the mesh.
    """
    check_finite(mesh, part, file)
    # STL/STEP tessellations are triangle soups: weld so normals, volume and
    # watertightness mean something.
    mesh.merge_vertices(merge_norm=True, merge_tex=True)
    if len(mesh.faces):
        keep = mesh.nondegenerate_faces()
        if not keep.all():
            log.debug("part %s: dropping %d degenerate faces", part, int((~keep).sum()))
            mesh.update_faces(keep)
        mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise InputError(
            f"Part {part!r} has no (non-degenerate) faces.",
            code="empty-geometry",
            part=part,
            file=file,
        )
    return mesh
