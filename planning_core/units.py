"""Unit removal **(ours, issue 10)**: parts that cannot be separated in place leave as one body.

Some parts of a real product are stuck for every removal order, each blocked by another
member of a small group: a bearing pressed into a wheel whose rib holds it axially, a
pulley on a motor shaft, a heat block screwed onto a heat break. The structure level reports
such groups (:class:`~planning_core.structure.model.InterlockedUnit`, a strongly connected
group of stuck parts). A cell removes the group as one rigid body, gripped as a whole, once
nothing outside it blocks or fastens it; the group is taken apart later, off the cell (the
plan leaves each unit whole and says so).

:func:`contract_units` turns such groups into single parts of a *contracted* assembly:

* a group is the interlocked group itself, or, when that group is blocked as a whole, the
  smallest imported sub-assembly containing it (the V-wheel sub-assembly with its spacer);
  a group is kept only when the contracted product's greedy peel removes it (it really can
  leave, fasteners and blockers first) and never holds the base;
* a group with a fastener that fixes a part outside it is not merged (that part's hold
  would be lost);
* the contracted analysis is derived from the full one, without new ray casts: a unit blocks
  / touches / is fastened by whatever blocks / touches / fastens any member (OR over the
  members), the relations between members vanish; its centroid is the volume-weighted mean;
  its tool is the largest member's (a gripper when that is a driver part).

Indices: :attr:`Contracted.members` maps each contracted part index to the imported parts it
stands for (a list of one for an ordinary part). Frames and units are the assembly's
(metres, +z up).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import numpy.typing as npt
import trimesh

from planning_core.assembly.model import Assembly, Label, Part, PartKind, Tool
from planning_core.structure.analyze import direction_name
from planning_core.structure.constraints import (
    constraint_edges,
    greedy_peel,
    interlocked_units,
    stuck_parts,
)
from planning_core.structure.model import StructureAnalysis

log = logging.getLogger(__name__)

UnitKind = Literal["interlocked", "subassembly"]


@dataclass(frozen=True)
class RemovalUnit:
    """A group of imported parts removed as one body (see module docstring).

    ``part``: its index in the contracted assembly; ``members``: imported part indices
    (ascending); ``kind``: "interlocked" (the strongly connected group itself) or
    "subassembly" (the smallest imported sub-assembly around it, ``path``); ``reason``: why
    the members cannot leave one by one.
    """

    part: int
    name: str
    members: list[int]
    member_names: list[str]
    kind: UnitKind
    path: str | None
    reason: str


@dataclass(frozen=True)
class Contracted:
    """The contracted assembly and its derived analysis (see module docstring)."""

    assembly: Assembly
    structure: StructureAnalysis
    units: list[RemovalUnit]
    members: list[list[int]]  # contracted index -> imported indices


def _membership(n: int, groups: list[list[int]]) -> tuple[list[list[int]], npt.NDArray[np.bool_]]:
    """Contracted index -> members (a unit at its first member's place) and the (n', n) matrix."""
    first = {g[0]: g for g in groups}
    inside = {i for g in groups for i in g}
    members: list[list[int]] = []
    for i in range(n):
        if i in first:
            members.append(list(first[i]))
        elif i not in inside:
            members.append([i])
    G = np.zeros((len(members), n), dtype=bool)
    for k, ms in enumerate(members):
        G[k, ms] = True
    return members, G


def _contract(m: npt.NDArray[np.bool_], G: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """OR of ``m`` over the members of rows and columns; the diagonal (inside a unit) cleared."""
    Gi = G.astype(np.int32)
    out = (Gi @ m.astype(np.int32) @ Gi.T) > 0
    np.fill_diagonal(out, False)
    return np.asarray(out, dtype=bool)


def contract_structure(
    s: StructureAnalysis, groups: list[list[int]], names: list[str], tools: list[Tool], volumes: list[float]
) -> tuple[StructureAnalysis, list[list[int]]]:
    """The analysis of the product with each of ``groups`` merged into one part.

    ``names`` / ``tools``: per contracted part; ``volumes``: per imported part (centroid
    weights). Units are regular parts; relations are ORed over members (module docstring).
    """
    members, G = _membership(s.n, groups)
    blocking = np.stack([_contract(s.blocking[d], G) for d in range(s.blocking.shape[0])])
    connection = _contract(s.connection, G)
    kinds = [s.kinds[ms[0]] if len(ms) == 1 else PartKind.REGULAR for ms in members]
    # only fastener rows carry connections (a unit is never a fastener)
    is_f = np.array([k is PartKind.FASTENER for k in kinds], dtype=bool)
    connection &= is_f[:, None]
    w = np.asarray(volumes, dtype=float)
    centroids = np.array(
        [np.average(np.asarray(s.centroids)[ms], axis=0, weights=np.maximum(w[ms], 1e-15)) for ms in members]
    )
    axes = np.array(
        [np.asarray(s.fastener_axes)[ms[0]] if len(ms) == 1 else np.full(3, np.nan) for ms in members]
    )
    base = next(k for k, ms in enumerate(members) if s.base in ms)
    targets = sorted({k for k, ms in enumerate(members) if any(t in ms for t in s.targets)})
    grounded = None if s.grounded is None else np.array([bool(s.grounded[ms].any()) for ms in members])
    dnames = [direction_name(d) for d in np.asarray(s.directions)]
    edges, notes = constraint_edges(blocking, connection, np.asarray(s.directions), base, names)
    return (
        StructureAnalysis(
            part_names=names,
            kinds=kinds,
            tools=tools,
            base=base,
            targets=targets,
            directions=np.asarray(s.directions),
            contact=_contract(s.contact, G),
            blocking=blocking,
            gravity_blocking=_contract(s.gravity_blocking, G),
            connection=connection,
            constraint_edges=edges,
            centroids=centroids,
            fastener_axes=axes,
            stuck=stuck_parts(blocking, connection, is_f, base, names, dnames),
            timings=dict(s.timings),
            notes=[*s.notes, *notes],
            grounded=grounded,
            units=interlocked_units(blocking, connection, is_f, base, names, dnames),
        ),
        members,
    )


def _unit_tool(assembly: Assembly, group: list[int]) -> Tool:
    """The largest member's tool; a unit is gripped as a whole, so never a driver."""
    big = max(group, key=lambda i: (assembly.parts[i].volume, -i))
    tool = assembly.parts[big].label.tool
    return Tool.GRIPPER if tool is Tool.DRIVER else tool


