"""Structural analysis entry point: ``analyze(assembly) -> StructureAnalysis``.

Stages (timed in ``StructureAnalysis.timings``, seconds):

``prepare``    surface samples, Embree scenes;
``contact``    broad phase + python-fcl narrow phase (:mod:`contact`);
``connection`` fastener axes, roles and ``K`` (:mod:`connection`);
``blocking``   ray-cast ``B_d`` plus the fastener axis model (:mod:`blocking`);
``constraints`` constraint edges and stuck parts (:mod:`constraints`).

Frames and units: assembly frame, metres, +z up, gravity -z.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.assembly.model import Assembly, Part
from planning_core.errors import InputError, PlanningCancelled
from planning_core.structure.access import driver_access_blocking
from planning_core.structure.blocking import ray_blocking
from planning_core.structure.connection import ConnectionResult, apply_axis_model, compute_connections
from planning_core.structure.constraints import constraint_edges, interlocked_units, stuck_parts
from planning_core.structure.contact import ContactResult, compute_contacts
from planning_core.structure.model import StructureAnalysis
from planning_core.structure.options import (
    DriverCorridor,
    StructureOptions,
    dedupe_directions,
    opposite_index,
    resolve_directions,
    resolve_tolerances,
    with_opposites,
)
from planning_core.structure.raycast import SceneSet
from planning_core.structure.sampling import SurfaceSamples, face_sample_count, sample_surface

if TYPE_CHECKING:
    import trimesh

log = logging.getLogger(__name__)

Progress = Callable[[float, dict[str, object]], None]

# Share of the progress bar per stage (measured proportions on the shared assemblies).
_STAGE_SPAN = {
    "prepare": (0.0, 0.1),
    "contact": (0.1, 0.3),
    "connection": (0.3, 0.45),
    "blocking": (0.45, 0.95),
    "constraints": (0.95, 1.0),
}


def direction_name(d: npt.NDArray[np.float64]) -> str:
    """'+x', '-z', ... for axis directions; rounded components otherwise."""
    for k, axis in enumerate("xyz"):
        for sign, s in ((1.0, "+"), (-1.0, "-")):
            e = np.zeros(3)
            e[k] = sign
            if np.dot(d, e) > 1 - 1e-9:
                return s + axis
    return "(" + ",".join(f"{x:+.2f}" for x in d) + ")"


def _validate(assembly: Assembly) -> None:
    n = len(assembly.parts)
    if n == 0:
        raise InputError("the assembly has no parts", code="empty-geometry")
    for i, p in enumerate(assembly.parts):
        if p.index != i:
            raise InputError(f"part {p.name!r} has index {p.index}, expected {i}", part=p.name)
        if len(p.mesh.faces) == 0:
            raise InputError(f"part {p.name!r} has no faces", code="empty-geometry", part=p.name)
        if not np.all(np.isfinite(p.mesh.vertices)):
            raise InputError(
                f"part {p.name!r} has NaN or infinite vertices", code="nan-geometry", part=p.name
            )
    if not 0 <= assembly.base < n:
        raise InputError(f"base index {assembly.base} is not a part index", field="base")


def _with_fastener_axes(
    dirs: npt.NDArray[np.float64], axes: list[npt.NDArray[np.float64]], tol_deg: float
) -> tuple[npt.NDArray[np.float64], int]:
    """Append removal directions (and opposites) that are far from every direction of ``dirs``."""
    cos_tol = np.cos(np.radians(tol_deg))
    out = list(dirs)
    added = 0
    for u in axes:
        if max(float(np.dot(u, e)) for e in out) < cos_tol:
            out.append(u)
            out.append(-u)
            added += 1
    return np.array(out, dtype=float), added


def analyze(
    assembly: Assembly,
    options: StructureOptions | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    processes: int = 1,
) -> StructureAnalysis:
    """Contact, blocking, connection and constraint relations of ``assembly``.

    ``processes``: worker processes for the contact pairs (:mod:`planning_core.parallel`);
    the analysis is the same for any number.

    See :class:`planning_core.structure.model.StructureAnalysis` for the matrix
    semantics and the module docstrings of this package for the rules used.
    Raises :class:`InputError` on unusable input and :class:`PlanningCancelled` when
    ``cancel()`` returns True (checked between batches, well under 0.5 s apart).
    """
    opts = options or StructureOptions()
    _validate(assembly)
    parts = assembly.parts
    n = len(parts)
    timings: dict[str, float] = {}
    notes: list[str] = []

    def check_cancel() -> None:
        if cancel is not None and cancel():
            raise PlanningCancelled("structural analysis cancelled")

    def report(stage: str, frac: float, **extra: object) -> None:
        if progress is not None:
            lo, hi = _STAGE_SPAN[stage]
            progress(lo + (hi - lo) * min(max(frac, 0.0), 1.0), {"stage": stage, "parts": n, **extra})

    # ---- prepare
    t0 = time.perf_counter()
    base_dirs = resolve_directions(opts)
    tol = resolve_tolerances(opts, assembly.scale)
    meshes = _outward_meshes(parts, notes)
    bounds = np.array([p.bounds for p in parts], dtype=float)
    samples = _ray_samples(meshes, opts, tol.spacing, check_cancel)
    scenes = SceneSet(meshes, bounds, margin=2.0 * tol.contact + tol.inward)
    timings["prepare"] = time.perf_counter() - t0
    report("prepare", 1.0, rays_per_direction=int(sum(len(s) for s in samples)))

    # ---- contact
    t0 = time.perf_counter()
    contacts = compute_contacts(meshes, bounds, tol.contact, scenes, check_cancel, processes)
    timings["contact"] = time.perf_counter() - t0
    report("contact", 1.0, contacts=int(contacts.contact.sum() // 2))

    # ---- connection
    t0 = time.perf_counter()
    conn = compute_connections(
        parts,
        meshes,
        contacts.contact,
        scenes,
        tol.contact,
        tol.inward,
        opts.fastener_samples,
        opts.seed,
        opts.max_ray_hits,
        check_cancel,
        bounds=bounds,
        graze_cos=opts.graze_cos,
    )
    notes.extend(conn.notes)
    timings["connection"] = time.perf_counter() - t0
    report("connection", 1.0, connections=int(conn.connection.sum()))

    # ---- directions: D (+ fastener axes) and the cast set (D plus gravity, with opposites)
    directions = base_dirs
    if opts.add_fastener_axes and conn.geometry:
        directions, added = _with_fastener_axes(
            base_dirs, [-g.axis for g in conn.geometry.values()], opts.fastener_axis_tol_deg
        )
        if added:
            notes.append(f"{added} fastener removal axes added to the direction set (inclined fasteners)")
    down = np.array([[0.0, 0.0, -1.0]])  # gravity
    cast_dirs = with_opposites(dedupe_directions(np.concatenate([directions, down])))
    opposite = opposite_index(cast_dirs)
    gravity_index = int(np.argmax(cast_dirs @ down[0]))

    # ---- blocking
    t0 = time.perf_counter()
    travel = _travel_limits(opts, meshes, [p.is_fastener for p in parts], cast_dirs, tol.contact)
    full = ray_blocking(
        samples,
        scenes,
        bounds,
        cast_dirs,
        opposite=opposite,
        inward=tol.inward,
        graze_cos=opts.graze_cos,
        max_hits=opts.max_ray_hits,
        check_cancel=check_cancel,
        progress=lambda f: report("blocking", f),
        travel=travel,
        overlapping=np.asarray(contacts.overlap.any(axis=1), dtype=bool),
    )
    _fastener_rules(full, parts, contacts, conn, scenes, cast_dirs, opposite, directions, opts, notes)
    blocking = full[: len(directions)].copy()
    gravity = full[gravity_index].copy()
    timings["blocking"] = time.perf_counter() - t0

    # ---- constraints, stuck parts
    t0 = time.perf_counter()
    names = [p.name for p in parts]
    edges, edge_notes = constraint_edges(blocking, conn.connection, directions, assembly.base, names)
    notes.extend(edge_notes)
    is_fastener = np.array([p.is_fastener for p in parts], dtype=bool)
    stuck = stuck_parts(
        blocking, conn.connection, is_fastener, assembly.base, names, [direction_name(d) for d in directions]
    )
    units = interlocked_units(
        blocking, conn.connection, is_fastener, assembly.base, names, [direction_name(d) for d in directions]
    )
    timings["constraints"] = time.perf_counter() - t0
    report("constraints", 1.0, constraint_edges=len(edges), stuck=len(stuck))

    axes = np.full((n, 3), np.nan)
    for f, g in conn.geometry.items():
        axes[f] = g.axis
    notes.append(
        f"tolerances: contact {tol.contact * 1e3:.3f} mm, ray inward offset {tol.inward * 1e3:.3f} mm, "
        f"sample spacing {tol.spacing * 1e3:.2f} mm; {len(scenes.scenes)} ray scenes"
    )
    log.info("structure of %s: %s", assembly.name, {k: round(v, 3) for k, v in timings.items()})
    return StructureAnalysis(
        part_names=names,
        kinds=[p.label.kind for p in parts],
        tools=[p.label.tool for p in parts],
        base=assembly.base,
        targets=list(assembly.targets),
        directions=directions,
        contact=contacts.contact,
        blocking=blocking,
        gravity_blocking=gravity,
        connection=conn.connection,
        constraint_edges=edges,
        centroids=np.array([p.centroid for p in parts], dtype=float),
        fastener_axes=axes,
        stuck=stuck,
        timings=timings,
        notes=notes,
        grounded=_grounded(bounds, assembly.base, tol.contact),
        units=units,
    )


def _outward_meshes(parts: list[Part], notes: list[str]) -> list[trimesh.Trimesh]:
    """The parts' meshes, a copy flipped where a part is inside out (negative signed volume):
    rays rely on outward winding (entering vs leaving); CAD exports keep it even when open."""
    meshes = []
    for part in parts:
        if float(part.mesh.volume) < 0:
            flipped = part.mesh.copy()
            flipped.invert()
            meshes.append(flipped)
            notes.append(f"part {part.name!r} has inward-facing triangles (negative volume): flipped")
        else:
            meshes.append(part.mesh)
    return meshes


def _ray_samples(
    meshes: list[trimesh.Trimesh], opts: StructureOptions, spacing: float, check_cancel: Callable[[], None]
) -> list[SurfaceSamples]:
    """Surface samples that emit the blocking rays, seeded per part (deterministic)."""
    samples = []
    for i, m in enumerate(meshes):
        count = face_sample_count(float(m.area), spacing, opts.min_samples, opts.max_samples)
        # Vertices in proportion to the surface budget: a finely tessellated screw needs a
        # few hundred rays, not one per thread vertex.
        n_vert = min(opts.max_vertex_samples, max(2 * count, 4 * opts.min_samples))
        samples.append(sample_surface(m, count, n_vert, np.random.default_rng([opts.seed, i])))
        if i % 16 == 0:
            check_cancel()
    return samples


def _fastener_rules(
    full: npt.NDArray[np.bool_],
    parts: list[Part],
    contacts: ContactResult,
    conn: ConnectionResult,
    scenes: SceneSet,
    cast_dirs: npt.NDArray[np.float64],
    opposite: npt.NDArray[np.int64],
    directions: npt.NDArray[np.float64],
    opts: StructureOptions,
    notes: list[str],
) -> None:
    """In place on ``full``: the axis model of every fastener and what it fixes (the hole is
    often not modelled), then the driver's access corridor in front of each head."""
    skipped = apply_axis_model(
        full,
        cast_dirs,
        opposite,
        conn.connection,
        contacts.contact if conn.hole is None else contacts.contact | conn.hole | conn.hole.T,
        conn.geometry,
        opts.fastener_axis_tol_deg,
    )
    for f, host in skipped:
        notes.append(
            f"fastener {parts[f].name!r} in {parts[host].name!r}: its axis is not in the direction set; "
            "blocking left to geometry (enable add_fastener_axes)"
        )
    if opts.driver_corridor is None or not conn.geometry:
        return
    corridors = opts.driver_corridor
    if isinstance(corridors, DriverCorridor):
        corridors = (corridors,)
    # a part blocks a fastener's driver when it stands in every driver's corridor
    types = [p.label.fastener_type for p in parts]
    found = [
        set(
            driver_access_blocking(
                conn.geometry,
                types,
                conn.connection,
                scenes,
                directions,
                corridor,
                opts.fastener_axis_tol_deg,
                opts.graze_cos,
            )
        )
        for corridor in corridors
    ]
    access: set[tuple[int, int, int]] = set.intersection(*found) if found else set()
    for d, f, j in sorted(access):
        full[d, f, j] = True
    if access:
        notes.append(
            f"driver access: {len({(f, j) for _, f, j in access})} (fastener, part) pairs where the part "
            "stands in every driver's way until it is removed"
        )


