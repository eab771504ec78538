"""Multi-objective NES design search: the Pareto front of impact reduction against power-loss increase.

The paper picks one design per mass ratio from a coarse grid with a priority rule and looks
at the friction penalty afterwards. Here the trade-off itself is searched for, over the
continuous design space ``epsilon`` (mass ratio, %), ``k_t`` (Nm/rad^3), ``c_t`` (Nms/rad) and
optionally the pendulum length ``L_t`` (m), with four objectives per design, each over the
last ``run.stat_cycles`` cycles of the run (cycle means, so the cycle-to-cycle scatter of
this non-periodic response does not steer the search; :mod:`.improvements`)::

    severity  = I_bar(four peak accelerations)        maximise (%)
    noi       = I_bar(NoI top, NoI bottom)             maximise (%)
    et        = I_bar(ET_TS, ET_ATS)                   maximise (%)
    power_loss = 100 (mean P_L,3dof / mean P_L,2dof - 1) minimise (%, the increase)

``I_bar`` is :func:`.improvements.group_improvement`'s multi-cycle improvement against the
2-DOF baseline; the power-loss increase is minus the same estimator on ``power_loss_mean``.

Optimiser: NSGA-II of pymoo (maintained, installed, deterministic from a seed through its
own ``numpy.random.Generator``, with an ask/tell interface so that every evaluation goes
through the project's run cache). Each proposed design is a :class:`~.cache.Task` hashed
on all its inputs and stored as ``DIR/runs/<hash>.json`` by the sweep's own cache
functions, and run on the sweep's local process pool or a dask.distributed scheduler. A
design coincides with a sweep run when its values do (e.g. the baseline, or a grid
point), so the two commands can share a cache directory.

Resumption is a deterministic replay: NSGA-II's proposals depend only on the seed and
the objective values of earlier proposals; the objective values come bit for bit from the
cache (JSON stores float64 exactly), so rerunning an interrupted search with the same
settings re-proposes the same designs, which are cache hits until the point of
interruption. No algorithm state is pickled.

Proposed designs are rounded to :attr:`Variable.resolution` before they are evaluated (and
the rounded values are handed back to the algorithm), so cache keys and tables show the
decimals a designer would use.

The front is kept over *all* evaluated designs (an archive), not only NSGA-II's last
population.

The pieces: the design space (:mod:`.design_space`), the Pareto utilities and the generic
NSGA-II driver (:mod:`.pareto`), the objectives and their evaluation through the run cache
(:mod:`.evaluation`); this module runs the search and compares the front with reference designs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from pistones.models.params import ParameterError, Params

from pistones.analysis.study.cache import Task, pressure_id
from pistones.analysis.study.design_space import SearchSpace
from pistones.analysis.study.evaluation import OBJECTIVES, SENSE, DesignEvaluator, Evaluation, _cycles_array
from pistones.analysis.study.executor import run_task
from pistones.analysis.study.pareto import Generation, dominates, nsga2_search


@dataclass(frozen=True)
class Reference:
    """A design marked on the plots and compared with the front (a paper or grid optimum).

    Attributes
    ----------
    label : str
        e.g. ``"paper 12.5 %"``, ``"grid 12.5 %"``.
    kind : str
        ``"paper"`` or ``"grid"``.
    evaluation : Evaluation
    dominated_by : tuple of int
        Indices (into :attr:`OptimiseResult.evaluations`) of front designs that dominate it.
    dominated_by_lighter : tuple of int
        Those of them with a mass ratio no larger than the reference's.
    """

    label: str
    kind: str
    evaluation: Evaluation
    dominated_by: tuple[int, ...] = ()
    dominated_by_lighter: tuple[int, ...] = ()


@dataclass(frozen=True)
class OptimiseResult:
    """Outcome of :func:`run_optimise`.

    Attributes
    ----------
    evaluations : tuple of Evaluation
        Every proposed design in proposal order (the archive).
    front : ndarray of int
        Indices of the non-dominated feasible designs, sorted by power-loss increase.
    progress : tuple of Generation
    references : tuple of Reference
    space : SearchSpace
    settings : dict
        Budget, population size, seed, rpm, cycles, evaluated cycles, code version, baseline.
    n_simulations : int
        Distinct design runs of the search (cache hits of earlier invocations included).
    n_computed, n_cached : int
        Simulations run by this invocation / taken from the cache (baseline and references included).
    """

    evaluations: tuple[Evaluation, ...]
    front: np.ndarray
    progress: tuple[Generation, ...]
    references: tuple[Reference, ...]
    space: SearchSpace
    settings: dict = field(repr=False)
    n_simulations: int = 0
    n_computed: int = 0
    n_cached: int = 0

    def front_evaluations(self) -> list[Evaluation]:
        """The evaluations on the Pareto front, in the order of :attr:`front`."""
        return [self.evaluations[i] for i in self.front]


def reference_designs(params: Params, selection: dict | None = None, *, paper: bool = True,
                      bases: Sequence[str] = ("mean",)) -> list[tuple[str, str, dict]]:
    """Designs to mark: the paper's Table 1 optima and the grid optima of a ``selection.json``.

    Parameters
    ----------
    params : Params
        Unused but for symmetry with the search (the designs use its other NES values).
    selection : dict, optional
        A ``pistones select`` ``selection.json`` (schema ``pistones.selection/1``).
    paper : bool
        Include the paper's Table 1 designs (docs/model.md s.10).
    bases : sequence of ``"mean"``/``"last"``
        Which grid optimum of each mass ratio: the multi-cycle one and/or the paper's
        last-cycle one (a design both bases pick is listed once).

    Returns
    -------
    list of (label, kind, {parameter key: value})
    """
    from pistones.analysis.study.paper import TABLE1

    field_of = {"mean": "optimum_multicycle", "last": "optimum"}
    out = []
    if paper:
        for eps, d in TABLE1.items():
            if d is not None:
                out.append((f"paper {eps:g} %", "paper", {"nes.mass_ratio": eps, "nes.k_t": d[0], "nes.c_t": d[1]}))
    if selection is not None:
        for rec in selection.get("mass_ratios", []):
            picked: dict[tuple, list[str]] = {}
            for b in bases:
                o = rec.get(field_of[b]) or {}
                if not o.get("na", True):
                    picked.setdefault((float(o["k_t"]), float(o["c_t"])), []).append(b)
            for (kt, ct), bs in picked.items():
                tag = "" if len(bases) == 1 else f" ({' = '.join(bs)})"
                out.append((f"grid {rec['epsilon']:g} %{tag}", "grid",
                            {"nes.mass_ratio": float(rec["epsilon"]), "nes.k_t": kt, "nes.c_t": ct}))
    return out


def run_optimise(params: Params, space: SearchSpace, out_dir: str | Path, *, budget: int = 200, pop_size: int = 20,
                 seed: int = 1, pressure=None, workers: int | None = 1, scheduler: str | None = None,
                 runner: Callable[[Task], dict] = run_task, references: Sequence[tuple[str, str, dict]] = (),
                 confidence: float = 0.95, max_gamma_amplitude_deg: float | None = None,
                 on_generation: Callable[[Generation], None] | None = None,
                 objectives: Sequence[str] = OBJECTIVES) -> OptimiseResult:
    """Run (or resume by replay) the NSGA-II design search into ``out_dir``.

    Parameters
    ----------
    params : Params
        Base set: ``run.cycles``, ``run.stat_cycles`` (the cycles the objectives average),
        engine speed, tolerances; the NES values not searched.
    space : SearchSpace
        :func:`design_space`.
    out_dir : path
        Run cache (``runs/``); the command writes its tables and figures there too.
    budget, pop_size, seed : see :func:`nsga2_search`
    pressure, workers, scheduler, runner, confidence : see :class:`DesignEvaluator`
    references : sequence of (label, kind, design)
        Designs to evaluate besides the search (not counted in the budget), e.g.
        :func:`reference_designs`; each is compared with the front.
    max_gamma_amplitude_deg : float, optional
        Swing constraint: designs whose swing amplitude (``gamma_amplitude``, the largest over
        the evaluated cycles) exceeds this many degrees are infeasible (not the bore-room
        limit of :func:`design_space`'s ``max_swing_deg``, which bounds ``L_t``).
    on_generation : callable, optional
        Progress callback.
    objectives : sequence of str
        The objectives searched (:data:`OBJECTIVES` by default; add :data:`NVH_OBJECTIVES` to
        search on the noise at the liner too). Every evaluation records all of them anyway.
    """
    bad = [o for o in objectives if o not in SENSE]
    if bad or not objectives:
        raise ParameterError(f"objective {bad[0] if bad else ''!r}: use some of {', '.join(SENSE)}")
    limit = None if max_gamma_amplitude_deg is None else math.radians(max_gamma_amplitude_deg)
    ev = DesignEvaluator(params, out_dir, pressure=pressure, workers=workers, scheduler=scheduler, runner=runner,
                         confidence=confidence, max_gamma_amplitude=limit, objectives=objectives)
    ev.baseline_record()
    archive: list[Evaluation] = []

    def evaluate(X: np.ndarray, gen: int):
        evals, info = ev.evaluate([space.values(x) for x in X], generation=gen)
        archive.extend(evals)
        if limit is not None:
            info = dict(info, violation=np.array([e.violation for e in evals]))
        return np.array([e.vector for e in evals]), info

    res = nsga2_search(evaluate, space.lower, space.upper, n_obj=len(ev.names), budget=budget, pop_size=pop_size,
                       seed=seed, round_x=space.round, on_generation=on_generation)
    # a design proposed twice (NSGA-II re-proposal or a rounding collision) is one run: keep
    # its first occurrence on the front
    first: dict[str, int] = {}
    for i, e in enumerate(archive):
        first.setdefault(e.key, i)
    front = np.array([i for i in np.nonzero(res.front)[0] if first[archive[i].key] == i], dtype=int)
    pl = np.array([archive[i].objectives["power_loss"][0] for i in front])
    # sort by power-loss increase, then by the design values (a total, deterministic order)
    order = sorted(range(len(front)), key=lambda j: (pl[j], tuple(archive[front[j]].values[n] for n in
                                                                   ("epsilon", "k_t", "c_t", "length"))))
    front = front[order] if len(front) else front.astype(int)
    refs = []
    if references:
        ref_evals, _ = ev.evaluate([d for _, _, d in references], generation=0)
        for (label, kind, _), e in zip(references, ref_evals):
            dom = tuple(int(i) for i in front if e.ok and dominates(archive[i].vector, e.vector))
            lighter = tuple(i for i in dom if archive[i].values["epsilon"] <= e.values["epsilon"] + 1e-12)
            refs.append(Reference(label, kind, e, dom, lighter))
    settings = {"budget": int(budget), "pop_size": int(pop_size), "seed": int(seed), "rpm": float(params.engine.rpm),
                "cycles": int(params.run.cycles), "eval_cycles": int(params.run.stat_cycles),
                "rtol": float(params.solver.rtol), "atol": float(params.solver.atol),
                "confidence": float(confidence), "pressure": pressure_id(pressure), "code_version": ev._code,
                "objectives": list(ev.names),
                "max_gamma_amplitude_deg": None if max_gamma_amplitude_deg is None else float(max_gamma_amplitude_deg),
                "n_outside_swing": sum(e.ok and not e.within_swing for e in archive),
                "baseline_key": ev.baseline[0].key, "parameter_set": params.name,
                "baseline_power_loss_w": float(np.mean(_cycles_array(ev.baseline_record(), ("power_loss_mean",)))),
                "algorithm": "NSGA-II (pymoo), LHS initial sample, SBX eta 15 p 0.9, PM eta 20"}
    return OptimiseResult(evaluations=tuple(archive), front=front, progress=res.progress, references=tuple(refs),
                          space=space, settings=settings, n_simulations=len({e.key for e in archive}),
                          n_computed=ev.n_computed, n_cached=ev.n_cached)
