"""The objectives of a design and their evaluation through the run cache (docs/optimise.md s.1, s.4).

Each design's objectives (severity, NoI, ET improvements and the power-loss increase, and
the noise ones) are multi-cycle improvements against the 2-DOF baseline
(:func:`objectives`); :class:`DesignEvaluator` runs the designs as sweep tasks, cached in
``DIR/runs/`` and shared with ``pistones sweep``, and returns one :class:`Evaluation` each.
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
from pistones.analysis.study.design_space import NAMES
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


def to_minimise(objectives: dict[str, float], names: Sequence[str] = OBJECTIVES) -> np.ndarray:
    """Objective dict -> vector to minimise (improvements negated)."""
    return np.array([-SENSE[o] * objectives[o] for o in names], dtype=float)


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
        ``Task -> record`` (:func:`.executor.run_task`; tests substitute stand-ins).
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
