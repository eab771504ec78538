"""The NES design sweep: one 2-DOF baseline and a grid of 3-DOF designs (docs/model.md s.5).

Every run (the baseline and each design) is a :class:`Task` identified by a hash of its
complete inputs -- the full flat parameter set, the model (2-DOF or 3-DOF), backend,
tolerances, cycles, engine speed, the pressure-trace content, the model script of the
Exudyn backend and the code version (a hash of the physics sources plus the package
version). A finished run is stored as ``DIR/runs/<hash>.json``, written atomically (temp
file in the same directory, then ``os.replace``), so

- a rerun, or a sweep resumed after it was killed, computes only the missing runs;
- a changed input gives a new hash and is recomputed (old files stay, unused);
- a failed run is stored with ``status = "failed"`` and its reason, and the sweep goes on
  (``retry_failed=True`` runs failed tasks again).

A run stores its per-cycle metrics over the evaluated cycles only (``run.stat_cycles``
of them, the last cycles of the run), never its history, so the whole paper grid takes a
few MB. Histories (last three cycles) are written to ``DIR/histories/<hash>.nc`` only for
the designs named in ``keep_history`` (and the baseline), which later figures need.

Execution: local worker processes by default (``fork`` where available; each worker
loads the compiled integrator once), or a dask.distributed cluster given by its scheduler
address; the parent alone writes the cache files, so remote workers need no shared disk.
:func:`gather` collects the runs into an xarray Dataset with dims
``(epsilon, k_t, c_t, cycle)`` (the baseline as ``baseline_<metric>`` over ``cycle``),
sorted and free of timings, so identical inputs give an identical Dataset.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from pistones.models.pressure import PressureTable

from pistones.analysis.interrupt import deferred_interrupts, interrupted, raise_if_interrupted
from pistones.analysis.provenance import CODE_MODULES, code_version, module_sources  # noqa: F401  (re-exported)
from pistones.models.params import ParameterError, Params

#: version of the run-file layout and of the hashed input description
SCHEMA = 1

#: metrics a run stores per evaluated cycle, those its backend provides (``gamma_amplitude``,
#: max |gamma| per cycle in rad: docs/model.md s.11; ``min_film_thickness``, the smallest oil
#: film in m, only a wet run has: docs/lubrication.md s.7). A run record and sweep.nc carry
#: only the metrics present, so a dry sweep's files do not change with the wet entries.
METRICS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom",
           "et_ts", "et_ats", "et_ts_loading", "et_ats_loading", "max_penetration", "power_loss_mean",
           "gamma_amplitude", "spring_torque_max", "damper_torque_max", "min_film_thickness",
           # the noise at the liner and the hardware cost (docs/nvh.md)
           "a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a", "slap_energy",
           "rod_force_peak", "rod_force_peak_change", "pivot_force_peak", "pivot_force_mean", "swing_envelope")

BACKENDS = ("ode", "exudyn")



# --------------------------------------------------------------------------- the grid

def _clean(v: float) -> float:
    """Grid values as the decimal the user means (0.1 + 0.2 -> 0.3), so hashes are stable."""
    return float(round(float(v), 10)) + 0.0


def inclusive_range(start: float, stop: float, step: float) -> tuple[float, ...]:
    """``start, start+step, ..., stop`` with ``stop`` included (within 1e-9 of a step)."""
    if not all(math.isfinite(x) for x in (start, stop, step)):
        raise ParameterError(f"range {start}:{stop}:{step}: values must be finite")
    if step <= 0:
        if start == stop:
            return (_clean(start),)
        raise ParameterError(f"range {start}:{stop}:{step}: STEP must be > 0")
    if stop < start:
        raise ParameterError(f"range {start}:{stop}:{step}: STOP must not be below START")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    from pistones.analysis.guards import check_axis_count

    check_axis_count(n, f"{start}:{stop}:{step}")     # before generating the values
    return tuple(_clean(start + i * step) for i in range(n))


def parse_range(text: str, name: str) -> tuple[float, ...]:
    """Parse ``START:STOP:STEP`` (inclusive) or a single value."""
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise ParameterError(f"--{name} {text!r}: expected START:STOP:STEP numbers") from None
    if len(nums) == 1:
        return (_clean(nums[0]),)
    if len(nums) != 3:
        raise ParameterError(f"--{name} {text!r}: expected START:STOP:STEP")
    try:
        return inclusive_range(*nums)
    except ParameterError as exc:               # name the option the range came from
        raise ParameterError(f"--{name} {exc}") from None


def parse_list(text: str, name: str) -> tuple[float, ...]:
    """Parse ``5,7.5,10`` (or a range ``START:STOP:STEP``)."""
    if ":" in text:
        return parse_range(text, name)
    try:
        vals = tuple(_clean(float(p)) for p in text.split(",") if p.strip())
    except ValueError:
        raise ParameterError(f"--{name} {text!r}: expected comma-separated numbers") from None
    if not vals:
        raise ParameterError(f"--{name} {text!r}: no values")
    return vals


@dataclass(frozen=True)
class Grid:
    """The design grid (sorted, duplicates removed).

    Attributes
    ----------
    epsilon : tuple of float
        Mass ratios (%).
    k_t : tuple of float
        Cubic torsion stiffness (Nm/rad^3).
    c_t : tuple of float
        Torsion damping (Nms/rad).
    """

    epsilon: tuple[float, ...]
    k_t: tuple[float, ...]
    c_t: tuple[float, ...]

    def __post_init__(self):
        for name in ("epsilon", "k_t", "c_t"):
            vals = tuple(sorted({_clean(v) for v in getattr(self, name)}))
            if not vals:
                raise ParameterError(f"grid {name}: no values")
            object.__setattr__(self, name, vals)
        if self.epsilon[0] <= 0:
            raise ParameterError(f"grid epsilon = {self.epsilon[0]!r}: mass ratios must be > 0")
        if self.k_t[0] < 0 or self.c_t[0] < 0:
            raise ParameterError(f"grid k_t = {self.k_t[0]!r}, c_t = {self.c_t[0]!r}: k_t and c_t must be >= 0")

    def check(self, params: Params) -> None:
        """Refuse a grid whose extreme designs ``params`` cannot take (ParameterError), before any run."""
        for e, k, c in ((self.epsilon[0], self.k_t[0], self.c_t[0]), (self.epsilon[-1], self.k_t[-1], self.c_t[-1])):
            params.with_values({"nes.mass_ratio": e, "nes.k_t": k, "nes.c_t": c}, source="grid")

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_epsilon, n_k_t, n_c_t)``."""
        return len(self.epsilon), len(self.k_t), len(self.c_t)

    @property
    def size(self) -> int:
        """Number of designs, the product of :attr:`shape`."""
        return int(np.prod(self.shape))

    def designs(self) -> list[tuple[float, float, float]]:
        """Every design ``(epsilon %, k_t Nm/rad^3, c_t Nms/rad)`` in grid order (epsilon slowest, c_t fastest)."""
        return [(e, k, c) for e in self.epsilon for k in self.k_t for c in self.c_t]


