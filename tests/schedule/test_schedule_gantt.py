"""Gantt chart: a bar per task, the resource rows, SVG and PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planning_core.schedule import render_gantt, solve, synthetic_problem


def test_gantt_svg_and_png(tmp_path: Path) -> None:
    p = synthetic_problem(20, np.random.default_rng(1), s1_share=0.3, s2_share=0.3)
    p.ordered_setups = True
    s = solve(p)
    svg_path, png_path = tmp_path / "g.svg", tmp_path / "g.png"
    svg = render_gantt(s, svg_path=svg_path, png_path=png_path, title="twenty jobs")
    assert svg.count('id="task-') == len(s.tasks)
    for t in s.tasks:
        assert f'id="task-{t.id}"' in svg
    for row in ("Arm1_S1", "Arm2_S1", "ExternalAxis_S2", "Arm1_S3", "Arm2_S3"):
        assert row in svg
    assert "part_000" in svg  # bar labels
    assert svg_path.read_text(encoding="utf-8") == svg
    data = png_path.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
