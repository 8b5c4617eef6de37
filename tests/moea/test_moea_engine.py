"""The many-objective engine on its own: reference points, dominance, seeded niching,
survivals, archives, choice, and the loop on ZDT1 (Zitzler, Deb & Thiele 2000)."""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest

from planning_core.moea import (
    CleanFirstSurvival,
    EliteArchive,
    GroupedSurvival,
    NonDominatedArchive,
    choose_index,
    das_dennis,
    evolve,
    non_dominated,
    non_dominated_mask,
    select_nsga3,
)


@dataclass
class Pt:
    """A member with explicit fields (what the engine reads)."""

    genes: np.ndarray
    vector: tuple[float, ...]
    violations: int = 0
    name: str = ""

    @property
    def key(self) -> bytes:
        return np.asarray(self.genes).tobytes()


def test_das_dennis_fills_the_population_with_simplex_points() -> None:
    ref = das_dennis(4, 40)  # C(4+3, 3) = 35 <= 40 < C(5+3, 3) = 56
    assert ref.shape == (35, 4)
    assert np.allclose(ref.sum(axis=1), 1.0) and (ref >= 0).all()
    assert das_dennis(3, 16).shape == (15, 3)  # p = 4: C(6, 2) = 15


def test_non_dominated_keeps_equal_rows_and_drops_dominated_ones() -> None:
    F = [[1, 2], [2, 1], [1, 2], [2, 2], [0, 3]]
    assert non_dominated(F) == [0, 1, 2, 4]
    assert non_dominated_mask(np.zeros((0, 2))).shape == (0,)


def test_niching_is_a_function_of_its_seeds_and_leaves_global_state_alone() -> None:
    rng = np.random.default_rng(3)
    F = rng.random((30, 3)).tolist()
    ref = das_dennis(3, 10)
    random.seed(11)
    np.random.seed(11)
    before = (random.random(), np.random.random())
    random.seed(11)
    np.random.seed(11)
    a = select_nsga3(F, 10, ref, 5, 6)
    assert (random.random(), np.random.random()) == before
    assert a == select_nsga3(F, 10, ref, 5, 6)
    assert len(set(a)) == 10


def test_grouped_survival_ranks_violations_then_duplicates() -> None:
    ref = das_dennis(2, 4)
    pts = [
        Pt(np.array([0]), (0.1, 0.9), violations=1, name="v1"),
        Pt(np.array([1]), (0.5, 0.5), name="ok"),
        Pt(np.array([1]), (0.5, 0.5), name="ok-dup"),
        Pt(np.array([2]), (0.9, 0.1), name="ok2"),
    ]
    out = GroupedSurvival(ref).select(pts, 3, np.random.default_rng(0))
    assert [p.name for p in out] == ["ok", "ok2", "v1"]


def test_clean_first_survival_niches_among_feasible_members_only() -> None:
    ref = das_dennis(2, 4)
    pts = [Pt(np.array([i]), (i / 5, 1 - i / 5)) for i in range(5)]
    pts.append(Pt(np.array([9]), (0.0, 0.0), violations=2))
    out = CleanFirstSurvival(ref).select(pts, 4, np.random.default_rng(0))
    assert len(out) == 4 and all(p.violations == 0 for p in out)
    few = CleanFirstSurvival(ref).select(pts[:2] + pts[-1:], 3, np.random.default_rng(0))
    assert few[-1].violations == 2


def test_archives_keep_the_front() -> None:
    elite: EliteArchive[Pt] = EliteArchive(capacity=3)
    elite.update([Pt(np.array([i]), (i, 4 - i), violations=1) for i in range(5)])
    assert elite.violations == 1 and len(elite.members) == 3
    kept = sorted(m.vector for m in elite.members.values())
    assert kept[0] == (0, 4) and kept[-1] == (4, 0), "the extremes are never dropped"
    elite.update([Pt(np.array([7]), (9, 9), violations=0)])
    assert elite.violations == 0 and len(elite.members) == 1
    front: NonDominatedArchive[Pt] = NonDominatedArchive()
    front.update(
        [Pt(np.array([0]), (1, 1)), Pt(np.array([1]), (2, 2)), Pt(np.array([2]), (0, 0), violations=1)]
    )
    assert [m.vector for m in front.members] == [(1, 1)]


def test_choice_rules() -> None:
    F = [[0.0, 10.0], [4.0, 4.0], [10.0, 0.0]]
    assert choose_index(F, "ideal") == 1
    assert choose_index(F, "weighted", [1.0, 0.0]) == 0
    with pytest.raises(ValueError):
        choose_index([], "ideal")


class Zdt1:
    """ZDT1 on [0, 1]^5: f1 = x0, f2 = g (1 - sqrt(f1 / g)), g = 1 + 9 mean(x1..x4); the
    Pareto front has g = 1."""

    objective_names = ("f1", "f2")

    def evaluate(self, genes: Sequence[object]) -> list[Pt]:
        out = []
        for g in genes:
            x = np.asarray(g, dtype=float)
            gg = 1 + 9 * x[1:].mean()
            out.append(Pt(x, (float(x[0]), float(gg * (1 - np.sqrt(x[0] / gg))))))
        return out


class BlendGauss:
    def mate(self, a: object, b: object, rng: np.random.Generator) -> tuple[object, object]:
        xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        w = rng.random(xa.shape)
        c1, c2 = w * xa + (1 - w) * xb, w * xb + (1 - w) * xa
        return tuple(np.clip(c + rng.normal(0, 0.05, c.shape), 0, 1) for c in (c1, c2))  # type: ignore[return-value]


def _zdt_run(seed: int) -> list[Pt]:
    rng = np.random.default_rng(seed)
    prob = Zdt1()
    pop = prob.evaluate([rng.random(5) for _ in range(24)])
    run = evolve(pop, prob, BlendGauss(), GroupedSurvival(das_dennis(2, 24)), rng, generations=40)
    assert run.generations == 40 and run.stop_reason == "generations"
    assert len(run.population) == 24
    return run.population


def test_evolve_converges_on_zdt1_and_is_seeded() -> None:
    rng = np.random.default_rng(0)
    start = np.mean([1 + 9 * rng.random(5)[1:].mean() for _ in range(24)])
    pop = _zdt_run(0)
    end = float(np.mean([1 + 9 * np.asarray(p.genes)[1:].mean() for p in pop]))
    assert end < 1.5 < start, (start, end)
    f1 = sorted(p.vector[0] for p in pop)
    assert f1[-1] - f1[0] > 0.1, "the front is spread, not collapsed on one point"
    assert len(non_dominated([p.vector for p in pop])) >= 5
    again = _zdt_run(0)
    assert [p.vector for p in again] == [p.vector for p in pop]


def test_evolve_stops_on_the_time_budget_and_on_request() -> None:
    rng = np.random.default_rng(1)
    prob = Zdt1()
    pop = prob.evaluate([rng.random(5) for _ in range(8)])
    ticks = iter(range(100))
    run = evolve(
        pop,
        prob,
        BlendGauss(),
        GroupedSurvival(das_dennis(2, 8)),
        rng,
        generations=50,
        time_budget_s=3.0,
        clock=lambda: float(next(ticks)),
    )
    assert run.stop_reason == "time budget" and 0 < run.generations < 50
    run = evolve(
        pop,
        prob,
        BlendGauss(),
        GroupedSurvival(das_dennis(2, 8)),
        rng,
        generations=50,
        on_generation=lambda g, p, c: "enough" if g == 4 else None,
    )
    assert (run.generations, run.stop_reason) == (4, "enough")
