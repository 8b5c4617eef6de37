"""Bookkeeping while a sample product is built: parts, labels and the generator's own
knowledge of how the product comes apart.

The generator knows facts that a structural analysis has to *discover* (which parts a
fastener holds, which boxes bound each part). They are kept in :class:`GeneratedProduct`
so tests can check the geometry against them and other levels can use a product whose
ground truth is known. Frames and units: assembly frame, metres, +z up.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Assembly, FastenerType, Label, Part, PartKind, Tool
from planning_core.samples.parts import FastenerGeometry

Box = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]


@dataclass
class Proxy:
    """A conservative axis-aligned box (metres) of part of a part.

    ``bore`` proxies are the portions of a fastener that legitimately overlap its hosts
    (a shank inside the plate it passes through, a nut's bore around its bolt).
    """

    lo: npt.NDArray[np.float64]
    hi: npt.NDArray[np.float64]
    bore: bool = False


@dataclass
class PartRecord:
    """One part plus the generator's ground truth about it."""

    name: str
    mesh: trimesh.Trimesh
    label: Label
    proxies: list[Proxy]
    module: str
    axis: str | None = None  # fasteners: removal direction ("+z" ...), tip -> head
    hosts: list[int] = field(default_factory=list)  # fasteners: parts the fastener overlaps / holds
    before: list[int] = field(default_factory=list)  # parts that must be removed before this one


@dataclass
class GeneratedProduct:
    """A generated :class:`Assembly` and the generator's ground truth.

    ``records[i]`` describes ``assembly.parts[i]``. ``removal_plan`` (filled by
    :func:`planning_core.samples.verify.plan_rounds`) is one complete straight-line
    disassembly, first removed first: ``(part index, direction key)``;
    ``removal_rounds[k]`` is the peeling round of step ``k`` (see ``plan_rounds``).
    """

    assembly: Assembly
    records: list[PartRecord]
    removal_plan: list[tuple[int, str]] = field(default_factory=list)
    removal_rounds: list[int] = field(default_factory=list)

    def set_plan(self, steps: list[tuple[int, str, int]]) -> None:
        self.removal_plan = [(i, d) for i, d, _ in steps]
        self.removal_rounds = [r for _, _, r in steps]


def label_for(kind: PartKind, tool: Tool, fastener_type: FastenerType | None = None) -> Label:
    return Label(kind=kind, tool=tool, fastener_type=fastener_type, reason="generated", source="manifest")


class ProductBuilder:
    """Accumulates parts with unique, meaningful names."""

    def __init__(self) -> None:
        self.records: list[PartRecord] = []
        self._counters: dict[str, int] = defaultdict(int)
        self._names: set[str] = set()

    def unique(self, prefix: str, numbered: bool = True) -> str:
        """``prefix`` itself when ``numbered`` is False and free, else ``prefix_007``."""
        if not numbered and prefix not in self._names:
            return prefix
        while True:
            self._counters[prefix] += 1
            name = f"{prefix}_{self._counters[prefix]:03d}"
            if name not in self._names:
                return name

    def add(
        self,
        name: str,
        mesh: trimesh.Trimesh,
        kind: PartKind,
        tool: Tool,
        module: str,
        proxies: list[Box] | None = None,
    ) -> int:
        """Add a non-fastener part; ``proxies`` default to the mesh's bounding box."""
        if name in self._names:
            raise ValueError(f"duplicate part name {name}")
        self._names.add(name)
        boxes = proxies if proxies is not None else [(mesh.bounds[0].copy(), mesh.bounds[1].copy())]
        self.records.append(
            PartRecord(
                name=name,
                mesh=mesh,
                label=label_for(kind, tool),
                proxies=[Proxy(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes],
                module=module,
            )
        )
        return len(self.records) - 1

    def add_fastener(
        self, geom: FastenerGeometry, module: str, hosts: list[int], name: str | None = None
    ) -> int:
        """Add a fastener holding ``hosts``; each host must then wait for it (``before``)."""
        if name is None:
            kind_name = {
                FastenerType.SCREW: f"{geom.size}X{geom.length_mm:g}_screw",
                FastenerType.BOLT: f"{geom.size}X{geom.length_mm:g}_bolt",
                FastenerType.NUT: f"hex_nut_{geom.size}",
                FastenerType.WASHER: f"washer_{geom.size}",
            }.get(geom.fastener_type, f"{geom.fastener_type.value}_{geom.size}")
            name = self.unique(kind_name)
        elif name in self._names:
            raise ValueError(f"duplicate part name {name}")
        self._names.add(name)
        proxies = [Proxy(geom.bore_box[0], geom.bore_box[1], bore=True)]
        if geom.head_box is not None:
            proxies.append(Proxy(geom.head_box[0], geom.head_box[1], bore=False))
        self.records.append(
            PartRecord(
                name=name,
                mesh=geom.mesh,
                label=label_for(PartKind.FASTENER, Tool.DRIVER, geom.fastener_type),
                proxies=proxies,
                module=module,
                axis=geom.axis,
                hosts=[],
            )
        )
        idx = len(self.records) - 1
        self.link(idx, hosts)
        return idx

    def link(self, fastener: int, hosts: list[int]) -> None:
        """Record that ``fastener`` holds ``hosts``: non-fastener hosts must wait for it."""
        rec = self.records[fastener]
        for h in hosts:
            if h not in rec.hosts:
                rec.hosts.append(h)
            if self.records[h].label.kind is not PartKind.FASTENER and fastener not in self.records[h].before:
                self.records[h].before.append(fastener)

    def build(self, name: str, base: int, targets: list[int], notes: list[str]) -> GeneratedProduct:
        parts = [Part(index=i, name=r.name, mesh=r.mesh, label=r.label) for i, r in enumerate(self.records)]
        self.records[base].label = label_for(PartKind.BASE, self.records[base].label.tool)
        parts[base].label = self.records[base].label
        assembly = Assembly(
            name=name,
            parts=parts,
            base=base,
            targets=list(targets),
            source="generated",
            unit_scale=1.0,
            up_axis="+z",
            notes=list(notes),
        )
        return GeneratedProduct(assembly=assembly, records=self.records)
