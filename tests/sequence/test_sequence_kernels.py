"""Differential tests: the compiled sequence evaluation (kernels.py, fast.py, greedy_fast.py)
against the pure-Python reference, field by field and exactly (floats compared with ==).

Chromosomes: random permutations (they fail early), repaired ones (long prefixes, supported
steps), and the ones a short real GA run evaluates, on generated products (with fastening;
with supported removals), voxel products and a bundled real CAD assembly; plus a whole
``plan_sequence`` with the kernels switched off and on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import pytest
from seq_builders import from_relations, stacked_product

from planning_core.assembly.model import PartKind
from planning_core.sequence import SequenceModel, SequenceOptions, initialise, nsga3, plan_sequence
from planning_core.sequence.feasibility import trace_order
from planning_core.sequence.objectives import Decoded, OrderEvaluator
from planning_core.sequence.operators import insertion_mutation, order_crossover, swap_mutation
from planning_core.sequence.repair import PriorityRepair
from planning_core.structure.model import StructureAnalysis
from planning_core.task import make_allocation_evaluator
from planning_core.task.greedy_fast import GreedyAllocation
from planning_core.task.model import TaskObjectives
from planning_core.task.objectives import ChangeCosts, TaskContext, greedy_scored, objectives_of_counts

Chrom = npt.NDArray[np.int64]
Alloc = Callable[[Sequence[int]], tuple[TaskObjectives, int]]


def reference_allocation(full: TaskContext) -> Alloc:
    """The greedy hook as make_allocation_evaluator built it before the compiled one."""

    def evaluator(order: Sequence[int]) -> tuple[TaskObjectives, int]:
        ctx = full.steps(np.asarray(order, dtype=np.int64))
        if ctx.n == 0:
            return TaskObjectives(0.0, 0.0, 0.0), 0
        _, counts, unreachable = greedy_scored(ctx)
        return objectives_of_counts(ctx, counts), unreachable

    return evaluator


def cell_allocation(s: StructureAnalysis, seed: int, *, masks: bool) -> GreedyAllocation:
    """The greedy allocation on a random cell: some parts out of an arm's reach, stage angle
    masks, initial tools and a turn cost (as levels.run_sequence builds it)."""
    rng = np.random.default_rng(seed)
    reach = rng.random((s.n, 2)) < 0.8
    reach[rng.random(s.n) < 0.05] = False  # a few parts no arm reaches
    angle = rng.integers(0, 8, size=(s.n, 2)).astype(np.int64) if masks else None
    alloc = make_allocation_evaluator(
        part_tools=s.tools,
        centroids=np.asarray(s.centroids, dtype=float),
        reachable=reach,
        n_arms=2,
        initial_tools=[s.tools[0], None],
        method="greedy",
        angle_masks=angle,
        costs=ChangeCosts(turn=0.25, tool_change_s=8.0),
    )
    assert isinstance(alloc, GreedyAllocation)
    return alloc


def ga_chromosomes(s: StructureAnalysis, supported: bool, generations: int = 4) -> list[Chrom]:
    """The chromosomes a short real GA run evaluates (recorded as it runs)."""
    seen: list[Chrom] = []
    orig = nsga3.SequenceProblem.evaluate

    def record(self: nsga3.SequenceProblem, genes: Sequence[object]) -> list[nsga3.Member]:
        seen.extend(np.asarray(g, dtype=np.int64).copy() for g in genes)
        return orig(self, genes)

    mp = pytest.MonkeyPatch()
    mp.setattr(nsga3.SequenceProblem, "evaluate", record)
    try:
        opts = SequenceOptions(population=24, generations=generations, seed=3, supported=supported)
        plan_sequence(s, opts)
    finally:
        mp.undo()
    return seen


def chromosomes(model: SequenceModel, rng: np.random.Generator, count: int) -> list[Chrom]:
    """Random, repaired-random, CCC and mutated-CCC chromosomes."""
    movers = np.asarray(model.movers, dtype=np.int64)
    ccc = [np.asarray(c, dtype=np.int64) for c in initialise(model, "ccc", 4, rng)]
    repair = PriorityRepair(model, compiled=False)
    out: list[Chrom] = [*ccc]
    for i in range(count):
        r = rng.permutation(movers)
        out.append(r)
        out.append(repair.reference(r))
        a, b = ccc[i % len(ccc)], ccc[(i + 1) % len(ccc)]
        c, _ = order_crossover(a, b, rng)
        c = swap_mutation(insertion_mutation(c, rng), rng)
        out.append(c)
        out.append(repair.reference(c))
    return out


def assert_same(fast: OrderEvaluator, ref: OrderEvaluator, chroms: Sequence[Chrom]) -> None:
    """Every Decoded field equal, one call at a time and as a population."""
    many = fast.evaluate_many(list(chroms))
    for c, d_many in zip(chroms, many, strict=True):
        want = ref.reference(c)
        got = fast(c)
        for dec in (got, d_many):
            assert isinstance(dec, Decoded)
            assert dec.prefix == want.prefix
            assert dec.directions == want.directions
            assert dec.objectives == want.objectives  # exactly, not approximately
            assert dec.violations == want.violations
            assert dec.available == want.available
            assert dec.allocation_violations == want.allocation_violations
            assert dec.holds == want.holds
            assert dec == want


def evaluators(
    model: SequenceModel, alloc: GreedyAllocation, *, targets_only: bool = False
) -> tuple[OrderEvaluator, OrderEvaluator]:
    weights = {t: 1.0 + i for i, t in enumerate(model.targets)} if targets_only else None
    fast = OrderEvaluator(model, alloc, targets_only=targets_only, target_weights=weights, cache_size=0)
    ref = OrderEvaluator(
        model,
        reference_allocation(alloc.full),
        targets_only=targets_only,
        target_weights=weights,
        cache_size=0,
        compiled=False,
    )
    assert fast.compiled and not ref.compiled
    return fast, ref


@pytest.fixture(scope="module")
def products(generated_structure: Callable[[int], StructureAnalysis]) -> dict[str, StructureAnalysis]:
    from planning_core.samples import condenser_unit, television
    from planning_core.structure import analyze

    return {
        "generated_60": generated_structure(60),
        "condenser": analyze(condenser_unit()),
        "television": analyze(television()),
    }


@pytest.mark.parametrize("name", ["generated_60", "condenser", "television"])
@pytest.mark.parametrize("supported", [False, True])
def test_decoding_equals_the_reference_on_generated_products(
    products: dict[str, StructureAnalysis], name: str, supported: bool
) -> None:
    s = products[name]
    model = SequenceModel.build(s, supported=supported)
    rng = np.random.default_rng(11)
    chroms = chromosomes(model, rng, 40)
    for alloc in (cell_allocation(s, 1, masks=False), cell_allocation(s, 2, masks=True)):
        fast, ref = evaluators(model, alloc)
        assert_same(fast, ref, chroms)
    fast, ref = evaluators(model, cell_allocation(s, 3, masks=True), targets_only=True)
    assert model.targets
    assert_same(fast, ref, chroms)
    # setup codes (a driver's bit / socket) as the tool codes f_efficiency compares
    setups = [int(c) for c in rng.integers(0, 6, size=s.n)]
    with_setups = SequenceModel.build(s, supported=supported, setups=setups)
    fast, ref = evaluators(with_setups, cell_allocation(s, 4, masks=True))
    assert_same(fast, ref, chroms)


@pytest.mark.parametrize("supported", [False, True])
def test_decoding_equals_the_reference_on_ga_chromosomes(
    products: dict[str, StructureAnalysis], supported: bool
) -> None:
    s = products["condenser"]
    model = SequenceModel.build(s, supported=supported)
    chroms = ga_chromosomes(s, supported)
    assert len(chroms) >= 100
    fast, ref = evaluators(model, cell_allocation(s, 4, masks=True))
    assert_same(fast, ref, chroms)
    assert any(d.holds and max(d.holds) >= 0 for d in fast.evaluate_many(chroms)) or not supported


@pytest.mark.parametrize("seed", range(6))
def test_decoding_equals_the_reference_on_voxel_products(seed: int) -> None:
    s = stacked_product(seed, n_plates=10)
    for supported in (False, True):
        model = SequenceModel.build(s, supported=supported)
        chroms = chromosomes(model, np.random.default_rng(seed), 30)
        fast, ref = evaluators(model, cell_allocation(s, seed, masks=seed % 2 == 0))
        assert_same(fast, ref, chroms)


def test_decoding_equals_the_reference_on_real_cad(
    real_structure: Callable[[str], StructureAnalysis],
) -> None:
    for name in ("step_as1", "sprinkler"):
        s = real_structure(name)
        for supported in (False, True):
            model = SequenceModel.build(s, supported=supported)
            chroms = chromosomes(model, np.random.default_rng(5), 40)
            chroms += ga_chromosomes(s, supported, generations=2)
            fast, ref = evaluators(model, cell_allocation(s, 6, masks=True))
            assert_same(fast, ref, chroms)


def test_first_failure_and_repair_equal_the_reference(products: dict[str, StructureAnalysis]) -> None:
    from planning_core.sequence.kernels import first_failure, pack

    for name in ("condenser", "television"):
        s = products[name]
        for supported in (False, True):
            model = SequenceModel.build(s, supported=supported)
            pk = pack(model)
            fast, ref = PriorityRepair(model), PriorityRepair(model, compiled=False)
            for c in chromosomes(model, np.random.default_rng(7), 40):
                assert first_failure(pk.bits, pk.meta, c) == trace_order(model, c).first_failure()
                out = fast(c)
                assert out.dtype == np.int64
                assert np.array_equal(out, ref(c))


def test_greedy_allocation_equals_the_reference(products: dict[str, StructureAnalysis]) -> None:
    s = products["television"]
    rng = np.random.default_rng(9)
    for seed in range(4):
        alloc = cell_allocation(s, seed, masks=seed % 2 == 1)
        if seed == 3:  # the distances computed per step instead of looked up (large products)
            alloc.dist = np.zeros((0, 0), dtype=np.float64)
        ref = reference_allocation(alloc.full)
        orders = [rng.permutation(s.n)[: int(rng.integers(0, s.n + 1))] for _ in range(60)]
        for order in orders:
            assert alloc(order) == ref(order.tolist())
            if len(order):
                ctx = alloc.full.steps(order)
                arms, counts, unreachable = alloc.counts(order)
                want_arms, want_counts, want_un = greedy_scored(ctx)
                assert np.array_equal(arms, want_arms)
                assert counts == want_counts and unreachable == want_un
        X = np.stack([rng.permutation(s.n) for _ in range(20)])
        lengths = rng.integers(0, s.n + 1, size=20).astype(np.int64)
        f, v = alloc.batch(X, lengths)
        for i in range(20):
            obj, un = ref(X[i, : lengths[i]].tolist())
            want = 1.0 if lengths[i] == 0 else min(1.0, max(0.0, obj.total / 3.0))
            assert f[i] == want and v[i] == (un if lengths[i] else 0)


def test_plan_sequence_is_the_same_with_and_without_kernels(
    products: dict[str, StructureAnalysis], monkeypatch: pytest.MonkeyPatch
) -> None:
    s = products["condenser"]
    opts = SequenceOptions(population=20, generations=5, seed=1, supported=True)
    fast = plan_sequence(s, opts)
    monkeypatch.setenv("DISASM_SEQUENCE_KERNELS", "0")
    ref = plan_sequence(s, opts)
    assert fast.chosen == ref.chosen
    assert fast.front == ref.front
    assert fast.left_in_place == ref.left_in_place
    assert fast.evaluations == ref.evaluations
    assert fast.notes == ref.notes
    assert [(h.best, h.mean, h.hypervolume, h.share_feasible) for h in fast.history] == [
        (h.best, h.mean, h.hypervolume, h.share_feasible) for h in ref.history
    ]


def test_one_held_part_at_a_time() -> None:
    """A stack base < A < B < C, B and C also touching the base: removing A leaves only B
    unsupported (a supported step, B next), removing B then leaves only C unsupported; the
    reference refuses that second supported step in a row, and so must the kernels."""
    import itertools

    R = PartKind.REGULAR
    s = from_relations(
        ["base", "A", "B", "C", "D"],
        [PartKind.BASE, R, R, R, R],
        0,
        blocks=[(1, 0, ["-z"]), (2, 1, ["-z"]), (3, 2, ["-z"]), (4, 0, ["-z"])],
        contacts=[(1, 0), (2, 1), (3, 2), (2, 0), (3, 0), (4, 0)],
    )
    model = SequenceModel.build(s, supported=True)
    chroms = [np.array(p, dtype=np.int64) for p in itertools.permutations([1, 2, 3, 4])]
    fast, ref = evaluators(model, cell_allocation(s, 0, masks=False))
    assert_same(fast, ref, chroms)
    assert ref.reference(np.array([1, 2, 3, 4])).prefix == ()  # the chain is refused
    assert ref.reference(np.array([3, 1, 2, 4])).holds == (-1, 2, -1, -1)  # one supported step
    fast_r, ref_r = PriorityRepair(model), PriorityRepair(model, compiled=False)
    for c in chroms:
        assert np.array_equal(fast_r(c), ref_r.reference(c))


def test_jit_compiles_in_memory_where_numba_cannot_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    """numba raises at decoration when no cache location is writable (a read-only install
    and home); planning_core.jit then compiles without the cache."""
    import planning_core.jit as pj

    real = pj.numba.njit

    def njit(*args: object, **kwargs: object) -> object:
        if kwargs.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file 'x.py'")
        return real(*args, **kwargs)

    monkeypatch.setattr(pj.numba, "njit", njit)

    def f(x: int) -> int:
        return x + 1

    g = pj.jit(f)
    assert g(41) == 42
    assert g.signatures  # compiled, not the Python function


def test_order_crossover_child_equals_the_reference() -> None:
    from planning_core.sequence.operators import _ox_child, ox_child_reference

    rng = np.random.default_rng(13)
    for m in (2, 3, 7, 74, 133):
        labels = rng.permutation(3 * m)[:m].astype(np.int64) + int(rng.integers(-5, 5))  # any labels
        for _ in range(40):
            p1, p2 = rng.permutation(labels), rng.permutation(labels)
            a, b = sorted(int(x) for x in rng.choice(m + 1, size=2, replace=False))
            assert np.array_equal(_ox_child(p1, p2, a, b), ox_child_reference(p1, p2, a, b))


def test_invalid_orders_take_the_reference_path(products: dict[str, StructureAnalysis]) -> None:
    """The kernels do not check indices; an order naming no part, or a part twice, must not
    reach them (the reference's behaviour is kept: an IndexError for an unknown part; the
    repair of a child with a repeated part, which the GA never makes, is the reference's)."""
    model = SequenceModel.build(products["generated_60"])
    fast, ref = evaluators(model, cell_allocation(products["generated_60"], 0, masks=False))
    bad = np.asarray(model.movers, dtype=np.int64).copy()
    bad[3] = model.n + 5
    with pytest.raises(IndexError):
        ref.reference(bad)
    with pytest.raises(IndexError):
        fast(bad)
    from planning_core.sequence.repair import _valid

    twice = np.asarray(model.movers, dtype=np.int64).copy()
    twice[5] = twice[4]
    assert _valid(np.asarray(model.movers, dtype=np.int64), model.n)
    assert not _valid(twice, model.n) and not _valid(bad, model.n)  # the kernel never sees them


@pytest.mark.parametrize(("n", "kind"), [(64, "enclosure"), (65, "condenser"), (129, "enclosure")])
def test_decoding_equals_the_reference_at_word_boundaries(n: int, kind: str) -> None:
    """Part counts at the uint64 word boundaries (one full word, one bit over, two words and
    one bit), selective mode included."""
    from planning_core.samples import generate_product
    from planning_core.structure import analyze

    s = analyze(generate_product(n, seed=1, kind=kind))
    assert s.n == n
    for supported in (False, True):
        model = SequenceModel.build(s, supported=supported)
        chroms = chromosomes(model, np.random.default_rng(n), 30)
        for targets_only in (False, True):
            fast, ref = evaluators(model, cell_allocation(s, n, masks=True), targets_only=targets_only)
            assert_same(fast, ref, chroms)
        repair = PriorityRepair(model)
        for c in chroms:
            assert np.array_equal(repair(c), repair.reference(c))
