"""Options of the structural analysis and the rules that turn them into concrete tolerances.

All lengths are metres in the assembly frame (+z up). Every tolerance left at ``None``
is derived from the product size by :func:`resolve_tolerances`, so the same options
work for a 5 cm hot end and a 2 m cabinet (rules documented there).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from planning_core.errors import InputError

DirectionSet = Literal["axis6", "axis26"]

# Reference product size for the default tolerances: a 0.5 m bounding-box diagonal gets
# the nominal 0.2 mm contact tolerance (PLANNING.md); other sizes scale linearly.
_REFERENCE_DIAGONAL_M = 0.5
_NOMINAL_TOL_CONTACT_M = 0.2e-3
_TOL_CONTACT_CLAMP_M = (0.05e-3, 2.0e-3)


@dataclass(frozen=True)
class DriverCorridor:
    """The driver's envelope in front of a fastener head (metres): a tip (socket / bit,
    sized per head up to ``max_tip_radius_m``) then the motor body, coaxial with the
    fastener; see :mod:`planning_core.structure.access`."""

    tip_length_m: float = 0.08
    max_tip_radius_m: float = 0.0175
    body_radius_m: float = 0.025
    body_length_m: float = 0.14
    samples: int = 48

    @staticmethod
    def of_tool(
        radius_m: float, length_m: float, tip_radius_m: float | None, tip_length_m: float
    ) -> DriverCorridor:
        """The corridor of a cell's driver (``ToolGeometry`` fields)."""
        if tip_radius_m is None or tip_length_m <= 0:
            return DriverCorridor(tip_length_m=0.0, max_tip_radius_m=radius_m, body_radius_m=radius_m,
                                  body_length_m=length_m)  # fmt: skip
        return DriverCorridor(tip_length_m, tip_radius_m, radius_m, length_m)


