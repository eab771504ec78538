"""Run the direct ODE model and package a :class:`~pistones.analysis.backends.result.SimulationResult`.

>>> from pistones.models import default_params
>>> res = simulate(default_params(), nes=True)          # 60 cycles at 3000 rpm
>>> res.metrics["noi_top"], res.metrics_stats()["noi_top"]["mean"]

``store`` picks the cycles kept on the output grid (``"default"``: the first and the last
three, docs/model.md s.11; ``"all"``, ``"last"`` (last three), ``"none"``); ``evaluate`` picks the
cycles whose metrics are computed (``"all"`` or ``"stats"``: the last ``run.stat_cycles``,
which is what design sweeps need).
"""
from __future__ import annotations

import functools
import time

import numpy as np
import xarray as xr

from pistones.models.pressure import PressureTable, pressure_table
from pistones.models.params import ParameterError, Params

from pistones.analysis.backends.derived import add_derived
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.result import PENDULUM_METRICS, VARIABLE_UNITS, SimulationResult
from pistones.analysis.provenance import history_attributes

_STATUS = {0: "success", -1: "too many steps", -2: "step size underflow", -3: "non-finite state"}

#: a run that needs more steps than this has gone wrong (a 60-cycle run takes ~1e5)
MAX_STEPS_PER_CYCLE = 200_000


def cycle_masks(n: int, store: str, evaluate: str, stat_cycles: int):
    """Boolean masks (store, evaluate) over ``n`` cycles for the ``store``/``evaluate`` options."""
    store_mask = np.zeros(n, dtype=np.bool_)
    if store == "all":
        store_mask[:] = True
    elif store == "default":
        store_mask[0] = True
        store_mask[-3:] = True
    elif store == "last":
        store_mask[-3:] = True
    elif store != "none":
        raise ValueError(f"store={store!r}: use 'default', 'all', 'last' or 'none'")
    eval_mask = np.zeros(n, dtype=np.bool_)
    if evaluate == "all":
        eval_mask[:] = True
    elif evaluate == "stats":
        eval_mask[-stat_cycles:] = True
    else:
        raise ValueError(f"evaluate={evaluate!r}: use 'all' or 'stats'")
    return store_mask, eval_mask


def warm_up() -> None:
    """Compile (or load from numba's cache) the integrator outside any timed region."""
    _warm()


@functools.lru_cache(maxsize=1)
def _warm():
    from pistones.models.params import default_params

    p = default_params()
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one = sched._replace(seg_t0=sched.seg_t0[:1], seg_t1=sched.seg_t0[:1], seg_off=sched.seg_off[:1],
                         seg_cycle=sched.seg_cycle[:1], seg_j0=sched.seg_j0[:1], seg_j1=sched.seg_j0[:1], n_cycles=1)
    off = np.zeros(1, np.bool_)
    ode.integrate(np.zeros(ode.N_STATE), ode.pack_params(p, True), ode.pressure_arrays(tab), one,
                  ode.Options(1e-8, ode.atol_vector(p, 1.0), 1e-7, 1e-5, 10, off, off))


