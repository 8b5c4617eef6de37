"""``plan_sequence``: the sequence level end to end (initialise, NSGA-III, choose, explain).

Orders are removal orders, first removed first. The returned plan's ``steps`` is the
decoded feasible, stable prefix of the chosen chromosome; the parts it does not remove
are listed in ``left_in_place`` with the reason (the base: "base (fixture-held)").
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planning_core.moea import RULE_TEXT, choose_index, non_dominated
from planning_core.sequence.feasibility import _dir_label, _names
from planning_core.sequence.init_ccc import CCCInitialiser, ccc_chromosome
from planning_core.sequence.initialise import initialise
from planning_core.sequence.nsga3 import GAOperators, run_nsga3
from planning_core.sequence.objectives import Decoded, OrderEvaluator, default_allocation
from planning_core.sequence.operators import (
    CROSSOVERS,
    adjacent_swap_mutation,
    insertion_mutation,
    inversion_mutation,
    swap_mutation,
)
from planning_core.sequence.options import AllocationEvaluator, Cancel, Progress, SequenceOptions
from planning_core.sequence.polish import default_budget, polish_extremes
from planning_core.sequence.repair import PriorityRepair
from planning_core.sequence.result import LeftInPlace, Objectives, SequenceCandidate, SequenceResult
from planning_core.sequence.state import SequenceModel, iter_bits
from planning_core.structure.model import StructureAnalysis

BASE_REASON = "base (fixture-held)"


def candidate_of(dec: Decoded) -> SequenceCandidate:
    """A decoded chromosome as the public candidate type (its steps are feasible and stable)."""
    return SequenceCandidate(
        steps=dec.steps,
        objectives=Objectives(*dec.objectives),
        feasible=True,
        stable=True,
        violations=dec.violations,
    )


def explain_left_in_place(
    model: SequenceModel, removed: tuple[int, ...] | list[int], *, targets_done: bool = False
) -> list[LeftInPlace]:
    """Why each part not in ``removed`` stays, judged on the state after the plan."""
    s = model.structure
    present = model.all_bits
    for p in removed:
        present &= ~(1 << int(p))
    stuck = {st.part: st.reason for st in s.stuck}
    out: list[LeftInPlace] = []
    for p in iter_bits(present):
        if p == model.base:
            out.append(LeftInPlace(p, BASE_REASON))
            continue
        if targets_done:
            out.append(LeftInPlace(p, "not needed: every target is out (selective disassembly)"))
            continue
        reasons: list[str] = []
        fast = iter_bits(model.attach_bits[p] & present)
        if fast:
            reasons.append("still fixed by fastener(s) " + _names(s, fast))
        fm = model.free_mask(p, present)
        if not fm:
            per = []
            for d in range(model.n_directions):
                bl = iter_bits(model.block_bits[d][p] & present & ~(1 << p))
                per.append((len(bl), f"{_dir_label(s, d)} by {_names(s, bl, 3)}"))
            per.sort(key=lambda x: x[0])
            reasons.append("blocked in every direction (" + "; ".join(t for _, t in per[:3]) + ")")
        if not reasons:
            after = present & ~(1 << p)
            uns = iter_bits(model.unsupported_after(p, after))
            flo = iter_bits(model.floating_in(after))
            if uns:
                reasons.append("removing it would leave " + _names(s, uns) + " unsupported")
            if flo:
                reasons.append("removing it would leave " + _names(s, flo) + " floating")
        if p in stuck:
            reasons.append("stuck in the assembled state: " + stuck[p])
        if not reasons:
            reasons.append("removable, but not reached by the chosen plan")
        out.append(LeftInPlace(p, "; ".join(reasons)))
    return out


def availability(
    model: SequenceModel, evaluator: OrderEvaluator, chromosomes: list[list[int]]
) -> tuple[float, float]:
    """(share of available chromosomes, mean number of parts their prefix removes)."""
    if not chromosomes:
        return 0.0, 0.0
    decs = [evaluator(np.asarray(c, dtype=np.int64)) for c in chromosomes]
    return (
        sum(d.available for d in decs) / len(decs),
        float(np.mean([d.removed for d in decs])),
    )


def plan_sequence(
    structure: StructureAnalysis,
    options: SequenceOptions | None = None,
    *,
    allocation: AllocationEvaluator | None = None,
    reachable: npt.NDArray[np.bool_] | None = None,
    n_arms: int = 2,
    setups: Sequence[int] | None = None,
    progress: Progress | None = None,
    cancel: Cancel | None = None,
) -> SequenceResult:
    """Plan a removal order with NSGA-III (paper §IV-A/B, Algorithm 1 initialisation).

    ``allocation``: the ``f_allocation`` hook ``(order) -> (TaskObjectives, violations)``;
    default: the greedy allocation of :mod:`planning_core.task` on ``reachable``
    (n_parts x n_arms, None = every arm reaches every part) with ``n_arms`` arms.
    ``setups`` (per part): the codes whose changes ``f_efficiency`` counts instead of the tool
    kinds (:meth:`SequenceModel.build`).
    Same ``structure``, options and seed => the same result.
    """
    opts = options or SequenceOptions()
    opts.validate()
    t0 = time.perf_counter()
    model = SequenceModel.build(
        structure, stability=opts.stability, supported=opts.supported and n_arms >= 2, setups=setups
    )
    alloc = allocation or default_allocation(model, reachable, n_arms)
    rng = np.random.default_rng(opts.seed)
    evaluator = OrderEvaluator(
        model,
        alloc,
        targets_only=opts.targets_only,
        target_weights=opts.target_weights,
        cache_size=opts.cache_size,
    )
    notes = list(model.notes)
    if opts.targets_only and not model.targets:
        notes.append("targets_only requested but the assembly has no targets: planning a full disassembly")

    if model.n_movers == 0:
        empty = evaluator(np.zeros(0, dtype=np.int64))
        cand = candidate_of(empty)
        return SequenceResult(
            chosen=cand,
            front=[cand],
            history=[],
            left_in_place=[LeftInPlace(model.base, BASE_REASON)],
            unreachable_targets=[],
            init_method=opts.init,
            seed=opts.seed,
            evaluations=evaluator.evaluations,
            elapsed_s=time.perf_counter() - t0,
            choice_rule=RULE_TEXT[opts.choice],
            notes=[*notes, "only the base: nothing to remove"],
        )

    if opts.init == "ccc":
        ini = CCCInitialiser(model)
        initial = [ccc_chromosome(model, rng, ini) for _ in range(opts.population)]
        if ini.stats.relaxed_steps:
            notes.append(
                f"CCC: {ini.stats.relaxed_steps} of {ini.stats.steps} steps used the fastener-only "
                "constraint set (no admissible node under all constraint edges)"
            )
    else:
        initial = initialise(model, opts.init, opts.population, rng)
    share0, removed0 = availability(model, evaluator, initial)
    evaluator.evaluations -= len(initial)  # the GA re-scores them (cached); count them once
    notes.append(
        f"initialisation {opts.init}: {share0:.0%} available chromosomes, mean {removed0:.1f} of "
        f"{model.n_movers} non-base parts removed by their prefix"
    )

    ops = GAOperators(
        crossover=CROSSOVERS[opts.crossover],
        mutations=[
            (swap_mutation, opts.swap_rate),
            (insertion_mutation, opts.insertion_rate),
            (inversion_mutation, opts.inversion_rate),
            (adjacent_swap_mutation, opts.adjacent_swap_rate),
        ],
        crossover_rate=opts.crossover_rate,
        repair=PriorityRepair(model) if opts.repair else None,
    )
    outcome = run_nsga3(
        [np.asarray(c, dtype=np.int64) for c in initial],
        evaluator,
        ops,
        rng,
        generations=opts.generations,
        time_budget_s=opts.time_budget_s,
        stagnation_generations=opts.stagnation_generations,
        hv_tolerance=opts.hv_tolerance,
        progress=progress,
        cancel=cancel,
    )
    notes.append(f"stopped after {outcome.generations} generations: {outcome.stop_reason}")
    polished = polish_extremes(
        outcome.population + outcome.archive,
        evaluator,
        ops.repair,
        rng,
        max_evaluations=(
            opts.polish_evaluations
            if opts.polish_evaluations is not None
            else default_budget(opts.population, opts.generations, model.n_movers)
        ),
        cancel=cancel,
    )
    if polished:
        notes.append(f"final local search improved {len(polished)} extreme plan(s)")

    # final non-dominated set among the least-violating members of the final population
    # and the elite archive, one entry per plan
    pool = outcome.population + outcome.archive + polished
    vmin = min(m.decoded.violations for m in pool)
    uniq: dict[tuple[int, ...], Decoded] = {}
    for m in pool:
        if m.decoded.violations == vmin:
            uniq.setdefault(m.decoded.prefix, m.decoded)
    decs = sorted(uniq.values(), key=lambda d: (d.objectives, d.prefix))
    F = np.array([d.objectives for d in decs], dtype=float)
    front_decs = [decs[i] for i in non_dominated(F)]
    k = choose_index([d.objectives for d in front_decs], opts.choice, opts.weights)
    chosen_dec = front_decs[k]
    chosen = candidate_of(chosen_dec)
    removed = set(chosen_dec.prefix)
    targets_done = bool(model.targets) and opts.targets_only and all(t in removed for t in model.targets)
    left = explain_left_in_place(model, chosen_dec.prefix, targets_done=targets_done)
    unreachable = [t for t in model.targets if t not in removed]
    if unreachable:
        notes.append("targets not removed by the chosen plan: " + _names(structure, unreachable))
    notes.append(
        f"chosen plan removes {len(chosen_dec.prefix)} of {model.n_movers} non-base parts"
        + ("" if chosen_dec.available else " (not maximal: more parts could come out)")
    )
    return SequenceResult(
        chosen=chosen,
        front=[candidate_of(d) for d in front_decs],
        history=outcome.history,
        left_in_place=left,
        unreachable_targets=unreachable,
        init_method=opts.init,
        seed=opts.seed,
        evaluations=evaluator.evaluations,
        elapsed_s=time.perf_counter() - t0,
        choice_rule=RULE_TEXT[opts.choice],
        notes=notes,
    )
