"""The direct ODE's wet run on the Winkler skirt with the deflection as a state (the content film).

``lube.elasticity = "dynamic"`` (docs/lubrication.md s.11.3.4; the prototype of s.11.3.3 is
:func:`run_content`, the same engine). :func:`pistones.analysis.backends.ode.wet_run.simulate_wet`
dispatches here. The content states are stiff (s.11.3.2: up to ~4e5 1/s at the estimated stiffness,
~1e8 1/s at 1e14 Pa/m), so the whole system is integrated implicitly: by scipy's solvers stepped one
step at a time (``scipy.integrate.BDF``, the flooded edges' default, or ``Radau``), with the Jacobian of
:func:`_jac_analytic`, or, the liner-film supply's default (a one-step method: its liner changes between
steps), by the compiled Rosenbrock-W loop of :mod:`.content_rosw` (``method="ROS34PW2"``).

State (the wet run's layout, :mod:`.wet`): the six mechanical states, the four contact-work
integrals and the friction energy (``wet.N_STATE`` = 11, their rates the same kernel outputs as
:func:`.wet.rhs`'s), then the content of both skirt sides' fine half grids
(:func:`pistones.models.film.content_skirt.n_content`; start: a just-full film at zero pressure,
``c = c_0``, the analogue of the mass-conserving run's full fill), then the integrated edge inflow
(m^3), then, with the liner-film supply, the oil through each end of each side (m^3; TS top, TS
bottom, ATS top, ATS bottom). Right-hand side (:func:`dynamic_rhs`): the one kernel's mechanical rows,
:func:`pistones.models.equations.evaluate_given_loads`, with the loads of
:func:`~pistones.models.film.content_skirt.content_skirt_loads` (lateral force, moment about the pin,
friction), the equivalent corner loads and the work rates packed by the helper
:func:`~pistones.models.equations.evaluate_film` uses (:func:`~pistones.models.equations.pack_film_outputs`),
plus the content rates and the fluxes.

Recorded as the wet run records (:func:`.wet.integrate_wet`), with its own compiled pieces: the
output grid's points (:func:`.wet._accumulate_film_point`, :func:`.wet._store_film_point`; the state
from the solver's dense output, the loads from the kernel at that state), at every accepted step's end
the asperity onsets, film minima and smallest fill (:func:`.wet._count_asperity_onsets`,
:func:`.wet._fold_film_minima`), the asperity share's trapezoid (:func:`.wet._fill_step`), and per
cycle :func:`.wet._close_cycle_wet`; the oil balances are :func:`.wet._fill_close`'s formulas with the
content's oil ``sum A c`` in place of the rigid gap's ``sum theta h dA`` (:func:`_oil_close`).
The liner film is :mod:`pistones.models.film.supply`'s, exchanged after every accepted step by
:func:`~pistones.models.film.supply.liner_exchange` from the integrated end fluxes.

A compliance matrix (``lube.compliance_file``, docs/lubrication.md s.11.3.6) changes the kernel's node algebra
(:func:`~pistones.models.film.content.matrix_fields`) and :func:`_jac_analytic`'s content columns (by differences:
a node's fields depend on every content of its side), nothing else.

Not included: the Richardson half grid (the loads are the fine grid's; compare with
``lube.richardson = 0``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from pistones.models.equations import (I_D, I_L, I_OMEGA, I_R, N_OUT_FILM, O_POWER, evaluate_given_loads,
                                       pack_film_outputs, pack_params)
from pistones.models.film import content_skirt as cs
from pistones.models.film.asperity import LAMBDA_FIT_MAX
from pistones.models.film import content as C_
from pistones.models.film.skirt import FP_HALF_ARC as FP_HALF_ARC_, FP_NC as FP_NC_, FP_NY as FP_NY_
from pistones.models.film.skirt import FP_ETA as FP_ETA_, FP_HF as FP_HF_, FP_KASP as FP_KASP_, FP_R as FP_R_
from pistones.models.film.skirt import (FP_C, FP_KMAT, FP_LINER_FILM, FP_LINER_N, FP_LS, FP_SIGMA, N_END_FLUX,
                                        N_OUT as N_FILM_OUT, OUT_F_FRIC, OUT_F_LAT, OUT_H_MIN_ATS, OUT_H_MIN_TS,
                                        OUT_M_PIN, OUT_W_ATS, OUT_W_TS, OUT_WA_ATS, OUT_WA_TS, pack_film_params)
from pistones.models.film.supply import ends_film as _g_ends, liner_exchange, liner_grid, liner_oil_volume
from pistones.models.kinematics import slider_crank
from pistones.models.params import Params
from pistones.models.pressure import PressureTable, pressure_table

from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import wet
from pistones.analysis.backends.ode.loop import grid_stop, history_rows, open_cycle
from pistones.analysis.backends.ode.wet import (_A_W, _A_WA, _F_ASP, _F_FILL, _F_LEAK, _F_LINER_MEAN, _F_LINER_MIN,
                                                _F_LINER_V, _F_MASS, _F_OIL, N_STATE, _accumulate_film_point,
                                                _close_cycle_wet, _count_asperity_onsets, _fill_step,
                                                _fold_film_minima, _new_cycle_metrics_wet, _store_film_point, _x_top)

#: the six mechanical states (of the wet run's eleven)
N_MECH = 6
#: the pin's kinematics, compiled here from the public function (equations' own copy is private)
_crank = numba.njit(cache=True, inline="always")(slider_crank)
#: :func:`run_content`'s step history (one row per accepted solver step)
HIST = ("t", "crank_angle_deg", "e_t", "e_b", "e_t_dot", "e_b_dot", "e_t_ddot", "e_b_ddot", "h_min_TS", "h_min_ATS",
        "F_lat", "M_pin", "F_fric", "W_TS", "W_ATS", "Wa_TS", "Wa_ATS", "oil_volume", "oil_inflow", "n_full")
#: status codes (the wet run's, :data:`.wet.STATUS_WET`, and the dry ones)
STATUS = {0: "success", -1: "too many steps", -2: "step size underflow", -3: "non-finite state", **wet.STATUS_WET}


def layout(FP, supply: bool) -> dict:
    """Where the states sit: ``content`` (slice), ``inflow`` (index), ``ends`` (slice, empty without supply), ``n``."""
    nc = cs.n_content(FP)
    q = N_STATE + nc
    ne = N_END_FLUX if supply else 0
    return {"content": slice(N_STATE, q), "inflow": q, "ends": slice(q + 1, q + 1 + ne), "n": q + 1 + ne}


@numba.njit(cache=True)
def dynamic_rhs(t, y, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, dy):
    """``dy = f(t, y)`` of the content-film wet run (module docstring).

    ``fout`` receives the film channels (:data:`.skirt.OUT_NAMES`), ``og`` (``N_OUT_FILM``) the rows' outputs in
    :func:`~pistones.models.equations.evaluate_film`'s layout, ``extra`` (:data:`.content_skirt.N_EXTRA`) the
    content kernel's balances; ``g_ends`` the liner film ahead of the four ends (used if ``supply``).
    """
    nc = y.shape[0] - N_STATE - 1 - (N_END_FLUX if supply else 0)
    xd = _crank(P[I_OMEGA] * t, P[I_OMEGA], P[I_R], P[I_L], P[I_D])[1]
    c = y[N_STATE:N_STATE + nc]
    dc = dy[N_STATE:N_STATE + nc]
    if supply:
        cs.content_skirt_loads_supply(y[0], y[1], xd, FP, comp, c, dc, work, fout, extra, g_ends)
    else:
        cs.content_skirt_loads(y[0], y[1], xd, FP, comp, c, dc, work, fout, extra)
    evaluate_given_loads(t, y, P, th0, step, ptab, dptab, off, fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC], og)
    pack_film_outputs(og, fout, og[7], og[9], og[10], y[3], y[4], P)     # F_G, x_pin', p as evaluate_given_loads set them
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = og[0]
    dy[4] = og[1]
    dy[5] = og[2]
    dy[6] = og[11]
    dy[7] = og[12]
    dy[8] = og[13]
    dy[9] = og[14]
    dy[10] = og[O_POWER]
    dy[N_STATE + nc] = extra[cs.CW_QIN]
    if supply:
        for k in range(N_END_FLUX):
            dy[N_STATE + nc + 1 + k] = extra[cs.CW_END + k]


@numba.njit(cache=True, inline="always")
def _difference_column(k, t, y, yy, f0, d, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends,
                       supply, scale, J):
    """Column ``k`` of the Jacobian by a one-sided difference of :func:`dynamic_rhs` (state ``k`` stepped by
    ``scale[k]``; ``f0`` the rates at ``y``, ``yy`` a copy of ``y``, left as it was, ``d`` scratch), every row."""
    hk = scale[k]
    yy[k] = y[k] + hk
    dynamic_rhs(t, yy, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, d)
    for i in range(y.shape[0]):
        J[i, k] = (d[i] - f0[i]) / hk
    yy[k] = y[k]


@numba.njit(cache=True)
def _jac_dense(t, y, f0, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, scale,
               ncols, J):
    """The Jacobian's first ``ncols`` columns (the mechanical states, the quadratures, the contents) by one-sided
    differences of :func:`dynamic_rhs` (column ``k`` stepped by ``scale[k]``); the later columns (the inflow
    integrals) are zero: nothing depends on them."""
    J[:, :] = 0.0
    yy = y.copy()
    d = np.empty(y.shape[0])
    for k in range(ncols):
        if 6 <= k < N_STATE:
            continue               # the quadratures: nothing depends on them
        _difference_column(k, t, y, yy, f0, d, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra,
                           g_ends, supply, scale, J)


@numba.njit(cache=True)
def _jac_analytic(t, y, f0, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, scale,
                  J, jac5, scratch, G):
    """The Jacobian (dense array ``J``, mostly zero): the six mechanical columns by one-sided differences of
    :func:`dynamic_rhs` (every row); with a compliance matrix (``FP[FP_KMAT]``) the content columns too, else
    analytic: the content block
    :func:`pistones.models.film.content.content_jacobian` (exact for the partition, the supply's edge fill held),
    the mechanical rows through the rows' load derivatives (three cheap differences of
    :func:`~pistones.models.equations.evaluate_given_loads`) times
    :func:`~pistones.models.film.content_skirt.load_gradient`; the inflow integral's row is the area-weighted sum
    of the content rows (exactly what its rate is, so the film's oil minus the inflow, a linear invariant, stays
    one in the Newton iterations); the quadratures' and end fluxes' content columns are zero (nothing feeds back
    from them)."""
    n = y.shape[0]
    nc = n - N_STATE - 1 - (N_END_FLUX if supply else 0)
    J[:, :] = 0.0
    yy = y.copy()
    d = np.empty(n)
    for k in range(N_MECH):
        _difference_column(k, t, y, yy, f0, d, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra,
                           g_ends, supply, scale, J)
    if FP[FP_KMAT] > 0.0:
        # a compliance matrix couples every content of a side to every other (models/film/content.py,
        # matrix_fields): the content columns by differences too, every row
        for k in range(N_STATE, N_STATE + nc):
            _difference_column(k, t, y, yy, f0, d, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og,
                               extra, g_ends, supply, scale, J)
        dynamic_rhs(t, y, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, d)
        _inflow_row(J, n, nc, FP)
        return
    # the base point again (the work's fields and the loads at y)
    dynamic_rhs(t, y, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, d)
    fl, mp, ff = fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC]
    m, ny = int(FP[FP_NC_]) // 2, int(FP[FP_NY_])
    nu = m * (ny - 1)
    dxx = FP[FP_R_] * 2.0 * FP[FP_HALF_ARC_] / (2 * m)
    dyy = FP[FP_LS] / ny
    u = og[9]
    for s in range(2):
        hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = cs._side_views(work, s, m, ny)
        C_.content_jacobian(c, hrn, hrx, hry, tbc, dxx, dyy, FP[FP_ETA_], u, comp, FP[FP_KASP_], 1.0 / FP[FP_SIGMA],
                            FP[FP_HF_], True, 1.0, jac5, scratch)
        for i in range(1, m + 1):
            for j in range(1, ny):
                r = N_STATE + s * nu + (i - 1) * (ny - 1) + (j - 1)
                J[r, r] = jac5[0, i, j]
                if i > 1:
                    J[r, r - (ny - 1)] = jac5[1, i, j]
                if i < m:
                    J[r, r + (ny - 1)] = jac5[2, i, j]
                if j > 1:
                    J[r, r - 1] = jac5[3, i, j]
                if j < ny - 1:
                    J[r, r + 1] = jac5[4, i, j]
    # the rows' dependence on the loads (linear), then on the contents through the loads
    cs.load_gradient(y[0], y[1], u, FP, comp, y[N_STATE:N_STATE + nc], work, G)
    o0 = np.empty(N_OUT_FILM)
    o1 = np.empty(N_OUT_FILM)
    evaluate_given_loads(t, y, P, th0, step, ptab, dptab, off, fl, mp, ff, o0)
    B = np.empty((3, 3))
    for q in range(3):
        dl = 1.0
        evaluate_given_loads(t, y, P, th0, step, ptab, dptab, off, fl + (dl if q == 0 else 0.0),
                             mp + (dl if q == 1 else 0.0), ff + (dl if q == 2 else 0.0), o1)
        for r in range(3):
            B[r, q] = (o1[r] - o0[r]) / dl
    for k in range(nc):
        for r in range(3):
            J[3 + r, N_STATE + k] = B[r, 0] * G[0, k] + B[r, 1] * G[1, k] + B[r, 2] * G[2, k]
    _inflow_row(J, n, nc, FP)


@numba.njit(cache=True)
def _inflow_row(J, n, nc, FP):
    """The inflow integral's row of ``J``: 2 sum_k A_k (the content rows), both whole sides."""
    m, ny = int(FP[FP_NC_]) // 2, int(FP[FP_NY_])
    nu = m * (ny - 1)
    dA = FP[FP_R_] * 2.0 * FP[FP_HALF_ARC_] / (2 * m) * (FP[FP_LS] / ny)
    iq = N_STATE + nc
    for col in range(n):
        acc = 0.0
        for k in range(nc):
            kk = k % nu
            area = dA * (0.5 if kk // (ny - 1) == m - 1 else 1.0)
            acc += area * J[N_STATE + k, col]
        J[iq, col] = 2.0 * acc


@numba.njit(cache=True)
def _grid_points(ts, Y, js, gpc, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply,
                 dy, cyc, hist, store_row, eval_mask, store_mask):
    """Evaluate, fold and store the output grid's points ``js`` (times ``ts``, states ``Y[:, k]`` from the
    step's dense output): the kernel at each point's state, then :func:`.wet._accumulate_film_point` /
    :func:`.wet._store_film_point` as the wet run does."""
    for q in range(js.shape[0]):
        j = js[q]
        gc = j // gpc
        yg = Y[:, q].copy()
        dynamic_rhs(ts[q], yg, P, th0, step, ptab, dptab, off, FP, comp, work, fout, og, extra, g_ends, supply, dy)
        if eval_mask[gc]:
            _accumulate_film_point(cyc, gc, yg, og, P)
        if store_mask[gc]:
            _store_film_point(hist, store_row[gc] + j - gc * gpc, ts[q], yg, og)


@numba.njit(cache=True)
def _step_end(y0, y1, fbase, fend, h, cyc, c, evaluated, th_min, h_asp, acc):
    """An accepted step's bookkeeping at its end: the asperity onsets between its ends, the film minima and the
    smallest fill (evaluated cycles), the asperity share's trapezoid. Returns the smaller film minimum."""
    h_ts1 = fend[OUT_H_MIN_TS]
    h_ats1 = fend[OUT_H_MIN_ATS]
    _count_asperity_onsets(fbase[OUT_H_MIN_TS], fbase[OUT_H_MIN_ATS], h_ts1, h_ats1, y1, h_asp, cyc, c)
    if evaluated:
        _fold_film_minima(cyc, c, h_ts1, h_ats1)
        if th_min < cyc[c, _F_FILL]:
            cyc[c, _F_FILL] = th_min
    _fill_step(h, fbase, fend, acc)
    return min(h_ts1, h_ats1)


@numba.njit(cache=True)
def _oil_close(cyc, c, v0, v_end, q0, q_end, e0, e_end, vl0, vl_end, liner, acc):
    """An evaluated cycle's oil balances and liner figures: :func:`.wet._fill_close`'s formulas with the content's
    oil (``v0``, ``v_end``: ``sum A c`` of both whole sides), the integrated edge inflow ``q0``, ``q_end`` and end
    fluxes ``e0``, ``e_end`` (their sums), the liner's oil ``vl0``, ``vl_end`` and film ``liner`` (empty: flooded)."""
    q_in = q_end - q0
    cyc[c, _F_OIL] = abs((v_end - v0) - q_in) / v0
    cyc[c, _F_ASP] = acc[_A_WA] / acc[_A_W] if acc[_A_W] > 0.0 else 0.0
    for f in (_F_MASS, _F_LINER_V, _F_LINER_MIN, _F_LINER_MEAN, _F_LEAK):
        cyc[c, f] = 0.0
    if liner.shape[0] > 0:
        side = q_in - (e_end - e0)
        cyc[c, _F_MASS] = abs((v_end - v0) + (vl_end - vl0) - side) / (v0 + vl0)
        cyc[c, _F_LINER_V] = vl_end
        g_min = np.inf
        g_sum = 0.0
        for k in range(liner.shape[0]):
            g_min = min(g_min, liner[k])
            g_sum += liner[k]
        cyc[c, _F_LINER_MIN] = g_min
        cyc[c, _F_LINER_MEAN] = g_sum / liner.shape[0]
        cyc[c, _F_LEAK] = -side


@dataclass
class DynamicRun:
    """What :func:`integrate_dynamic` returns: the wet run's record (``hist`` rows on the output grid in
    :data:`.wet.CHANNELS_WET`, ``cyc`` in :data:`.wet.CYCLE_FIELDS_WET`), the end state and liner film, the
    status and counts, and (if asked) one row per accepted step (:data:`HIST`) and the segments' dense output."""

    hist: np.ndarray
    cyc: np.ndarray
    y_end: np.ndarray
    liner: np.ndarray
    status: int
    message: str
    stats: dict
    steps_rows: list = field(default_factory=list)
    sol: list = field(default_factory=list)
    segments: list = field(default_factory=list)


def film_area(FP) -> float:
    """Both whole skirt sides' film area (m^2), ``2 R arc L_s``: the inflow integrals' absolute tolerance is the
    contents' times this (the prototype counted it twice)."""
    from pistones.models.film.skirt import FP_HALF_ARC, FP_R

    return 2.0 * FP[FP_R] * 2.0 * FP[FP_HALF_ARC] * FP[FP_LS]


def default_method(params: Params) -> str:
    """The solver for a run: with the liner-film supply ``"ROS34PW2"``, the compiled Rosenbrock-W stepper of
    :mod:`.content_rosw` (a one-step method, as the liner, and so the right-hand side, changes between steps;
    ~4x faster than scipy's Radau with the cycle metrics within Radau's own tolerance scatter, docs/lubrication.md
    s.11.3.4), else ``"BDF"`` (flooded: ROS34PW2 is faster there too, but BDF is the more accurate at the same
    rtol, its metrics' own tolerance scatter smaller than ROS34PW2's difference from it)."""
    return "ROS34PW2" if params.lube.supply == "liner-film" else "BDF"


def hist_row(t, y, omega, og, fout, extra, iq) -> tuple:
    """One :data:`HIST` row (``step_rows``) from the kernel's outputs at ``(t, y)``."""
    return (t, math.degrees(omega * t), y[0], y[1], y[3], y[4], og[0], og[1], fout[OUT_H_MIN_TS], fout[OUT_H_MIN_ATS],
            fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC], fout[OUT_W_TS], fout[OUT_W_ATS], fout[OUT_WA_TS],
            fout[OUT_WA_ATS], extra[cs.CW_V], y[iq], extra[cs.CW_NFULL])


