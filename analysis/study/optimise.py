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
through the project's run cache). Each proposed design is a :class:`~.sweep.Task` hashed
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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from pistones.models.params import ParameterError, Params

from pistones.analysis.metrics.improvements import ET, NOI, SEVERITY, group_improvement
from pistones.analysis.study.cost import record_cycles
from pistones.analysis.provenance import code_version
from pistones.analysis.study.cache import Task, needs_run, pressure_id, read_run, task_inputs, task_key, write_run
from pistones.analysis.study.executor import run_task, run_tasks

#: objective names, in the order of the objective vector (the default search)
OBJECTIVES = ("severity", "noi", "et", "power_loss")
#: the noise at the liner (docs/nvh.md), objectives a search may add (``pistones optimise --objective``):
#: the improvement of a_liner's RMS and of the slap kinetic energy (%)
NVH_OBJECTIVES = ("nvh", "slap")
#: +1: larger is better (an improvement, %); -1: smaller is better (the power-loss increase, %)
SENSE = {"severity": 1, "noi": 1, "et": 1, "power_loss": -1, "nvh": 1, "slap": 1}
#: criteria (run metrics) behind each objective
OBJECTIVE_MEMBERS = {"severity": SEVERITY, "noi": NOI, "et": ET, "power_loss": ("power_loss_mean",),
                     "nvh": ("a_liner_rms",), "slap": ("slap_energy",)}
LABELS = {"severity": "mean severity improvement (%)", "noi": "mean NoI improvement (%)",
          "et": "mean ET improvement (%)", "power_loss": "power-loss increase (%)",
          "nvh": "liner acceleration RMS improvement (%)", "slap": "slap kinetic energy improvement (%)"}
#: the hardware cost each evaluation records (docs/nvh.md s.4): metric, how it is reduced over the cycles
HARDWARE = (("pivot_force_peak", "max"), ("pivot_force_mean", "mean"), ("swing_envelope", "max"),
            ("rod_force_peak_change", "mean"))
#: impact objectives, each plotted against the power-loss increase
IMPACT = ("severity", "noi", "et")


# --------------------------------------------------------------------------- the design space

@dataclass(frozen=True)
class Variable:
    """One design variable.

    Attributes
    ----------
    key : str
        Parameter key it sets (``"nes.mass_ratio"``, ``"nes.k_t"``, ``"nes.c_t"``, ``"nes.length"``).
    name : str
        Short name (column of ``pareto.csv``).
    lower, upper : float
        Bounds (the parameter's unit); ``lower == upper`` fixes the variable.
    decimals : int
        Proposals are rounded to this many decimals (the resolution of the search).
    """

    key: str
    name: str
    lower: float
    upper: float
    decimals: int

    def __post_init__(self):
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ParameterError(f"{self.name} range {self.lower}:{self.upper}: values must be finite")
        if self.upper < self.lower:
            raise ParameterError(f"{self.name} range {self.lower}:{self.upper}: upper bound below lower bound")

    @property
    def fixed(self) -> bool:
        """Whether the variable is fixed (``lower == upper``): set on every design, not searched."""
        return self.lower == self.upper


#: default rounding of each variable: 0.001 %, 0.001 Nm/rad^3, 1e-6 Nms/rad, 0.01 mm
DECIMALS = {"nes.mass_ratio": 3, "nes.k_t": 3, "nes.c_t": 6, "nes.length": 5}
NAMES = {"nes.mass_ratio": "epsilon", "nes.k_t": "k_t", "nes.c_t": "c_t", "nes.length": "length"}
UNITS = {"epsilon": "%", "k_t": "Nm/rad^3", "c_t": "Nms/rad", "length": "m"}


def pendulum_room(params: Params, max_swing_deg: float = 90.0) -> float:
    """Longest pendulum that stays inside the bore while swinging up to ``max_swing_deg`` (m).

    The bob swings on a circle of radius ``L_t`` about the pin; its lateral distance from
    the cylinder axis is ``|e_p - L_t sin(gamma)| <= c + L_t sin(gamma_max)``, which must stay
    below the bore radius ``B/2``: ``L_t <= (B/2 - c) / sin(gamma_max)``. For
    ``gamma_max = 90 deg`` (any swing) this is the bore radius less the clearance, 47.98 mm
    with the default set; the paper's 50 mm needs swings below 73.6 deg. The bob is a point
    mass (docs/model.md s.4), so its size is not subtracted.

    Parameters
    ----------
    params : Params
        Uses ``engine.bore`` (m) and ``contact.clearance`` (m).
    max_swing_deg : float
        Largest pendulum angle ``|gamma|`` the design must accommodate (deg, in (0, 90]).
    """
    if not 0.0 < max_swing_deg <= 90.0:
        raise ParameterError(f"max swing {max_swing_deg!r} deg: must lie in (0, 90]")
    return (0.5 * params.engine.bore - params.contact.clearance) / math.sin(math.radians(max_swing_deg))


