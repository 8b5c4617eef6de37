"""Initialisers: CCC gives 100 % available chromosomes; CC and random are the baselines."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from seq_builders import fig3_structure, stacked_product
from seq_cases import SHARED_CASES

from planning_core.errors import InputError
from planning_core.sequence import SequenceModel, check_order, initialise
from planning_core.sequence.init_ccc import CCCInitialiser
from planning_core.sequence.objectives import OrderEvaluator, default_allocation
from planning_core.structure.model import StructureAnalysis


def shares(
    s: StructureAnalysis, method: str, count: int, seed: int = 0
) -> tuple[float, float, list[list[int]]]:
    model = SequenceModel.build(s)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    chroms = initialise(model, method, count, np.random.default_rng(seed))
    decs = [ev(np.asarray(c)) for c in chroms]
    return sum(d.available for d in decs) / count, float(np.mean([d.removed for d in decs])), chroms


def assert_ccc_all_available(s: StructureAnalysis, count: int = 30) -> None:
    model = SequenceModel.build(s)
    ini = CCCInitialiser(model)
    rng = np.random.default_rng(1)
    ev = OrderEvaluator(model, default_allocation(model, None, 2))
    for _ in range(count):
        head = ini.order(rng)
        # the order Algorithm 1 builds is feasible and stable step by step ...
        check = check_order(model, head)
        assert check.ok, check.failures[:3]
        # ... and maximal: nothing else could come out after it (the chromosome is available)
        assert ev.is_maximal(head)
        chrom = head + [int(p) for p in model.movers if int(p) not in set(head)]
        assert ev(np.asarray(chrom)).available


def test_chromosomes_are_permutations_of_the_non_base_parts() -> None:
    s = fig3_structure()
    for method in ("ccc", "cc", "random"):
        for c in initialise(s, method, 10, np.random.default_rng(0)):
            assert sorted(c) == [0, 1, 2, 3, 4, 6]
    with pytest.raises(InputError):
        initialise(s, "magic", 3, np.random.default_rng(0))


def test_ccc_on_fig3_follows_the_paper() -> None:
    s = fig3_structure()
    for c in initialise(s, "ccc", 20, np.random.default_rng(3)):
        # P3, P4 (P5's screws) first, then P5, then P1, P2 and P7 last
        assert set(c[:2]) == {2, 3} and c[2] == 4 and set(c[3:5]) == {0, 1} and c[5] == 6
    assert_ccc_all_available(s)


@pytest.mark.parametrize("seed", range(5))
def test_ccc_all_available_on_voxel_products(seed: int) -> None:
    s = stacked_product(seed, n_plates=9)
    assert_ccc_all_available(s)
    share, removed, _ = shares(s, "ccc", 20, seed)
    assert share == 1.0 and removed == s.n - 1  # fully disassemblable products come apart fully


def test_ccc_beats_random_and_cc_on_voxel_products() -> None:
    tot = {"ccc": 0.0, "cc": 0.0, "random": 0.0}
    for seed in range(4):
        s = stacked_product(seed, n_plates=9)
        for m in tot:
            tot[m] += shares(s, m, 25, seed)[0]
    assert tot["ccc"] == 4.0
    assert tot["random"] < tot["ccc"] and tot["cc"] < tot["ccc"]


def test_same_seed_same_chromosomes() -> None:
    s = stacked_product(2, n_plates=9)
    for method in ("ccc", "cc", "random"):
        a = initialise(s, method, 8, np.random.default_rng(5))
        b = initialise(s, method, 8, np.random.default_rng(5))
        assert a == b
    assert initialise(s, "ccc", 8, np.random.default_rng(5)) != initialise(
        s, "ccc", 8, np.random.default_rng(6)
    )


@pytest.mark.parametrize("name", sorted(SHARED_CASES))
def test_ccc_all_available_on_real_assemblies(
    name: str, real_structure: Callable[[str], StructureAnalysis]
) -> None:
    assert_ccc_all_available(real_structure(name), count=10)


@pytest.mark.parametrize("n", [74, 133])
def test_ccc_all_available_on_generated_products(n: int, generated_structure) -> None:
    s = generated_structure(n)
    assert_ccc_all_available(s, count=4)
    share, removed, _ = shares(s, "ccc", 4)
    assert share == 1.0 and removed == s.n - 1  # generated products come apart completely
