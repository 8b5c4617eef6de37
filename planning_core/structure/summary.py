"""Human-facing summaries of a :class:`StructureAnalysis` (dict for APIs, text for people)."""

from __future__ import annotations

from typing import Any

import numpy as np

from planning_core.assembly.model import PartKind
from planning_core.structure.analyze import direction_name
from planning_core.structure.constraints import greedy_peel
from planning_core.structure.model import StructureAnalysis


def removable_now(analysis: StructureAnalysis) -> list[int]:
    """Parts that can leave the full assembly right now (free direction, no fastener on)."""
    out = []
    for i in range(analysis.n):
        if i == analysis.base or analysis.connection[:, i].any():
            continue
        if analysis.free_directions(i):
            out.append(i)
    return out


def summary(analysis: StructureAnalysis) -> dict[str, Any]:
    """Counts and lists a user needs to judge the analysis (JSON-ready)."""
    names = analysis.part_names
    by_kind: dict[str, list[str]] = {k.value: [] for k in PartKind}
    for i in range(analysis.n):
        by_kind[analysis.kinds[i].value].append(names[i])
    peel = greedy_peel(analysis.blocking, analysis.connection, analysis.is_fastener, analysis.base)
    return {
        "parts": analysis.n,
        "parts_by_kind": by_kind,
        "base": names[analysis.base],
        "directions": [direction_name(d) for d in analysis.directions],
        "contacts": int(np.triu(analysis.contact, 1).sum()),
        "connections": int(analysis.connection.sum()),
        "constraint_edges": len(analysis.constraint_edges),
        "removable_now": [names[i] for i in removable_now(analysis)],
        "greedy_peel_removed": len(peel),
        "stuck": [{"part": names[s.part], "reason": s.reason} for s in analysis.stuck],
        "units": [{"parts": [names[i] for i in u.parts], "reason": u.reason} for u in analysis.units],
        "timings_s": {k: round(v, 4) for k, v in analysis.timings.items()},
        "notes": list(analysis.notes),
    }


def summary_text(analysis: StructureAnalysis) -> str:
    """A short multi-line report: parts by label, relations, removable parts, stuck parts."""
    s = summary(analysis)
    names = analysis.part_names
    lines = [
        f"{s['parts']} parts, base {s['base']!r}; directions {' '.join(s['directions'])}",
    ]
    for kind, members in s["parts_by_kind"].items():
        if members:
            lines.append(f"  {kind} ({len(members)}): {', '.join(members)}")
    lines.append(
        f"{s['contacts']} contacts, {s['connections']} connections, {s['constraint_edges']} constraint edges"
    )
    for f, p in zip(*np.nonzero(analysis.connection), strict=True):
        lines.append(f"  {names[f]} fixes {names[p]}")
    lines.append("removable now: " + (", ".join(s["removable_now"]) or "none"))
    lines.append(f"greedy peeling removes {s['greedy_peel_removed']} of {s['parts'] - 1} non-base parts")
    for st in s["stuck"]:
        lines.append(f"  STUCK {st['part']}: {st['reason']}")
    for u in analysis.units:
        lines.append(f"  UNIT {u.reason}")
    lines.extend(f"note: {n}" for n in s["notes"])
    return "\n".join(lines)
