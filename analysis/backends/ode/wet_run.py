"""Run the direct ODE with the lubricated skirt and package a :class:`~pistones.analysis.backends.result.SimulationResult`.

:func:`pistones.analysis.backends.ode.run.simulate` dispatches here when
``params.contact.model == "reynolds"``; the options mean the same (``store``, ``evaluate``,
``pressure``). The integrator is :func:`.wet.integrate_wet` (Rosenbrock-W, docs/lubrication.md
s.8) with ``solver.rtol`` / ``solver.atol`` (its own convergence study: docs/convergence.md,
``convergence_wet``). What differs from a dry run: ``f_A..f_D`` in the
history are the film's equivalent corner loads, the history gains ``h_min_TS``, ``h_min_ATS``,
``W_TS``, ``W_ATS``, ``F_fric``, the cycle metrics gain ``min_film_thickness`` and
``power_loss_mean`` comes from the coupled film's friction (not the post-processed model of
docs/model.md s.6), and an impact is the onset of asperity contact (docs/lubrication.md s.7).
With ``lube.skirt = "elastic"`` and ``lube.elasticity = "dynamic"`` :func:`simulate_wet` hands the run to
:func:`.content_run.simulate_dynamic` (the content film, docs/lubrication.md s.11.3.4), same result.
"""
from __future__ import annotations

import functools
import time

import numpy as np

from pistones.models.equations import pack_params
from pistones.models.film.skirt import FP_LINER_N, FP_SUPPLY, N_END_FLUX, film_work, n_theta, pack_film_params
from pistones.models.params import Params
from pistones.models.pressure import PressureTable, pressure_table

from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import wet
from pistones.analysis.backends.ode.loop import S_ACCEPTED, S_REJECTED, S_STATUS
from pistones.analysis.backends.ode.record import package_loop
from pistones.analysis.backends.ode.run import MAX_STEPS_PER_CYCLE
from pistones.analysis.backends.result import SUPPLY_METRICS, SimulationResult, cycle_masks

_STATUS = {0: "success", -1: "too many steps", -2: "step size underflow", -3: "non-finite state", **wet.STATUS_WET}


def warm_up() -> None:
    """Compile (or load from numba's cache) the wet integrator outside any timed region."""
    _warm()


@functools.lru_cache(maxsize=1)
def _warm():
    from pistones.models.params import default_params

    p = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    # one segment of 1 us with no grid points: compiles everything, integrates next to nothing
    one_seg = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t0[:1] + 1e-6, seg_off=s.seg_off[:1],
                         seg_cycle=s.seg_cycle[:1], seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1], n_cycles=1)
    FP = pack_film_params(p)
    args = wet.make_args(pack_params(p, True), tab, FP, film_work(FP))
    one = np.ones(1, np.bool_)
    wet.integrate_wet(np.zeros(wet.N_STATE), args, one_seg, ode.Options(1e-6, ode.atol_vector(p), 1e-7, 1e-5, 100,
                                                                         one, one))