def segments(schedule, t_stop):
    """The schedule's segments as every stepper of the dynamic run walks them: ``(sg, t0, t1, off, ci)`` (index,
    start, end cut at ``t_stop``, offset, cycle), until a segment is empty."""
    for sg in range(schedule.seg_t0.shape[0]):
        t0 = float(schedule.seg_t0[sg])
        t1 = float(min(schedule.seg_t1[sg], t_stop))
        if t1 <= t0:
            return
        yield sg, t0, t1, float(schedule.seg_off[sg]), int(schedule.seg_cycle[sg])


def oil_start(extra, y, iq, ends, FP, liner, supply) -> dict:
    """A cycle's oil at its start (the kernel's outputs ``extra`` at ``y``): the film's, the inflow integral, the
    end fluxes' and the liner's, as :func:`_oil_close` reads them."""
    return {"v": extra[cs.CW_V], "q": y[iq], "e": float(np.sum(y[ends])),
            "vl": liner_oil_volume(FP, liner) if supply else 0.0}


def close_segment(S, schedule, sg, ci, t1, y, off, t_cycle0, evaluated, oil0, evaluate):
    """A segment's end for every stepper of the dynamic run: if its cycle ends there, close the cycle's metrics and,
    if the cycle is evaluated, its oil balances (``S`` :func:`run_setup`'s namespace; ``evaluate(t, y, off)`` the
    kernel at the cycle's end, into ``S.extra``)."""
    ends_cyc = sg == schedule.seg_t0.shape[0] - 1 or int(schedule.seg_cycle[sg + 1]) != ci
    if ends_cyc and t1 >= float(schedule.seg_t1[sg]):
        _close_cycle_wet(S.cyc, ci, y, S.w_start, t1 - t_cycle0, evaluated)
        if evaluated:
            evaluate(t1, y, off)
            _oil_close(S.cyc, ci, oil0["v"], S.extra[cs.CW_V], oil0["q"], y[S.iq], oil0["e"], float(np.sum(y[S.ends])),
                       oil0["vl"], liner_oil_volume(S.FP, S.liner) if S.supply else 0.0, S.liner, S.acc)


