"""The NES design sweep: one 2-DOF baseline and a grid of 3-DOF designs (docs/model.md s.5).

:class:`SweepSpec` says what to run (the base parameters, the :class:`~.grid.Grid`, the
backend, a model script, a pressure trace, the designs whose history is kept);
:func:`build_tasks` makes one :class:`~.cache.Task` per run, keyed by the hash of its
complete inputs (:mod:`.cache`); :func:`run_sweep` runs the tasks the cache lacks
(:func:`.executor.run_tasks`: local processes or a Dask cluster), so a rerun, or a sweep
resumed after it was killed, computes only the missing runs, a changed input gives a new hash
and is recomputed, and a failed run is stored with ``status = "failed"`` and its reason while
the sweep goes on (``retry_failed=True`` runs failed tasks again).

A run stores its per-cycle metrics over the evaluated cycles only (``run.stat_cycles``
of them, the last cycles of the run), never its history, so the whole paper grid takes a
few MB. Histories (last three cycles) are written to ``DIR/histories/<hash>.nc`` only for
the designs named in ``keep_history`` (and the baseline), which later figures need.
:func:`gather` collects the runs into an xarray Dataset with dims
``(epsilon, k_t, c_t, cycle)`` (the baseline as ``baseline_<metric>`` over ``cycle``),
sorted and free of timings, so identical inputs give an identical Dataset
(:func:`load_dataset` reads it back).
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pistones.models.params import ParameterError, Params
from pistones.models.pressure import PressureTable

from pistones.analysis.provenance import code_version
from pistones.analysis.study.cache import (METRICS, Task, canonical_json, needs_run, pressure_id, read_run, task_inputs,
                                           task_key, write_run)
from pistones.analysis.study.executor import run_task, run_tasks
from pistones.analysis.study.grid import Grid, clean_value

BACKENDS = ("ode", "exudyn")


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
    keep = {tuple(clean_value(x) for x in d) for d in spec.keep_history}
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

    from pistones.analysis.io import make_dirs, write_netcdf, write_text

    make_dirs(out_dir, "runs", "histories")       # inside --out, under its lock
    remove_stale_temps(out_dir, legacy=True)      # of writes killed in an earlier sweep
    all_tasks = [base] + tasks
    todo = [t for t in all_tasks if needs_run(out_dir, t, retry_failed)]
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
    write_netcdf(path, ds)
    n_failed = int((ds["status"].values != 1).sum()) + int(ds.attrs["baseline_status"] != "ok")
    res = SweepResult(dataset=ds, n_tasks=len(all_tasks), n_computed=len(todo), n_cached=len(all_tasks) - len(todo),
                      n_failed=n_failed, wall_s=time.perf_counter() - t_start, solve_s=solve_s, path=path)
    summary = {"n_tasks": res.n_tasks, "n_computed": res.n_computed, "n_cached": res.n_cached,
               "n_failed": res.n_failed, "n_failed_now": n_failed_new, "wall_s": res.wall_s,
               "solve_s_computed": res.solve_s, "workers": None if scheduler else workers,
               "scheduler": scheduler, "backend": spec.backend, "grid": ds.attrs["grid"],
               # the runs' tolerance: the sweep's own (sweep_params), not solver.rtol/atol
               "rtol": ds.attrs["rtol"], "atol": ds.attrs["atol"], "tolerance": ds.attrs["tolerance"]}
    write_text(out_dir / "sweep.json", json.dumps(summary, indent=1))
    return res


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
            attrs["model_built_parameters"] = canonical_json(model.built_parameters(mbs))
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
        "params": canonical_json(p.flat()),
        "grid": f"epsilon {grid.epsilon[0]}..{grid.epsilon[-1]} ({len(grid.epsilon)}), "
                f"k_t {grid.k_t[0]}..{grid.k_t[-1]} ({len(grid.k_t)}), c_t {grid.c_t[0]}..{grid.c_t[-1]} ({len(grid.c_t)})",
        "baseline_key": base.key,
        "baseline_status": "not run" if base_doc is None else base_doc["result"]["status"],
        "baseline_message": "not run" if base_doc is None else base_doc["result"]["message"],
    })
    return ds


def _fill(data: dict, idx, rec: dict, cycles: list[int]) -> None:
    """Put a run record's metrics of ``cycles`` into ``data[m][idx]`` (NaN where missing)."""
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
    want = None if design is None else tuple(clean_value(x) for x in design)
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
