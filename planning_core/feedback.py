"""Motion -> sequence feedback: precedences learned from steps the motion level could not plan.

When the tool (body or bit / socket) of every grasp candidate of a step collides with parts
still present, the step cannot be executed until they are gone, whatever the arm does.
The sequence level never saw that (its blocking is about the part's own path, plus the
driver corridor in front of a head). Each such failure becomes a precedence "those parts
first" for the next round of sequence, task and motion planning
(:func:`planning_core.fixture.with_precedences`) **(ours, issue 10)**.

Only collisions the grasp sampler names are used ("... the tool collides with body: A /
tip: B, C (best candidate)"): they name what the tool hits with the product as it is at
that step. Failures of IK, paths or the camera rule say nothing about which part to take
out first and teach nothing; nor does a hit on the base or the cell.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from planning_core.motion.model import MotionPlan
from planning_core.sequence.result import RemovalStep

_HIT = re.compile(r"collides with (.*?) \(best candidate\)")


@dataclass(frozen=True)
class LearnedPrecedence:
    """``first`` must be removed before ``then`` (part indices), and why."""

    first: int
    then: int
    reason: str


def hit_names(reason: str) -> set[str]:
    """Names the grasp sampler reported hit in a failure ``reason`` (any piece, any candidate)."""
    out: set[str] = set()
    for m in _HIT.finditer(reason):
        for piece in m.group(1).split(" / "):
            _, _, names = piece.partition(": ")
            for name in names.split(", "):
                name = re.sub(r" \+\d+$", "", name.strip())
                if name:
                    out.add(name)
    return out


def learn_precedences(
    steps: list[RemovalStep],
    motion: MotionPlan,
    names: list[str],
    base: int,
) -> list[LearnedPrecedence]:
    """Precedences from the unplanned steps of ``motion`` (indices of the planned product)."""
    index = {n: i for i, n in enumerate(names)}
    out: list[LearnedPrecedence] = []
    seen: set[tuple[int, int]] = set()
    for task, step in zip(motion.tasks, steps, strict=True):
        if task.planned or task.reason is None:
            continue
        for name in sorted(hit_names(task.reason)):
            j = index.get(name)
            if j is None or j == base or j == step.part or (j, step.part) in seen:
                continue
            seen.add((j, step.part))
            out.append(
                LearnedPrecedence(
                    j,
                    step.part,
                    f"the tool removing {names[step.part]} collides with {name}: remove {name} first",
                )
            )
    return out