def simulate(params: Params, *, nes: bool = False, store: str = "default", evaluate: str = "all",
             pressure: PressureTable | None = None) -> SimulationResult:
    """Integrate ``params.run.cycles`` engine cycles at ``params.engine.rpm``.

    Parameters
    ----------
    params : Params
    nes : bool, default False
        3-DOF piston + pendulum NES (``nes.*`` values) instead of the 2-DOF piston.
    store, evaluate : str
        Cycles kept in ``history`` / cycles whose metrics are computed (module docstring).
    pressure : PressureTable, optional
        A measured trace (:func:`pistones.models.pressure.read_pressure_csv`); default Wiebe.

    Returns
    -------
    SimulationResult
        ``backend="ode"``. A failed integration returns ``success=False`` with the reason in
        ``message`` and the cycles completed so far.
    """
    if params.contact.model == "reynolds":
        # the lubricated skirt: its own stiff integrator (docs/lubrication.md)
        from pistones.analysis.backends.ode.wet_run import simulate_wet
        return simulate_wet(params, nes=nes, store=store, evaluate=evaluate, pressure=pressure)
    if params.contact.model != "hertz":
        raise ParameterError(f"contact.model = {params.contact.model!r}: the direct ODE couples 'hertz' and 'reynolds'")
    n = params.run.cycles
    table = pressure_table(params, pressure)
    sched = ode.cycle_schedule(params, table, n)
    store_mask, eval_mask = cycle_masks(n, store, evaluate, params.run.stat_cycles)
    keep_mask = store_mask | eval_mask            # evaluated cycles also feed friction
    P = ode.pack_params(params, nes)
    atol = ode.atol_vector(params, params.engine.omega)
    max_step = ode.MAX_STEP_DEG / 720.0 * params.engine.cycle_time
    warm_up()
    t0 = time.perf_counter()
    hist, cyc, _, stats = ode.integrate(
        np.zeros(ode.N_STATE), P, ode.pressure_arrays(table), sched,
        ode.Options(rtol=params.solver.rtol, atol=atol, h_first=1e-3 * max_step, max_step=max_step,
                    max_steps=MAX_STEPS_PER_CYCLE * n, eval_mask=eval_mask, store_mask=keep_mask))
    solve_s = time.perf_counter() - t0
    status = int(stats[0])
    if status != 0:
        hist, cyc = _blank_incomplete(hist, cyc, keep_mask, sched.grid_per_cycle, sched.grid_dt)
    history = _history(hist, keep_mask, sched, params)
    cycle_metrics = _cycle_dataset(cyc, eval_mask, nes)
    cycle_metrics = add_power_loss(cycle_metrics, history, eval_mask, params)
    cycle_metrics, history, nvh = add_derived(cycle_metrics, history, params, nes)
    if history is not None:
        stored = np.flatnonzero(store_mask) + 1
        history = history.isel(crank_angle_deg=np.isin(history["cycle"].values, stored)) if store_mask.any() else None
    if history is not None:
        history.attrs.update(history_attributes(params, "ode", {"kind": "3dof-nes" if nes else "2dof"}))
    return SimulationResult(
        params=params, nes=nes, backend="ode", history=history, cycle_metrics=cycle_metrics,
        success=status == 0, message=_STATUS.get(status, f"status {status}"), solve_s=solve_s,
        stats={"steps": int(stats[1]), "rejected": int(stats[2]), "fev": int(stats[3]),
               "contact_switches": int(stats[4]), "switch_fallbacks": int(stats[5])},
        pressure_source=table.source, nvh=nvh)


def _blank_incomplete(hist, cyc, keep_mask, grid_per_cycle, grid_dt):
    """A failed run: NaN for every cycle it did not finish (its counters would read 0 and
    its history rows are uninitialised), so they are reported as missing, never as zero."""
    done = np.isfinite(cyc[:, ode.CYCLE_FIELDS.index("et_ts")])    # closed at each cycle's end
    cyc = cyc.copy()
    cyc[~done, :] = np.nan
    hist = hist.copy()
    for row, c in enumerate(np.flatnonzero(keep_mask)):
        if not done[c]:
            sl = slice(row * grid_per_cycle, (row + 1) * grid_per_cycle)
            hist[sl, :] = np.nan
            hist[sl, 0] = (c * grid_per_cycle + np.arange(grid_per_cycle)) * grid_dt   # the grid's times
    return hist, cyc


def _history(hist, keep_mask, sched, params) -> xr.Dataset | None:
    if hist.shape[0] == 0:
        return None
    cycles = np.repeat(np.flatnonzero(keep_mask) + 1, sched.grid_per_cycle)
    omega = params.engine.omega
    theta = hist[:, 0] * omega * ode.RAD2DEG
    data = {name: ("crank_angle_deg", hist[:, i], {"units": VARIABLE_UNITS[name]})
            for i, name in enumerate(ode.CHANNELS)}
    ds = xr.Dataset(data, coords={
        "crank_angle_deg": ("crank_angle_deg", theta, {"units": "deg", "long_name": "crank angle from the first firing TDC"}),
        "cycle": ("crank_angle_deg", cycles),
        "cycle_angle_deg": ("crank_angle_deg", theta - 720.0 * (cycles - 1), {"units": "deg"}),
    })
    return ds