@dataclass(frozen=True)
class SearchSpace:
    """The design variables; fixed ones (``lower == upper``) are set but not searched."""

    variables: tuple[Variable, ...]

    @property
    def free(self) -> tuple[Variable, ...]:
        """The searched variables (not fixed), in search-vector order."""
        return tuple(v for v in self.variables if not v.fixed)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the free variables, shape (n_free,), in their units (%, Nm/rad^3, Nms/rad, m)."""
        return np.array([v.lower for v in self.free], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the free variables, shape (n_free,), in their units."""
        return np.array([v.upper for v in self.free], dtype=float)

    def round(self, x: np.ndarray) -> np.ndarray:
        """Round search vectors (n, n_free) to each variable's resolution, within the bounds."""
        x = np.array(x, dtype=float, ndmin=2)
        out = np.empty_like(x)
        for j, v in enumerate(self.free):
            out[:, j] = np.clip(np.round(x[:, j], v.decimals), v.lower, v.upper) + 0.0
        return out

    def values(self, x: Sequence[float]) -> dict[str, float]:
        """``{parameter key: value}`` of one search vector (fixed variables included)."""
        it = iter(x)
        return {v.key: float(v.lower) if v.fixed else float(next(it)) for v in self.variables}


def design_space(params: Params, *, mass_ratio=(5.0, 20.0), k_t=(10.0, 110.0), c_t=(0.0, 0.04),
                 length=None, max_swing_deg: float = 90.0) -> SearchSpace:
    """The NES design space of the search (defaults: the paper's grid ranges).

    Parameters
    ----------
    params : Params
        Base set; without ``length`` the pendulum length stays ``nes.length``.
    mass_ratio, k_t, c_t : (float, float)
        Bounds in %, Nm/rad^3, Nms/rad (equal bounds fix the variable).
    length : (float, float), optional
        Bounds of ``L_t`` (m); the upper one must respect :func:`pendulum_room`.
    max_swing_deg : float
        Swing the pendulum must have room for (deg), see :func:`pendulum_room`.
    """
    rng = {"nes.mass_ratio": mass_ratio, "nes.k_t": k_t, "nes.c_t": c_t}
    if mass_ratio[0] <= 0:
        raise ParameterError(f"mass ratio range {mass_ratio[0]}:{mass_ratio[1]}: must be > 0")
    for opt, name, (lo, hi) in (("--kt-range", "k_t", k_t), ("--ct-range", "c_t", c_t)):
        if lo < 0:                                    # the option and the value, not a generic complaint
            raise ParameterError(f"{opt} {lo:g}:{hi:g}: {name} must be >= 0")
    if length is not None:
        room = pendulum_room(params, max_swing_deg)
        if length[0] <= 0:
            raise ParameterError(f"pendulum length range {length[0]}:{length[1]}: must be > 0")
        if length[1] > room + 1e-12:
            raise ParameterError(f"pendulum length {length[1]:g} m does not fit the bore: a pendulum swinging up to "
                                 f"{max_swing_deg:g} deg needs L_t <= (bore/2 - clearance)/sin(swing) = {room:.5f} m")
        rng["nes.length"] = length
    variables = tuple(Variable(k, NAMES[k], float(lo), float(hi), DECIMALS[k]) for k, (lo, hi) in rng.items())
    space = SearchSpace(variables)
    if not space.free:
        raise ParameterError("every design variable is fixed (all ranges are single values): nothing to search")
    return space


# --------------------------------------------------------------------------- Pareto utilities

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


def to_minimise(objectives: dict[str, float], names: Sequence[str] = OBJECTIVES) -> np.ndarray:
    """Objective dict -> vector to minimise (improvements negated)."""
    return np.array([-SENSE[o] * objectives[o] for o in names], dtype=float)


# --------------------------------------------------------------------------- the generic search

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


# --------------------------------------------------------------------------- evaluating designs