@dataclass(frozen=True)
class StructureOptions:
    """Tunable parameters of :func:`planning_core.structure.analyze`.

    ``directions``: "axis6" (±x, ±y, ±z, default), "axis26" (the 26 directions of the
    3x3x3 grid) or an explicit (D, 3) array of directions (normalised; opposite
    directions are added when missing so that ``blocking`` has its symmetry).
    ``add_fastener_axes`` (default True): append each fastener's removal direction
    (tip -> head) and its opposite when it is more than ``fastener_axis_tol_deg`` away
    from every direction already in ``D``; an inclined screw (the 45-degree LCD screws of
    the CR-10 controller box) is otherwise stuck. Axis-aligned products keep ``D``.
    ``tol_contact``: contact distance; None -> 0.2 mm x (bbox diagonal / 0.5 m), clamped
    to [0.05, 2] mm.
    ``inward_offset``: how far ray origins are pulled inside the moving part along the
    inward surface normal, so that rays sliding along touching faces do not graze;
    None -> tol_contact / 4.
    ``graze_cos``: hits on triangles whose normal is within this cosine of perpendicular
    to the ray are grazing and ignored.
    ``sample_spacing``: mean spacing of the surface samples that emit rays; None -> bbox
    diagonal / 200. ``min_samples`` / ``max_samples`` bound the per-part face-sample
    count (vertices are used in addition: at most ``max_vertex_samples`` and at most
    max(2 x face samples, 4 x min_samples) of them, evenly subsampled).
    ``fastener_samples``: surface samples per fastener for the connection analysis.
    ``escape_factor``: None (default) - a part blocks another when it lies anywhere on
    the straight path out of the product's bounding box (PLANNING.md). A number k -
    *local escape* model (ours): only the first k x (the mover's own extent along d) +
    2 x tol_contact of travel is checked, i.e. the part only has to clear its own
    footprint; the rest of the path is left to the motion level. Internal screws of a
    closed box (CR-10 controller box) are then removable along their axis although a far
    wall lies on the straight line - but so is a part under a cover with a gap larger than
    its own size (a terminal block 50 mm under the top cover of the generated condenser
    becomes removable first), so the default stays the straight path out of the box.
    ``fastener_approach_m``: the rule for fasteners **(ours)**, default 0.15 m: a screw,
    bolt or nut is free along d when it can travel its own length (thread disengaged)
    plus this clear straight approach along d - the room a nut-runner (bit, socket and
    body, about the default tool's length) needs on the fastener's axis. It then leaves on
    the driver and the motion level plans how the tool gets there and back (or reports
    the part). A screw under a cover nearer than that waits for the cover; an internal
    screw of a closed box whose axis points at a far wall (more than the approach away)
    does not. None: fasteners too must travel straight out of the bounding box. (Lowering it
    to an angle head's 55 mm was measured on 2026-12-18: Controller_Box +1 part, the generated
    condenser 73 -> 43 of 73, its screws ordered before the covers an inline driver needs
    gone; it stays the inline nut-runner's.)
    ``driver_corridor``: the nut-runner's envelope in front of each fastener head
    (:mod:`planning_core.structure.access`, **ours**): parts in it block the fastener
    along its axis, so the sequence waits for them (or reports the fastener stuck).
    Several corridors (one per driver of the cell): a part blocks only when it stands in
    every one (some driver may fit where another does not).
    None (the default of a bare ``analyze()``): geometry only. ``plan()`` switches it on
    with the cell's own driver (``PlanOptions.structure.driver_access``, default true):
    measured 2026-12-16 on the generated condenser 61 -> 70 of 73 removals planned (its
    motor target recovered), unchanged on step_as1, Y_limit, Sprinkler and Controller_Box
    (3, 1, 6, 9); Controller_Box's stable sequence then removes 18 parts instead of 24.
    ``seed``: seed of the generator that places surface samples (deterministic).
    """

    directions: DirectionSet | npt.NDArray[np.float64] | list[list[float]] = "axis6"
    add_fastener_axes: bool = True
    tol_contact: float | None = None
    inward_offset: float | None = None
    graze_cos: float = 0.02
    sample_spacing: float | None = None
    min_samples: int = 48
    max_samples: int = 1500
    max_vertex_samples: int = 1500
    fastener_samples: int = 600
    fastener_axis_tol_deg: float = 12.0
    max_ray_hits: int = 200
    escape_factor: float | None = None
    fastener_approach_m: float | None = 0.15
    driver_corridor: DriverCorridor | tuple[DriverCorridor, ...] | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("tol_contact", "inward_offset", "sample_spacing"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive length in metres, got {value!r}", field=name)
        if not 0.0 <= self.graze_cos < 0.5:
            raise InputError("graze_cos must be in [0, 0.5)", field="graze_cos")
        if self.min_samples < 1 or self.max_samples < self.min_samples:
            raise InputError("need 1 <= min_samples <= max_samples", field="min_samples")
        if self.escape_factor is not None and not (
            np.isfinite(self.escape_factor) and self.escape_factor > 0
        ):
            raise InputError("escape_factor must be a positive number or None", field="escape_factor")
        if self.fastener_approach_m is not None and not (
            np.isfinite(self.fastener_approach_m) and self.fastener_approach_m >= 0
        ):
            raise InputError(
                "fastener_approach_m must be a length >= 0 in metres or None", field="fastener_approach_m"
            )
        if self.fastener_samples < 50:
            raise InputError("fastener_samples must be at least 50", field="fastener_samples")


@dataclass(frozen=True)
class Tolerances:
    """Concrete lengths (metres) used by one analysis run."""

    contact: float
    inward: float
    spacing: float
    diagonal: float


def resolve_tolerances(options: StructureOptions, diagonal: float) -> Tolerances:
    """Derive the concrete tolerances from the product's bounding-box diagonal (metres).

    Rule (ours): contact tolerance = 0.2 mm x diagonal / 0.5 m, clamped to
    [0.05 mm, 2 mm]; inward ray offset = contact / 4; sample spacing = diagonal / 200.
    Explicit option values win.
    """
    diagonal = max(float(diagonal), 1e-6)
    lo, hi = _TOL_CONTACT_CLAMP_M
    contact = options.tol_contact or float(
        np.clip(_NOMINAL_TOL_CONTACT_M * diagonal / _REFERENCE_DIAGONAL_M, lo, hi)
    )
    inward = options.inward_offset or contact / 4.0
    spacing = options.sample_spacing or diagonal / 200.0
    return Tolerances(contact=contact, inward=inward, spacing=spacing, diagonal=diagonal)


def _unit_rows(vectors: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    norms = np.linalg.norm(vectors, axis=1, keepdims=True)
    return vectors / norms


def _axis6() -> npt.NDArray[np.float64]:
    return np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def _axis26() -> npt.NDArray[np.float64]:
    grid = [v for v in itertools.product((-1, 0, 1), repeat=3) if any(v)]
    # Axis directions first (in axis6 order) so direction indices 0..5 mean the same in both sets.
    axis = [tuple(int(x) for x in row) for row in _axis6()]
    rest = [v for v in grid if v not in axis]
    return _unit_rows(np.array(axis + rest, dtype=float))


def with_opposites(dirs: npt.NDArray[np.float64], tol: float = 1e-6) -> npt.NDArray[np.float64]:
    """Append the opposite of every direction that has none (order otherwise kept)."""
    out = [d for d in dirs]
    for d in dirs:
        if not any(np.dot(d, e) < -1 + tol for e in out):
            out.append(-d)
    return np.array(out, dtype=float)


def dedupe_directions(dirs: npt.NDArray[np.float64], tol: float = 1e-6) -> npt.NDArray[np.float64]:
    out: list[npt.NDArray[np.float64]] = []
    for d in dirs:
        if not any(np.dot(d, e) > 1 - tol for e in out):
            out.append(d)
    return np.array(out, dtype=float)


def resolve_directions(options: StructureOptions) -> npt.NDArray[np.float64]:
    """The (D, 3) unit removal directions requested by ``options`` (before fastener axes)."""
    spec = options.directions
    if isinstance(spec, str):
        if spec == "axis6":
            return _axis6()
        if spec == "axis26":
            return _axis26()
        raise InputError(
            f"unknown direction set {spec!r}; use 'axis6', 'axis26' or a (D, 3) array", field="directions"
        )
    arr = np.asarray(spec, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise InputError("directions must be a (D, 3) array of vectors", field="directions")
    norms = np.linalg.norm(arr, axis=1)
    if not np.all(np.isfinite(norms)) or np.any(norms < 1e-12):
        raise InputError("directions must be finite non-zero vectors", field="directions")
    return with_opposites(dedupe_directions(arr / norms[:, None]))


def opposite_index(dirs: npt.NDArray[np.float64], tol: float = 1e-6) -> npt.NDArray[np.int64]:
    """For each direction the index of its opposite (-1 when absent)."""
    dots = dirs @ dirs.T
    opp = np.full(len(dirs), -1, dtype=np.int64)
    for d in range(len(dirs)):
        hits = np.flatnonzero(dots[d] < -1 + tol)
        if len(hits):
            opp[d] = int(hits[0])
    return opp
