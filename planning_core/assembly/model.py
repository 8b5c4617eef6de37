"""In-memory assembly model: parts, meshes, labels.

Frame and units: every mesh is in the *assembly frame*, metres, +z up (gravity -z).
Importers (``planning_core.assembly.io``) normalise units and the up axis before a
:class:`Assembly` is built; nothing downstream converts again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # the mesh type only: importing the model must not load the mesh stack
    import trimesh

Float3 = npt.NDArray[np.float64]
"""A 3-vector in the assembly frame (metres)."""
Transform = npt.NDArray[np.float64]
"""A 4x4 homogeneous transform (metres)."""


class PartKind(StrEnum):
    BASE = "base"
    FASTENER = "fastener"
    REGULAR = "regular"


class FastenerType(StrEnum):
    SCREW = "screw"
    BOLT = "bolt"
    NUT = "nut"
    WASHER = "washer"
    RIVET = "rivet"
    CLIP = "clip"


class Tool(StrEnum):
    GRIPPER = "gripper"  # parallel two-finger gripper
    SUCTION = "suction"  # vacuum cup
    DRIVER = "driver"  # air screwdriver / nut runner


LabelSource = Literal["manifest", "inferred", "override"]


@dataclass
class Label:
    """What a part is and which tool removes it, with the reason it was chosen."""

    kind: PartKind
    tool: Tool
    fastener_type: FastenerType | None = None
    reason: str = ""
    source: LabelSource = "inferred"

    def to_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind.value,
            "tool": self.tool.value,
            "fastener_type": self.fastener_type.value if self.fastener_type else None,
            "reason": self.reason,
            "source": self.source,
        }


@dataclass
class Part:
    """One rigid part of the product.

    ``mesh`` is already placed in the assembly frame (metres, +z up); ``transform`` is
    the placement the CAD file gave the part's own geometry (after unit/up-axis
    normalisation), kept for round-tripping and display. ``group`` is the path of
    sub-assemblies the part sits in, outermost first: the sub-folder names of a
    per-part folder / ZIP, or the product (assembly) node names of a STEP/glTF scene;
    ``()`` for a part at the top level of the product. It is bookkeeping only: the
    geometry is already placed, no level plans by sub-assembly.
    """

    index: int
    name: str
    mesh: trimesh.Trimesh
    label: Label
    transform: Transform = field(default_factory=lambda: np.eye(4))
    group: tuple[str, ...] = ()

    @property
    def subassembly(self) -> str:
        """``group`` as a ``/``-separated path; ``""`` for a top-level part."""
        return "/".join(self.group)

    @property
    def is_fastener(self) -> bool:
        return self.label.kind is PartKind.FASTENER

    @property
    def bounds(self) -> npt.NDArray[np.float64]:
        """(2, 3) axis-aligned bounds, metres."""
        return np.asarray(self.mesh.bounds, dtype=float)

    @property
    def volume(self) -> float:
        """Volume in m^3; the convex hull's when the mesh is not watertight."""
        if self.mesh.is_watertight and self.mesh.volume > 0:
            return float(self.mesh.volume)
        try:
            return float(self.mesh.convex_hull.volume)
        except Exception:  # degenerate (flat) parts have no hull volume
            return 0.0

    @property
    def centroid(self) -> Float3:
        """Centre of mass estimate (uniform density; hull centroid when open), metres."""
        if self.mesh.is_watertight and self.mesh.volume > 0:
            return np.asarray(self.mesh.center_mass, dtype=float)
        try:
            return np.asarray(self.mesh.convex_hull.center_mass, dtype=float)
        except Exception:
            return np.asarray(self.mesh.bounds.mean(axis=0), dtype=float)


@dataclass
class SubAssembly:
    """One node of an assembly's sub-assembly tree.

    ``name`` is the node's own name (``""`` for the root, the product itself), ``path``
    its ``/``-separated path from the root (``""`` for the root, e.g. ``"Fans/Left"``);
    ``parts`` are the indices of the parts directly in this sub-assembly (part order)
    and ``children`` its sub-assemblies, in order of their first part.
    """

    name: str
    path: str
    parts: list[int] = field(default_factory=list)
    children: list[SubAssembly] = field(default_factory=list)

    def all_parts(self) -> list[int]:
        """Indices of every part in this sub-tree, sorted."""
        out = list(self.parts)
        for child in self.children:
            out.extend(child.all_parts())
        return sorted(out)

    def walk(self) -> list[SubAssembly]:
        """This node and every node below it, depth first (parents before children)."""
        out = [self]
        for child in self.children:
            out.extend(child.walk())
        return out

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "path": self.path,
            "parts": list(self.parts),
            "children": [c.to_dict() for c in self.children],
        }


@dataclass
class Assembly:
    """A product to disassemble.

    ``base`` indexes the fixture-held chassis (kind ``base``); ``targets`` index the
    parts to recover in selective disassembly (may be empty). ``source`` records the
    file it came from and ``unit_scale`` the factor applied to reach metres.
    """

    name: str
    parts: list[Part]
    base: int
    targets: list[int] = field(default_factory=list)
    source: str = ""
    unit_scale: float = 1.0
    up_axis: str = "+z"
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.parts)

    def subassembly_tree(self) -> SubAssembly:
        """The sub-assembly tree built from every part's ``group``.

        The root (name and path ``""``) holds the top-level parts; every level that a
        part's group passes through is a node, even one with no parts of its own.
        """
        root = SubAssembly(name="", path="")
        nodes: dict[tuple[str, ...], SubAssembly] = {(): root}
        for p in self.parts:
            node = root
            for depth in range(1, len(p.group) + 1):
                key = p.group[:depth]
                child = nodes.get(key)
                if child is None:
                    child = SubAssembly(name=key[-1], path="/".join(key))
                    nodes[key] = child
                    node.children.append(child)
                node = child
            node.parts.append(p.index)
        return root

    def subassemblies(self) -> dict[str, list[int]]:
        """Sub-assembly path (``""``: top level) -> indices of the parts directly in it.

        Every node of :meth:`subassembly_tree`, depth first; a level with only
        sub-assemblies below it maps to ``[]``.
        """
        return {node.path: list(node.parts) for node in self.subassembly_tree().walk()}

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parts]

    def index_of(self, name: str) -> int:
        for p in self.parts:
            if p.name == name:
                return p.index
        raise KeyError(name)

    def indices_of(self, names: list[str], field: str) -> list[int]:
        """Part indices of ``names``; an unknown name is an InputError naming it and ``field``."""
        from planning_core.errors import InputError

        by_name = {p.name: p.index for p in self.parts}
        for name in names:
            if name not in by_name:
                raise InputError(
                    f"part {name!r} is not in the assembly", code="unknown-part", part=name, field=field
                )
        return [by_name[name] for name in names]

    @property
    def bounds(self) -> npt.NDArray[np.float64]:
        """(2, 3) bounds of the whole product, metres."""
        b = np.array([p.bounds for p in self.parts])
        return np.array([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])

    @property
    def scale(self) -> float:
        """Diagonal of the product's bounding box, metres."""
        b = self.bounds
        return float(np.linalg.norm(b[1] - b[0]))
