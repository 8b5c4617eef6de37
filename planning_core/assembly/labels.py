"""Part labels: kind (base / fastener / regular), fastener subtype and removal tool.

Every label carries a human ``reason`` and a ``source`` (``inferred``, ``manifest`` or
``override``) so a user can see why the planner thinks a part is a screw and fix it.

Inference rules (ours, PLANNING.md §Labels):

* **Names first.** A name is split into words (at ``_ - . space``, digit/letter and
  lower/upper case boundaries). Its *head noun* is the last word that is not a
  number, a single letter, a thread designation (``M3``, ``M3X25``), a standard code
  (``DIN``, ``ISO``...) or a trailing modifier (``copy``, ``left``, ``steel``...). In
  English compound names the head noun comes last, so ``M3X6Pan_Head_Screw004`` and
  ``bolt_1_4`` are fasteners while ``Screw_cover`` (a cover) and ``Nut_holder`` (a
  holder) are not. Whole words only: ``Nutrient`` and ``Screwdriver_holder`` are not
  fasteners. A name made only of a metric designation with a length (``M3X25-P``) is a
  screw. ``pin`` is *not* a fastener word: dowel / locating pins are press-fitted
  features, not driven, and "pin" is common in electronics names (pin header).
* **Geometry** only when the name says nothing (``00``, ``Part12``, ``Body3``): small
  relative to the product, near-cylindrical and embedded in / coaxial with a larger
  part. See :func:`geometric_fasteners`. Conservative on purpose: a false fastener
  makes the planner unscrew a bracket, a missed one only costs a manual label.
* **Base**: the part with the largest volume (hull volume for open meshes) among the
  parts touching the lowest plane (min z within 1 % of the product diagonal).
* **Tools**: screw, bolt, nut, rivet -> driver (a rivet is drilled out by the driver
  spindle); washer and clip -> gripper (a washer is lifted off once its screw or nut
  is gone, a clip is pulled; neither can be turned). Regular parts -> suction when
  light and with a large exposed flat face, else gripper. Mass = volume (the mesh's
  when watertight, else its convex hull's) x a nominal 2700 kg/m^3 (aluminium: heavier
  than plastics, lighter than steel; hulls over-estimate open shells, which errs
  towards the gripper); "large" = a planar facet >= 9 cm^2 (a ~30 mm cup) and >= 15 %
  of the part's surface; "exposed" = at least half of the probe rays cast along its
  normal from its face centres hit nothing. Thresholds live in :class:`LabelOptions`.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt
import trimesh
from scipy.spatial import ConvexHull, QhullError

from planning_core.assembly.manifest import LabelOverride, Manifest
from planning_core.assembly.model import Assembly, FastenerType, Label, Part, PartKind, Tool
from planning_core.errors import InputError

log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------- names

FASTENER_WORDS: dict[str, FastenerType] = {
    **dict.fromkeys(("screw", "screws", "setscrew", "capscrew", "grubscrew"), FastenerType.SCREW),
    **dict.fromkeys(("bolt", "bolts"), FastenerType.BOLT),
    **dict.fromkeys(("nut", "nuts", "locknut", "hexnut", "nylocnut", "nyloc"), FastenerType.NUT),
    **dict.fromkeys(("washer", "washers"), FastenerType.WASHER),
    **dict.fromkeys(("rivet", "rivets"), FastenerType.RIVET),
    **dict.fromkeys(("clip", "clips", "circlip", "circlips"), FastenerType.CLIP),
}
# Words skipped when looking for the head noun (they follow the noun in CAD names).
_TRAILING_MODIFIERS = frozenset(
    {
        "copy", "mirror", "mirrored", "left", "right", "lh", "rh", "steel", "stainless", "zinc",
        "brass", "nylon", "black", "galvanised", "galvanized", "long", "short", "din", "iso",
        "ansi", "jis", "gb", "en", "asme", "std", "default", "instance", "inst", "step", "stl",
        "body", "solid", "mesh", "part", "prt", "mm", "inch", "in",
    }
)  # fmt: skip
# Words that, with numbers, make a name meaningless (generic CAD object names).
_GENERIC_WORDS = frozenset(
    {
        "part", "parts", "body", "bodies", "solid", "mesh", "object", "obj", "component", "comp",
        "shape", "brep", "group", "node", "instance", "inst", "geometry", "geom", "default",
        "untitled", "unnamed", "copy", "product", "assembly", "asm", "prt", "sld", "step", "stl",
        "item", "piece", "model", "feature", "import", "imported", "face", "faces",
    }
)  # fmt: skip
_METRIC_WITH_LENGTH = re.compile(r"(?<![a-z])m(\d+(?:[.,]\d+)?)\s*[x×*]\s*(\d+(?:[.,]\d+)?)", re.IGNORECASE)
_METRIC = re.compile(r"^m\d+(?:[.,]\d+)?(?:x\d+(?:[.,]\d+)?)?$", re.IGNORECASE)
_WORD = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")


def name_words(name: str) -> list[str]:
    """Lower-case words of a CAD name: ``"M3X6Pan_Head_Screw004"`` -> m, 3, x, 6, pan, head, screw, 004.

    Chunks between separators that look like a thread designation (``M3X25``) are kept
    as one word so they can be recognised.
    """
    words: list[str] = []
    for chunk in re.split(r"[\W_]+", name):
        if not chunk:
            continue
        m = re.match(r"^(m\d+(?:x\d+)?)(.*)$", chunk, re.IGNORECASE)
        if m and _METRIC.match(m.group(1)):
            words.append(m.group(1).lower())
            chunk = m.group(2)
        words.extend(w.lower() for w in _WORD.findall(chunk))
    return words


def _is_filler(word: str) -> bool:
    return word.isdigit() or len(word) == 1 or bool(_METRIC.match(word)) or word in _TRAILING_MODIFIERS


def head_noun(name: str) -> str | None:
    """The last meaningful word of ``name`` (see module doc), or None."""
    for w in reversed(name_words(name)):
        if not _is_filler(w):
            return w
    return None


def fastener_from_name(name: str) -> tuple[FastenerType, str] | None:
    """Fastener subtype and reason when the name says the part is a fastener."""
    head = head_noun(name)
    if head is not None and head in FASTENER_WORDS:
        ftype = FASTENER_WORDS[head]
        return ftype, f"name {name!r}: head word {head!r} denotes a {ftype.value}"
    if head is None and _METRIC_WITH_LENGTH.search(name):
        return FastenerType.SCREW, f"name {name!r} is a metric thread designation with a length (a screw)"
    return None


def name_is_uninformative(name: str) -> bool:
    """True when ``name`` carries no word beyond numbers and generic CAD terms."""
    return all(w.isdigit() or len(w) <= 2 or w in _GENERIC_WORDS for w in name_words(name))


# ------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class LabelOptions:
    """Thresholds of the label inference (dimensionless unless stated).

    ``nominal_density`` (kg/m^3, aluminium-like: heavier than plastics, lighter than
    steel) turns hull volume into a mass estimate; ``suction_max_mass`` (kg) and
    ``suction_min_face_area`` (m^2, a ~30 mm cup) bound the suction choice.
    """

    base_plane_tol: float = 0.01  # share of the product diagonal
    fastener_max_size: float = 0.12  # part diagonal / product diagonal
    fastener_max_volume_share: float = 0.05  # hull volume / largest part hull volume
    fastener_min_roundness: float = 0.80  # minor / middle principal extent
    fastener_min_cylinder_fill: float = 0.55  # hull volume / bounding-cylinder volume
    fastener_host_volume_ratio: float = 5.0  # host hull volume / candidate hull volume
    nominal_density: float = 2700.0
    suction_max_mass: float = 1.5
    suction_min_face_area: float = 9e-4
    suction_min_face_share: float = 0.15  # facet area / part surface area


class PartGeometry:
    """Per-part figures shared by the rules (metres, m^3); volumes computed on first use."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.mesh = mesh
        self.bounds = np.asarray(mesh.bounds, dtype=float)

    @property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.bounds[1] - self.bounds[0]))

    @cached_property
    def hull(self) -> ConvexHull | None:
        """qhull of the vertices (scipy directly: trimesh's hull also repairs winding, ~10x slower)."""
        v = np.asarray(self.mesh.vertices, dtype=float)
        if len(v) < 4:
            return None
        try:
            return ConvexHull(v)
        except QhullError:  # flat or degenerate point sets have no hull
            return None

    @cached_property
    def hull_volume(self) -> float:
        return float(self.hull.volume) if self.hull is not None else 0.0

    @cached_property
    def volume(self) -> float:
        """Watertight volume, else the hull's (same rule as ``Part.volume``)."""
        m = self.mesh
        return float(m.volume) if m.is_watertight and m.volume > 0 else self.hull_volume