def run_setup(params: Params, *, nes, schedule, eval_mask, keep_mask, table, k, y0, liner0, atol_mech, atol_content,
              rtol, max_step_deg, max_steps):
    """What every stepper of the dynamic run sets up alike (:func:`integrate_dynamic`, and
    :func:`.content_rosw.integrate_rosw`): the packed parameters and layout, the start, the kernel's work arrays,
    the Jacobian's, the tolerances and difference steps, the step limits and the records. Returns a namespace."""
    from types import SimpleNamespace

    k = float(params.lube.skirt_stiffness if k is None else k)
    if not (k > 0.0 and math.isfinite(k)):
        raise ValueError(f"skirt stiffness must be finite and > 0 Pa/m, got {k!r}")
    supply = params.lube.supply == "liner-film"
    comp = 1.0 / k
    FP = pack_film_params(params, richardson=False)
    work = cs.work_for(params, FP)
    lay = layout(FP, supply)
    n = lay["n"]
    nc = cs.n_content(FP)
    iq = lay["inflow"]
    omega = params.engine.omega
    if y0 is None:
        y = np.zeros(n)
        y[lay["content"]] = cs.initial_content(FP, comp, 0.0, 0.0, work=work)
    else:
        y = np.array(y0, dtype=float)
        if y.shape != (n,):
            raise ValueError(f"y0 has {y.size} states, the run has {n}")
    n_liner = int(FP[FP_LINER_N]) if supply else 0
    if supply:
        liner = np.full(2 * n_liner, FP[FP_LINER_FILM]) if liner0 is None else np.array(liner0, float).ravel()
    else:
        liner = np.zeros(0)
    m_, ny_ = int(FP[FP_NC_]) // 2, int(FP[FP_NY_])
    area = film_area(FP)
    atol = np.empty(n)
    atol[:N_MECH] = ode.atol_vector(params) if atol_mech is None else atol_mech
    atol[N_MECH:N_STATE] = 1e30             # the quadratures: no error control (the wet run's stages)
    if atol_content is None:
        atol_content = params.solver.content_atol
    atol[lay["content"]] = atol_content
    atol[iq:] = atol_content * area
    # the end fluxes feed nothing back within a step (the liner is exchanged between steps) and the oil balance does
    # not rest on them (the film's inflow integral does): no error control, as the quadratures
    atol[lay["ends"]] = 1e30
    # difference steps: ~sqrt(eps) of each state's scale
    scale = np.empty(n)
    scale[:3] = 1e-11
    scale[3:6] = 1e-8
    scale[N_MECH:] = 1.0
    scale[lay["content"]] = 1e-14 if k > 5e12 else 1e-13
    max_step = math.inf if max_step_deg is None else math.radians(max_step_deg) / omega
    hist, store_row = history_rows(schedule.n_cycles, schedule.grid_per_cycle, keep_mask, len(wet.CHANNELS_WET))
    return SimpleNamespace(
        k=k, supply=supply, comp=comp, P=pack_params(params, nes), FP=FP, lay=lay, n=n, nc=nc, iq=iq,
        ends=lay["ends"], omega=omega, y=y, liner=liner, g=np.zeros(4), work=work,
        fout=np.zeros(N_FILM_OUT), og=np.zeros(N_OUT_FILM), extra=np.zeros(cs.N_EXTRA), m=m_, ny=ny_,
        Jd=np.zeros((n, n)), jac5=np.zeros((5, m_ + 1, ny_ + 1)), scratch6=np.zeros((6, m_ + 1, ny_ + 1)),
        Gl=np.zeros((3, nc)), th0=table.theta0_deg, stp=table.step_deg, ptab=table.p, dptab=table.dp, atol=atol,
        rtol=params.solver.rtol if rtol is None else rtol, scale=scale, max_step=max_step,
        max_steps=ode_max_steps(schedule) if max_steps is None else max_steps,
        h_asp=LAMBDA_FIT_MAX * FP[FP_SIGMA], c_cl=FP[FP_C], gpc=schedule.grid_per_cycle, grid_dt=schedule.grid_dt,
        hist=hist, store_row=store_row, cyc=_new_cycle_metrics_wet(schedule.n_cycles, eval_mask),
        w_start=np.zeros(5), acc=np.zeros(10), fbase=np.zeros(N_FILM_OUT))


