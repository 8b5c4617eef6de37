"""Feasibility ``X^F`` and stability ``X^S`` of removal orders (PLANNING.md, binding).

A step removing part ``p`` from the parts still present ``R_k`` is *feasible* when
(1) no fastener fixing ``p`` is still present (fasteners themselves are exempt),
(2) some direction ``d`` is free: no present part blocks ``p`` along ``d``, and
(3) the base is not removed before other parts.
It is *stable* when, in ``R_{k+1}``, every guarded non-base part (see
:mod:`planning_core.sequence.state`) is still tied to the base through contact/
connection links and is still held against gravity (supported along -z by a present
part, or fastened to one).

The whole order is evaluated at once (:func:`trace_order`): with ``T[j]`` the step at
which part j leaves (``len(order)`` for parts that stay), part j is present during step
k iff ``T[j] > k``. Blocking and fastener tests are then triangular masks over the
reordered matrices; a part q becomes unsupported at step ``max_j T[j]`` over its
holders j, and floats at the bottleneck (max over paths of the min ``T``) of its tie
path to the base, found by a vectorised max-min relaxation. The states do not depend on
earlier failures, so all steps are judged in one pass.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planning_core.errors import InputError
from planning_core.sequence.state import SequenceModel
from planning_core.structure.model import StructureAnalysis

RULES: tuple[str, ...] = (
    "fastener-attached",
    "blocked",
    "base-not-last",
    "unstable-floating",
    "unstable-unsupported",
    "duplicate",
    "unknown-part",
)
FEASIBILITY_RULES = frozenset({"fastener-attached", "blocked", "base-not-last", "duplicate", "unknown-part"})
STABILITY_RULES = frozenset({"unstable-floating", "unstable-unsupported"})


@dataclass(frozen=True)
class StepFailure:
    """Step ``step`` (0-based, first removed first) removing ``part`` breaks ``rule``."""

    step: int
    part: int
    rule: str
    reason: str


@dataclass
class OrderCheck:
    """Verdict on one removal order (first removed first).

    ``directions[k]`` is the direction index chosen for step k (``-1`` when the step is
    blocked or invalid); directions are chosen to minimise direction changes over the
    feasible prefix, ties towards +z. ``prefix`` is the length of the longest feasible
    and stable prefix. ``removed_targets`` says whether every target leaves within it.
    """

    feasible: bool
    stable: bool
    directions: list[int]
    failures: list[StepFailure]
    prefix: int
    removed_targets: bool = True
    judged_steps: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.feasible and self.stable


@dataclass
class OrderTrace:
    """Per-step flags of one order, from :func:`trace_order` (arrays of length m)."""

    order: npt.NDArray[np.int64]
    blocked: npt.NDArray[np.bool_]  # (D, m): direction d blocked at step k
    fastener_bad: npt.NDArray[np.bool_]  # (m,)
    unsupported_at: npt.NDArray[np.int64]  # (n,): step at which part q loses support, or -1
    floating_at: npt.NDArray[np.int64]  # (n,): step after which part q floats, or -1
    removal_step: npt.NDArray[np.int64]  # (n,) T
    # (m,): the part the other arm holds during step k and carries off at step k + 1, or -1
    carried_after: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def m(self) -> int:
        return len(self.order)

    def first_failure(self) -> int:
        """Index of the first step that is infeasible or unstable (m when none); a prefix never
        ends on a supported step (its carry-off must be in it)."""
        L = self._first_failure()
        if L > 0 and len(self.carried_after) >= L and self.carried_after[L - 1] >= 0:
            L -= 1
        return L

    def _first_failure(self) -> int:
        m = self.m
        cand = [m]
        bad_dir = self.blocked.all(axis=0) if self.blocked.shape[0] else np.ones(m, dtype=bool)
        bad = bad_dir | self.fastener_bad
        if bad.any():
            cand.append(int(np.argmax(bad)))
        u = self.unsupported_at[self.unsupported_at >= 0]
        if u.size:
            cand.append(int(u.min()))
        f = self.floating_at[self.floating_at >= 0]
        if f.size:
            cand.append(int(f.min()))
        return min(cand)


def _bottleneck(model: SequenceModel, T: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Max over tie paths base -> q of the min removal step on the path (q included).

    Vectorised Bellman-Ford style max-min relaxation over the tie edge list (segment
    maxima with ``np.maximum.reduceat``); converges in at most the hop count of the
    widest paths, typically a handful of iterations.
    """
    n = len(T)
    inf = np.iinfo(np.int64).max
    b = np.full(n, -1, dtype=np.int64)
    b[model.base] = inf
    Tc = T.copy()
    Tc[model.base] = inf
    src, nbr, starts = model.tie_rows, model.tie_cols, model.tie_starts
    if nbr.size == 0:
        return b
    for _ in range(n):
        seg = np.maximum.reduceat(b[nbr], starts)
        cand = np.full(n, -1, dtype=np.int64)
        cand[src] = seg
        nb = np.maximum(b, np.minimum(Tc, cand))
        nb[model.base] = inf
        if np.array_equal(nb, b):
            break
        b = nb
    return b