def part_geometry(mesh: trimesh.Trimesh) -> PartGeometry:
    """Lazy bounds and volume estimates of one mesh (assembly frame, metres)."""
    return PartGeometry(mesh)


def infer_base(geoms: Sequence[PartGeometry], options: LabelOptions, exclude: set[int]) -> tuple[int, str]:
    """Largest-volume part among those touching the lowest plane; returns (index, reason)."""
    lows = np.array([g.bounds[0, 2] for g in geoms])
    all_b = np.array([g.bounds for g in geoms])
    diag = float(np.linalg.norm(all_b[:, 1].max(axis=0) - all_b[:, 0].min(axis=0)))
    tol = options.base_plane_tol * diag
    zmin = float(lows.min())
    candidates = [i for i in range(len(geoms)) if lows[i] <= zmin + tol and i not in exclude]
    if not candidates:
        candidates = [i for i in range(len(geoms)) if i not in exclude] or list(range(len(geoms)))
    best = max(candidates, key=lambda i: (geoms[i].volume, -i))
    reason = (
        f"largest volume ({geoms[best].volume:.3g} m^3) of the {len(candidates)} parts touching the "
        f"lowest plane z={zmin:.4g} m (tolerance {tol:.3g} m)"
    )
    return best, reason


def _principal_frame(
    points: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(centre, axes) of a point set: axes rows are principal directions."""
    c = points.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((points - c).T))
    return c, vecs.T


def cylinder_fit(
    geom: PartGeometry,
) -> tuple[float, float, float, float, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
    """Best principal axis for a cylinder: (roundness, fill, length, radius, centre, axis).

    For each principal direction the cross-section extents of the two others give a
    roundness (min/max, 1 for a circle, 0.87 for a hexagon); the most round one is the
    axis. ``fill`` = hull volume / volume of the bounding cylinder about that axis.
    """
    hull = geom.hull
    if hull is None or geom.hull_volume <= 0:
        return None
    hull_volume = geom.hull_volume
    pts = np.asarray(hull.points[hull.vertices], dtype=float)
    c, axes = _principal_frame(pts)
    proj = (pts - c) @ axes.T
    ext = proj.max(axis=0) - proj.min(axis=0)
    best = None
    for k in range(3):
        o = [j for j in range(3) if j != k]
        a, b = ext[o[0]], ext[o[1]]
        if max(a, b) <= 0:
            continue
        roundness = float(min(a, b) / max(a, b))
        if best is None or roundness > best[0]:
            best = (roundness, k)
    if best is None:
        return None
    roundness, k = best
    o = [j for j in range(3) if j != k]
    mid = (proj.max(axis=0) + proj.min(axis=0)) / 2
    radial = np.linalg.norm(proj[:, o] - mid[o], axis=1)
    radius = float(radial.max())
    length = float(ext[k])
    if radius <= 0 or length <= 0:
        return None
    fill = hull_volume / (np.pi * radius**2 * length)
    centre = c + mid @ axes
    return roundness, float(fill), length, radius, centre, axes[k]


def _surrounded(
    host: trimesh.Trimesh,
    centre: npt.NDArray[np.float64],
    axis: npt.NDArray[np.float64],
    length: float,
    radius: float,
) -> bool:
    """True when radial rays from the candidate's axis hit ``host`` all around.

    From 3 points on the central half of the axis, 8 rays each go out perpendicular to
    the axis; if for one point >= 7 of them either hit the host within 3 radii (a hole
    around the axis) or leave the host's material (first hit on an outward-facing face:
    the axis runs inside the host, as with screws modelled overlapping their host), the
    part is embedded. A part standing free in a tray is not: the walls are far and
    entered, not left.
    """
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    dirs = np.outer(np.cos(ang), u) + np.outer(np.sin(ang), v)
    for t in (-0.25, 0.0, 0.25):
        origin = centre + t * length * axis
        origins = np.repeat(origin[None, :], len(dirs), axis=0)
        locs, ray_idx, tri_idx = host.ray.intersects_location(origins, dirs, multiple_hits=False)
        if len(ray_idx) == 0:
            continue
        dist = np.linalg.norm(locs - origins[ray_idx], axis=1)
        # A first hit on a face pointing away from the ray is an exit: the axis point is
        # inside the host's material (a screw modelled overlapping its host).
        exiting = np.einsum("ij,ij->i", host.face_normals[tri_idx], dirs[ray_idx]) > 0
        if np.unique(ray_idx[(dist <= 3 * radius) | exiting]).size >= 7:
            return True
    return False


def geometric_fasteners(
    names: Sequence[str],
    meshes: Sequence[trimesh.Trimesh],
    geoms: Sequence[PartGeometry],
    kinds: Sequence[tuple[PartKind, FastenerType | None, str]],
    opts: LabelOptions,
) -> dict[int, tuple[FastenerType, str]]:
    """Fasteners recognised from geometry, for parts whose names say nothing.

    All of: diagonal <= ``fastener_max_size`` x product diagonal; hull volume <=
    ``fastener_max_volume_share`` x the largest part's; near-cylindrical (roundness
    and cylinder fill above thresholds); and a host part (>= ``fastener_host_volume_ratio``
    times bigger, AABBs overlapping) surrounds its axis (see :func:`_surrounded`).
    Subtype: screw when the length is >= 1.2 diameters, else nut (a short ring in a
    hole; washers cannot be told from nuts by shape alone).
    """
    out: dict[int, tuple[FastenerType, str]] = {}
    todo = [
        i for i in range(len(geoms)) if kinds[i][0] is PartKind.REGULAR and name_is_uninformative(names[i])
    ]
    if not todo:
        return out
    all_b = np.array([g.bounds for g in geoms])
    diag = float(np.linalg.norm(all_b[:, 1].max(axis=0) - all_b[:, 0].min(axis=0)))
    vmax = max(g.hull_volume for g in geoms)
    for i in todo:
        g = geoms[i]
        if (
            g.diagonal > opts.fastener_max_size * diag
            or g.hull_volume > opts.fastener_max_volume_share * vmax
        ):
            continue
        fit = cylinder_fit(g)
        if fit is None:
            continue
        roundness, fill, length, radius, centre, axis = fit
        if roundness < opts.fastener_min_roundness or fill < opts.fastener_min_cylinder_fill:
            continue
        pad = 0.1 * g.diagonal
        for j, h in enumerate(geoms):
            if j == i or h.hull_volume < opts.fastener_host_volume_ratio * g.hull_volume:
                continue
            if np.any(g.bounds[0] - pad > h.bounds[1]) or np.any(h.bounds[0] > g.bounds[1] + pad):
                continue
            if _surrounded(meshes[j], centre, axis, length, radius):
                ftype = FastenerType.SCREW if length >= 1.2 * 2 * radius else FastenerType.NUT
                out[i] = (
                    ftype,
                    f"geometry: small ({g.diagonal / diag:.1%} of the product diagonal), cylindrical "
                    f"(roundness {roundness:.2f}, fill {fill:.2f}, "
                    f"length/diameter {length / (2 * radius):.2f}) "
                    f"and its axis runs through {names[j]!r}",
                )
                break
    return out


def suction_candidates(
    meshes: Sequence[trimesh.Trimesh],
    geoms: Sequence[PartGeometry],
    parts: Sequence[int],
    opts: LabelOptions,
) -> dict[int, tuple[bool, str]]:
    """Decide suction vs gripper for the regular ``parts``; returns (ok, reason) per part.

    Suction needs: estimated mass (volume x ``nominal_density``) <= ``suction_max_mass``;
    a planar facet of area >= ``suction_min_face_area`` and >= ``suction_min_face_share``
    of the part's surface; and that facet exposed: at least half of the rays cast
    along its normal from its face centres (<= 16) hit no part (this one included).
    """
    out: dict[int, tuple[bool, str]] = {}
    # (part, [(face centres, normal, area) of up to 4 large flat faces, largest first])
    todo: list[tuple[int, list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]]]] = []
    for i in parts:
        mass = geoms[i].volume * opts.nominal_density
        if mass > opts.suction_max_mass:
            out[i] = (
                False,
                f"gripper: estimated mass {mass:.2f} kg > {opts.suction_max_mass} kg for suction",
            )
            continue
        mesh = meshes[i]
        # Planar patches: trimesh facets (>= 2 coplanar faces) plus single faces.
        groups = [np.asarray(f) for f in mesh.facets]
        areas = list(np.asarray(mesh.facets_area, dtype=float)) if len(groups) else []
        fa = np.asarray(mesh.area_faces, dtype=float)
        if fa.size:
            groups.append(np.array([int(fa.argmax())]))
            areas.append(float(fa.max()))
        order = np.argsort(areas)[::-1] if areas else np.zeros(0, dtype=int)
        min_area = max(opts.suction_min_face_area, opts.suction_min_face_share * float(mesh.area))
        big = [k for k in order[:4] if areas[k] >= min_area]
        if not big:
            best = float(areas[order[0]]) if len(order) else 0.0
            share = best / mesh.area if mesh.area > 0 else 0.0
            out[i] = (
                False,
                f"gripper: largest flat face {best * 1e4:.1f} cm^2 ({share:.0%} of the surface) "
                "is too small for a cup",
            )
            continue
        patches = []
        for k in big:
            faces = groups[k]
            sel = faces[np.linspace(0, len(faces) - 1, min(16, len(faces))).astype(int)]
            normal = np.asarray(mesh.face_normals[sel[0]], dtype=float)
            patches.append((np.asarray(mesh.triangles_center[sel]), normal, float(areas[k])))
        todo.append((i, patches))
    if todo:
        scene = trimesh.util.concatenate(list(meshes))
        assert isinstance(scene, trimesh.Trimesh)
        all_b = np.array([g.bounds for g in geoms])
        eps = max(1e-7, 1e-6 * float(np.linalg.norm(all_b[:, 1].max(axis=0) - all_b[:, 0].min(axis=0))))
        for i, patches in todo:
            mass = geoms[i].volume * opts.nominal_density
            best_free = 0.0
            for centres, normal, area in patches:
                origins = centres + eps * normal
                dirs = np.repeat(normal[None, :], len(origins), axis=0)
                free = float(1.0 - scene.ray.intersects_any(origins, dirs).mean())
                best_free = max(best_free, free)
                if free >= 0.5:
                    out[i] = (
                        True,
                        f"suction: flat face {area * 1e4:.1f} cm^2 facing {np.round(normal, 2).tolist()} "
                        f"is exposed ({free:.0%} of probe rays free), estimated mass {mass:.2f} kg",
                    )
                    break
            else:
                out[i] = (
                    False,
                    f"gripper: its {len(patches)} largest flat faces are covered "
                    f"(at most {best_free:.0%} of probe rays free)",
                )
    return out


# ---------------------------------------------------------------------------- tools


def default_tool(kind: PartKind, ftype: FastenerType | None, suction_ok: bool) -> Tool:
    """Tool rule of the module doc."""
    if kind is PartKind.FASTENER:
        if ftype in (FastenerType.WASHER, FastenerType.CLIP):
            return Tool.GRIPPER
        return Tool.DRIVER
    return Tool.SUCTION if suction_ok else Tool.GRIPPER


# ----------------------------------------------------------------------- inference

NOT_INFERRED = "not inferred (label given by the caller)"
"""Placeholder reason of parts :func:`infer_labels` was told to skip."""


@dataclass
class InferredLabels:
    """Result of :func:`infer_labels`: one label per part, the base, and evidence.

    ``suction_ok[i]`` records whether part i qualifies for suction, so a later kind
    change (manifest / override) can re-derive the tool without geometry.
    """

    labels: list[Label]
    base: int
    suction_ok: list[bool] = field(default_factory=list)
    suction_reason: list[str] = field(default_factory=list)
    base_inferred: bool = True  # False when the caller named the base


def infer_labels(
    names: Sequence[str],
    meshes: Sequence[trimesh.Trimesh],
    options: LabelOptions | None = None,
    base_exclude: set[int] | None = None,
    skip: set[int] | None = None,
    base: int | None = None,
) -> InferredLabels:
    """Infer a label for every part from names and geometry (assembly frame, metres).

    ``base_exclude`` lists parts that must not be chosen as base (e.g. the manifest
    says they are fasteners). ``skip`` lists parts whose label the caller sets
    entirely (the manifest gives kind, subtype and tool): they get a placeholder
    regular label that says so, and cost no geometry work. ``base``, when given, is
    the base named by the caller (no base inference).
    """
    opts = options or LabelOptions()
    skipped = skip or set()
    geoms = [part_geometry(m) for m in meshes]
    n = len(names)
    kinds: list[tuple[PartKind, FastenerType | None, str]] = []
    for name in names:
        hit = fastener_from_name(name)
        if hit is not None:
            kinds.append((PartKind.FASTENER, hit[0], hit[1]))
        else:
            kinds.append((PartKind.REGULAR, None, ""))
    for i in skipped:
        kinds[i] = (PartKind.REGULAR, None, "label given by the caller")
    named_regular = [(PartKind.FASTENER, None, "") if i in skipped else k for i, k in enumerate(kinds)]
    geo = geometric_fasteners(names, meshes, geoms, named_regular, opts)
    for i, (gtype, why) in geo.items():
        kinds[i] = (PartKind.FASTENER, gtype, why)
    base_inferred = base is None
    if base is None:
        exclude = set(base_exclude or set()) | {i for i in range(n) if kinds[i][0] is PartKind.FASTENER}
        base, base_reason = infer_base(geoms, opts, exclude)
    else:
        base_reason = "named by the caller"
    # The base is included so a later demotion (manifest names another base) knows its tool.
    regular = [i for i in range(n) if kinds[i][0] is PartKind.REGULAR and i not in skipped]
    suction = suction_candidates(meshes, geoms, regular, opts)
    suction_ok = [False] * n
    suction_reason = [""] * n
    for i, (ok, why) in suction.items():
        suction_ok[i] = ok
        suction_reason[i] = why
    labels: list[Label] = []
    for i in range(n):
        kind, ftype, why = kinds[i]
        if i == base:
            labels.append(Label(PartKind.BASE, Tool.GRIPPER, None, f"base: {base_reason}", "inferred"))
            continue
        if i in skipped:
            labels.append(Label(PartKind.REGULAR, Tool.GRIPPER, None, NOT_INFERRED, "inferred"))
            continue
        tool = default_tool(kind, ftype, suction_ok[i])
        if kind is PartKind.REGULAR:
            why = "no fastener word in the name and no fastener-like geometry"
        tool_why = (
            suction_reason[i] if kind is PartKind.REGULAR else f"{ftype.value if ftype else ''} -> {tool}"
        )
        labels.append(Label(kind, tool, ftype, f"{why}; tool: {tool_why}", "inferred"))
    return InferredLabels(
        labels=labels,
        base=base,
        suction_ok=suction_ok,
        suction_reason=suction_reason,
        base_inferred=base_inferred,
    )


def fully_given(names: Sequence[str], manifest: Manifest) -> tuple[set[int], int | None]:
    """Parts whose label the manifest fixes completely, and the base it names.

    Complete means kind and tool given (and the subtype for fasteners), so no rule
    would change any field; those parts need no inference.
    """
    index = {n: i for i, n in enumerate(names)}
    full: set[int] = set()
    for n, ov in manifest.labels.items():
        if n not in index or ov.kind is None:
            continue
        tool = manifest.tools.get(n) or ov.tool
        if ov.kind is PartKind.BASE or (
            tool is not None and (ov.kind is not PartKind.FASTENER or ov.fastener_type is not None)
        ):
            full.add(index[n])
    base = index.get(manifest.base) if manifest.base is not None else None
    if base is None:
        claims = [index[n] for n, ov in manifest.labels.items() if ov.kind is PartKind.BASE and n in index]
        base = claims[0] if len(claims) == 1 else None
    return full, base


def _override_label(old: Label, ov: LabelOverride, tool: Tool | None, suction_ok: bool, source: str) -> Label:
    kind = ov.kind if ov.kind is not None else old.kind
    if kind is PartKind.FASTENER:
        ftype: FastenerType | None = (
            ov.fastener_type
            or (old.fastener_type if old.kind is PartKind.FASTENER else None)
            or FastenerType.SCREW
        )
    else:
        ftype = None
    new_tool = tool or ov.tool
    if new_tool is None:
        same_class = kind is old.kind and ftype == old.fastener_type
        new_tool = old.tool if same_class else default_tool(kind, ftype, suction_ok)
    changed = [
        f"{k}={v}"
        for k, v in (("kind", ov.kind), ("fastener_type", ov.fastener_type), ("tool", tool or ov.tool))
        if v is not None
    ]
    reason = f"{source}: {', '.join(changed) or 'no change'}"
    if old.reason != NOT_INFERRED:
        reason += f" (was: {old.reason})"
    return Label(kind, new_tool, ftype, reason, source)  # type: ignore[arg-type]


def check_names(names: Sequence[str], wanted: dict[str, str], file: str | None = None) -> None:
    """Raise ``unknown-part`` for the first name in ``wanted`` (name -> field) not in ``names``."""
    known = set(names)
    missing = [(n, f) for n, f in wanted.items() if n not in known]
    if missing:
        name, fld = missing[0]
        raise InputError(
            f"Part {name!r} named in {fld} is not in the assembly.",
            code="unknown-part",
            part=name,
            field=fld,
            file=file,
            details={"missing": [n for n, _ in missing], "known": sorted(known)[:50]},
        )


def apply_labels(
    inferred: InferredLabels,
    names: Sequence[str],
    manifest: Manifest,
    meshes: Sequence[trimesh.Trimesh] | None = None,
    source: str = "manifest",
) -> tuple[list[Label], int]:
    """Apply manifest ``base``, ``labels`` and ``tools`` on top of inferred labels.

    Returns (labels, base index). Names are validated (``unknown-part``). Exactly one
    part ends up with kind base: manifest ``base`` wins, then a ``labels`` entry with
    kind base; two different base claims are ``invalid-manifest``. When the manifest
    demotes the inferred base and names no other, the base is re-inferred among the
    remaining parts (needs ``meshes``).
    """
    wanted: dict[str, str] = {}
    if manifest.base is not None:
        wanted[manifest.base] = "base"
    for n in manifest.labels:
        wanted.setdefault(n, f"labels.{n}")
    for n in manifest.tools:
        wanted.setdefault(n, f"tools.{n}")
    check_names(names, wanted)
    index = {n: i for i, n in enumerate(names)}
    labels = list(inferred.labels)
    base = inferred.base
    claims = {index[n] for n, ov in manifest.labels.items() if ov.kind is PartKind.BASE}
    if manifest.base is not None:
        claims.add(index[manifest.base])
    if len(claims) > 1:
        raise InputError(
            "The manifest names more than one base part: "
            + ", ".join(sorted(names[i] for i in claims))
            + ".",
            code="invalid-manifest",
            field="base",
        )
    demoted = {index[n] for n, ov in manifest.labels.items() if ov.kind not in (None, PartKind.BASE)}
    new_base = next(iter(claims)) if claims else None
    if new_base is None and base in demoted:
        if meshes is None:
            raise InputError(
                "The manifest changes the kind of the inferred base part; name the base explicitly.",
                code="invalid-manifest",
                field="base",
            )
        geoms = [part_geometry(m) for m in meshes]
        exclude = demoted | {i for i, lab in enumerate(labels) if lab.kind is PartKind.FASTENER}
        new_base, _ = infer_base(geoms, LabelOptions(), exclude)
    if new_base is not None and new_base == base and labels[base].source != source:
        labels[base] = Label(
            PartKind.BASE,
            labels[base].tool,
            None,
            f"base named by the {source}"
            + (f" (agrees with the inference: {labels[base].reason})" if inferred.base_inferred else ""),
            source,  # type: ignore[arg-type]
        )
    elif new_base is not None and new_base != base:
        # The old base becomes what it would have been without being the base.
        labels[base] = Label(
            PartKind.REGULAR,
            default_tool(PartKind.REGULAR, None, inferred.suction_ok[base] if inferred.suction_ok else False),
            None,
            f"not the base ({source} names {names[new_base]!r})",
            "inferred",
        )
        labels[new_base] = Label(PartKind.BASE, Tool.GRIPPER, None, f"base named by the {source}", source)  # type: ignore[arg-type]
        base = new_base
    suction_ok = inferred.suction_ok or [False] * len(names)
    for n in sorted(set(manifest.labels) | set(manifest.tools)):
        i = index[n]
        ov = manifest.labels.get(n, LabelOverride())
        if i == base and ov.kind in (None, PartKind.BASE):
            tool = manifest.tools.get(n) or ov.tool
            if tool is not None:
                labels[i] = Label(PartKind.BASE, tool, None, labels[i].reason, source)  # type: ignore[arg-type]
            continue
        if ov.kind is PartKind.BASE:
            ov = LabelOverride(kind=None, fastener_type=None, tool=ov.tool)
        labels[i] = _override_label(labels[i], ov, manifest.tools.get(n), suction_ok[i], source)
    return labels, base


def relabel(assembly: Assembly, overrides: dict[str, LabelOverride]) -> Assembly:
    """Return a copy of ``assembly`` with user overrides applied (source ``override``).

    Names are validated (``unknown-part``). Meshes are shared with the input (parts
    are new objects); the input assembly is not modified. A ``kind: base`` override
    moves the base; demoting the base without naming a new one re-infers it.
    """
    names = assembly.names
    labels = [p.label for p in assembly.parts]
    suction_ok = [lab.tool is Tool.SUCTION for lab in labels]
    inferred = InferredLabels(labels=labels, base=assembly.base, suction_ok=suction_ok)
    manifest = Manifest(labels={k: LabelOverride.model_validate(v) for k, v in overrides.items()})
    new_labels, base = apply_labels(
        inferred, names, manifest, meshes=[p.mesh for p in assembly.parts], source="override"
    )
    parts = [
        Part(index=p.index, name=p.name, mesh=p.mesh, label=lab, transform=p.transform, group=p.group)
        for p, lab in zip(assembly.parts, new_labels, strict=True)
    ]
    return Assembly(
        name=assembly.name,
        parts=parts,
        base=base,
        targets=list(assembly.targets),
        source=assembly.source,
        unit_scale=assembly.unit_scale,
        up_axis=assembly.up_axis,
        notes=[*assembly.notes, f"relabelled {len(overrides)} parts"],
    )
