"""The paper's CCC-graph chromosome initialisation (Algorithm 1).

Order convention: the paper *prepends* each picked node to ``O`` whose ``O_1`` is
removed last, so its first pick is removed first. Here the pick is *appended* to a
removal order stored first removed first: the same sequence, no reversal needed.

Per step, on the working graph of the parts still present (faithful to Algorithm 1):

1. ``DistanceFromBase``: BFS hop distance from the base in the undirected CCC graph
   (contact, connection and constraint links, direction ignored);
2. layers: the nodes not reachable from the base first, then the distance layers
   from farthest to nearest;
3. ``U``: nodes whose constraint in-degree in the working graph is zero;
4. per layer: ``M`` = collision-free nodes (some direction of D free of present parts),
   ``A = M ∩ U``; if ``A`` has fasteners they are preferred, otherwise its regular parts
   are considered; a node is drawn uniformly from the first layer with candidates;
5. if the drawn node is a non-fastener with direct fasteners still attached, one of
   those fasteners (drawn uniformly among the admissible ones) is removed instead;
6. stop when no node is admissible in any layer.

Our additions **(ours)**, both documented in PLANNING terms: the "order and motion
feasibility check" that filters candidates also applies X^S (a candidate whose removal
would leave a guarded part floating or unsupported is not admissible) — the paper's
100 % available chromosomes need it; and when a step finds no admissible node, it is
retried once with ``U`` computed from fastener constraint edges only (the other
constraint edges are the structure level's full-assembly heuristic and can outlive
their cause once the blocker's neighbours are gone). ``relaxed_steps`` counts those.
Candidates are drawn lazily (uniform draw, then the stability test, rejection on
failure), which keeps uniformity over the admissible set while testing few nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning_core.sequence.state import SequenceModel, iter_bits


@dataclass
class CCCStats:
    """Counters of one CCC run (for reports and tests)."""

    steps: int = 0
    relaxed_steps: int = 0
    fastener_substitutions: int = 0


def distance_layers(model: SequenceModel, present: int) -> list[int]:
    """BFS layers (bitsets) from the base in the CCC graph restricted to ``present``.

    Element 0 is the base itself; element k the nodes at hop distance k.
    """
    base_bit = 1 << model.base
    layers = [base_bit]
    seen = base_bit
    frontier = base_bit
    links = model.ccc_bits
    while frontier:
        nxt = 0
        f = frontier
        while f:  # the union of the frontier's links (no index list: this runs per step)
            low = f & -f
            nxt |= links[low.bit_length() - 1]
            f ^= low
        nxt &= present & ~seen
        if not nxt:
            break
        layers.append(nxt)
        seen |= nxt
        frontier = nxt
    return layers


def _fastener_preds(model: SequenceModel) -> list[int]:
    """Constraint predecessors of each part that are fasteners fixing it."""
    out = []
    for p in range(model.n):
        out.append(model.constraint_pred_bits[p] & model.attach_bits[p])
    return out


class CCCInitialiser:
    """Algorithm 1; one instance per structure, :meth:`order` draws one chromosome."""

    def __init__(self, model: SequenceModel, *, stability_filter: bool = True, relax_when_stuck: bool = True):
        self.model = model
        self.stability_filter = stability_filter
        self.relax_when_stuck = relax_when_stuck
        self._fpreds = _fastener_preds(model)
        # U per step tests only the parts that have constraint predecessors at all; the
        # others are always in it (the same set, without a Python loop over every part).
        # Index 0: all constraint edges, 1: fastener edges only (the relaxed retry).
        self._preds = (model.constraint_pred_bits, self._fpreds)
        self._constrained = tuple([p for p in range(model.n) if pr[p]] for pr in self._preds)
        self._unconstrained = tuple(model.all_bits & ~sum(1 << p for p in c) for c in self._constrained)
        self._is_f_bits = 0
        for p in np.flatnonzero(model.is_fastener):
            self._is_f_bits |= 1 << int(p)
        self.stats = CCCStats()

    def _admissible(self, p: int, present: int, u_bits: int) -> bool:
        """Collision-free, constraint-free and (with the filter) stable removal of p."""
        m = self.model
        if not (u_bits >> p) & 1:
            return False
        if not m.free_mask(p, present):
            return False
        if self.stability_filter:
            return m.stable_after(p, present & ~(1 << p))
        return True

    def _pick(self, cands: int, present: int, u_bits: int, rng: np.random.Generator) -> int | None:
        """Uniform draw among admissible members of ``cands`` (lazy rejection)."""
        pool = iter_bits(cands)
        m = self.model
        while pool:
            i = int(rng.integers(len(pool)))
            p = pool.pop(i)
            if not self._admissible(p, present, u_bits):
                continue
            fast = m.attach_bits[p] & present
            if fast and not m.is_fastener[p]:
                # "detach one of its direct fasteners instead"
                fl = iter_bits(fast)
                while fl:
                    j = int(rng.integers(len(fl)))
                    f = fl.pop(j)
                    if self._admissible(f, present, u_bits):
                        self.stats.fastener_substitutions += 1
                        return f
                continue
            return p
        return None

    def _step(self, present: int, rng: np.random.Generator, relaxed: bool) -> int | None:
        m = self.model
        layers = distance_layers(m, present)
        reached = 0
        for lay in layers:
            reached |= lay
        movers_present = present & ~(1 << m.base)
        unreachable = movers_present & ~reached
        ordered = ([unreachable] if unreachable else []) + list(reversed(layers[1:]))
        which = 1 if relaxed else 0
        preds = self._preds[which]
        u_bits = movers_present & self._unconstrained[which]
        for p in self._constrained[which]:
            if (movers_present >> p) & 1 and not preds[p] & present:
                u_bits |= 1 << p
        for lay in ordered:
            cands = lay & u_bits
            if not cands:
                continue
            fast = cands & self._is_f_bits
            g = self._pick(fast, present, u_bits, rng) if fast else None
            if g is None:
                g = self._pick(cands & ~self._is_f_bits, present, u_bits, rng)
            if g is not None:
                return g
        return None

    def order(self, rng: np.random.Generator) -> list[int]:
        """The removal order Algorithm 1 builds (first removed first), possibly partial."""
        m = self.model
        present = m.all_bits
        out: list[int] = []
        while present & ~(1 << m.base):
            g = self._step(present, rng, relaxed=False)
            if g is None and self.relax_when_stuck:
                g = self._step(present, rng, relaxed=True)
                if g is not None:
                    self.stats.relaxed_steps += 1
            if g is None:
                break
            out.append(g)
            present &= ~(1 << g)
            self.stats.steps += 1
        return out


def ccc_chromosome(
    model: SequenceModel, rng: np.random.Generator, init: CCCInitialiser | None = None
) -> list[int]:
    """A full chromosome: the CCC order, then the parts it leaves in place (shuffled)."""
    ini = init or CCCInitialiser(model)
    head = ini.order(rng)
    taken = set(head)
    rest = [int(p) for p in model.movers if int(p) not in taken]
    tail = [rest[i] for i in rng.permutation(len(rest))] if rest else []
    return head + tail