def run_wet(params: Params, *, nes: bool, schedule, eval_mask, keep_mask, table: PressureTable, y0=None,
            rtol=None, atol=None, jac_vel_every=1, fwork=None, method=0, with_t=True, jac_disp_every=None,
            grid_loads=3, quad_order=4, atol_vector=None):
    """The raw integration of a wet run: :func:`.wet.integrate_wet`'s (history array, cycle array, end state, stats).

    ``schedule`` is an :class:`.integrator.Schedule` (:func:`.integrator.cycle_schedule`);
    ``eval_mask`` / ``keep_mask`` the cycles evaluated / stored; ``y0`` the initial state
    (zero by default); ``rtol`` / ``atol`` override ``solver.rtol`` / ``solver.atol``;
    ``jac_vel_every`` as :func:`.wet.integrate_wet`'s; ``fwork`` the film
    kernel's work array to use (:func:`~pistones.models.film.skirt.film_work`; it holds the liner film of the
    liner-film supply, which the run updates in place), a fresh one by default. ``method``,
    ``with_t``, ``grid_loads``, ``quad_order`` and ``jac_disp_every`` (default :data:`.wet.JAC_DISP_EVERY`) as :func:`.wet.integrate_wet`'s.
    ``atol_vector`` (6 floats) replaces the six mechanical states' absolute tolerances
    (:func:`.integrator.atol_vector` of the parameters; for studies of the error weights, docs/convergence.md).
    """
    P = pack_params(params, nes)
    FP = pack_film_params(params)
    if method != 0 and n_theta(FP) > 0:
        # RODASP's rule for explicit rows is of order 1 and its quadrature fix covers the 11 rigid states only
        raise ValueError(f"method {method} (RODASP) is for the rigid Swift-Stieber film; lube.cavitation = "
                         f"{params.lube.cavitation!r} has fill states, use method 0 (ROS34PW2)")
    args = wet.make_args(P, table, FP, film_work(FP) if fwork is None else fwork)
    atol_v = ode.atol_vector(params if atol is None else params.with_values({"solver.atol": atol}))
    if atol_vector is not None:
        if atol is not None:
            raise ValueError("give atol or atol_vector, not both")
        atol_v = np.asarray(atol_vector, dtype=float)
        if atol_v.shape != (6,) or not np.all((atol_v > 0.0) & np.isfinite(atol_v)):
            raise ValueError(f"atol_vector must be 6 finite positive tolerances, got {atol_vector!r}")
    rtol = params.solver.rtol if rtol is None else rtol
    max_step = wet.MAX_STEP_DEG / 720.0 * params.engine.cycle_time
    y = initial_state(FP) if y0 is None else np.asarray(y0, dtype=float)
    options = ode.Options(rtol=rtol, atol=atol_v, h_first=1e-3 * max_step, max_step=max_step,
                          max_steps=MAX_STEPS_PER_CYCLE * schedule.n_cycles, eval_mask=eval_mask, store_mask=keep_mask)
    return wet.integrate_wet(y, args, schedule, options, wet.JAC_DISP_EVERY if jac_disp_every is None else jac_disp_every,
                             jac_vel_every, method, with_t, grid_loads, quad_order)


def initial_state(FP):
    """The wet run's start: the mechanical states and integrals at zero, a full film (fill fraction 1)
    for the mass-conserving model's fill states (``n_theta`` of them after the 11 others)."""
    nt = n_theta(FP)
    # then (mass-conserving) the integral of the oil flowing in through the film's edges (m^3), and
    # (liner-film supply) those through each end of each side (models/film/supply.py)
    y = np.zeros(wet.N_STATE + nt + (1 if nt else 0) + (N_END_FLUX if FP[FP_SUPPLY] > 0.0 else 0))
    y[wet.N_STATE:wet.N_STATE + nt] = 1.0
    return y