def trace_order(model: SequenceModel, order: npt.NDArray[np.int64]) -> OrderTrace:
    """Evaluate every step of ``order`` (distinct, valid, non-base part indices).

    Steps after a failing one are judged on the states the order implies (the failing
    part counts as removed), so each failure is reported where it occurs.
    """
    n = model.n
    m = len(order)
    T = np.full(n, m, dtype=np.int64)
    T[order] = np.arange(m, dtype=np.int64)
    steps = np.arange(m, dtype=np.int64)
    present = T[None, :] > steps[:, None]  # (m, n): part j present during step k (j != order[k])
    blocked = np.asarray((model.block[:, order, :] & present[None, :, :]).any(axis=2), dtype=bool)
    fastener_bad = np.asarray((model.attach[order] & present).any(axis=1), dtype=bool)

    big = m
    # unsupported: q present after its last holder left
    E = np.where(model.holders, T[None, :], -1).max(axis=1)
    unsup = model.held0 & (E >= 0) & (big > E) & (T > E)
    unsup[model.base] = False
    unsupported_at = np.where(unsup, E, -1)
    # floating: q present after its bottleneck step
    b = _bottleneck(model, T)
    flo = model.tied0 & (b >= 0) & (b < T) & (b < big)
    flo[model.base] = False
    carried_after = np.full(m, -1, dtype=np.int64)
    if model.supportable_bits:
        # supported removals: q loses its holds at step s and leaves at s + 1, held meanwhile
        s_u = np.where(unsup, E, big)
        s_f = np.where(flo, b, big)
        s = np.minimum(s_u, s_f)
        ok = model.supportable & (unsup | flo) & (s + 1 == T) & (~unsup | (s == E)) & (~flo | (b == s))
        idx = np.flatnonzero(ok)
        # one pair at a time: the arm carrying a part off cannot hold another one
        chained = np.isin(s[idx], T[idx])
        idx = idx[~chained]
        unsup[idx] = False
        flo[idx] = False
        carried_after[s[idx]] = idx
        unsupported_at = np.where(unsup, E, -1)
        floating_at = np.where(flo, b, -1)
    else:
        floating_at = np.where(flo, b, -1)
    return OrderTrace(
        order=order,
        blocked=blocked,
        fastener_bad=fastener_bad,
        unsupported_at=unsupported_at.astype(np.int64),
        floating_at=floating_at.astype(np.int64),
        removal_step=T,
        carried_after=carried_after,
    )


def choose_directions(free_masks: Sequence[int], dir_order: Sequence[int]) -> tuple[list[int], int]:
    """Directions minimising the number of changes over consecutive steps.

    Greedy segmentation is optimal here: extend the current segment while the running
    intersection of free-direction masks is non-empty, start a new one when it empties.
    Each segment uses its most preferred common direction (``dir_order``). Returns
    (directions, number of changes); a mask of 0 yields direction -1 and ends a segment.
    """
    out: list[int] = []
    changes = 0
    seg_start = 0
    cur = 0
    masks = list(free_masks)

    def close(end: int) -> None:
        if end <= seg_start:
            return
        d = next(d for d in dir_order if (cur >> d) & 1)
        out.extend([d] * (end - seg_start))

    for k, fm in enumerate(masks):
        if fm == 0:
            close(k)
            out.append(-1)
            seg_start, cur = k + 1, 0
            continue
        if cur and cur & fm:
            cur &= fm
            continue
        if k > seg_start:
            close(k)
            changes += 1
        seg_start, cur = k, fm
    close(len(masks))
    return out, changes


