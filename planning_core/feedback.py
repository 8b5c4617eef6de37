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

A failure reason lists one such collision per alternative tried (stage angle, tool, bit /
socket and extension). One alternative freed is enough, so the precedences learned are
those of the alternative whose hits are fewest to clear (ties: the first tried), not the
union over all of them: the union would order every part any tool touched before the step
(an inline driver's long body touches much that an angle head does not), and often closes
a cycle in the sequence that no plan can satisfy.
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
    return {name for hits, _ in alternative_hits(reason) for name in hits}


def alternative_hits(reason: str) -> list[tuple[set[str], int]]:
    """Per alternative reported in a failure ``reason`` (in order): the names its tool hit and
    how many more it hit without naming them (a long list ends in "+3")."""
    out: list[tuple[set[str], int]] = []
    for m in _HIT.finditer(reason):
        hits: set[str] = set()
        more = 0
        for piece in m.group(1).split(" / "):
            _, _, names = piece.partition(": ")
            for name in names.split(", "):
                extra = re.search(r" \+(\d+)$", name.strip())
                if extra:
                    more += int(extra.group(1))
                name = re.sub(r" \+\d+$", "", name.strip())
                if name:
                    hits.add(name)
        out.append((hits, more))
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
        # the alternative cheapest to free: every part it hits can be removed first (a hit on
        # the base, the cell or an unknown name cannot), fewest parts
        # (those it hits without naming them are counted: clearing the named ones is then a
        # first step, the next round learns the rest)
        options = [
            (len(hits) + more, sorted(index[n] for n in hits))
            for hits, more in alternative_hits(task.reason)
            if hits and all(n in index and index[n] not in (base, step.part) for n in hits)
        ]
        if not options:
            continue
        for j in min(options, key=lambda o: o[0])[1]:
            name = names[j]
            if (j, step.part) in seen:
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
