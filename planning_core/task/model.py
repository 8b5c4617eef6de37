"""Typed results of the task (arm assignment) level.

``arms[k]`` is the 0-based arm index that performs removal step ``k`` (steps are in
removal order, first removed first); ``tools[k]`` the tool it uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planning_core.assembly.model import Tool


@dataclass(frozen=True)
class TaskObjectives:
    """Paper Eq. (task): each normalised, minimised."""

    parallel: float  # C_parallel / n
    change: float  # C_change / (n - 1)
    distance: float  # S_distance / (n * f_max)

    @property
    def total(self) -> float:
        return self.parallel + self.change + self.distance

    def to_dict(self) -> dict[str, float]:
        return {"parallel": self.parallel, "change": self.change, "distance": self.distance}


@dataclass
class Allocation:
    arms: list[int]
    tools: list[Tool]
    objectives: TaskObjectives
    tool_changes: int
    method: str = "nsga3"
    front: list[tuple[list[int], TaskObjectives]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    stage_turns: int = 0  # the fewest stage turns the assignment needs (task.objectives.stage_turns)

    def to_json(self, order: list[int], part_names: list[str]) -> dict[str, Any]:
        return {
            "steps": [
                {
                    "step": k,
                    "part": p,
                    "name": part_names[p],
                    "arm": self.arms[k],
                    "tool": self.tools[k].value,
                }
                for k, p in enumerate(order)
            ],
            "objectives": self.objectives.to_dict(),
            "tool_changes": self.tool_changes,
            "stage_turns": self.stage_turns,
            "method": self.method,
            "front": [{"arms": a, "objectives": o.to_dict()} for a, o in self.front],
            "notes": list(self.notes),
        }
