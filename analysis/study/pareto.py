"""Pareto utilities and the generic NSGA-II search (pymoo) with an external, batch-wise evaluator.

Nothing here knows about pistons: :func:`nsga2_search` minimises objective vectors that an
``evaluate(X, generation)`` callable returns (docs/optimise.md s.3); the design search
(:mod:`.optimise`) gives it the run-cache evaluator of :mod:`.evaluation`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from pistones.models.params import ParameterError


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """``a`` Pareto-dominates ``b`` (minimisation): no worse in every objective, better in one."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(a <= b) and np.any(a < b))


def pareto_mask(F: np.ndarray) -> np.ndarray:
    """Non-dominated rows of ``F`` (n, m), minimisation; rows with NaN are never on the front.

    Identical rows are all kept (none dominates the other).
    """
    F = np.asarray(F, dtype=float)
    n = F.shape[0]
    ok = np.isfinite(F).all(axis=1)
    mask = ok.copy()
    idx = np.nonzero(ok)[0]
    G = F[idx]
    for i_local, i in enumerate(idx):
        le = (G <= G[i_local]).all(axis=1)
        lt = (G < G[i_local]).any(axis=1)
        if np.any(le & lt):
            mask[i] = False
    return mask if n else np.zeros(0, dtype=bool)


@dataclass(frozen=True)
class Generation:
    """Progress after one NSGA-II generation.

    Attributes
    ----------
    index : int
        Generation number (1 = the initial sample).
    evaluations : int
        Designs proposed so far (duplicates and cache hits included).
    front_size : int
        Non-dominated feasible designs in the archive so far.
    computed, cached : int
        Simulations run now and taken from the cache in this generation.
    """

    index: int
    evaluations: int
    front_size: int
    computed: int = 0
    cached: int = 0


@dataclass(frozen=True)
class SearchResult:
    """Every evaluation of :func:`nsga2_search` (the archive) and its front.

    Attributes
    ----------
    X : ndarray, shape (n, n_var)
        Evaluated points (as evaluated, i.e. rounded).
    F : ndarray, shape (n, n_obj)
        Objectives to minimise (NaN for failed points).
    feasible : ndarray of bool, shape (n,)
    generation : ndarray of int, shape (n,)
        Generation that proposed each point.
    front : ndarray of bool, shape (n,)
        Non-dominated feasible points (a point evaluated twice appears twice).
    progress : tuple of Generation
    """

    X: np.ndarray
    F: np.ndarray
    feasible: np.ndarray
    generation: np.ndarray
    front: np.ndarray
    progress: tuple[Generation, ...]


def nsga2_search(evaluate: Callable[[np.ndarray, int], tuple[np.ndarray, dict]], lower, upper, *, n_obj: int,
                 budget: int, pop_size: int, seed: int,
                 round_x: Callable[[np.ndarray], np.ndarray] | None = None,
                 on_generation: Callable[[Generation], None] | None = None) -> SearchResult:
    """NSGA-II (pymoo) over a box with an external, batch-wise evaluator.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X, generation) -> (F, info)``: ``X`` (n, n_var) points, ``F`` (n, n_obj)
        objectives to minimise, NaN rows for points that could not be evaluated (they are
        infeasible to NSGA-II); ``info`` may hold ``computed`` and ``cached`` counts.
    lower, upper : array_like, shape (n_var,)
        Box bounds.
    n_obj : int
    budget : int
        Evaluations in all: an initial Latin-hypercube sample of ``pop_size`` and then
        generations of ``pop_size`` offspring; the last generation is cut to fit.
    pop_size : int
        Population size (>= 4).
    seed : int
        Seed of NSGA-II's random generator: equal seeds and equal objective values give the
        same proposals, bit for bit.
    round_x : callable, optional
        Maps proposals to the points actually evaluated (e.g. rounding); the algorithm is
        told the mapped points.
    on_generation : callable, optional
        Called with a :class:`Generation` after each batch.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.operators.sampling.lhs import LHS
    from pymoo.problems.static import StaticProblem

    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if pop_size < 4:
        raise ParameterError(f"population size {pop_size}: must be >= 4")
    if budget < pop_size:
        raise ParameterError(f"budget {budget}: must be at least the population size {pop_size}")
    problem = Problem(n_var=len(lower), n_obj=n_obj, n_ieq_constr=1, xl=lower, xu=upper)
    algorithm = NSGA2(pop_size=pop_size, sampling=LHS(), eliminate_duplicates=True)
    algorithm.setup(problem, termination=("n_gen", 10 ** 9), seed=int(seed), verbose=False)
    xs, fs, gens, progress = [], [], [], []
    n_done = 0
    gen = 0
    while n_done < budget:
        remaining = budget - n_done
        # NSGA-II's first ask is the initial sample (pop_size points); later ones the offspring
        if gen > 0:
            algorithm.n_offsprings = min(pop_size, remaining)
        pop = algorithm.ask()
        if pop is None or len(pop) == 0:
            break
        if len(pop) > remaining:            # the initial sample when budget is not a multiple
            pop = pop[:remaining]
        X = pop.get("X")
        if round_x is not None:
            X = round_x(X)
            pop.set("X", X)
        gen += 1
        F, info = evaluate(X, gen)
        F = np.asarray(F, dtype=float).reshape(len(X), n_obj)
        bad = ~np.isfinite(F).all(axis=1)
        # failed runs: infeasible (constraint violated), objectives replaced by a finite value
        # so that pymoo's sorting stays defined; feasibility is compared first anyway
        G = np.where(bad, 1.0, -1.0)
        viol = info.get("violation")
        if viol is not None:
            # a design outside an optional constraint (e.g. the swing amplitude): infeasible, by how much
            viol = np.asarray(viol, dtype=float)
            G = np.where(bad & np.isfinite(viol) & (viol > 0), viol, G)
        G = G[:, None]
        Fs = np.where(bad[:, None], 1e12, F)
        Evaluator().eval(StaticProblem(problem, F=Fs, G=G), pop)
        algorithm.tell(infills=pop)
        xs.append(X)
        fs.append(F)
        gens.append(np.full(len(X), gen))
        n_done += len(X)
        allF = np.concatenate(fs)
        # identical objective rows are one design evaluated twice: count them once
        g = Generation(index=gen, evaluations=n_done, front_size=len(np.unique(allF[pareto_mask(allF)], axis=0)),
                       computed=int(info.get("computed", 0)), cached=int(info.get("cached", 0)))
        progress.append(g)
        if on_generation is not None:
            on_generation(g)
    X = np.concatenate(xs) if xs else np.zeros((0, len(lower)))
    F = np.concatenate(fs) if fs else np.zeros((0, n_obj))
    return SearchResult(X=X, F=F, feasible=np.isfinite(F).all(axis=1),
                        generation=np.concatenate(gens) if gens else np.zeros(0, int),
                        front=pareto_mask(F), progress=tuple(progress))