@dataclass(frozen=True)
class Evaluation:
    """One evaluated design.

    Attributes
    ----------
    values : dict
        ``{short name: value}`` of the design (epsilon %, k_t Nm/rad^3, c_t Nms/rad, length m).
    key : str
        Its run's cache key (``DIR/runs/<key>.json``).
    status, message : str
        Of the run (``ok``/``failed``).
    objectives : dict
        ``{objective: (mean, low, high)}`` in % (interval at ``confidence``); NaN when failed.
    power_loss_w : float
        The design's mean power loss over the evaluated cycles (W).
    generation : int
        Generation that proposed it (0 for reference designs).
    gamma_amplitude : float
        Its swing amplitude: the largest ``max |gamma|`` over the evaluated cycles (rad; NaN
        when the run does not record it).
    swing_limit : float or None
        The optional swing constraint (rad): a design above it (or without a recorded swing)
        is infeasible, kept in the archive but never on the front.
    """

    values: dict
    key: str
    status: str
    message: str
    objectives: dict
    power_loss_w: float
    generation: int = 0
    gamma_amplitude: float = math.nan
    swing_limit: float | None = None
    #: the objectives of the search, in the order of :attr:`vector`
    names: tuple = OBJECTIVES
    #: the hardware cost (:data:`HARDWARE`: N, N, m, N; NaN where the run does not record it)
    hardware: dict = field(default_factory=dict)

    @property
    def within_swing(self) -> bool:
        """No swing constraint, or a recorded swing amplitude within it."""
        return self.swing_limit is None or (math.isfinite(self.gamma_amplitude)
                                            and self.gamma_amplitude <= self.swing_limit)

    @property
    def violation(self) -> float:
        """How far (rad) the swing exceeds the constraint (0 within it; 1 when not recorded)."""
        if self.within_swing:
            return 0.0
        return self.gamma_amplitude - self.swing_limit if math.isfinite(self.gamma_amplitude) else 1.0

    @property
    def ok(self) -> bool:
        """Whether the run succeeded and every objective is finite."""
        return self.status == "ok" and all(math.isfinite(self.objectives[o][0]) for o in self.names)

    @property
    def vector(self) -> np.ndarray:
        """Objectives to minimise (NaN when not ok or outside the swing constraint)."""
        if not self.ok or not self.within_swing:
            return np.full(len(self.names), np.nan)
        return to_minimise({o: self.objectives[o][0] for o in self.names}, self.names)


