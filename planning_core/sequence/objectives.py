"""The four sequence objectives and the decoding of a chromosome into a plan.

All four are minimised and lie in [0, 1] **(ours, PLANNING.md §Sequence objectives)**,
computed on the *decoded prefix* of a chromosome (its longest feasible and stable
prefix, cut after the last target in selective mode), with ``L`` its length:

* ``f_difficulty = (mean_k c_k + mean_k |c_k - c_{k-1}|) / 2`` with ``c_k`` the removed
  part's degree of constraint at its step (blocked directions / |D|);
* ``f_efficiency = (direction changes + tool-type changes + supported steps) / (2 (L - 1))``
  (at most 1); a "tool-type change" is a change of ``SequenceModel.tool_codes``: the tool
  kind, or with the pipeline's setup codes (:mod:`planning_core.task.setups`) also a driver's
  bit / socket, which the schedule pays as a tool change too (ours); the direction of each
  step is chosen to minimise the changes (see
  :func:`~planning_core.sequence.feasibility.choose_directions`); a supported removal (the
  other arm holds a part while this one is taken out, ours) costs like a change: both arms
  work on one step, so the search uses one only where the order needs it;
* ``f_priority``: weighted mean over targets of ``position / (N - 1)`` (N = non-base
  parts; the first removal scores 0; a target left in place scores 1); 0 without targets;
* ``f_allocation``: the sum of the task objectives (``f_parallel + f_change +
  f_distance``, each in [0, 1]) of the injected allocation, divided by 3.

An empty prefix scores 1 on every objective. Constraint handling: ``violations`` =
non-base parts the plan leaves in place (selective mode: targets not yet out) plus the
steps no arm can reach; lower is better before any objective is compared, so a plan
removing more parts beats one removing fewer. ``available`` (the paper's "available"
chromosome) = the prefix is *maximal*: no part still in place could be removed next
feasibly and stably (selective mode: or every target is out).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.sequence.feasibility import choose_directions, free_masks_of, trace_order
from planning_core.sequence.options import AllocationEvaluator
from planning_core.sequence.result import Objectives, RemovalStep
from planning_core.sequence.state import SequenceModel

if TYPE_CHECKING:
    from planning_core.sequence.fast import FastEvaluator


@dataclass(frozen=True)
class Decoded:
    """A chromosome decoded into the plan it stands for."""

    prefix: tuple[int, ...]
    directions: tuple[int, ...]
    objectives: tuple[float, float, float, float]
    violations: int
    available: bool
    allocation_violations: int = 0
    holds: tuple[int, ...] = ()  # per step: the part held by the other arm meanwhile, or -1

    @property
    def removed(self) -> int:
        return len(self.prefix)

    @property
    def steps(self) -> list[RemovalStep]:
        holds = self.holds or (-1,) * len(self.prefix)
        return [RemovalStep(p, d, h) for p, d, h in zip(self.prefix, self.directions, holds, strict=True)]

    def as_objectives(self) -> Objectives:
        return Objectives(*self.objectives)


def default_allocation(
    model: SequenceModel, reachable: npt.NDArray[np.bool_] | None, n_arms: int
) -> AllocationEvaluator:
    """The greedy allocation of :mod:`planning_core.task` (the shared definition)."""
    from planning_core.task import make_allocation_evaluator

    s = model.structure
    return make_allocation_evaluator(
        part_tools=s.tools,
        centroids=np.asarray(s.centroids, dtype=float),
        reachable=reachable,
        n_arms=n_arms,
        initial_tools=None,
        method="greedy",
    )


def difficulty(degrees: npt.NDArray[np.float64]) -> float:
    if degrees.size == 0:
        return 1.0
    change = float(np.abs(np.diff(degrees)).mean()) if degrees.size > 1 else 0.0
    return 0.5 * (float(degrees.mean()) + change)


def efficiency(direction_changes: int, tools: npt.NDArray[np.int64], supported: int = 0) -> float:
    L = len(tools)
    if L == 0:
        return 1.0
    if L == 1:
        return 0.0
    tool_changes = int(np.count_nonzero(tools[1:] != tools[:-1]))
    return min(1.0, (direction_changes + tool_changes + supported) / (2.0 * (L - 1)))


class OrderEvaluator:
    """Decodes chromosomes (permutations of the non-base parts) and scores them.

    Results are cached per decoded prefix (LRU, ``cache_size`` entries): children that
    share their parent's prefix are not rescored. ``evaluations`` counts calls.

    Chromosomes are decoded by the compiled kernels (:mod:`planning_core.sequence.fast`)
    unless ``compiled=False`` or ``DISASM_SEQUENCE_KERNELS=0``; :meth:`reference`,
    :meth:`trace_prefix`, :meth:`score_prefix` and :meth:`is_maximal` are the pure-Python
    definition they reproduce exactly (``tests/sequence/test_sequence_kernels.py``).
    """

    def __init__(
        self,
        model: SequenceModel,
        allocation: AllocationEvaluator,
        *,
        targets_only: bool = False,
        target_weights: dict[int, float] | None = None,
        cache_size: int = 200_000,
        compiled: bool | None = None,
    ) -> None:
        self.model = model
        self.allocation = allocation
        self.targets_only = targets_only and bool(model.targets)
        self.targets = list(model.targets)
        tw = target_weights or {}
        self.target_weight = np.array([float(tw.get(t, 1.0)) for t in self.targets], dtype=float)
        self.cache_size = cache_size
        self._cache: OrderedDict[bytes, Decoded] = OrderedDict()
        self.evaluations = 0
        self.n_movers = model.n_movers
        self._target_set = set(self.targets)
        # the compiled path (sequence/fast.py) unless switched off; this class's own methods
        # below stay the reference it is tested against. Imported here: fast.py needs Decoded,
        # and a model that is never evaluated does not load numba.
        from planning_core.sequence.fast import FastEvaluator, use_kernels

        self._fast: FastEvaluator | None = FastEvaluator.build(self) if use_kernels(model, compiled) else None

    def prefix_length(self, perm: npt.NDArray[np.int64]) -> tuple[int, npt.NDArray[np.bool_]]:
        """(decoded prefix length, blocked (D, m)) of a chromosome."""
        L, blocked, _ = self.trace_prefix(perm)
        return L, blocked

    def trace_prefix(
        self, perm: npt.NDArray[np.int64]
    ) -> tuple[int, npt.NDArray[np.bool_], npt.NDArray[np.int64]]:
        """(decoded prefix length, blocked (D, m), held part per step or -1) of a chromosome."""
        tr = trace_order(self.model, perm)
        L = tr.first_failure()
        if self.targets_only:
            T = tr.removal_step
            tpos = T[self.targets]
            if (tpos < L).all():
                L = int(tpos.max()) + 1
                if tr.carried_after[L - 1] >= 0:  # the held part leaves with it
                    L += 1
        return L, tr.blocked, tr.carried_after

    @property
    def compiled(self) -> bool:
        return self._fast is not None

    def __call__(self, perm: Sequence[int] | npt.NDArray[np.int64]) -> Decoded:
        self.evaluations += 1
        arr = np.asarray(perm, dtype=np.int64)
        if self._fast is not None:
            return self._fast.evaluate([arr])[0]
        return self.reference(arr)

    def evaluate_many(self, perms: Sequence[npt.NDArray[np.int64]]) -> list[Decoded]:
        """``[self(p) for p in perms]`` in one compiled call (a GA population)."""
        self.evaluations += len(perms)
        if self._fast is not None:
            return self._fast.evaluate([np.asarray(p, dtype=np.int64) for p in perms])
        return [self.reference(np.asarray(p, dtype=np.int64)) for p in perms]

    def cached(self, key: bytes) -> Decoded | None:
        """The cached decoding of the prefix ``key`` (its bytes), marked as recently used."""
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
        return hit

    def store(self, key: bytes, dec: Decoded) -> None:
        self._cache[key] = dec
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)

    def reference(self, arr: npt.NDArray[np.int64]) -> Decoded:
        """The pure Python/numpy decoding (the compiled path's reference; not counted)."""
        L, blocked, holds = self.trace_prefix(arr)
        key = arr[:L].tobytes()
        hit = self.cached(key)
        if hit is not None:
            return hit
        dec = self.score_prefix(arr[:L], blocked[:, :L], holds[:L])
        self.store(key, dec)
        return dec

    def score_prefix(
        self,
        prefix: npt.NDArray[np.int64],
        blocked: npt.NDArray[np.bool_],
        holds: npt.NDArray[np.int64] | None = None,
    ) -> Decoded:
        """Objectives of a feasible+stable prefix with its per-step blocked directions and the
        part held by the other arm per step (-1: none; None: no supported step)."""
        model = self.model
        L = len(prefix)
        held = np.full(L, -1, dtype=np.int64) if holds is None else np.asarray(holds, dtype=np.int64)
        D = model.n_directions
        masks = free_masks_of(blocked, L)
        dirs, dchanges = choose_directions(masks, model.dir_order)
        degrees = blocked.sum(axis=0).astype(float) / max(D, 1)
        tools = model.tool_codes[prefix]
        f_diff = difficulty(degrees)
        f_eff = efficiency(dchanges, tools, int(np.count_nonzero(held >= 0)))
        f_pri = self.priority(prefix)
        alloc_viol = 0
        if L == 0:
            f_alloc = 1.0
        else:
            task_obj, alloc_viol = self.allocation([int(p) for p in prefix])
            f_alloc = min(1.0, max(0.0, task_obj.total / 3.0))
        removed_set = set(int(p) for p in prefix)
        if self.targets_only:
            missing = sum(1 for t in self.targets if t not in removed_set)
            violations = missing + int(alloc_viol)
            available = missing == 0 or self.is_maximal(prefix)
        else:
            violations = (self.n_movers - L) + int(alloc_viol)
            available = self.n_movers == L or self.is_maximal(prefix)
        return Decoded(
            prefix=tuple(int(p) for p in prefix),
            directions=tuple(dirs),
            objectives=(f_diff, f_eff, f_pri, f_alloc),
            violations=violations,
            available=available,
            allocation_violations=int(alloc_viol),
            holds=tuple(int(h) for h in held),
        )

    def priority(self, prefix: npt.NDArray[np.int64]) -> float:
        if not self.targets:
            return 0.0
        denom = max(self.n_movers - 1, 1)
        pos = {int(p): k for k, p in enumerate(prefix)}
        scores = np.array([pos[t] / denom if t in pos else 1.0 for t in self.targets], dtype=float)
        w = self.target_weight
        return float((scores * w).sum() / w.sum()) if w.sum() > 0 else float(scores.mean())

    def is_maximal(self, prefix: Sequence[int] | npt.NDArray[np.int64]) -> bool:
        """True when no part still in place can be removed next (feasibly and stably)."""
        model = self.model
        present = model.all_bits
        for p in prefix:
            present &= ~(1 << int(p))
        for q in model.movers:
            ok, _ = model.removable(int(q), present)
            if ok:
                return False
            if (
                (present >> int(q)) & 1
                and model.fastener_free(int(q), present)
                and model.any_free(int(q), present)
            ) and model.supported_pair(int(q), present) >= 0:
                return False
        return True