def integrate_dynamic(params: Params, *, nes: bool, schedule, eval_mask, keep_mask, table: PressureTable, k=None,
                      method=None, rtol=None, atol_mech=None, atol_content=None, max_step_deg=wet.MAX_STEP_DEG,
                      t_stop=math.inf, step_rows=False, dense=False, progress=None, y0=None, liner0=None,
                      max_steps=None, jacobian="analytic") -> DynamicRun:
    """Integrate the content-film wet run over ``schedule`` (module docstring).

    ``k`` the Winkler stiffness (Pa/m; default ``lube.skirt_stiffness``); ``method`` ``"BDF"`` or ``"Radau"``
    (scipy's), or ``"ROS34PW2"`` (:func:`.content_rosw.integrate_rosw`, compiled; no ``dense``; ``max_steps``
    counts attempts there) (default :func:`default_method`); ``rtol`` (default ``solver.rtol``); ``atol_mech`` the six mechanical
    absolute tolerances (default :func:`.integrator.atol_vector`, the wet run's); ``atol_content`` the contents'
    (m; default ``solver.content_atol``; the film's inflow integral's is this times both sides' film area); the quadratures and the end fluxes
    have no error control (as the quadratures in the wet run); ``max_step_deg`` the step cap (crank degrees;
    the wet run's 0.5 by default, so that the asperity onsets are judged as often); ``t_stop`` stops early (s); ``step_rows`` records :data:`HIST` per
    step, ``dense`` keeps the dense output; ``progress(deg)`` at each segment's end; ``y0``, ``liner0`` a start
    (default: rest, a just-full film, the liner at ``lube.liner_film``); ``jacobian`` ``"analytic"`` (the
    content block and the loads' content gradient analytic, the mechanical columns differenced: :func:`_jac_analytic`)
    or ``"differences"`` (every column by one-sided differences: :func:`_jac_dense`), handed to scipy as a sparse
    matrix (its LU is SuperLU's).
    """
    import scipy.sparse as sp
    from scipy.integrate import BDF, OdeSolution, Radau

    method = default_method(params) if method is None else method
    if method == "ROS34PW2":
        from pistones.analysis.backends.ode.content_rosw import integrate_rosw

        return integrate_rosw(params, nes=nes, schedule=schedule, eval_mask=eval_mask, keep_mask=keep_mask,
                              table=table, k=k, rtol=rtol, atol_mech=atol_mech, atol_content=atol_content,
                              max_step_deg=max_step_deg, t_stop=t_stop, step_rows=step_rows, dense=dense,
                              progress=progress, y0=y0, liner0=liner0, max_steps=max_steps, jacobian=jacobian)
    solver_cls = {"BDF": BDF, "Radau": Radau}.get(method)
    if solver_cls is None:
        raise ValueError(f"method {method!r}: use 'BDF', 'Radau' or 'ROS34PW2'")
    if jacobian not in ("analytic", "differences"):
        raise ValueError(f"jacobian {jacobian!r}: use 'analytic' or 'differences'")
    S = run_setup(params, nes=nes, schedule=schedule, eval_mask=eval_mask, keep_mask=keep_mask, table=table, k=k, y0=y0,
                  liner0=liner0, atol_mech=atol_mech, atol_content=atol_content, rtol=rtol,
                  max_step_deg=max_step_deg, max_steps=max_steps)
    k, supply, comp, P, FP, n, nc, iq, ends = S.k, S.supply, S.comp, S.P, S.FP, S.n, S.nc, S.iq, S.ends
    omega, y, liner, g, work, fout, og, extra = S.omega, S.y, S.liner, S.g, S.work, S.fout, S.og, S.extra
    Jd, jac5, scratch6, Gl, th0, stp, ptab, dptab = S.Jd, S.jac5, S.scratch6, S.Gl, S.th0, S.stp, S.ptab, S.dptab
    atol, rtol, scale, max_step, max_steps = S.atol, S.rtol, S.scale, S.max_step, S.max_steps
    h_asp, c_cl = S.h_asp, S.c_cl
    gpc, grid_dt, hist, store_row, cyc, w_start, acc, fbase = (S.gpc, S.grid_dt, S.hist, S.store_row, S.cyc, S.w_start,
                                                               S.acc, S.fbase)
    dy = np.zeros(n)
    ncols = N_STATE + nc
    counts = {"steps": 0, "nfev": 0, "njev": 0, "nlu": 0, "book": 0}
    rows, sols, segs = [], [], []
    status, message = 0, "success"
    oil0 = {}

    def evaluate(t, yv, off):
        dynamic_rhs(t, yv, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, dy)
        counts["book"] += 1
        return dy

    def record_row(t, yv):
        rows.append(hist_row(t, yv, omega, og, fout, extra, iq))

    if supply:
        _g_ends(FP, liner, _x_top(float(schedule.seg_t0[0]), P, FP), g)
    cur_cycle = -1
    t_cycle0 = float(schedule.seg_t0[0])
    t_wall = time.perf_counter()
    evaluate(float(schedule.seg_t0[0]), y, float(schedule.seg_off[0]))
    if step_rows:
        record_row(float(schedule.seg_t0[0]), y)
    for sg, t0, t1, off, ci in segments(schedule, t_stop):
        evaluated = bool(eval_mask[ci])
        need_grid = bool(eval_mask[ci] or keep_mask[ci])
        if ci != cur_cycle:
            open_cycle(w_start, y)
            acc[:] = 0.0
            evaluate(t0, y, off)
            oil0 = oil_start(extra, y, iq, ends, FP, liner, supply)
            cur_cycle = ci
            t_cycle0 = t0
        evaluate(t0, y, off)
        fbase[:] = fout

        def fun(t, yv, off=off):
            d = np.empty(n)
            dynamic_rhs(t, yv, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, d)
            return d

        def jac(t, yv, off=off):
            f0 = fun(t, yv)
            if jacobian == "analytic":
                _jac_analytic(t, yv, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                              scale, Jd, jac5, scratch6, Gl)
            else:
                _jac_dense(t, yv, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                           scale, ncols, Jd)
            return sp.csc_matrix(Jd)

        solver = solver_cls(fun, t0, y, t1, rtol=rtol, atol=atol, jac=jac, max_step=max_step)
        jg = int(schedule.seg_j0[sg])
        full_seg = t1 >= float(schedule.seg_t1[sg])
        j_end = int(schedule.seg_j1[sg])
        seg_ts, seg_interp = [t0], []
        while solver.status == "running":
            if counts["steps"] >= max_steps:
                status, message = -1, STATUS[-1]
                break
            msg = solver.step()
            if solver.status == "failed":
                status = -2
                message = f"{method} stopped at {math.degrees(omega * solver.t):.3f} deg: {msg}"
                break
            counts["steps"] += 1
            ta, tb = float(solver.t_old), float(solver.t)
            ya, yb = y, solver.y.copy()
            if not np.all(np.isfinite(yb)):
                status, message = -3, STATUS[-3]
                break
            last = solver.status == "finished" and full_seg      # (a run stopped at t_stop takes no later points)
            interp = solver.dense_output() if (need_grid or dense) else None
            if dense:
                seg_ts.append(tb)
                seg_interp.append(interp)
            # the step's end
            evaluate(tb, yb, off)
            fend = fout.copy()
            h_min = _step_end(ya, yb, fbase, fend, tb - ta, cyc, ci, evaluated, extra[cs.CW_THMIN], h_asp, acc)
            if h_min < -c_cl:
                status, message = -5, STATUS[-5]
                y = yb
                break
            if step_rows:
                record_row(tb, yb)
            if need_grid and j_end > jg:
                j_stop = grid_stop(jg, j_end, tb, last, grid_dt)
                if j_stop > jg:
                    js = np.arange(jg, j_stop)
                    ts = js * grid_dt
                    Y = interp(np.clip(ts, ta, tb))
                    if Y.ndim == 1:
                        Y = Y[:, None]
                    _grid_points(ts, Y, js, gpc, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g,
                                 supply, np.zeros(n), cyc, hist, store_row, eval_mask, keep_mask)
                    counts["book"] += js.size
                    jg = j_stop
            if supply:
                # the liner gives and takes the ends' oil of the step, then the ends' fill for the next step
                acc[5] += liner_exchange(FP, liner, yb[ends] - ya[ends], _x_top(ta, P, FP), _x_top(tb, P, FP))
                _g_ends(FP, liner, _x_top(tb, P, FP), g)
                f_new = evaluate(tb, yb, off).copy()
                if method == "Radau":
                    solver.f = f_new            # the step end's slope with the new edge fill (Radau's error estimate)
                fbase[:] = fout
            else:
                fbase[:] = fend
            y = yb
        counts["nfev"] += solver.nfev
        counts["njev"] += solver.njev
        counts["nlu"] += solver.nlu
        if dense and seg_interp:
            sols.append(OdeSolution(np.array(seg_ts), seg_interp))
            segs.append((t0, seg_ts[-1]))
        if status != 0:
            break
        if progress is not None:
            progress(math.degrees(omega * t1))
        close_segment(S, schedule, sg, ci, t1, y, off, t_cycle0, evaluated, oil0, evaluate)
        if t1 >= t_stop:
            break
    per_jac = N_MECH + 1 if jacobian == "analytic" else ncols - (N_STATE - N_MECH)
    stats = {"integrator": f"scipy-{method.lower()}", "steps": counts["steps"], "film_solves": counts["nfev"]
             + counts["njev"] * per_jac + counts["book"], "rhs_evaluations": counts["nfev"],
             "jacobians": counts["njev"], "factorisations": counts["nlu"], "liner_deficit": float(acc[5]),
             "wall_s": time.perf_counter() - t_wall}
    return DynamicRun(hist=hist, cyc=cyc, y_end=y, liner=liner, status=status, message=message, stats=stats,
                      steps_rows=rows, sol=sols, segments=segs)


