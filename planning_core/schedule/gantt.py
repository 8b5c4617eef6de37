"""Gantt chart of a schedule: one row per resource, one labelled bar per task (seconds).

Rendered with matplotlib's object API (``Figure`` + Agg canvas; no ``pyplot`` global
state, safe in worker processes). Each bar carries the SVG id ``task-<task id>`` so a
viewer (or a test) can find it.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from planning_core.schedule.model import OPERATOR, ROBOT_FLIP, Schedule, parallel_spans

COLOURS = {
    "tool_change": "#e6a23c",
    "pose_adjustment": "#67c23a",
    "disassembly": "#409eff",
    "refixture": "#b37feb",  # manual: the operator turns the product over (hatched)
    "hold": "#8cc5ff",  # the other arm holds a part during a supported removal (dotted)
}
PARALLEL_COLOUR = "#13c2c2"  # band behind the S3 rows while two arms disassemble at once
LABEL_CHARS = 14


def resource_rows(schedule: Schedule, n_arms: int | None = None) -> list[str]:
    """Rows top to bottom: Arm{k}_S1..., ExternalAxis_S2, Arm{k}_S3... (all arms shown)."""
    arms = set()
    for t in schedule.tasks:
        m = re.fullmatch(r"Arm(\d+)_S[13]", t.resource)
        if m:
            arms.add(int(m.group(1)))
    count = max([n_arms or 2, *arms])
    operator = [r for r in (OPERATOR, ROBOT_FLIP) if any(t.resource == r for t in schedule.tasks)]
    return (
        operator
        + [f"Arm{k}_S1" for k in range(1, count + 1)]
        + ["ExternalAxis_S2"]
        + [f"Arm{k}_S3" for k in range(1, count + 1)]
    )


def _refixture_note(schedule: Schedule) -> str:
    """' (manual)', ' (robot)' or ' (manual / robot)': who turns the product in this schedule."""
    who = [
        w
        for w, r in (("manual", OPERATOR), ("robot", ROBOT_FLIP))
        if any(t.resource == r for t in schedule.tasks)
    ]
    return f" ({' / '.join(who)})" if who else ""


def _truncate(name: str) -> str:
    return name if len(name) <= LABEL_CHARS else name[: LABEL_CHARS - 1] + "…"


def render_gantt(
    schedule: Schedule,
    svg_path: str | Path | None = None,
    png_path: str | Path | None = None,
    title: str = "",
    n_arms: int | None = None,
) -> str:
    """Draw ``schedule``; write SVG / PNG files when paths are given; return the SVG text."""
    rows = resource_rows(schedule, n_arms)
    row_of = {r: i for i, r in enumerate(rows)}
    span = max(schedule.makespan_s, 1e-3)
    width = min(40.0, max(10.0, 0.06 * len(schedule.tasks) + 6.0))
    fig = Figure(figsize=(width, 0.7 * len(rows) + 1.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    # Text narrower than its bar is written horizontally, otherwise vertically, small.
    px_per_s = width * 72.0 * 0.8 / span
    for t in schedule.tasks:
        y = row_of.get(t.resource)
        if y is None:  # an unexpected resource still gets a row of its own
            y = len(rows)
            rows.append(t.resource)
            row_of[t.resource] = y
        manual = t.kind == "refixture" and t.resource == OPERATOR
        bar = Rectangle(
            (t.start_s, y - 0.38),
            max(t.end_s - t.start_s, 0.0),
            0.76,
            facecolor=COLOURS.get(t.kind, "#909399"),
            edgecolor="black",
            linewidth=0.4,
            hatch="//" if manual else ".." if t.kind == "hold" else None,
        )
        bar.set_gid(f"task-{t.id}")
        ax.add_patch(bar)
        if t.kind == "refixture":
            # nobody else works meanwhile: shade the whole chart over the manual step
            ax.axvspan(t.start_s, t.end_s, color=COLOURS["refixture"], alpha=0.15, linewidth=0)
        label = (
            "re-fixture (manual)"
            if manual
            else "robot flip"
            if t.kind == "refixture"
            else "hold " + _truncate(t.name)
            if t.kind == "hold"
            else _truncate(t.name)
        )
        wide = (t.end_s - t.start_s) * px_per_s > 5.5 * len(label)
        ax.text(
            (t.start_s + t.end_s) / 2,
            y,
            label,
            ha="center",
            va="center",
            fontsize=6 if wide else 4.5,
            rotation=0 if wide else 90,
            clip_on=True,
        )
    # parallel disassembly (issue 11): a band behind the S3 rows wherever two arms work at once
    s3_rows = [row_of[r] for r in rows if r.endswith("_S3") and r in row_of]
    spans = parallel_spans(schedule)
    for a, b in spans:
        if s3_rows:
            ax.add_patch(
                Rectangle(
                    (a, min(s3_rows) - 0.48),
                    b - a,
                    max(s3_rows) - min(s3_rows) + 0.96,
                    facecolor=PARALLEL_COLOUR,
                    alpha=0.25,
                    linewidth=0,
                    zorder=0,
                )
            )
    ax.axvline(schedule.makespan_s, color="red", linestyle="--", linewidth=1.0)
    ax.text(
        schedule.makespan_s,
        -0.85,
        f"makespan {schedule.makespan_s:.1f} s ",
        color="red",
        fontsize=8,
        ha="right",
    )
    ax.set_xlim(0, span * 1.08)
    ax.set_ylim(len(rows) - 0.5, -1.2)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_xlabel("time [s]")
    ax.grid(axis="x", linewidth=0.3)
    ax.legend(
        handles=[
            Patch(
                facecolor=c,
                edgecolor="black",
                label=k.replace("_", " ") + (_refixture_note(schedule) if k == "refixture" else ""),
            )
            for k, c in COLOURS.items()
            if k not in ("refixture", "hold") or any(t.kind == k for t in schedule.tasks)
        ]
        + ([Patch(facecolor=PARALLEL_COLOUR, alpha=0.25, label="two arms disassembling")] if spans else []),
        loc="upper left",
        fontsize=7,
        ncols=3,
    )
    heading = title or "Schedule"
    ax.set_title(
        f"{heading} — {schedule.solver_status}, {schedule.tool_changes} tool changes, "
        f"{schedule.pose_adjustments} pose adjustments"
        + (f", {sum(b - a for a, b in spans):.1f} s of parallel disassembly" if spans else ""),
        fontsize=10,
    )
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    svg = buf.getvalue()
    if svg_path is not None:
        Path(svg_path).write_text(svg, encoding="utf-8")
    if png_path is not None:
        fig.savefig(str(png_path), format="png", dpi=110)
    return svg