def paper_grid() -> Grid:
    """docs/model.md s.5: k_t 10..110 step 5 (21), c_t 0..0.04 step 0.005 (9), epsilon 5..20 step 2.5 (7)."""
    return Grid(inclusive_range(5, 20, 2.5), inclusive_range(10, 110, 5), inclusive_range(0, 0.04, 0.005))


# --------------------------------------------------------------------------- hashing

def pressure_id(pressure: PressureTable | None) -> str:
    """``"wiebe"`` (derived from the parameters) or a hash of a measured table's content."""
    if pressure is None:
        return "wiebe"
    h = hashlib.sha256()
    h.update(repr((float(pressure.theta0_deg), float(pressure.step_deg))).encode())
    h.update(np.ascontiguousarray(pressure.p, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(pressure.dp, dtype=np.float64).tobytes())
    return "table:" + h.hexdigest()[:16]


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def task_inputs(params: Params, *, nes: bool, backend: str, code: str, pressure: str,
                model_sha: str | None) -> dict[str, Any]:
    """The complete description of a run that its hash is taken over."""
    flat = params.flat()
    if not nes:
        # the 2-DOF model does not read nes.* (m_t = k_t = c_t = 0): the baseline must not
        # be recomputed because the base set's default design changed
        flat = {k: v for k, v in flat.items() if not k.startswith("nes.")}
    return {"schema": SCHEMA, "code": code, "backend": backend, "model_script": model_sha,
            "nes": bool(nes), "pressure": pressure, "evaluate": "stats", "params": flat}


def task_key(inputs: dict[str, Any]) -> str:
    """Cache key of a run: the first 24 hex digits of the SHA-256 of its canonical :func:`task_inputs`."""
    return hashlib.sha256(_canonical(inputs).encode()).hexdigest()[:24]


# --------------------------------------------------------------------------- tasks and running

@dataclass(frozen=True)
class Task:
    """One run of the sweep.

    Attributes
    ----------
    key : str
        Hash of ``inputs``; names the cache file.
    params : Params
        The run's complete parameter set (the design's ``nes.*`` values set).
    nes : bool
        3-DOF design (else the 2-DOF baseline).
    design : tuple (epsilon %, k_t Nm/rad^3, c_t Nms/rad) or None for the baseline
    backend : str
    history : bool
        Keep the last three cycles' history.
    pressure : PressureTable or None
    model : str or None
        Exudyn model script (path) for the ``exudyn`` backend.
    """

    key: str
    params: Params
    nes: bool
    design: tuple[float, float, float] | None
    backend: str = "ode"
    history: bool = False
    pressure: PressureTable | None = field(default=None, repr=False)
    model: str | None = None


def _finite_or_none(v: float):
    return float(v) if math.isfinite(v) else None


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its record (never raises for a failing run).

    Returns
    -------
    dict
        ``status`` (``"ok"``/``"failed"``), ``message``, ``cycles`` (evaluated cycle numbers,
        1-based), ``metrics`` ``{name: [value per evaluated cycle, None for NaN]}``,
        ``solve_s`` and ``stats``; with ``history`` the xarray history under ``"history"``.
    """
    try:
        res = _simulate(task)
    except Exception as exc:  # a run that cannot be computed is data, not a crash
        if _interrupted(exc):
            # Ctrl-C inside compiled code surfaces as a SystemError caused by the
            # KeyboardInterrupt: that is the user stopping the sweep, not a failed design
            raise KeyboardInterrupt from exc
        return {"status": "failed", "message": f"{type(exc).__name__}: {exc}", "cycles": [], "metrics": {},
                "solve_s": None, "stats": {}}
    cm = res.cycle_metrics
    metrics = {m: [_finite_or_none(x) for x in cm[m].values] for m in METRICS if m in cm}
    rec = {"status": "ok" if res.success else "failed", "message": str(res.message),
           "cycles": [int(c) for c in cm["cycle"].values], "metrics": metrics,
           "solve_s": float(res.solve_s), "stats": dict(res.stats)}
    if task.history and res.history is not None:
        rec["history"] = res.history
    return rec


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was caused, directly or along its chain, by a KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _simulate(task: Task):
    from pistones.analysis.backends.simulate import simulate

    return simulate(task.params, backend=task.backend, nes=task.nes, store="last" if task.history else "none",
                    evaluate="stats", pressure=task.pressure, model_script=task.model)


def _init_worker() -> None:
    """Process-pool initialiser: load the compiled integrator once per worker."""
    try:
        from pistones.analysis.backends.ode.run import warm_up

        warm_up()
    except Exception:  # a broken import shows up as a failed task with its reason
        pass


def _pool_worker_init() -> None:
    """Pool-worker initialiser: die with the sweep process, then load the integrator."""
    if sys.platform.startswith("linux"):
        # PR_SET_PDEATHSIG: a killed sweep must not leave workers computing orphaned runs
        try:
            import ctypes
            import signal

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))
        except (OSError, AttributeError):
            pass
    # Ctrl-C reaches the whole process group: the sweep process handles it (and stops the
    # workers), so a worker idle in the pool's queue does not print a KeyboardInterrupt traceback
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _init_worker()


# --------------------------------------------------------------------------- the cache

def _atomic_write_text(path: Path, text: str) -> None:
    from pistones.analysis.io import write_text

    write_text(path, text)


def atomic_write_netcdf(ds, path: Path, **kw) -> None:
    """Write an xarray Dataset as NetCDF (h5netcdf): built in memory, space checked, then
    written via a temp file and ``os.replace`` (:func:`pistones.analysis.io.write_netcdf`)."""
    from pistones.analysis.io import write_netcdf

    write_netcdf(path, ds, **kw)


#: cache files already reported as corrupt by this process (warn once each)
_WARNED: set[str] = set()


def _warn_corrupt(path: Path, why: str) -> None:
    if str(path) not in _WARNED:
        _WARNED.add(str(path))
        print(f"pistones: warning: ignoring corrupt cache file {str(path)!r} ({why}); the run is recomputed",
              file=sys.stderr, flush=True)


def _run_doc_problem(doc: Any, key: str) -> str | None:
    """Why a parsed run file is unusable (None if it is a well-formed record of ``key``)."""
    if not isinstance(doc, dict):
        return f"a JSON {type(doc).__name__}, not a run record"
    if doc.get("key") != key:
        return "its key does not match its file name"
    r = doc.get("result")
    if not isinstance(r, dict) or r.get("status") not in ("ok", "failed"):
        return "no result with status ok/failed"
    if not isinstance(r.get("cycles"), list) or not isinstance(r.get("metrics"), dict):
        return "result lacks cycles/metrics"
    n = len(r["cycles"])
    for m, vals in r["metrics"].items():
        if not isinstance(vals, list) or len(vals) != n or not all(v is None or isinstance(v, (int, float))
                                                                   for v in vals):
            return f"metric {m!r} is not a list of {n} numbers"
    if not isinstance(r.get("message", ""), str):
        return "message is not a string"
    return None


def _folder_in_the_way(path: Path) -> bool:
    """A folder where a cache file belongs (``runs/KEY.json`` made a folder): cleared so the run can be stored.

    An empty one is removed; one with content is moved aside to ``NAME.moved-aside-PID`` in
    the same cache folder, named in a warning. Either way the run is recomputed and stored
    (a folder there used to block every resume: the rename onto it failed each time).
    """
    if not path.is_dir() or path.is_symlink():
        return False
    try:
        os.rmdir(path)
        what = "removed it (it was empty)"
    except OSError:
        aside = path.with_name(f"{path.name}.moved-aside-{os.getpid()}")
        try:
            os.rename(path, aside)
        except OSError as exc:
            from pistones.analysis.guards import WriteFault

            raise WriteFault(f"cache file {str(path)!r} is a folder and cannot be moved aside "
                             f"({exc.strerror}); remove it and rerun") from None
        what = f"moved it aside to {aside.name!r}"
    print(f"pistones: warning: cache file {str(path)!r} was a folder; {what}; the run is recomputed",
          file=sys.stderr, flush=True)
    return True


def read_run(out_dir: Path, key: str) -> dict[str, Any] | None:
    """The stored record of a run, or None if absent or unreadable (then it is recomputed).

    A file that exists but is not a well-formed record (truncated, empty, garbage, valid
    JSON of the wrong shape) is reported once on stderr, naming it, and treated as missing.
    """
    path = Path(out_dir) / "runs" / f"{key}.json"
    if _folder_in_the_way(path):
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        _warn_corrupt(path, f"unreadable: {exc}")
        return None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        _warn_corrupt(path, f"not JSON: {exc}")
        return None
    why = _run_doc_problem(doc, key)
    if why is not None:
        _warn_corrupt(path, why)
        return None
    return doc


def history_ok(path: Path) -> bool:
    """A stored history file opens as NetCDF with the recorded variables (else it is redone)."""
    if _folder_in_the_way(path) or not path.exists():
        return False
    try:
        import xarray as xr

        with xr.open_dataset(path, engine="h5netcdf") as ds:
            if "e_t" not in ds or ds.sizes.get("crank_angle_deg", 0) == 0:
                raise ValueError("no e_t history")
            ds["e_t"].values                                  # reads (and checks) the data
    except Exception as exc:  # h5py raises OSError, KeyError, ValueError ... on damaged files
        _warn_corrupt(path, f"not a readable history: {type(exc).__name__}")
        return False
    return True


def write_run(out_dir: Path, task: Task, inputs: dict[str, Any], rec: dict[str, Any]) -> None:
    """Store a finished run (and its history, if it has one) atomically."""
    out_dir = Path(out_dir)
    rec = dict(rec)
    hist = rec.pop("history", None)
    if hist is not None:
        enc = {v: {"zlib": True, "complevel": 4} for v in hist.data_vars}
        atomic_write_netcdf(hist, out_dir / "histories" / f"{task.key}.nc", encoding=enc)
    doc = {"key": task.key, "design": None if task.design is None else
           dict(zip(("epsilon", "k_t", "c_t"), task.design)), "inputs": inputs, "result": rec}
    _atomic_write_text(out_dir / "runs" / f"{task.key}.json", json.dumps(doc, sort_keys=True))


# --------------------------------------------------------------------------- the sweep

@dataclass(frozen=True)
class SweepSpec:
    """What to run.

    Attributes
    ----------
    params : Params
        Base set: engine speed, cycles, ``run.stat_cycles`` (evaluated cycles), tolerances.
    grid : Grid
    backend : str
        ``"ode"`` (default) or ``"exudyn"``.
    model : str, optional
        Edited Exudyn model script (implies the Exudyn backend).
    pressure : PressureTable, optional
        Measured pressure trace (default: the Wiebe model of ``params``).
    keep_history : tuple of (epsilon, k_t, c_t)
        Designs whose last three cycles are stored (those outside the grid are ignored);
        the baseline's history is kept when this is non-empty.
    """

    params: Params
    grid: Grid
    backend: str = "ode"
    model: str | None = None
    pressure: PressureTable | None = field(default=None, repr=False)
    keep_history: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ParameterError(f"backend {self.backend!r}: use one of {', '.join(BACKENDS)}")
        if self.model is not None and self.backend != "exudyn":
            raise ParameterError("a model script needs the exudyn backend")


def sweep_params(params: Params, backend: str = "ode") -> Params:
    """The base set as the sweep runs it: at the sweep's own tolerance (ODE backend).

    ``solver.sweep_rtol`` / ``solver.sweep_atol`` replace ``solver.rtol`` / ``solver.atol``:
    a sweep reads its runs only through multi-cycle statistics, which the convergence
    study shows unchanged at the looser tolerance (docs/convergence.md). Set them equal
    to run a sweep at the default tolerance. The Exudyn backend (whose step follows
    ``solver.rtol``, docs/exudyn.md) keeps the default: the study covered the ODE only.
    """
    if backend != "ode":
        return params
    s = params.solver
    return params.with_values({"solver.rtol": s.sweep_rtol, "solver.atol": s.sweep_atol}, source="solver.sweep_*")


def build_tasks(spec: SweepSpec) -> tuple[Task, list[Task], dict[str, dict]]:
    """The baseline task, the design tasks (grid order) and every task's hashed inputs."""
    code = code_version(spec.backend)
    pid = pressure_id(spec.pressure)
    model_sha = None
    if spec.model is not None:
        try:
            model_sha = hashlib.sha256(Path(spec.model).read_bytes()).hexdigest()[:16]
        except OSError as exc:
            raise ParameterError(f"cannot read model script {spec.model!r}: {exc.strerror}") from None
    keep = {tuple(_clean(x) for x in d) for d in spec.keep_history}
    inputs: dict[str, dict] = {}

    def make(params, nes, design, hist):
        inp = task_inputs(params, nes=nes, backend=spec.backend, code=code, pressure=pid, model_sha=model_sha)
        key = task_key(inp)
        inputs[key] = inp
        return Task(key=key, params=params, nes=nes, design=design, backend=spec.backend, history=hist,
                    pressure=spec.pressure, model=spec.model)

    designs = spec.grid.designs()
    run_params = sweep_params(spec.params, spec.backend)
    base = make(run_params, False, None, bool(keep & set(designs)))
    tasks = [make(run_params.with_values({"nes.mass_ratio": e, "nes.k_t": k, "nes.c_t": c}, source="sweep"),
                  True, (e, k, c), (e, k, c) in keep)
             for e, k, c in designs]
    return base, tasks, inputs


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    dataset : xarray.Dataset
        The gathered results (:func:`gather`).
    n_tasks, n_computed, n_cached, n_failed : int
        Runs in the sweep, computed now, taken from the cache, failed (stored or new).
    wall_s : float
        Wall time of the whole sweep (s).
    solve_s : float
        Summed integration time of the runs computed now (s).
    path : Path
        The NetCDF file written.
    """

    dataset: Any
    n_tasks: int
    n_computed: int
    n_cached: int
    n_failed: int
    wall_s: float
    solve_s: float
    path: Path


def _needs_run(out_dir: Path, task: Task, retry_failed: bool) -> bool:
    doc = read_run(out_dir, task.key)
    if doc is None:
        return True
    if retry_failed and doc["result"]["status"] == "failed":
        return True
    if task.history and doc["result"]["status"] == "ok" and not history_ok(out_dir / "histories" / f"{task.key}.nc"):
        return True
    return False


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, retry_failed: bool = False,
              runner: Callable[[Task], dict] = run_task) -> SweepResult:
    """Run (or resume) a sweep into ``out_dir`` and gather its Dataset.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Holds ``runs/``, ``histories/``, ``sweep.nc`` and ``sweep.json``.
    workers : int, optional
        Local worker processes (default: the CPU count; 1 runs in this process).
    scheduler : str, optional
        Address of a dask.distributed scheduler (``tcp://HOST:PORT``); the tasks run there.
    progress : bool
        Show a progress bar with ETA on stderr.
    retry_failed : bool
        Run tasks stored as failed again.
    runner : callable
        ``Task -> record`` (:func:`run_task`; tests substitute stand-ins).
    """
    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    base, tasks, inputs = build_tasks(spec)
    from pistones.analysis.guards import remove_stale_temps

    from pistones.analysis.io import make_dirs

    make_dirs(out_dir, "runs", "histories")       # inside --out, under its lock
    remove_stale_temps(out_dir, legacy=True)      # of writes killed in an earlier sweep
    all_tasks = [base] + tasks
    todo = [t for t in all_tasks if _needs_run(out_dir, t, retry_failed)]
    n_failed_new = 0
    solve_s = 0.0

    def done(task: Task, rec: dict) -> None:
        nonlocal n_failed_new, solve_s
        write_run(out_dir, task, inputs[task.key], rec)
        n_failed_new += rec["status"] != "ok"
        solve_s += rec.get("solve_s") or 0.0

    run_tasks(todo, runner, done, workers=workers, scheduler=scheduler, progress=progress)
    ds = gather(spec, out_dir, tasks=(base, tasks))
    path = out_dir / "sweep.nc"
    atomic_write_netcdf(ds, path)
    n_failed = int((ds["status"].values != 1).sum()) + int(ds.attrs["baseline_status"] != "ok")
    res = SweepResult(dataset=ds, n_tasks=len(all_tasks), n_computed=len(todo), n_cached=len(all_tasks) - len(todo),
                      n_failed=n_failed, wall_s=time.perf_counter() - t_start, solve_s=solve_s, path=path)
    summary = {"n_tasks": res.n_tasks, "n_computed": res.n_computed, "n_cached": res.n_cached,
               "n_failed": res.n_failed, "n_failed_now": n_failed_new, "wall_s": res.wall_s,
               "solve_s_computed": res.solve_s, "workers": None if scheduler else workers,
               "scheduler": scheduler, "backend": spec.backend, "grid": ds.attrs["grid"],
               # the runs' tolerance: the sweep's own (sweep_params), not solver.rtol/atol
               "rtol": ds.attrs["rtol"], "atol": ds.attrs["atol"], "tolerance": ds.attrs["tolerance"]}
    _atomic_write_text(out_dir / "sweep.json", json.dumps(summary, indent=1))
    return res


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="sweep", file=sys.stderr, disable=not enabled,
                smoothing=0.05, dynamic_ncols=True)


def needs_run(out_dir: Path, task: Task, retry_failed: bool = False) -> bool:
    """Whether ``task`` has no usable stored record in ``out_dir`` (or a failed one, with ``retry_failed``)."""
    return _needs_run(Path(out_dir), task, retry_failed)


def run_tasks(todo: Sequence[Task], runner: Callable[[Task], dict], done: Callable[[Task, dict], None], *,
              workers: int | None = None, scheduler: str | None = None, progress: bool = True) -> None:
    """Run ``todo`` on local worker processes or a dask.distributed cluster; ``done(task, record)`` per run.

    Parameters
    ----------
    todo : sequence of Task
    runner : callable
        ``Task -> record`` (:func:`run_task`), run in the workers.
    done : callable
        Called in this process with each finished task and its record (in completion order);
        the caller stores it, so remote workers need no shared disk.
    workers : int, optional
        Local worker processes (default: the CPU count); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a dask.distributed scheduler (``tcp://HOST:PORT``).
    progress : bool
        Show a progress bar.
    """
    if not todo:
        return
    if scheduler:
        _run_dask(todo, scheduler, runner, done, progress)
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise ParameterError(f"--workers {n}: must be >= 1")
    _run_local(todo, min(n, len(todo)), runner, done, progress)


#: what the first Ctrl-C inside a sweep loop says (analysis/interrupt.py)
_STOP_NOTE = "finishing the runs in progress (they are kept), then stopping; the same command resumes"


def _run_local(todo: Sequence[Task], workers: int, runner, done, progress: bool) -> None:
    if workers <= 1:
        _init_worker()
        with _progress_bar(len(todo), progress) as bar, deferred_interrupts(_STOP_NOTE):
            for task in todo:
                done(task, runner(task))
                bar.update()
                raise_if_interrupted()
        return
    # fork shares the already-loaded compiled code with the workers; warm up first so no
    # worker compiles or loads numba's cache on its own
    _init_worker()
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pool_worker_init) as pool:
        # submitted as the workers free up, one run queued ahead so that none idles: a Ctrl-C
        # then leaves at most workers + 1 runs to finish (submitting all at once would hand the
        # pool's call queue further runs that can no longer be cancelled)
        queue = iter(enumerate(todo))
        outstanding: dict = {}

        def submit(n: int) -> None:
            for i, t in itertools.islice(queue, n):
                outstanding[pool.submit(runner, t)] = i

        submit(workers + 1)
        try:
            with _progress_bar(len(todo), progress) as bar, deferred_interrupts(_STOP_NOTE):
                while outstanding:
                    # a timeout, so that a Ctrl-C is seen while every worker is busy
                    finished, _ = wait(outstanding, timeout=0.25, return_when=FIRST_COMPLETED)
                    for fut in sorted(finished, key=outstanding.get):
                        done(todo[outstanding.pop(fut)], fut.result())
                        bar.update()
                    if interrupted():
                        # nothing new starts; the runs in progress (workers ignore SIGINT)
                        # finish and are stored like any other
                        for f in [f for f in outstanding if f.cancel()]:
                            del outstanding[f]
                    else:
                        submit(len(finished))
            raise_if_interrupted()
        except BaseException:
            # a second Ctrl-C or a fault: the pool waits for the runs in progress, whose results
            # are dropped. Terminating the workers instead makes the pool's manager thread print
            # a traceback.
            for f in outstanding:
                f.cancel()
            raise


#: seconds a ``--scheduler`` has to answer the Dask handshake and an identity request
HANDSHAKE_TIMEOUT_S = 10.0


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Refuse (ParameterError, exit 2) an address where no Dask scheduler answers within ``timeout`` s.

    ``distributed.Client(address, timeout=...)`` does not bound the wait on a port that
    accepts the connection but never answers the Dask handshake (a silent socket, an HTTP
    server: over 900 s seen, issue 27). So the handshake and an ``identity`` request are made
    here by hand, each bounded, and the reply must come from a scheduler (not a worker).
    Only ``tcp://`` addresses are probed (``tls://`` and ``ws://`` need the cluster's
    security settings, which the dask client reads from its configuration).
    """
    import asyncio

    from distributed.comm import connect

    t = HANDSHAKE_TIMEOUT_S if timeout is None else float(timeout)
    if not address.strip().startswith("tcp://"):
        return          # tls/ws need the cluster's security settings: left to the dask client

    async def probe():
        comm = await asyncio.wait_for(connect(address, timeout=t), t)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), t)
            return await asyncio.wait_for(comm.read(), t)
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(probe(), 2 * t + 1))
    except (asyncio.TimeoutError, TimeoutError):
        raise ParameterError(f"--scheduler {address!r}: no Dask scheduler answered within {t:g} s "
                             f"(something listens there, but not a dask.distributed scheduler)") from None
    except Exception as exc:
        why = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise ParameterError(f"--scheduler {address!r}: not a Dask scheduler ({why})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ParameterError(f"--scheduler {address!r}: answers as {kind!r}, not as a Dask scheduler")


class SchedulerLost(RuntimeError):
    """The Dask scheduler (or its workers) went away mid-sweep: a fault (exit 1); the runs stored so far stay."""


def _quiet_distributed():
    """Silence distributed's loggers (a lost scheduler logs dozens of traceback lines) for the duration.

    Every logger of ``distributed``, ``tornado`` and ``asyncio`` is silenced, children
    included (distributed's configuration gives ``distributed.client`` and others levels of
    their own). After a fault they stay silenced: the client's threads go on logging their
    reconnection attempts after the sweep has given up, and the process is about to end.
    """
    import logging
    from contextlib import contextmanager

    prefixes = ("distributed", "tornado", "asyncio")

    @contextmanager
    def cm():
        names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in prefixes]
        loggers = [logging.getLogger(n) for n in {*prefixes, *names}]
        levels = [lg.level for lg in loggers]
        for lg in loggers:
            lg.setLevel(logging.CRITICAL + 1)
        yield
        for lg, lv in zip(loggers, levels):       # restored only after a clean run
            lg.setLevel(lv)
    return cm()