def ode_max_steps(schedule) -> int:
    """The wet run's step limit for a schedule (:data:`.run.MAX_STEPS_PER_CYCLE` per cycle)."""
    from pistones.analysis.backends.ode.run import MAX_STEPS_PER_CYCLE

    return MAX_STEPS_PER_CYCLE * int(schedule.n_cycles)


def simulate_dynamic(params: Params, *, nes: bool = False, store: str = "default", evaluate: str = "all",
                     pressure: PressureTable | None = None, method=None):
    """The wet run with ``lube.elasticity = "dynamic"``: :func:`integrate_dynamic` over ``run.cycles`` packaged as a
    :class:`~pistones.analysis.backends.result.SimulationResult` by the wet run's packaging
    (:func:`.record.package_loop`), with the same history channels, cycle metrics and ``film_state``."""
    from pistones.analysis.backends.ode.record import package_loop
    from pistones.analysis.backends.result import FILL_METRICS, SUPPLY_METRICS, cycle_masks

    nc_ = params.run.cycles
    table = pressure_table(params, pressure)
    sched = ode.cycle_schedule(params, table, nc_)
    store_mask, eval_mask = cycle_masks(nc_, store, evaluate, params.run.stat_cycles)
    keep_mask = store_mask | eval_mask
    t0 = time.perf_counter()
    r = integrate_dynamic(params, nes=nes, schedule=sched, eval_mask=eval_mask, keep_mask=keep_mask, table=table,
                          method=method)
    solve_s = time.perf_counter() - t0
    fill = FILL_METRICS + (SUPPLY_METRICS if params.lube.supply == "liner-film" else ())
    stats = {k: v for k, v in r.stats.items() if k != "wall_s"}
    res = package_loop(
        params, nes=nes, hist=r.hist, cyc=r.cyc, status=r.status, message=r.message, schedule=sched,
        store_mask=store_mask, eval_mask=eval_mask, channels=wet.CHANNELS_WET, fields=wet.CYCLE_FIELDS_WET,
        extra=("power_loss_mean", "min_film_thickness", "min_film_ts", "min_film_ats", *fill),
        long_names=dict.fromkeys(("f_A", "f_B", "f_C", "f_D"),
                                 "film load at the corner, statically equivalent (docs/lubrication.md s.7)"),
        solve_s=solve_s, stats=stats, pressure_source=table.source,
        record={"kind": "3dof-nes" if nes else "2dof", "contact": "reynolds"})
    res.film_state.update(end_state(params, r))
    return res