class DesignEvaluator:
    """Evaluates lists of designs through the sweep's cached task runner.

    Parameters
    ----------
    params : Params
        Base set (engine speed, cycles, evaluated cycles, tolerances, default NES).
    out_dir : path
        Holds ``runs/`` (the cache, shared with ``pistones sweep``).
    pressure : PressureTable, optional
        Measured pressure trace (default: the Wiebe model).
    workers, scheduler : see :func:`.sweep.run_sweep`
    runner : callable
        ``Task -> record`` (:func:`.sweep.run_task`; tests substitute stand-ins).
    confidence : float
        Level of the objective intervals.
    max_gamma_amplitude : float, optional
        Swing constraint (rad): designs whose recorded ``gamma_amplitude`` exceeds it are infeasible.
    """

    def __init__(self, params: Params, out_dir: str | Path, *, pressure=None, workers: int | None = 1,
                 scheduler: str | None = None, runner: Callable[[Task], dict] = run_task,
                 confidence: float = 0.95, max_gamma_amplitude: float | None = None,
                 objectives: Sequence[str] = OBJECTIVES):
        self.max_gamma_amplitude = max_gamma_amplitude
        self.names = tuple(objectives)
        self.params = params
        self.out_dir = Path(out_dir)
        self.pressure = pressure
        self.workers = workers
        self.scheduler = scheduler
        self.runner = runner
        self.confidence = confidence
        self._code = code_version("ode")
        self._pid = pressure_id(pressure)
        (self.out_dir / "runs").mkdir(parents=True, exist_ok=True)
        self.n_computed = 0
        self.n_cached = 0
        self.baseline = self._task(params, False, None)
        self._base_rec = None

    def _task(self, params: Params, nes: bool, values: dict | None) -> tuple[Task, dict]:
        inp = task_inputs(params, nes=nes, backend="ode", code=self._code, pressure=self._pid, model_sha=None)
        design = None if values is None else (params.nes.mass_ratio, params.nes.k_t, params.nes.c_t)
        return Task(key=task_key(inp), params=params, nes=nes, design=design, pressure=self.pressure), inp

    def _run(self, tasks: list[tuple[Task, dict]]) -> tuple[int, int]:
        """Run the tasks missing from the cache; returns (computed, cached) counts."""
        unique = {}
        for t, inp in tasks:
            unique.setdefault(t.key, (t, inp))
        todo = [(t, inp) for t, inp in unique.values() if needs_run(self.out_dir, t)]
        inputs = {t.key: inp for t, inp in todo}

        def done(task: Task, rec: dict) -> None:
            write_run(self.out_dir, task, inputs[task.key], rec)

        run_tasks([t for t, _ in todo], self.runner, done, workers=self.workers, scheduler=self.scheduler,
                  progress=False)
        self.n_computed += len(todo)
        self.n_cached += len(unique) - len(todo)
        return len(todo), len(unique) - len(todo)

    def baseline_record(self) -> dict:
        """The 2-DOF baseline's stored result (run if missing)."""
        if self._base_rec is None:
            self._run([self.baseline])
            doc = read_run(self.out_dir, self.baseline[0].key)
            rec = doc["result"]
            if rec["status"] != "ok":
                raise ParameterError(f"the 2-DOF baseline run failed ({rec['message']}); nothing to compare with")
            self._base_rec = rec
        return self._base_rec

    def evaluate(self, designs: Sequence[dict[str, float]], generation: int = 0) -> tuple[list[Evaluation], dict]:
        """Evaluate designs ``{parameter key: value}`` (e.g. ``{"nes.k_t": 50.0, ...}``).

        Returns
        -------
        evaluations : list of Evaluation
            In the order of ``designs``.
        info : dict
            ``computed`` and ``cached`` simulations of this call.
        """
        base = self.baseline_record()
        tasks = [self._task(self.params.with_values(d, source="optimise"), True, d) for d in designs]
        computed, cached = self._run(tasks)
        out = []
        for (task, _), d in zip(tasks, designs):
            doc = read_run(self.out_dir, task.key)
            rec = doc["result"] if doc is not None else {"status": "failed", "message": "not run", "metrics": {}}
            names = {NAMES[k]: float(v) for k, v in d.items()}
            full = {"epsilon": task.params.nes.mass_ratio, "k_t": task.params.nes.k_t, "c_t": task.params.nes.c_t,
                    "length": task.params.nes.length}
            full.update(names)
            obj, pl = objectives(base, rec, confidence=self.confidence)
            sw = _cycles_array(rec, ("gamma_amplitude",)) if rec.get("status") == "ok" else np.array([np.nan])
            hw = {}
            for m, how in HARDWARE:
                v = _cycles_array(rec, (m,))[:, 0] if rec.get("status") == "ok" else np.array([np.nan])
                hw[m] = float(getattr(np, how)(v)) if v.size and np.isfinite(v).all() else math.nan
            out.append(Evaluation(values=full, key=task.key, status=rec["status"], message=str(rec["message"]),
                                  objectives=obj, power_loss_w=pl, generation=generation,
                                  gamma_amplitude=float(np.max(sw)) if np.isfinite(sw).all() else math.nan,
                                  swing_limit=self.max_gamma_amplitude, names=self.names, hardware=hw))
        return out, {"computed": computed, "cached": cached}


# (cycles, members) array of a run record's metrics, NaN where missing: the one helper of the cost module
_cycles_array = record_cycles


def objectives(base_rec: dict, rec: dict, *, confidence: float = 0.95) -> tuple[dict, float]:
    """The objectives of a design's run record against the baseline's (the default four and the noise ones).

    Returns
    -------
    objectives : dict
        ``{name: (mean, low, high)}`` (%); the power-loss entry is the *increase*
        (``-I_bar``), its interval flipped accordingly. NaN when the run failed.
    power_loss_w : float
        Mean power loss of the design over its evaluated cycles (W).
    """
    nan3 = (math.nan, math.nan, math.nan)
    every = OBJECTIVES + NVH_OBJECTIVES
    if rec.get("status") != "ok":
        return {o: nan3 for o in every}, math.nan
    out = {}
    for o in every:
        mem = OBJECTIVE_MEMBERS[o]
        st = group_improvement(_cycles_array(base_rec, mem), _cycles_array(rec, mem), confidence=confidence)
        mean, low, high = float(st.mean), float(st.low), float(st.high)
        out[o] = (mean, low, high) if SENSE[o] > 0 else (-mean + 0.0, -high + 0.0, -low + 0.0)
    pl = _cycles_array(rec, ("power_loss_mean",))
    return out, float(np.mean(pl)) if np.isfinite(pl).all() else math.nan


# --------------------------------------------------------------------------- the search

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
