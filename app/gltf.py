"""A small binary glTF 2.0 (GLB) writer: named node trees, triangle meshes, flat materials and
keyframe animations. No planning or web code: :mod:`app.scene_export` describes what to draw.

Written by hand (numpy + json) rather than through trimesh's exporter because the exports need
node animations (translation / rotation / scale samplers), which trimesh does not write, and
``extras`` on every node (part index, kind, tool) that viewers pass through (three.js puts them
in ``userData``). Positions are float32 metres; indices uint32; one buffer, one binary chunk.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from planning_core.rotations import quat_xyzw

FLOAT = 5126
UINT32 = 5125
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963

Path = Literal["translation", "rotation", "scale"]
Interpolation = Literal["LINEAR", "STEP"]


@dataclass
class Material:
    name: str
    rgba: tuple[float, float, float, float]
    metallic: float = 0.1
    roughness: float = 0.7


@dataclass
class Node:
    """A glTF node. ``matrix`` (4x4, column vectors) or TRS; a node that is animated must use TRS."""

    name: str
    children: list[int] = field(default_factory=list)
    mesh: int | None = None
    translation: tuple[float, float, float] | None = None
    rotation: tuple[float, float, float, float] | None = None  # quaternion x, y, z, w
    scale: tuple[float, float, float] | None = None
    extras: dict[str, Any] | None = None


@dataclass
class Channel:
    """One animated property of one node: ``times`` (s, strictly increasing) and ``values``
    ((N, 3) for translation / scale, (N, 4) xyzw quaternions for rotation)."""

    node: int
    path: Path
    times: np.ndarray
    values: np.ndarray
    interpolation: Interpolation = "LINEAR"


class GlbBuilder:
    """Collects buffers, meshes, nodes and animations; :meth:`to_bytes` writes the GLB."""

    def __init__(self, generator: str, extras: dict[str, Any] | None = None) -> None:
        self._bin = bytearray()
        self._views: list[dict[str, Any]] = []
        self._accessors: list[dict[str, Any]] = []
        self._meshes: list[dict[str, Any]] = []
        self._materials: list[dict[str, Any]] = []
        self.nodes: list[Node] = []
        self._roots: list[int] = []
        self._animations: list[dict[str, Any]] = []
        self._generator = generator
        self._extras = extras

    # ---- low level ------------------------------------------------------------------------
    def _view(self, data: bytes, target: int | None) -> int:
        while len(self._bin) % 4:
            self._bin.append(0)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self._bin), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self._bin.extend(data)
        self._views.append(view)
        return len(self._views) - 1

    def _accessor(self, arr: np.ndarray, kind: str, target: int | None, bounds: bool) -> int:
        if kind == "SCALAR" and arr.dtype == np.uint32:
            comp = UINT32
        else:
            arr = np.ascontiguousarray(arr, dtype=np.float32)
            comp = FLOAT
        view = self._view(np.ascontiguousarray(arr).tobytes(), target)
        acc: dict[str, Any] = {
            "bufferView": view,
            "componentType": comp,
            "count": int(arr.shape[0]),
            "type": kind,
        }
        if bounds:  # required for positions and animation inputs
            flat = arr.reshape(arr.shape[0], -1)
            acc["min"] = [float(v) for v in flat.min(axis=0)]
            acc["max"] = [float(v) for v in flat.max(axis=0)]
        self._accessors.append(acc)
        return len(self._accessors) - 1

    # ---- content --------------------------------------------------------------------------
    def material(self, m: Material) -> int:
        self._materials.append(
            {
                "name": m.name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": list(m.rgba),
                    "metallicFactor": m.metallic,
                    "roughnessFactor": m.roughness,
                },
                "doubleSided": True,  # CAD meshes are not always consistently wound
                **({"alphaMode": "BLEND"} if m.rgba[3] < 1 else {}),
            }
        )
        return len(self._materials) - 1

    def mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, material: int) -> int:
        """A triangle mesh: ``vertices`` (N, 3) metres, ``faces`` (M, 3) vertex indices.
        Flat-looking normals are left to the viewer (glTF: flat shading when normals are absent)."""
        v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.uint32).reshape(-1)
        pos = self._accessor(v, "VEC3", ARRAY_BUFFER, bounds=True)
        idx = self._accessor(f, "SCALAR", ELEMENT_ARRAY_BUFFER, bounds=False)
        self._meshes.append(
            {
                "name": name,
                "primitives": [{"attributes": {"POSITION": pos}, "indices": idx, "material": material}],
            }
        )
        return len(self._meshes) - 1

    def node(self, node: Node, parent: int | None = None) -> int:
        self.nodes.append(node)
        i = len(self.nodes) - 1
        if parent is None:
            self._roots.append(i)
        else:
            self.nodes[parent].children.append(i)
        return i

    def animation(self, name: str, channels: list[Channel]) -> None:
        samplers: list[dict[str, Any]] = []
        out: list[dict[str, Any]] = []
        for ch in channels:
            t = np.asarray(ch.times, dtype=np.float32)
            if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) <= 0):
                raise ValueError(f"animation channel of node {ch.node}: times must strictly increase")
            width = 4 if ch.path == "rotation" else 3
            vals = np.asarray(ch.values, dtype=np.float32).reshape(t.size, width)
            inp = self._accessor(t, "SCALAR", None, bounds=True)
            outp = self._accessor(vals, "VEC4" if width == 4 else "VEC3", None, bounds=False)
            samplers.append({"input": inp, "output": outp, "interpolation": ch.interpolation})
            out.append({"sampler": len(samplers) - 1, "target": {"node": ch.node, "path": ch.path}})
        if out:
            self._animations.append({"name": name, "samplers": samplers, "channels": out})

    # ---- output ---------------------------------------------------------------------------
    def _node_json(self, n: Node) -> dict[str, Any]:
        d: dict[str, Any] = {"name": n.name}
        if n.children:
            d["children"] = n.children
        if n.mesh is not None:
            d["mesh"] = n.mesh
        if n.translation is not None:
            d["translation"] = [float(v) for v in n.translation]
        if n.rotation is not None:
            d["rotation"] = [float(v) for v in n.rotation]
        if n.scale is not None:
            d["scale"] = [float(v) for v in n.scale]
        if n.extras:
            d["extras"] = n.extras
        return d

    def to_bytes(self) -> bytes:
        while len(self._bin) % 4:
            self._bin.append(0)
        doc: dict[str, Any] = {
            "asset": {"version": "2.0", "generator": self._generator},
            "scene": 0,
            "scenes": [{"name": "scene", "nodes": self._roots}],
            "nodes": [self._node_json(n) for n in self.nodes],
        }
        if self._extras:
            doc["asset"]["extras"] = self._extras
        for key, items in (
            ("meshes", self._meshes),
            ("materials", self._materials),
            ("accessors", self._accessors),
            ("bufferViews", self._views),
            ("animations", self._animations),
        ):
            if items:
                doc[key] = items
        if self._bin:
            doc["buffers"] = [{"byteLength": len(self._bin)}]
        js = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()
        js += b" " * (-len(js) % 4)
        chunks = struct.pack("<II", len(js), 0x4E4F534A) + js
        if self._bin:
            chunks += struct.pack("<II", len(self._bin), 0x004E4942) + bytes(self._bin)
        return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def quat_about_z(angle_rad: float) -> tuple[float, float, float, float]:
    h = angle_rad / 2
    return (0.0, 0.0, float(np.sin(h)), float(np.cos(h)))


def quat_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """xyzw unit quaternion of a 3x3 rotation (glTF's order)."""
    return quat_xyzw(R)


# glTF is +y up; the service's frames are +z up: a root rotation of -90 deg about x maps
# (x, y, z) -> (x, z, -y), so the node tree below keeps the service's coordinates as they are.
Z_UP_TO_Y_UP: tuple[float, float, float, float] = (-float(np.sqrt(0.5)), 0.0, 0.0, float(np.sqrt(0.5)))