def simulate_wet(params: Params, *, nes: bool = False, store: str = "default", evaluate: str = "all",
                 pressure: PressureTable | None = None, atol_vector=None) -> SimulationResult:
    """Integrate ``params.run.cycles`` engine cycles with the oil film on the skirt.

    Same parameters and result as :func:`pistones.analysis.backends.ode.run.simulate`;
    a failed integration (solver failure, film collapse, film solver not settling) returns
    ``success=False`` with the reason in ``message`` and the cycles completed so far.
    ``atol_vector``: as :func:`run_wet`'s (the rigid and the quasi-static elastic films; refused for the dynamic
    elastic skirt, whose content film has its own tolerances).
    """
    if params.lube.skirt == "elastic" and params.lube.elasticity == "dynamic":
        # the deflection as a state: the content film (docs/lubrication.md s.11.3.4)
        from pistones.analysis.backends.ode.content_run import simulate_dynamic

        if atol_vector is not None:
            raise ValueError("atol_vector is for the rigid film's run; the dynamic elastic skirt has its own weights")
        return simulate_dynamic(params, nes=nes, store=store, evaluate=evaluate, pressure=pressure)
    n = params.run.cycles
    table = pressure_table(params, pressure)
    sched = ode.cycle_schedule(params, table, n)
    store_mask, eval_mask = cycle_masks(n, store, evaluate, params.run.stat_cycles)
    keep_mask = store_mask | eval_mask
    warm_up()
    t0 = time.perf_counter()
    mc = params.lube.cavitation == "mass-conserving"
    fwork = film_work(pack_film_params(params)) if mc else None
    hist, cyc, y_end, stats = run_wet(params, nes=nes, schedule=sched, eval_mask=eval_mask, keep_mask=keep_mask,
                                      table=table, fwork=fwork, atol_vector=atol_vector)
    solve_s = time.perf_counter() - t0
    status = int(stats[S_STATUS])
    # the mass-conserving film's smallest fill fraction per cycle (its fill states at the step ends)
    fill = ("min_fill_fraction", "oil_balance_rel_residual", "asperity_share") \
        if params.lube.cavitation == "mass-conserving" else ()
    if params.lube.cavitation == "mass-conserving" and params.lube.supply == "liner-film":
        fill += SUPPLY_METRICS
    # f_A..f_D are the film's equivalent corner loads; the coupled film gives power_loss_mean
    res = package_loop(
        params, nes=nes, hist=hist, cyc=cyc, status=status, message=_STATUS.get(status, f"status {status}"),
        schedule=sched, store_mask=store_mask, eval_mask=eval_mask, channels=wet.CHANNELS_WET,
        fields=wet.CYCLE_FIELDS_WET,
        extra=("power_loss_mean", "min_film_thickness", "min_film_ts", "min_film_ats", *fill),
        long_names=dict.fromkeys(("f_A", "f_B", "f_C", "f_D"),
                                 "film load at the corner, statically equivalent (docs/lubrication.md s.7)"),
        solve_s=solve_s, stats={"integrator": "rosenbrock-w", "steps": int(stats[S_ACCEPTED]),
                                "rejected": int(stats[S_REJECTED]), "film_solves": int(stats[wet.S_FILM]),
                                "jacobians": int(stats[wet.S_JAC]),
                                "factorisations": int(stats[wet.S_FACT])},
        pressure_source=table.source, record={"kind": "3dof-nes" if nes else "2dof", "contact": "reynolds"})
    if mc:
        res.film_state.update(end_film_state(params, y_end, fwork))
    return res


def end_film_state(params: Params, y_end, fwork) -> dict:
    """The mass-conserving run's end for :class:`SimulationResult`'s ``film_state``: its state and, with the
    liner-film supply, both sides' liner film (m) on the liner cells' centres (m, up from the crank axis)."""
    out = {"y_end": np.array(y_end, copy=True)}
    if params.lube.supply == "liner-film":
        from pistones.models.film.supply import liner_grid, liner_slot

        FP = pack_film_params(params)
        n = int(FP[FP_LINER_N])
        o = liner_slot(FP)
        out["liner"] = fwork[o:o + 2 * n].reshape(2, n).copy()
        out["liner_x"] = liner_grid(FP)
    return out


def python_rhs_wet(params: Params, *, nes: bool, pressure: PressureTable | None = None):
    """The wet model's ``f(t, y)`` and Jacobian ``jac(t, y)`` over the six mechanical states, for
    scipy's implicit solvers (``solve_ivp(..., method="Radau", jac=jac)``): the compiled kernel
    called from Python, the Jacobian by :func:`.wet.jacobian` (exact film damping, differenced
    displacements). Valid from the first firing TDC to the pressure table's discontinuity."""
    P = pack_params(params, nes)
    FP = pack_film_params(params)
    if n_theta(FP):
        raise ValueError("python_rhs_wet: the mass-conserving film's fill states are not exposed here "
                         "(lube.cavitation = 'swift-stieber' only)")
    args = wet.make_args(P, pressure_table(params, pressure), FP, film_work(FP))
    fout = args.fout
    dy = np.zeros(wet.N_STATE)
    J = np.zeros((6, 6))
    scratch = np.zeros((3, max(wet.N_STATE, len(args.out))))

    def full(t, y6):
        y = np.zeros(wet.N_STATE)
        y[:6] = y6
        wet.rhs(t, y, args, dy, True)
        return y, dy.copy(), fout.copy()

    def rhs(t, y6):
        return full(t, y6)[1][:6]

    def jac(t, y6):
        y, f0, fbase = full(t, y6)
        wet.jacobian(t, y, f0, fbase, args, J, scratch)
        return J.copy()

    return rhs, jac
