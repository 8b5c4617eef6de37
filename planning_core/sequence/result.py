"""Typed results of the sequence level.

Orders are *first removed first* (step 0 is the first part taken off). ``direction``
indexes ``StructureAnalysis.directions`` (unit vectors, assembly frame, +z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class RemovalStep:
    part: int
    direction: int  # index into StructureAnalysis.directions
    # supported removal (ours): the part the other arm holds while this step runs and carries
    # off as the next step; -1: none
    holds: int = -1


@dataclass(frozen=True)
class LeftInPlace:
    """A part the plan does not remove, and why (stuck, blocked by a stuck part, ...)."""

    part: int
    reason: str


@dataclass(frozen=True)
class Objectives:
    """The four sequence objectives, each in [0, 1], all minimised."""

    difficulty: float
    efficiency: float
    priority: float
    allocation: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.difficulty, self.efficiency, self.priority, self.allocation)

    def to_dict(self) -> dict[str, float]:
        return {
            "difficulty": self.difficulty,
            "efficiency": self.efficiency,
            "priority": self.priority,
            "allocation": self.allocation,
        }


@dataclass
class SequenceCandidate:
    steps: list[RemovalStep]
    objectives: Objectives
    feasible: bool
    stable: bool
    violations: int = 0

    @property
    def order(self) -> list[int]:
        return [s.part for s in self.steps]


@dataclass(frozen=True)
class GenerationStats:
    generation: int
    elapsed_s: float
    best: tuple[float, ...]  # per objective, over feasible individuals
    mean: tuple[float, ...]
    hypervolume: float
    share_feasible: float


@dataclass
class SequenceResult:
    chosen: SequenceCandidate
    front: list[SequenceCandidate]
    history: list[GenerationStats]
    left_in_place: list[LeftInPlace]
    unreachable_targets: list[int]
    init_method: str
    seed: int
    evaluations: int
    elapsed_s: float
    choice_rule: str = "closest to the ideal point after normalisation"
    notes: list[str] = field(default_factory=list)

    def to_json(self, part_names: list[str], directions: Any) -> dict[str, Any]:
        def steps(c: SequenceCandidate) -> list[dict[str, Any]]:
            return [
                {
                    "step": k,
                    "part": s.part,
                    "name": part_names[s.part],
                    "direction": [float(x) for x in directions[s.direction]],
                    "direction_index": s.direction,
                    "supported_by_holding": None if s.holds < 0 else part_names[s.holds],
                }
                for k, s in enumerate(c.steps)
            ]

        return {
            "sequence": steps(self.chosen),
            "objectives": self.chosen.objectives.to_dict(),
            "feasible": self.chosen.feasible,
            "stable": self.chosen.stable,
            "choice_rule": self.choice_rule,
            "front": [
                {
                    "order": c.order,
                    "objectives": c.objectives.to_dict(),
                    "feasible": c.feasible,
                    "stable": c.stable,
                }
                for c in self.front
            ],
            "history": [
                {
                    "generation": h.generation,
                    "elapsed_s": h.elapsed_s,
                    "best": list(h.best),
                    "mean": list(h.mean),
                    "hypervolume": h.hypervolume,
                    "share_feasible": h.share_feasible,
                }
                for h in self.history
            ],
            "left_in_place": [
                {"part": p.part, "name": part_names[p.part], "reason": p.reason} for p in self.left_in_place
            ],
            "unreachable_targets": [{"part": t, "name": part_names[t]} for t in self.unreachable_targets],
            "init_method": self.init_method,
            "seed": self.seed,
            "evaluations": self.evaluations,
            "elapsed_s": self.elapsed_s,
            "removed": len(self.chosen.steps),
            "notes": list(self.notes),
        }