def end_state(params: Params, r: DynamicRun) -> dict:
    """``film_state`` of a dynamic run: ``content_end`` (its state vector: the content layout of :func:`layout`,
    not the mass-conserving run's ``y_end``) and, with the liner-film supply, ``liner`` and ``liner_x`` as
    :func:`.wet_run.end_film_state` gives them."""
    out = {"content_end": np.array(r.y_end, copy=True)}
    if params.lube.supply == "liner-film":
        FP = pack_film_params(params, richardson=False)
        out["liner"] = r.liner.reshape(2, -1).copy()
        out["liner_x"] = liner_grid(FP)
    return out


# ---------------------------------------------------------------------------------------------- the prototype API

@dataclass
class ContentRunResult:
    """What :func:`run_content` returns: ``hist`` (dict of arrays, :data:`HIST`), the solver's counts, the
    status, wall time, and the oil balance ``(V(t) - V(0)) - (Q(t) - Q(0))`` over ``V(0)``."""

    hist: dict
    nfev: int
    njev: int
    nlu: int
    steps: int
    wall_s: float
    success: bool
    message: str
    sol: list = field(default_factory=list)
    segments: list = field(default_factory=list)
    k: float = 0.0
    n_state: int = 0
    run: DynamicRun | None = None

    def oil_balance_rel(self):
        """``max_t |V(t) - V(0) - (Q(t) - Q(0))| / V(0)``: the oil in the film against the integrated edge inflow."""
        h = self.hist
        v, q = h["oil_volume"], h["oil_inflow"]
        return np.abs((v - v[0]) - (q - q[0])).max() / v[0]

    def at(self, t):
        """The state at times ``t`` (s) from the segments' dense outputs (shape ``(n_state, len(t))``; NaN outside)."""
        t = np.atleast_1d(np.asarray(t, float))
        res = np.full((self.n_state, t.size), np.nan)
        for (t0, t1), s in zip(self.segments, self.sol):
            m = (t >= t0) & (t <= t1)
            if m.any():
                res[:, m] = s(t[m])
        return res