def _travel_limits(
    opts: StructureOptions,
    meshes: list[trimesh.Trimesh],
    is_fastener: list[bool],
    cast_dirs: npt.NDArray[np.float64],
    contact_tol: float,
) -> npt.NDArray[np.float64] | None:
    """(D, n) metres each part's path out is checked for, or None (the whole way out of the
    product's box): the local-escape model's k x the part's own extent along d, and the
    fasteners' approach length (``StructureOptions.escape_factor`` / ``fastener_approach_m``)."""
    if opts.escape_factor is None and opts.fastener_approach_m is None:
        return None
    extent = np.array([[np.ptp(np.asarray(m.vertices) @ d) for m in meshes] for d in cast_dirs], dtype=float)
    travel = np.full_like(extent, np.inf)
    if opts.escape_factor is not None:
        travel[:] = opts.escape_factor * extent + 2.0 * contact_tol
    if opts.fastener_approach_m is not None:
        fast = np.asarray(is_fastener, dtype=bool)
        local = extent[:, fast] + opts.fastener_approach_m + 2.0 * contact_tol
        travel[:, fast] = np.minimum(travel[:, fast], local)
    return travel


def _grounded(bounds: npt.NDArray[np.float64], base: int, tol: float) -> npt.NDArray[np.bool_]:
    """Parts whose lowest point lies on the product's lowest plane (the stage top) **(ours)**.

    The product stands on the stage, so such a part is held against gravity by the
    fixture even once everything that fastened it is gone; the base is excluded.
    """
    grounded = np.asarray(bounds[:, 0, 2] <= float(bounds[:, 0, 2].min()) + tol, dtype=bool)
    grounded[base] = False
    return grounded