def _dask_result(fut, scheduler: str, n_done: int, n_todo: int) -> dict:
    """The record of a finished future; a cancelled or lost one (the scheduler or its workers gone) is a fault.

    A run that cannot be computed comes back as a record, never as an exception, so any
    error here is the cluster's: :class:`SchedulerLost` (exit 1, one line), the runs
    stored so far kept for the resume.
    """
    import concurrent.futures

    def lost(why: str) -> SchedulerLost:
        return SchedulerLost(f"dask scheduler {scheduler}: {why}; {n_done} of {n_todo} runs were stored, "
                             f"rerun the same command (or with --workers instead of --scheduler) to resume")

    if fut.status == "cancelled":
        raise lost("the connection to the scheduler was lost")
    if fut.status != "finished":
        exc = fut.exception()
        raise lost(f"{type(exc).__name__}: {str(exc)[:200]}")
    try:
        return fut.result()
    except (OSError, TimeoutError, concurrent.futures.CancelledError) as exc:
        raise lost(f"the connection to the scheduler was lost ({type(exc).__name__})") from None


def _run_dask(todo: Sequence[Task], scheduler: str, runner, done, progress: bool) -> None:
    import dask
    from distributed import Client, as_completed as dask_completed

    probe_scheduler(scheduler)          # bounded: a port that never answers the handshake is refused
    n_done = 0
    with _quiet_distributed(), dask.config.set({"distributed.comm.timeouts.connect": f"{HANDSHAKE_TIMEOUT_S}s"}):
        try:
            # set_as_default=False: this process's own xarray/dask work (writing the histories)
            # stays local instead of being routed to the cluster
            client = Client(scheduler, timeout=f"{HANDSHAKE_TIMEOUT_S}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"--scheduler {scheduler!r}: cannot connect ({exc})") from None
        try:
            by_key = {t.key: t for t in todo}
            futures = client.map(runner, list(todo), key=[f"pistones-run-{t.key}" for t in todo], pure=False)
            # the cluster's runs in progress are not waited for: the loop stops at the next result
            with _progress_bar(len(todo), progress) as bar, deferred_interrupts(
                    "stopping at the next finished run; the same command resumes"):
                for fut in dask_completed(futures, loop=client.loop):
                    rec = _dask_result(fut, scheduler, n_done, len(todo))
                    done(by_key[fut.key[len("pistones-run-"):]], rec)
                    n_done += 1
                    bar.update()
                    raise_if_interrupted()
        finally:
            try:
                client.close(timeout=2)
            except Exception:  # a client whose scheduler is gone cannot close cleanly: nothing to keep
                pass


# --------------------------------------------------------------------------- gathering

def _model_script_attrs(spec: SweepSpec) -> dict:
    """An edited model script's SHA-256 and the parameters its built system uses (JSON), for sweep.nc."""
    if not spec.model:
        return {}
    from pistones.analysis.provenance import file_sha256

    attrs = {"model_script_sha256": file_sha256(spec.model)}
    try:
        from pistones.analysis.backends.exudyn.run import build_system
        from pistones.models.pressure import pressure_table

        sc, mbs, model = build_system(spec.params, nes=True, table=pressure_table(spec.params, spec.pressure),
                                      model_script=spec.model)
        if hasattr(model, "built_parameters"):
            attrs["model_built_parameters"] = _canonical(model.built_parameters(mbs))
        del model, mbs, sc
    except Exception as exc:  # the record must not break the gathering of finished runs
        attrs["model_built_parameters"] = f"unavailable: {type(exc).__name__}: {exc}"
    return attrs


def gather(spec: SweepSpec, out_dir: str | Path, *, tasks=None):
    """Collect the stored runs of ``spec`` into an xarray Dataset.

    Returns
    -------
    xarray.Dataset
        Coordinates ``epsilon`` (%), ``k_t`` (Nm/rad^3), ``c_t`` (Nms/rad), ``cycle``
        (evaluated cycle numbers, 1-based); per metric ``<m>`` dims (epsilon, k_t, c_t,
        cycle) and ``baseline_<m>`` dim (cycle); ``status`` (int8: 1 ok, 0 failed, -1 not
        run) and ``message`` (str) over the grid; attrs describe the run (no timings).
        Missing runs are NaN with status -1.
    """
    import xarray as xr

    out_dir = Path(out_dir)
    base, design_tasks = tasks if tasks is not None else build_tasks(spec)[:2]
    grid = spec.grid
    shape = grid.shape
    base_doc = read_run(out_dir, base.key)
    docs = [read_run(out_dir, t.key) for t in design_tasks]
    cycles = None
    for doc in [base_doc] + docs:
        if doc and doc["result"]["status"] == "ok" and doc["result"]["cycles"]:
            cycles = doc["result"]["cycles"]
            break
    if cycles is None:
        n = spec.params.run.stat_cycles
        cycles = list(range(spec.params.run.cycles - n + 1, spec.params.run.cycles + 1))
    nc = len(cycles)
    present = set()
    for doc in [base_doc] + docs:
        if doc and doc["result"]["status"] == "ok":
            present.update(doc["result"]["metrics"])
    names = [m for m in METRICS if m in present]
    data = {m: np.full(shape + (nc,), np.nan) for m in names}
    status = np.full(shape, -1, dtype=np.int8)
    message = np.full(shape, "not run", dtype=object)
    for flat_i, doc in enumerate(docs):
        idx = np.unravel_index(flat_i, shape)
        if doc is None:
            continue
        r = doc["result"]
        status[idx] = 1 if r["status"] == "ok" else 0
        message[idx] = r["message"]
        if r["status"] == "ok":
            _fill(data, idx, r, cycles)
    bdata = {m: np.full(nc, np.nan) for m in names}
    if base_doc is not None and base_doc["result"]["status"] == "ok":
        _fill(bdata, (), base_doc["result"], cycles)
    from pistones.analysis.backends.result import METRIC_UNITS

    dims = ("epsilon", "k_t", "c_t")
    ds = xr.Dataset(coords={
        "epsilon": ("epsilon", np.array(grid.epsilon), {"units": "%", "long_name": "NES mass ratio"}),
        "k_t": ("k_t", np.array(grid.k_t), {"units": "Nm/rad^3", "long_name": "cubic torsion stiffness"}),
        "c_t": ("c_t", np.array(grid.c_t), {"units": "Nms/rad", "long_name": "torsion damping"}),
        "cycle": ("cycle", np.array(cycles, dtype=np.int64), {"long_name": "evaluated engine cycle (1-based)"}),
    })
    for m in names:
        ds[m] = (dims + ("cycle",), data[m], {"units": METRIC_UNITS.get(m, "")})
        if np.isfinite(bdata[m]).any():       # the baseline has no pendulum metrics
            ds[f"baseline_{m}"] = (("cycle",), bdata[m], {"units": METRIC_UNITS.get(m, ""),
                                                          "long_name": f"{m} of the 2-DOF baseline"})
    ds["status"] = (dims, status, {"long_name": "1 ok, 0 failed, -1 not run"})
    ds["message"] = (dims, message.astype(str))
    p = spec.params
    ds.attrs.update({
        "title": "pistones NES design sweep",
        "backend": spec.backend,
        "model_script": spec.model or "",
        **_model_script_attrs(spec),
        "rpm": float(p.engine.rpm),
        "cycles": int(p.run.cycles),
        "eval_cycles": int(p.run.stat_cycles),
        "rtol": float(sweep_params(p, spec.backend).solver.rtol),
        "atol": float(sweep_params(p, spec.backend).solver.atol),
        "tolerance": ("solver.sweep_rtol / solver.sweep_atol (docs/convergence.md)" if spec.backend == "ode"
                      else "solver.rtol / solver.atol"),
        "pressure": pressure_id(spec.pressure),
        "code_version": code_version(spec.backend),
        "parameter_set": p.name,
        "params": _canonical(p.flat()),
        "grid": f"epsilon {grid.epsilon[0]}..{grid.epsilon[-1]} ({len(grid.epsilon)}), "
                f"k_t {grid.k_t[0]}..{grid.k_t[-1]} ({len(grid.k_t)}), c_t {grid.c_t[0]}..{grid.c_t[-1]} ({len(grid.c_t)})",
        "baseline_key": base.key,
        "baseline_status": "not run" if base_doc is None else base_doc["result"]["status"],
        "baseline_message": "not run" if base_doc is None else base_doc["result"]["message"],
    })
    return ds


def _fill(data: dict, idx, rec: dict, cycles: list[int]) -> None:
    pos = {c: i for i, c in enumerate(rec["cycles"])}
    sel = [pos.get(c) for c in cycles]
    for m, arr in data.items():
        vals = rec["metrics"].get(m)
        if vals is None:
            continue
        row = np.array([np.nan if (j is None or vals[j] is None) else vals[j] for j in sel], dtype=float)
        arr[idx] = row


def run_keys(spec: SweepSpec) -> dict[str, tuple[float, float, float] | None]:
    """Hash of every task of ``spec`` -> its design (None for the baseline)."""
    base, tasks, _ = build_tasks(spec)
    return {base.key: None, **{t.key: t.design for t in tasks}}


def history_path(out_dir: str | Path, spec: SweepSpec, design: tuple[float, float, float] | None) -> Path | None:
    """Path of a stored history (``design=None``: the baseline), or None if not kept."""
    keys = run_keys(spec)
    want = None if design is None else tuple(_clean(x) for x in design)
    for k, d in keys.items():
        if d == want:
            p = Path(out_dir) / "histories" / f"{k}.nc"
            return p if p.exists() else None
    return None


def load_dataset(out_dir: str | Path):
    """Open ``DIR/sweep.nc`` fully into memory."""
    import xarray as xr

    path = Path(out_dir) / "sweep.nc"
    if not path.exists():
        raise ParameterError(f"no sweep results in {str(out_dir)!r} (expected {path.name}; run 'pistones sweep' first)")
    from pistones.models.params import MAX_SWEEP_NC_BYTES, check_input_file

    check_input_file(path, "sweep results", MAX_SWEEP_NC_BYTES)       # a regular file (no FIFO, no device)
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except Exception as exc:  # truncated, empty or not HDF5: h5py/xarray raise OSError, ValueError, ...
        raise ParameterError(f"{str(path)!r} is not a readable NetCDF file ({type(exc).__name__}); rerun "
                             f"'pistones sweep' into {str(out_dir)!r} to rewrite it") from None
    need = {"epsilon", "k_t", "c_t", "cycle", "status"}
    if ds.attrs.get("title") != "pistones NES design sweep" or not need <= set(ds.variables):
        raise ParameterError(f"{str(path)!r} is not a pistones sweep result (no {', '.join(sorted(need))} or "
                             f"title attribute)")
    from pistones.analysis.metrics.improvements import CRITERIA

    lacking = [m for m in CRITERIA if m not in ds.variables or f"baseline_{m}" not in ds.variables]
    if lacking:           # a sweep.nc edited or from another tool: bad input naming the file, not a crash
        raise ParameterError(f"{str(path)!r} lacks the objective(s) {', '.join(lacking)} (or their baseline_ "
                             f"values); rerun 'pistones sweep' into {str(out_dir)!r}")
    return ds


# label results with the ODE code as imported, not as it may be edited later in this process
code_version("ode")