def run_content(params: Params, *, k=None, nes=False, cycles=1, deg_end=None, method="BDF", rtol=1e-6,
                atol_mech=None, atol_content=None, max_step_deg=None, dense=False, progress=None):
    """Integrate the content-film run without the output grid (the prototype's API; :func:`integrate_dynamic`).

    ``k`` the skirt's Winkler stiffness (Pa/m; default ``lube.skirt_stiffness``), ``nes`` the 3-DOF rows,
    ``cycles`` engine cycles, or up to ``deg_end`` crank degrees from the start; ``method`` ``"BDF"`` or
    ``"Radau"``, ``rtol``, ``atol_mech``, ``atol_content`` as :func:`integrate_dynamic`'s, ``max_step_deg`` a
    step cap (crank degrees; none by default), ``dense`` keep the dense output (:meth:`ContentRunResult.at`),
    ``progress`` a callable taking the crank angle reached (deg) at each segment's end. The edges follow
    ``lube.supply``.
    """
    table = pressure_table(params)
    sched = ode.cycle_schedule(params, table, cycles)
    none = np.zeros(cycles, np.bool_)
    t_stop = math.inf if deg_end is None else math.radians(deg_end) / params.engine.omega
    r = integrate_dynamic(params, nes=nes, schedule=sched, eval_mask=none, keep_mask=none, table=table, k=k,
                          method=method, rtol=rtol, atol_mech=atol_mech, atol_content=atol_content,
                          max_step_deg=max_step_deg, t_stop=t_stop, step_rows=True, dense=dense, progress=progress)
    rows = r.steps_rows
    hist = {name: np.array([row[i] for row in rows]) for i, name in enumerate(HIST)}
    st = r.stats
    return ContentRunResult(hist=hist, nfev=st["rhs_evaluations"], njev=st["jacobians"], nlu=st["factorisations"],
                            steps=st["steps"], wall_s=st["wall_s"], success=r.status == 0, message=r.message,
                            sol=r.sol, segments=r.segments, k=float(params.lube.skirt_stiffness if k is None else k),
                            n_state=r.y_end.size, run=r)