def _cycle_dataset(cyc, eval_mask, nes: bool = False, *, fields=None, extra=()) -> xr.Dataset:
    """Per-cycle metrics of the evaluated cycles; ``fields`` names ``cyc``'s columns (default the dry
    integrator's), ``extra`` the columns passed through as they are (the wet run's film metrics)."""
    f = {name: cyc[:, i] for i, name in enumerate(ode.CYCLE_FIELDS if fields is None else fields)}
    keys = {
        "et_acc_max": f["et_acc_max"], "et_acc_min": f["et_acc_min"],
        "eb_acc_max": f["eb_acc_max"], "eb_acc_min": f["eb_acc_min"],
        "noi_top": f["onsets_A"] + f["onsets_B"], "noi_bottom": f["onsets_C"] + f["onsets_D"],
        "et_ts": f["et_ts"], "et_ats": f["et_ats"],
        "et_ts_loading": f["et_ts_loading"], "et_ats_loading": f["et_ats_loading"],
        "max_penetration": f["max_penetration"],
        **{k: f[k] for k in extra},
    }
    if nes:
        keys.update({k: f[k] for k in PENDULUM_METRICS})
    idx = np.flatnonzero(eval_mask)
    return xr.Dataset({k: ("cycle", v[idx]) for k, v in keys.items()},
                      coords={"cycle": ("cycle", idx + 1)})


def add_power_loss(cycle_metrics: xr.Dataset, history, eval_mask, params) -> xr.Dataset:
    """Cycle-mean friction power loss of each evaluated cycle (docs/model.md s.6)."""
    from pistones.models.friction import friction_losses

    values = np.full(cycle_metrics.sizes["cycle"], np.nan)
    if history is not None:
        cyc = history["cycle"].values
        cols = [history[k].values for k in ("f_A", "f_B", "f_C", "f_D", "x_pin_dot")]
        for i, c in enumerate(cycle_metrics["cycle"].values):
            # each stored cycle is one contiguous block of the history
            idx = np.flatnonzero(cyc == c)
            if idx.size and np.isfinite(cols[0][idx[0]:idx[-1] + 1]).all():   # NaN: not completed
                sl = slice(idx[0], idx[-1] + 1)
                values[i] = friction_losses(*(col[sl] for col in cols), params).mean_power
    return cycle_metrics.assign(power_loss_mean=("cycle", values))


def free_response(params: Params, *, nes: bool, y0, t_end: float, grid_dt: float,
                  rtol: float | None = None, atol: float | None = None) -> xr.Dataset:
    """The engine-stopped model (no crank motion, no gas force) from a given initial state.

    For conservation checks: with gravity and damping set to zero in ``params`` the
    energy of :func:`pistones.models.energy.model_energy` is a constant of this motion.

    Parameters
    ----------
    y0 : array_like, shape (6,)
        ``e_t, e_b, gamma`` (m, m, rad) and their rates.
    t_end, grid_dt : float
        Duration and output spacing (s).
    """
    rtol = params.solver.rtol if rtol is None else rtol
    q = params if atol is None else params.with_values({"solver.atol": atol})
    table = pressure_table(params)
    n_grid = int(round(t_end / grid_dt)) + 1
    y = np.zeros(ode.N_STATE)
    y[:6] = y0
    P = ode.pack_params(params, nes, engine_stopped=True)
    atol_v = ode.atol_vector(q, 0.0)
    one = np.ones(1, dtype=np.bool_)
    sched = ode.Schedule(np.array([0.0]), np.array([t_end]), np.array([0.0]), np.zeros(1, np.int64),
                         np.zeros(1, np.int64), np.array([n_grid], np.int64), 1, grid_dt, n_grid)
    hist, _, _, stats = ode.integrate(
        y, P, ode.pressure_arrays(table), sched,
        ode.Options(rtol=rtol, atol=atol_v, h_first=1e-3 * grid_dt, max_step=grid_dt, max_steps=10_000_000,
                    eval_mask=one, store_mask=one))
    if stats[0] != 0:
        raise RuntimeError(f"free response failed: {_STATUS.get(int(stats[0]))}")
    return xr.Dataset({name: ("time_index", hist[:, i]) for i, name in enumerate(ode.CHANNELS)})


def python_rhs(params: Params, *, nes: bool, pressure: PressureTable | None = None):
    """The model's right-hand side ``f(t, y)`` as interpreted Python (first cycle's power stroke
    and later, up to the table's discontinuity), for scipy ``solve_ivp`` comparisons and
    benchmarks. ``y`` has ``direct_ode.N_STATE`` entries (six mechanical states, four work
    integrals)."""
    P = ode.pack_params(params, nes)
    tab = pressure_table(params, pressure)
    work = np.empty(ode.N_OUT)
    deriv = ode._deriv.py_func

    def rhs(t, y):
        dy = np.empty(ode.N_STATE)
        deriv(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0, work, dy)
        return dy

    return rhs
