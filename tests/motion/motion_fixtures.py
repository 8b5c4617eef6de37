"""Small box-built products for the motion tests, with an exact axis-aligned structure.

Every part is a union of axis-aligned boxes (cylinders for fasteners, bounded by their
boxes), so blocking along the six axis directions is exact from swept bounding boxes:
part i moving along d is blocked by j when j's boxes overlap the sweep of i's boxes (faces
merely touching do not block). Assembly frame, metres, +z up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from planning_core.assembly.model import Assembly, FastenerType, Label, Part, PartKind, Tool
from planning_core.cell import CellConfig, default_cell
from planning_core.structure.model import StructureAnalysis

DIRS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
PX, NX, PY, NY, PZ, NZ = range(6)
TOL = 1e-6


@dataclass
class Spec:
    name: str
    boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]]  # (lo, hi)
    kind: PartKind
    tool: Tool
    fastener: FastenerType | None = None
    axis: tuple[float, float, float] | None = None
    cylinders: list[tuple[tuple[float, float, float], float, float, float]] = field(default_factory=list)
    # cylinders: (centre xy + bottom z, radius, height, unused) along z


def _mesh(spec: Spec) -> trimesh.Trimesh:
    meshes = []
    for lo, hi in spec.boxes:
        lo_a, hi_a = np.array(lo), np.array(hi)
        b = trimesh.creation.box(extents=hi_a - lo_a)
        b.apply_translation((lo_a + hi_a) / 2)
        meshes.append(b)
    for (cx, cy, z0), r, h, _ in spec.cylinders:
        c = trimesh.creation.cylinder(radius=r, height=h, sections=16)
        c.apply_translation([cx, cy, z0 + h / 2])
        meshes.append(c)
    mesh = trimesh.util.concatenate(meshes)
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def _boxes(spec: Spec) -> list[tuple[np.ndarray, np.ndarray]]:
    out = [(np.array(lo), np.array(hi)) for lo, hi in spec.boxes]
    for (cx, cy, z0), r, h, _ in spec.cylinders:
        out.append((np.array([cx - r, cy - r, z0]), np.array([cx + r, cy + r, z0 + h])))
    return out


def _overlap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return bool(np.all(a[0] < b[1] - TOL) and np.all(b[0] < a[1] - TOL))


def _touch(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return bool(np.all(a[0] <= b[1] + 1e-4) and np.all(b[0] <= a[1] + 1e-4))


def _sweep(
    box: tuple[np.ndarray, np.ndarray], d: np.ndarray, far: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = box[0].copy(), box[1].copy()
    for k in range(3):
        if d[k] > 0:
            hi[k] += far
        elif d[k] < 0:
            lo[k] -= far
    return lo, hi


def build(specs: list[Spec], name: str = "box-product") -> tuple[Assembly, StructureAnalysis]:
    parts = []
    for i, s in enumerate(specs):
        label = Label(
            kind=s.kind, tool=s.tool, fastener_type=s.fastener, reason="test fixture", source="manifest"
        )
        parts.append(Part(index=i, name=s.name, mesh=_mesh(s), label=label))
    base = next(i for i, s in enumerate(specs) if s.kind is PartKind.BASE)
    asm = Assembly(name=name, parts=parts, base=base)
    n = len(specs)
    boxes = [_boxes(s) for s in specs]
    blocking = np.zeros((6, n, n), dtype=bool)
    contact = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            contact[i, j] = any(_touch(a, b) for a in boxes[i] for b in boxes[j])
            for d in range(6):
                blocking[d, i, j] = any(_overlap(_sweep(a, DIRS[d]), b) for a in boxes[i] for b in boxes[j])
    axes = np.full((n, 3), np.nan)
    for i, s in enumerate(specs):
        if s.axis is not None:
            axes[i] = s.axis
    structure = StructureAnalysis(
        part_names=[s.name for s in specs],
        kinds=[s.kind for s in specs],
        tools=[s.tool for s in specs],
        base=base,
        targets=[],
        directions=DIRS.copy(),
        contact=contact,
        blocking=blocking,
        gravity_blocking=blocking[NZ].copy(),
        connection=np.zeros((n, n), dtype=bool),
        constraint_edges=[],
        centroids=np.array([p.centroid for p in parts]),
        fastener_axes=axes,
    )
    return asm, structure


def screw(name: str, x: float, y: float, top: float, length: float = 0.016) -> Spec:
    """Screw standing in a hole: head (r 6 mm, 4 mm) on the surface at ``top``, shank below."""
    return Spec(
        name,
        [],
        PartKind.FASTENER,
        Tool.DRIVER,
        FastenerType.SCREW,
        (0.0, 0.0, -1.0),
        cylinders=[((x, y, top), 0.006, 0.004, 0.0), ((x, y, top - length), 0.003, length, 0.0)],
    )


def plate_with_holes(
    size: float, thickness: float, holes: list[tuple[float, float]], hole: float = 0.008
) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """Boxes of a square plate (centred, z in [0, thickness]) with square holes on y = 0."""
    h = size / 2
    w = hole / 2
    boxes = [((-h, -h, 0.0), (h, -w, thickness)), ((-h, w, 0.0), (h, h, thickness))]
    xs = sorted(x for x, _ in holes)
    x0 = -h
    for x in xs:
        boxes.append(((x0, -w, 0.0), (x - w, w, thickness)))
        x0 = x + w
    boxes.append(((x0, -w, 0.0), (h, w, thickness)))
    return boxes


def demo_product() -> tuple[Assembly, StructureAnalysis]:
    """Base plate with two screws, a suction cover, a gripper knob and a +x slider.

    The slider sits in a channel of the base (bridge above, wall at -x, rails at +-y), so it
    can only leave along +x.
    """
    t = 0.02
    base = plate_with_holes(0.34, t, [(-0.12, 0.0), (0.12, 0.0)])
    # channel for the slider at y = -0.11: wall at x in [0.04, 0.06], rails, bridge
    base += [
        ((0.04, -0.14, t), (0.06, -0.08, 0.06)),  # wall (-x side)
        ((0.06, -0.14, t), (0.15, -0.13, 0.05)),  # rail -y
        ((0.06, -0.09, t), (0.15, -0.08, 0.05)),  # rail +y
        ((0.06, -0.14, 0.05), (0.15, -0.08, 0.06)),  # bridge
    ]
    specs = [
        Spec("base", base, PartKind.BASE, Tool.GRIPPER),
        Spec("cover", [((-0.06, -0.04, t), (0.06, 0.08, 0.08))], PartKind.REGULAR, Tool.SUCTION),
        screw("screw_a", -0.12, 0.0, t),
        screw("screw_b", 0.12, 0.0, t),
        Spec("knob", [((-0.015, 0.1, t), (0.015, 0.13, 0.05))], PartKind.REGULAR, Tool.GRIPPER),
        Spec("slider", [((0.07, -0.125, t), (0.21, -0.095, 0.045))], PartKind.REGULAR, Tool.GRIPPER),
    ]
    return build(specs, "demo")


def on_stage_top(stage: bool = True) -> CellConfig:
    """The default cell with the product standing on the stage top (no fixture): the test
    products are built around the stage axis with their bottom at z = 0."""
    cfg = default_cell(stage)
    cfg.stage.fixture_height_m = 0.0
    return cfg