def _unit_name(assembly: Assembly, group: list[int], path: str | None) -> str:
    if path:
        return f"[{path}]"
    names = [assembly.parts[i].name for i in group]
    shown = " + ".join(names[:4]) + (f" + {len(names) - 4} more" if len(names) > 4 else "")
    return f"[{shown}]"


def _holds_outside(s: StructureAnalysis, group: list[int]) -> bool:
    """A member fastener fixes a part outside the group."""
    inside = np.zeros(s.n, dtype=bool)
    inside[group] = True
    return bool((s.connection[group][:, ~inside]).any())


def _leaves(s: StructureAnalysis, group: list[int], assembly: Assembly) -> bool:
    """The greedy peel of the product with ``group`` merged removes the merged part."""
    names = [p.name for p in assembly.parts]
    tools = [p.label.tool for p in assembly.parts]
    members, _ = _membership(s.n, [group])
    cnames = [names[ms[0]] if len(ms) == 1 else "unit" for ms in members]
    ctools = [tools[ms[0]] for ms in members]
    vols = [1.0] * s.n
    c, members = contract_structure(s, [group], cnames, ctools, vols)
    k = next(k for k, ms in enumerate(members) if len(ms) > 1)
    return k in greedy_peel(c.blocking, c.connection, c.is_fastener, c.base)


def _enclosing_subassemblies(assembly: Assembly, group: list[int]) -> list[tuple[str, list[int]]]:
    """Imported sub-assemblies containing every member, innermost first (top level excluded)."""
    paths = [assembly.parts[i].group for i in group]
    common: tuple[str, ...] = paths[0]
    for p in paths[1:]:
        k = 0
        while k < min(len(common), len(p)) and common[k] == p[k]:
            k += 1
        common = common[:k]
    out = []
    for depth in range(len(common), 0, -1):
        prefix = common[:depth]
        parts = [q.index for q in assembly.parts if q.group[:depth] == prefix]
        out.append(("/".join(prefix), sorted(parts)))
    return out


def contract_units(assembly: Assembly, structure: StructureAnalysis) -> Contracted | None:
    """Merge the interlocked groups that can leave as one body; None when there is none."""
    chosen: list[tuple[list[int], UnitKind, str | None, str]] = []
    taken: set[int] = set()
    for u in structure.units:
        candidates: list[tuple[list[int], UnitKind, str | None]] = [(list(u.parts), "interlocked", None)]
        candidates += [
            (parts, "subassembly", path) for path, parts in _enclosing_subassemblies(assembly, u.parts)
        ]
        for group, kind, path in candidates:
            if structure.base in group or taken & set(group) or _holds_outside(structure, group):
                continue
            if _leaves(structure, group, assembly):
                chosen.append((group, kind, path, u.reason))
                taken |= set(group)
                break
        else:
            log.info(
                "interlocked group %s cannot leave as one body either",
                [assembly.parts[i].name for i in u.parts],
            )
    if not chosen:
        return None
    groups = [g for g, *_ in chosen]
    members, _ = _membership(len(assembly.parts), groups)
    by_first = {g[0]: (g, kind, path, why) for g, kind, path, why in chosen}
    parts: list[Part] = []
    units: list[RemovalUnit] = []
    for k, ms in enumerate(members):
        if len(ms) == 1:
            parts.append(replace(assembly.parts[ms[0]], index=k))
            continue
        group, kind, path, why = by_first[ms[0]]
        name = _unit_name(assembly, group, path)
        mesh = trimesh.util.concatenate([assembly.parts[i].mesh for i in group])
        assert isinstance(mesh, trimesh.Trimesh)  # a list of meshes concatenates to one
        member_names = [assembly.parts[i].name for i in group]
        text = (
            f"unit removal of {', '.join(member_names)}: {why}; removed as one body"
            + (f" (the sub-assembly {path})" if path else "")
            + ", taken apart off the cell"
        )
        parts.append(
            Part(
                index=k,
                name=name,
                mesh=mesh,
                label=Label(kind=PartKind.REGULAR, tool=_unit_tool(assembly, group), reason=text),
                group=assembly.parts[group[0]].group if path is None else tuple(path.split("/")[:-1]),
            )
        )
        units.append(RemovalUnit(k, name, list(group), member_names, kind, path, text))
    old_to_new = {i: k for k, ms in enumerate(members) for i in ms}
    contracted = Assembly(
        name=assembly.name,
        parts=parts,
        base=old_to_new[assembly.base],
        targets=sorted({old_to_new[t] for t in assembly.targets}),
        source=assembly.source,
        unit_scale=assembly.unit_scale,
        up_axis=assembly.up_axis,
        notes=[*assembly.notes, *(f"unit removal: {u.name} = {', '.join(u.member_names)}" for u in units)],
    )
    structure_c, _ = contract_structure(
        structure,
        groups,
        [p.name for p in parts],
        [p.label.tool for p in parts],
        [p.volume for p in assembly.parts],
    )
    return Contracted(contracted, structure_c, units, members)
