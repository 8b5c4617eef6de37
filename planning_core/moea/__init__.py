"""One many-objective evolutionary engine for the sequence and the task levels (pymoo style).

A level is a *problem* (:class:`Problem`: a batch of chromosomes -> evaluated members) plus
its injected *variation* (:class:`Variation`: two parents -> two children), *survival* and
*archive*; :func:`evolve` runs the generational loop, all randomness from one explicit
``numpy.random.Generator``. The parts:

* :mod:`.reference`: Das-Dennis reference points sized to the population;
* :mod:`.dominance`: non-dominated filtering (minimisation);
* :mod:`.niching`: DEAP's NSGA-III selection with its hidden global randomness pinned;
* :mod:`.survival`: constraint-domination survivals that cut with NSGA-III niching;
* :mod:`.archive`: archives of the best members seen over a run;
* :mod:`.choice`: the choice of one member out of a front (normalised objectives);
* :mod:`.engine`: the loop, its protocols and its stopping rules.

Objectives are minimised; every member exposes ``genes``, ``key`` (identity of the decoded
solution: duplicates share it), ``violations`` (0 = feasible; constraint domination ranks
fewer first) and ``vector`` (the objective values).
"""

from planning_core.moea.archive import EliteArchive, NonDominatedArchive
from planning_core.moea.choice import RULE_TEXT, choose_index, ideal_distances, normalise
from planning_core.moea.dominance import non_dominated, non_dominated_mask
from planning_core.moea.engine import Evolution, Member, Problem, Variation, evolve
from planning_core.moea.niching import select_nsga3
from planning_core.moea.reference import das_dennis
from planning_core.moea.survival import CleanFirstSurvival, GroupedSurvival, Survival

__all__ = [
    "RULE_TEXT",
    "CleanFirstSurvival",
    "EliteArchive",
    "Evolution",
    "GroupedSurvival",
    "Member",
    "NonDominatedArchive",
    "Problem",
    "Survival",
    "Variation",
    "choose_index",
    "das_dennis",
    "evolve",
    "ideal_distances",
    "non_dominated",
    "non_dominated_mask",
    "normalise",
    "select_nsga3",
]