def free_masks_of(blocked: npt.NDArray[np.bool_], upto: int) -> list[int]:
    """Integer free-direction masks of the first ``upto`` steps of a trace."""
    D = blocked.shape[0]
    if upto <= 0:
        return []
    weights = (1 << np.arange(D, dtype=np.int64))[:, None]
    vals = ((~blocked[:, :upto]).astype(np.int64) * weights).sum(axis=0)
    return [int(v) for v in vals]


def _names(structure: StructureAnalysis, idx: Sequence[int] | npt.NDArray[np.int64], limit: int = 6) -> str:
    names = [structure.part_names[int(i)] for i in idx]
    if len(names) > limit:
        return ", ".join(names[:limit]) + f" (+{len(names) - limit} more)"
    return ", ".join(names)


def _dir_label(structure: StructureAnalysis, d: int) -> str:
    v = np.asarray(structure.directions[d], dtype=float)
    axes = "xyz"
    k = int(np.argmax(np.abs(v)))
    if np.isclose(abs(v[k]), 1.0):
        return ("+" if v[k] > 0 else "-") + axes[k]
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ")"


@dataclass
class _Screened:
    """An order's steps sorted out before judging: the valid non-base parts with their step
    numbers, what was seen, where the base is (-1: not in the order) and the failures found."""

    valid: list[int]
    valid_steps: list[int]
    seen: set[int]
    base_step: int
    failures: list[StepFailure]


def _screen(model: SequenceModel, raw: list[int]) -> _Screened:
    """Unknown parts, repeats and a base removed before other parts."""
    s, n = model.structure, model.n
    out = _Screened([], [], set(), -1, [])
    for k, p in enumerate(raw):
        if not 0 <= p < n:
            out.failures.append(
                StepFailure(k, p, "unknown-part", f"part index {p} is not in the assembly (0..{n - 1})")
            )
            continue
        if p in out.seen:
            out.failures.append(
                StepFailure(k, p, "duplicate", f"{s.part_names[p]} is already removed at an earlier step")
            )
            continue
        out.seen.add(p)
        if p == model.base:
            out.base_step = k
            continue
        out.valid.append(p)
        out.valid_steps.append(k)
    if out.base_step >= 0 and out.base_step != len(raw) - 1:
        later = [p for p in raw[out.base_step + 1 :] if 0 <= p < n and p != model.base]
        out.failures.append(
            StepFailure(
                out.base_step,
                model.base,
                "base-not-last",
                f"the base {s.part_names[model.base]} is removed before {_names(s, later)}",
            )
        )
    return out


def _feasibility_failures(
    model: SequenceModel, tr: OrderTrace, arr: npt.NDArray[np.int64], step_of: list[int]
) -> list[StepFailure]:
    """X^F: a fastener still attached, or no free direction (blockers named per direction)."""
    s, D = model.structure, model.n_directions
    out: list[StepFailure] = []
    for k in range(tr.m):
        p = int(arr[k])
        if tr.fastener_bad[k]:
            present = tr.removal_step > k
            fs = np.flatnonzero(model.attach[p] & present)
            out.append(
                StepFailure(
                    step_of[k],
                    p,
                    "fastener-attached",
                    f"{s.part_names[p]} is still fixed by fastener(s) {_names(s, fs)}",
                )
            )
        if D == 0 or tr.blocked[:, k].all():
            present = tr.removal_step > k
            present[p] = False
            per_dir = []
            for d in range(D):
                bl = np.flatnonzero(model.block[d, p] & present)
                per_dir.append(f"{_dir_label(s, d)} by {_names(s, bl, 3)}")
            out.append(
                StepFailure(
                    step_of[k],
                    p,
                    "blocked",
                    f"{s.part_names[p]} has no free direction: " + "; ".join(per_dir),
                )
            )
    return out


def _stability_failures(
    model: SequenceModel, tr: OrderTrace, arr: npt.NDArray[np.int64], step_of: list[int]
) -> list[StepFailure]:
    """X^S: a part left without support against gravity, or floating (no path to the base)."""
    s = model.structure
    out: list[StepFailure] = []
    for q in np.flatnonzero(tr.unsupported_at >= 0):
        k = int(tr.unsupported_at[q])
        p = int(arr[k])
        out.append(
            StepFailure(
                step_of[k],
                p,
                "unstable-unsupported",
                f"removing {s.part_names[p]} leaves {s.part_names[int(q)]} with nothing holding it against "
                "gravity (no support below, no fastening)",
            )
        )
    for q in np.flatnonzero(tr.floating_at >= 0):
        k = int(tr.floating_at[q])
        p = int(arr[k])
        out.append(
            StepFailure(
                step_of[k],
                p,
                "unstable-floating",
                f"removing {s.part_names[p]} leaves {s.part_names[int(q)]} floating (no contact/connection "
                f"path to the base {s.part_names[model.base]})",
            )
        )
    return out


