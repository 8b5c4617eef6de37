"""The compiled path of the sequence evaluation (:mod:`planning_core.sequence.kernels`).

:class:`FastEvaluator` is what :class:`~planning_core.sequence.objectives.OrderEvaluator`
calls unless the kernels are switched off: a population is decoded and scored in one kernel
call, and with the greedy allocation (:class:`~planning_core.task.greedy_fast.GreedyAllocation`)
its ``f_allocation`` in a second one; other allocation hooks are called per new prefix as in
the reference. The prefix cache and the evaluation count are the evaluator's own, used in
the same order, so a run is the same with or without the kernels.

Switches: ``compiled=False`` on the evaluator or the repair, or the environment variable
``DISASM_SEQUENCE_KERNELS=0`` for a whole process (the pure-Python reference, e.g. to check a
plan against it). Models with more than :data:`MAX_DIRECTIONS` directions always use the
reference (the kernels keep a step's free directions in one int64).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planning_core.sequence.objectives import Decoded
from planning_core.sequence.state import SequenceModel

if TYPE_CHECKING:
    from planning_core.sequence.kernels import Packed
    from planning_core.sequence.objectives import OrderEvaluator
    from planning_core.task.greedy_fast import GreedyAllocation

MAX_DIRECTIONS = 62
I64 = npt.NDArray[np.int64]


def kernels_enabled() -> bool:
    """False when the environment switches the kernels off (``DISASM_SEQUENCE_KERNELS=0``)."""
    return os.environ.get("DISASM_SEQUENCE_KERNELS", "1") != "0"


def use_kernels(model: SequenceModel, compiled: bool | None = None) -> bool:
    """Whether to take the compiled path (``compiled=None``: unless the environment says no)."""
    if compiled is None:
        compiled = kernels_enabled()
    return compiled and model.n_directions <= MAX_DIRECTIONS


@dataclass
class FastEvaluator:
    owner: OrderEvaluator
    packed: Packed
    targets: I64
    weights: npt.NDArray[np.float64]
    greedy: GreedyAllocation | None

    @staticmethod
    def build(owner: OrderEvaluator) -> FastEvaluator:
        from planning_core.sequence.kernels import pack
        from planning_core.task.greedy_fast import GreedyAllocation

        alloc = owner.allocation
        return FastEvaluator(
            owner=owner,
            packed=pack(owner.model),
            targets=np.asarray(owner.targets, dtype=np.int64),
            weights=np.ascontiguousarray(owner.target_weight, dtype=np.float64),
            greedy=alloc if isinstance(alloc, GreedyAllocation) else None,
        )

    def evaluate(self, perms: Sequence[I64]) -> list[Decoded]:
        """The decodings of ``perms`` (chromosomes of one length; else one call each)."""
        if not perms:
            return []
        m = len(perms[0])
        if any(len(p) != m for p in perms):
            return [d for p in perms for d in self.evaluate([p])]
        from planning_core.sequence.kernels import decode_batch

        X = (
            np.ascontiguousarray(np.stack(perms), dtype=np.int64)
            if m
            else np.zeros((len(perms), 0), np.int64)
        )
        if m and (X.min() < 0 or X.max() >= self.owner.model.n):
            # the kernels do not check indices: such orders take the reference path, as before
            return [self.owner.reference(p) for p in X]
        P = len(X)
        width = max(m, 1)
        lengths = np.zeros(P, dtype=np.int64)
        dirs = np.zeros((P, width), dtype=np.int64)
        holds = np.zeros((P, width), dtype=np.int64)
        obj = np.zeros((P, 3), dtype=np.float64)
        viol = np.zeros(P, dtype=np.int64)
        avail = np.zeros(P, dtype=np.bool_)
        pk = self.packed
        ev = self.owner
        decode_batch(
            pk.bits,
            pk.meta,
            pk.dir_order,
            pk.tool_codes,
            X,
            self.targets,
            self.weights,
            ev.targets_only,
            lengths,
            dirs,
            holds,
            obj,
            viol,
            avail,
        )
        if self.greedy is not None:
            f_alloc, alloc_viol = self.greedy.batch(X, lengths)
        # Python objects for the whole population at once (one tolist per array, not per row)
        rows, dir_rows, hold_rows = X.tolist(), dirs.tolist(), holds.tolist()
        obj_rows, viol_l, avail_l = obj.tolist(), viol.tolist(), avail.tolist()
        if self.greedy is not None:
            fa_l, av_l = f_alloc.tolist(), alloc_viol.tolist()
        out: list[Decoded] = []
        for i, L in enumerate(lengths.tolist()):
            key = X[i, :L].tobytes()
            hit = ev.cached(key)
            if hit is not None:
                out.append(hit)
                continue
            prefix = rows[i][:L]
            if self.greedy is not None:
                fa, av = fa_l[i], av_l[i]
            elif L == 0:
                fa, av = 1.0, 0
            else:
                task_obj, v = ev.allocation(prefix)
                fa, av = min(1.0, max(0.0, task_obj.total / 3.0)), int(v)
            o = obj_rows[i]
            dec = Decoded(
                prefix=tuple(prefix),
                directions=tuple(dir_rows[i][:L]),
                objectives=(o[0], o[1], o[2], fa),
                violations=viol_l[i] + av,
                available=avail_l[i],
                allocation_violations=av,
                holds=tuple(hold_rows[i][:L]),
            )
            ev.store(key, dec)
            out.append(dec)
        return out
