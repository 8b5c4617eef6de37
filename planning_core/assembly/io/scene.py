"""Read scene formats (STEP/STP, GLB/glTF, OBJ with objects/groups) into leaf parts.

Nested sub-assemblies are flattened: every scene-graph node that carries geometry is
one part, named after the node, placed by its world transform (file units). The
product tree is kept as each part's ``group``: the names of the scene-graph nodes
between the root and the part (STEP: the assembly products above it), without the
nodes every part shares (the base frame and the product's own root node, e.g.
``as1``), so a part directly in the product has ``()``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh

from planning_core.assembly.io.raw import RawAssembly, RawPart, unique_names
from planning_core.assembly.limits import ImportLimits
from planning_core.errors import InputError

log = logging.getLogger(__name__)

STEP_SUFFIXES = (".step", ".stp")
GLTF_SUFFIXES = (".glb", ".gltf")
OBJ_SUFFIXES = (".obj",)
SCENE_SUFFIXES = STEP_SUFFIXES + GLTF_SUFFIXES + OBJ_SUFFIXES


def _load(path: Path) -> trimesh.Scene:
    suffix = path.suffix.lower()
    try:
        if suffix in OBJ_SUFFIXES:
            scene = trimesh.load_scene(str(path), split_objects=True, split_groups=True, process=False)
        else:
            # STEP goes through cascadio (OpenCASCADE -> GLB, converted to metres).
            scene = trimesh.load_scene(str(path), file_type=suffix.lstrip("."))
    except Exception as exc:  # parsers raise anything from ValueError to RuntimeError
        # cascadio reports a failed STEP translation as a missing temporary GLB: say what it means.
        why = (
            "OpenCASCADE could not translate the STEP data"
            if suffix in STEP_SUFFIXES
            else f"{type(exc).__name__}: {exc}"
        )
        raise InputError(
            f"Could not read {path.name}: {why}.",
            code="corrupt-file",
            file=path.name,
            details={"error": f"{type(exc).__name__}: {exc}"},
        ) from exc
    return scene


def read_scene(path: Path, limits: ImportLimits) -> RawAssembly:
    """Flatten the scene graph of ``path`` to one :class:`RawPart` per geometry node.

    Parts keep the file's node order; duplicate node names get ``_2``, ``_3``...
    Non-mesh geometry (curves, point clouds) is skipped and noted.
    """
    scene = _load(path)
    nodes = list(scene.graph.nodes_geometry)
    notes: list[str] = []
    entries: list[tuple[str, trimesh.Trimesh, np.ndarray]] = []
    skipped = 0
    faces = 0
    for node in nodes:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            skipped += 1
            continue
        faces += len(geom.faces)
        limits.check_face_count(faces, file=path.name)
        entries.append((str(node), geom, np.asarray(transform, dtype=float)))
        limits.check_part_count(len(entries), file=path.name)
    if skipped:
        notes.append(f"{skipped} scene nodes without triangle geometry were skipped")
    if not entries:
        raise InputError(f"{path.name} holds no triangle geometry.", code="empty-geometry", file=path.name)
    names = unique_names([e[0] for e in entries])
    groups = _groups(scene, [e[0] for e in entries])
    # Copy: instanced geometry is shared between nodes, parts must own their meshes.
    parts = [
        RawPart(name=n, mesh=g.copy(), transform=t, file=path.name, group=grp)
        for n, (_, g, t), grp in zip(names, entries, groups, strict=True)
    ]
    suffix = path.suffix.lower()
    log.info("read %d parts (%d faces) from %s", len(parts), faces, path)
    return RawAssembly(
        name=path.stem,
        source=str(path),
        parts=parts,
        # cascadio converts STEP to metres; glTF is metres and +Y up by specification.
        units="step-metres" if suffix in STEP_SUFFIXES else "metres" if suffix in GLTF_SUFFIXES else "guess",
        default_up_axis="+y" if suffix in GLTF_SUFFIXES else "+z",
        notes=notes,
    )


def _groups(scene: trimesh.Scene, nodes: list[str]) -> list[tuple[str, ...]]:
    """Ancestor node names of every node (outermost first), minus the prefix all share."""
    parents: dict[str, str] = dict(scene.graph.transforms.parents)
    chains: list[tuple[str, ...]] = []
    for node in nodes:
        chain: list[str] = []
        current = parents.get(node)
        seen = {node}
        while current is not None and current not in seen:
            seen.add(current)
            chain.append(str(current))
            current = parents.get(current)
        chains.append(tuple(reversed(chain)))
    if not chains:
        return []
    common = 0
    shortest = min(len(c) for c in chains)
    while common < shortest and len({c[common] for c in chains}) == 1:
        common += 1
    return [c[common:] for c in chains]