def _step_directions(
    model: SequenceModel, tr: OrderTrace, step_of: list[int], prefix: int, n_steps: int, base_step: int
) -> list[int]:
    """Removal direction per step of the order as given (-1: none): the change-minimising
    choice over the feasible prefix, each later feasible step its own preferred free one."""
    directions = [-1] * n_steps
    ok_steps = [k for k in range(tr.m) if step_of[k] < prefix]
    masks = free_masks_of(tr.blocked, len(ok_steps))
    dirs, _ = choose_directions(masks, model.dir_order)
    for k, d in enumerate(dirs):
        directions[step_of[k]] = d
    for k in range(len(ok_steps), tr.m):
        if model.n_directions and not tr.blocked[:, k].all():
            fm = free_masks_of(tr.blocked[:, k : k + 1], 1)[0]
            directions[step_of[k]] = next(d for d in model.dir_order if (fm >> d) & 1)
    if base_step >= 0 and base_step == n_steps - 1:
        directions[base_step] = model.dir_order[0]
    return directions


def check_order(
    structure: StructureAnalysis | SequenceModel,
    order: Sequence[int],
    *,
    targets_only: bool = False,
    stability: bool = True,
) -> OrderCheck:
    """Judge a removal order (first removed first; may be partial) against X^F and X^S.

    Every failing step is reported with its rule and a reason naming the parts involved
    (the blockers per direction, the fastener still attached, the part that would float
    or lose its support). Parts not in ``order`` stay in place. ``stability=False``
    skips X^S (ignored when a prebuilt :class:`SequenceModel` is passed). With ``targets_only``,
    only the steps up to the removal of the last target are judged (selective
    disassembly stops there); ``removed_targets`` says whether all targets come out.
    """
    model = (
        structure
        if isinstance(structure, SequenceModel)
        else SequenceModel.build(structure, stability=stability)
    )
    raw = [int(p) for p in order]
    sc = _screen(model, raw)
    selective = targets_only and bool(model.targets)
    judged = len(sc.valid)
    removed_targets = all(t in sc.seen for t in model.targets)
    if selective:
        pos = [sc.valid.index(t) for t in model.targets if t in sc.valid]
        if removed_targets and pos:
            judged = max(pos) + 1
    arr = np.asarray(sc.valid[:judged], dtype=np.int64)
    tr = trace_order(model, arr)
    step_of = sc.valid_steps[:judged]
    failures = (
        sc.failures
        + _feasibility_failures(model, tr, arr, step_of)
        + _stability_failures(model, tr, arr, step_of)
    )
    if selective and removed_targets:
        cutoff = step_of[judged - 1] if judged else -1
        failures = [f for f in failures if f.step <= cutoff]
    failures.sort(key=lambda f: (f.step, RULES.index(f.rule), f.part))

    # longest feasible+stable prefix, in steps of the order as given
    prefix = min((f.step for f in failures), default=len(raw))
    if selective and removed_targets and judged:
        prefix = min(prefix, step_of[judged - 1] + 1)
    notes = list(model.notes)
    if selective and not removed_targets:
        missing = [t for t in model.targets if t not in sc.seen]
        notes.append("targets not removed by this order: " + _names(model.structure, missing))
    return OrderCheck(
        feasible=not any(f.rule in FEASIBILITY_RULES for f in failures),
        stable=not any(f.rule in STABILITY_RULES for f in failures),
        directions=_step_directions(model, tr, step_of, prefix, len(raw), sc.base_step),
        failures=failures,
        prefix=prefix,
        removed_targets=removed_targets,
        judged_steps=tr.m,
        notes=notes,
    )


def validate_order(model: SequenceModel, order: Sequence[int]) -> npt.NDArray[np.int64]:
    """Order as an index array; raise :class:`InputError` for unknown or repeated parts."""
    arr = np.asarray(list(order), dtype=np.int64)
    if arr.size and (arr.min() < 0 or arr.max() >= model.n):
        raise InputError("Removal order names a part that does not exist.", code="unknown-part")
    if len(np.unique(arr)) != len(arr):
        raise InputError("Removal order repeats a part.", code="duplicate")
    return arr