def content_snapshots(result, angles_deg, what="content film snapshots"):
    """The content film at cycle angles of **one more cycle** of a dynamic run (its content is a state, not stored
    per output point): integrated from the run's end (``film_state["content_end"]`` and the liner film), stopping at
    each angle in increasing order, and the content kernel (:func:`dynamic_rhs`) evaluated there.

    ``angles_deg`` cycle angles in [0, 720) deg; ``what`` names the caller in the errors. Returns, in the order
    of ``angles_deg``, one dict per angle: ``angle`` (deg), ``psi`` (2, n_circ + 1) rad, ``y`` (n_axial + 1) m,
    then both whole sides' (the half grid mirrored about the side's axis) ``pressure`` (Pa), ``h`` (the deformed
    raw gap, m) and ``theta`` (the fill, unclamped), shape (2, n_circ + 1, n_axial + 1), and ``fout`` (the
    kernel's :data:`~pistones.models.film.skirt.OUT_NAMES` channels, a copy). Used by
    :func:`fill_snapshots_dynamic` (film_fill.png) and
    :func:`pistones.analysis.backends.film_snapshots.film_snapshots` (film_maps.png).
    """
    from pistones.analysis.backends.film_snapshots import checked_angles, content_grid, extra_cycle

    if "content_end" not in result.film_state:
        raise ValueError(f"{what} need a dynamic run's film_state['content_end']")
    angles = checked_angles(angles_deg)
    p, tab, s = extra_cycle(result.params)
    FP = pack_film_params(p, richardson=False)
    supply = p.lube.supply == "liner-film"
    comp = 1.0 / p.lube.skirt_stiffness
    y = np.array(result.film_state["content_end"], dtype=float)
    liner = np.array(result.film_state["liner"], float).ravel() if supply else None
    T = p.engine.cycle_time
    no = np.zeros(1, dtype=np.bool_)
    P = pack_params(p, result.nes)
    work = cs.work_for(p, FP)
    fout, og, extra, g = np.zeros(N_FILM_OUT), np.zeros(N_OUT_FILM), np.zeros(cs.N_EXTRA), np.zeros(4)
    psi, yy = content_grid(FP)
    t_prev = float(s.seg_t0[0])
    out = [None] * len(angles)
    for q in sorted(range(len(angles)), key=lambda q: angles[q]):
        a = angles[q]
        t_a = float(s.seg_t0[0]) + a / 720.0 * T
        part = ode.schedule_window(s, t_prev, t_a)
        if part is not None:
            r = integrate_dynamic(p, nes=result.nes, schedule=part, eval_mask=no, keep_mask=no, table=tab, y0=y,
                                  liner0=liner)
            if r.status != 0:
                raise RuntimeError(f"{what}: the extra cycle failed before {a:g} deg ({r.message})")
            y, liner = r.y_end, (r.liner if supply else None)
        t_prev = t_a
        if supply:
            _g_ends(FP, liner, _x_top(t_a, P, FP), g)
        off = float(s.seg_off[min(int(np.searchsorted(s.seg_t1, t_a, side="left")), s.seg_t1.size - 1)])
        dynamic_rhs(t_a, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, off, FP, comp, work, fout, og, extra, g,
                    supply, np.zeros(y.size))
        half = cs.side_fields(FP, work).transpose(1, 0, 2, 3)            # (side, p/h/theta, m + 1, ny + 1)
        fields = np.concatenate([half, half[:, :, -2::-1]], axis=2)
        out[q] = {"angle": a, "psi": psi.copy(), "y": yy.copy(), "pressure": fields[:, 0].copy(),
                  "h": fields[:, 1].copy(), "theta": fields[:, 2].copy(), "fout": fout.copy()}
    return out


def fill_snapshots_dynamic(result, angles_deg=None):
    """:func:`pistones.analysis.backends.film_snapshots.fill_snapshots` for a dynamic run: one more cycle from its end
    (``film_state["content_end"]`` and the liner film), stopping at each angle, and the content kernel's pressure,
    gap and fill there (the same list of ``(label, fields)``; :func:`content_snapshots`)."""
    from pistones.analysis.backends.film_snapshots import fill_fields

    angles = [15.0, 180.0, 375.0, 540.0] if angles_deg is None else sorted(float(a) for a in angles_deg)
    return [(f"cycle {result.params.run.cycles + 1}, {snap['angle']:.1f} deg", fill_fields(snap))
            for snap in content_snapshots(result, angles, "fill snapshots")]
