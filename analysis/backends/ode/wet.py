"""The direct ODE with the lubricated skirt (``contact.model = "reynolds"``), compiled.

The equations of motion are the one kernel's rows (:func:`pistones.models.equations.evaluate_film`:
the film's lateral force, moment and friction in place of the four Hertz corners,
docs/lubrication.md s.4). The squeeze film makes them stiff (damping up to ~6e8 N s/m, against
which an explicit step would shrink to nanoseconds) but smooth, so they are integrated by the
linearly-implicit Rosenbrock-W method ROS34PW2 (order 3, :mod:`.stiff`) without contact events.
``integrate_wet(method=1)`` steps with the order-4 Rosenbrock pair RODASP instead (issue 26
item 4; :data:`.stiff.RODASP`, not a W-method: it wants the full Jacobian every step and
``df/dt``, :func:`_time_derivative`); its longer steps get cubic film loads on the output grid
(:func:`_cubic_loads`) and an order-4 rule for the quadratures (:func:`_quadratures_m`).
docs/convergence.md (``convergence_wet_method``) measures it against ROS34PW2, the default.
As for :mod:`.integrator`, numba's cache does not see edits to the kernel in models/equations.py
or models/film/skirt.py: clear it after such an edit.

Jacobian (kept through rejections): the velocity columns use the film
kernel's exact squeeze-damping derivatives (the loads are linear in ``e_t', e_b'`` for a
fixed cavitated set) through the cheap rows :func:`~pistones.models.equations.evaluate_given_loads`;
the displacement columns are one-sided differences of the full film (two extra film solves,
every ``JAC_DISP_EVERY`` steps: the W-method keeps its order with a lagging Jacobian);
``df/dt`` is left out (``T = 0``), which the W-method tolerates at its order 3. Error control on
the six mechanical states with the dry model's weights (:func:`.integrator.atol_vector`).

Quadratures (no error control, same stages): the four contact-work integrals of the dry
model with the equivalent corner loads, and the friction energy ``int -F_fric x_pin' dt``.

Mass-conserving film (``lube.cavitation = "mass-conserving"``): the fill fraction of every film
node is a state after the 11 above (:func:`pistones.models.film.skirt.n_theta`), handed to the
kernel through its work array and advanced with the rates it returns, explicitly in the stages
(no Jacobian columns, no error control, as the quadratures); docs/lubrication.md s.11.2.1.

Output grid: the state from the cubic Hermite interpolant of the step's ends (values and slopes); the film loads linearly interpolated
between the two step ends (where the film is solved), the accelerations from the rows at the
grid point with those loads. Steps are capped at ``MAX_STEP_DEG``, and the test suite bounds
the interpolation error against full film solves at the grid points.

``max_penetration`` is the largest nominal overlap of the skirt surface with the liner,
``-min h``, negative while a film remains. Impacts (docs/lubrication.md s.7): an onset is the start of asperity contact on a side, its
minimum film falling below ``4 sigma`` (where Greenwood-Tripp load begins) between two step
ends; it counts at the top corner (A on TS, B on ATS) if the skirt top is the nearer end to
that side, else at the bottom (C, D).

:func:`integrate_wet` reads the dry integrator's :class:`~.integrator.Schedule` and
:class:`~.integrator.Options` records and drives compiled pieces as :func:`.integrator.integrate`
does, over three records: :class:`WetRhsInputs` (``args``: what :func:`rhs` reads),
:class:`WetStepper` (state, slopes, stages, Jacobian; :func:`new_wet_stepper`, also the orbits'
frozen-step map's) and the :class:`.loop.Recorder`. The bookkeeping shared with the dry loop
comes from :mod:`.loop` (step-size guard, grid walk, history rows, motion extrema, work
integrals, cycle bookkeeping). The wet pieces: the stepper (:func:`_open_segment`,
:func:`_ros_step`, :func:`_step_end`, :func:`_advance`, :func:`_update_jacobian`), per-cycle
metrics (:func:`_new_cycle_metrics_wet`, :func:`_count_asperity_onsets`,
:func:`_fold_film_minima`, :func:`_close_cycle_wet`) and the output grid
(:func:`_film_grid_points`, :func:`_film_point`, :func:`_accumulate_film_point`,
:func:`_store_film_point`).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pistones.models.equations import (I_A, I_D, I_L, I_LS, I_OMEGA, I_R, N_OUT_FILM, O_F_FRIC,
                                       O_H_MIN_ATS, O_H_MIN_TS, O_POWER, O_W_ATS, O_W_TS,
                                       equivalent_corner_loads, evaluate_film, evaluate_given_loads)
from pistones.models.film.asperity import LAMBDA_FIT_MAX
from pistones.models.film.skirt import (FP_A, FP_C, FP_DERIV, FP_LINER_N, FP_SIGMA, FP_SUPPLY, N_END_FLUX,
                                        OUT_WA_ATS, OUT_WA_TS, film_oil_volume, inflow_slot, n_theta,
                                        film_min, theta_offset,
                                        N_OUT as N_FILM_OUT, OUT_DFFRIC_DET, OUT_DFLAT_DET, OUT_DMPIN_DET,
                                        OUT_F_FRIC, OUT_F_LAT, OUT_ITER_ATS, OUT_ITER_TS, OUT_M_ATS, OUT_M_PIN,
                                        OUT_M_TS, OUT_W_ATS, OUT_W_TS)

from pistones.models.film.supply import liner_exchange, liner_oil_volume, liner_slot, set_edge_fill
from pistones.models.kinematics import slider_crank

#: the pin's kinematics, compiled here from the public function as models/equations.py compiles its own
#: (the same function and flags, so the same operations: bit-identical)
_crank = numba.njit(cache=True, inline="always")(slider_crank)

from pistones.analysis.backends.ode.loop import (C_ONSETS, C_PEN, CHANNELS, CYCLE_FIELDS, N_CH as N_CH_DRY, N_MECH,
                                                 S_ACCEPTED, S_REJECTED, S_STATUS, STATS, accumulate_motion,
                                                 close_cycle, ends_cycle, grid_fraction, grid_stop, new_cycle_metrics,
                                                 new_recorder, next_step, open_cycle, reject_nonfinite, store_point)
from pistones.analysis.backends.ode.stiff import (MAX_STAGES, METHOD_CODES, METHODS, N_STAGES, error_norm, factor_w,
                                                  factor_w_m, finish, finish_m, hermite, stage_solve, stage_solve_m,
                                                  stage_state, stage_state_m, step_factor, step_factor_m)

#: largest step in crank angle (deg), as the dry integrator; also bounds the load interpolation
MAX_STEP_DEG = 0.5
#: accepted steps between updates of the Jacobian's displacement columns (two film solves
#: each; the W-method keeps its order with a lagging Jacobian). Measured on the first 2-DOF
#: cycle at the default tolerance: every step 4481 steps / 28,976 film solves, every 3rd
#: 4476 / 22,957, every 12th 4465 / 20,642, the trajectory within 9e-12 m and the
#: severities within 1e-5 of every 3rd step
JAC_DISP_EVERY = 12

#: the stepper's ``method`` codes of :func:`integrate_wet` (0, the default: ROS34PW2 through the
#: original code path; 1: RODASP, order 4(3), :data:`.stiff.RODASP`), by name
WET_METHODS = {name: k for k, name in enumerate(METHOD_CODES)}
_RP = METHODS["RODASP"]
_RP_A, _RP_G, _RP_B, _RP_BHAT, _RP_ALPHA, _RP_GAMMA_I = _RP.a, _RP.g, _RP.b, _RP.bhat, _RP.alpha, _RP.gamma_i
_RP_GAMMA, _RP_S, _RP_EST = _RP.gamma, _RP.n_stages, _RP.est_order
#: time step of the difference quotient ``df/dt`` (s; ~2e-4 deg at 3000 rpm): far below the film's time scales,
#: far above round-off (``with_t`` of :func:`integrate_wet`)
DT_T = 1e-8

N_STATE = 11          # 6 mechanical, 4 contact-work integrals, friction energy
CHANNELS_WET = CHANNELS + ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric")
N_CH = len(CHANNELS_WET)
CYCLE_FIELDS_WET = CYCLE_FIELDS + ("min_film_thickness", "min_film_ts", "min_film_ats", "power_loss_mean",
                                   "min_fill_fraction", "oil_balance_rel_residual", "asperity_share",
                                   "mass_balance_rel_residual", "liner_oil_volume", "liner_film_min",
                                   "liner_film_mean", "oil_side_leakage")
N_CYC = len(CYCLE_FIELDS_WET)
(_F_MIN, _F_MIN_TS, _F_MIN_ATS, _F_POWER, _F_FILL, _F_OIL, _F_ASP, _F_MASS, _F_LINER_V, _F_LINER_MIN, _F_LINER_MEAN,
 _F_LEAK) = range(len(CYCLE_FIELDS), N_CYC)

#: entries of the statistics array :func:`integrate_wet` returns (the first three as the dry :data:`.loop.STATS`)
STATS_WET = STATS[:3] + ("film_solves", "jacobians", "factorisations")
#: ``factorisations``: the active-set steps (banded Cholesky factorisations, both sides, fine and
#: coarse grid) of the stage and step-end film solves (the Jacobian's difference columns not counted)
S_FILM, S_JAC, S_FACT = 3, 4, 5

#: status codes beyond the dry integrator's (0 success, -1 steps, -2 underflow, -3 non-finite)
STATUS_WET = {-4: "film solver did not settle", -5: "film collapse (nominal overlap deeper than the clearance)",
              -6: "singular iteration matrix"}

#: interpolated load slots (film output index): lateral force, moment, friction, side loads and moments
_LOADS = (OUT_F_LAT, OUT_M_PIN, OUT_F_FRIC, OUT_W_TS, OUT_W_ATS, OUT_M_TS, OUT_M_ATS)
#: kernel output slots of the history's film channels (after the dry ones), in ``CHANNELS_WET`` order
_HIST_FILM = (O_H_MIN_TS, O_H_MIN_ATS, O_W_TS, O_W_ATS, O_F_FRIC)


@numba.njit(cache=True)
def rhs(t, y, args, dy, final):
    """``y' = f(t, y)`` of the wet model (``args``: :class:`WetRhsInputs`); film derivatives on if ``final``."""
    P, th0, step, ptab, dptab, ctrl, FP, fwork, fout, out = args
    FP[FP_DERIV] = 1.0 if final else 0.0
    nt = n_theta(FP)
    if nt > 0:
        _theta_in(y, FP, fwork, nt)
    evaluate_film(t, y, P, th0, step, ptab, dptab, ctrl[0], FP, fwork, fout, out)
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = out[0]
    dy[4] = out[1]
    dy[5] = out[2]
    dy[6] = out[11]
    dy[7] = out[12]
    dy[8] = out[13]
    dy[9] = out[14]
    dy[10] = out[O_POWER]
    if nt > 0:
        t0 = theta_offset(FP)
        for k in range(nt):
            dy[N_STATE + k] = fwork[t0 + nt + k]
        # the last state integrates the oil flowing in through the edges (m^3), for the balance
        q = inflow_slot(FP)
        dy[N_STATE + nt] = fwork[q]
        if FP[FP_SUPPLY] > 0.0:
            # liner-film supply: then the oil through each end of each side (m^3; models/film/supply.py)
            for k in range(N_END_FLUX):
                dy[N_STATE + nt + 1 + k] = fwork[q + 1 + k]


@numba.njit(cache=True, inline="always")
def _theta_in(y, FP, fwork, nt):
    """The mass-conserving film's fill fractions (states after the 11 of the rigid film) into the kernel's work."""
    t0 = theta_offset(FP)
    for k in range(nt):
        fwork[t0 + k] = y[N_STATE + k]


class WetRhsInputs(NamedTuple):
    """What the wet right-hand side :func:`rhs` reads besides ``(t, y)`` (:func:`make_args`); numba-compatible.

    Attributes
    ----------
    P : float array, shape (N_PARAM,)
        Packed parameters (:func:`pistones.models.equations.pack_params`).
    th0, step : float
        The pressure table's first node and spacing (deg).
    ptab, dptab : float arrays
        Its pressure (Pa) and dp/dtheta (Pa/deg) on the nodes.
    ctrl : float array, shape (1,)
        The current segment's pressure-table offset (deg), set by the loop segment by segment.
    FP : float array
        Packed film parameters (:func:`pistones.models.film.skirt.pack_film_params`).
    fwork : float array
        The film kernel's work array (:func:`pistones.models.film.skirt.film_work`: fill fractions,
        their rates, the liner film of the liner-film supply, ...).
    fout : float array, shape (N_FILM_OUT,)
        The film kernel's outputs (``OUT_*``) at the last evaluation.
    out : float array, shape (N_OUT_FILM,)
        The equations' outputs (accelerations, corner loads, ``O_*``) at the last evaluation.
    """

    P: np.ndarray
    th0: float
    step: float
    ptab: np.ndarray
    dptab: np.ndarray
    ctrl: np.ndarray
    FP: np.ndarray
    fwork: np.ndarray
    fout: np.ndarray
    out: np.ndarray


def make_args(P, table, FP, fwork, offset=0.0) -> WetRhsInputs:
    """The :class:`WetRhsInputs` of :func:`rhs` (packed parameters, pressure table, film vectors)."""
    return WetRhsInputs(P, table.theta0_deg, table.step_deg, table.p, table.dp, np.array([float(offset)]), FP, fwork,
                        np.zeros(N_FILM_OUT), np.zeros(N_OUT_FILM))


class WetStepper(NamedTuple):
    """The Rosenbrock-W stepper's state and workspace (:func:`new_wet_stepper`), shared by the wet
    integrator and the orbits' frozen-step map (:func:`pistones.analysis.orbits.wetmap.wet_cycle`).

    ``y`` the state, ``y_new`` the step's end, ``f0`` / ``f2`` the slopes at the step's start / end,
    ``fs`` a stage's slope, ``K`` the stages (N_STAGES x n), ``tmp`` / ``ytmp`` / ``err`` stage scratch
    and the error estimate, ``T`` the time derivative (zero), ``J`` / ``W`` / ``piv`` the Jacobian, the
    iteration matrix and its pivots (N_MECH), ``scratch`` the Jacobian's, ``fbase`` / ``fend`` the film
    channels at the step's start / end, ``yg`` / ``og`` / ``lg`` a grid point's state, outputs and loads.
    """

    y: np.ndarray
    y_new: np.ndarray
    f0: np.ndarray
    fs: np.ndarray
    f2: np.ndarray
    K: np.ndarray
    tmp: np.ndarray
    ytmp: np.ndarray
    err: np.ndarray
    T: np.ndarray
    J: np.ndarray
    W: np.ndarray
    piv: np.ndarray
    scratch: np.ndarray
    fbase: np.ndarray
    fend: np.ndarray
    yg: np.ndarray
    og: np.ndarray
    lg: np.ndarray


@numba.njit(cache=True)
def new_wet_stepper(y0):
    """A :class:`WetStepper` starting from a copy of ``y0``."""
    n = y0.shape[0]
    return WetStepper(y0.copy(), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((N_STAGES, n)),
                      np.empty(n), np.empty(n), np.empty(n), np.zeros(n), np.zeros((N_MECH, N_MECH)),
                      np.zeros((N_MECH, N_MECH)), np.zeros(N_MECH, dtype=np.int64),
                      np.empty((3, max(n, N_OUT_FILM))), np.empty(N_FILM_OUT), np.empty(N_FILM_OUT), np.empty(n),
                      np.empty(N_OUT_FILM), np.empty(len(_LOADS)))


@numba.njit(cache=True)
def jacobian(t, y, f0, fbase, args, J, scratch, displacement=True):
    """Fill the 6 x 6 mechanical Jacobian at ``(t, y)``; ``fbase`` = film channels at that point.

    Velocity columns: film loads changed along their exact damping derivatives, rows from
    :func:`evaluate_given_loads` (no film solve); displacement columns (only if
    ``displacement``, else ``J`` keeps the previous ones): differences of the full model (two
    film solves); the pendulum angle does not enter the film.
    """
    P, th0, step, ptab, dptab, ctrl, FP, fwork, fout, out = args
    off = ctrl[0]
    yy = scratch[0]
    o0 = scratch[1]
    o1 = scratch[2]
    for i in range(3):
        for j in range(6):
            J[i, j] = 0.0
    J[0, 3] = 1.0
    J[1, 4] = 1.0
    J[2, 5] = 1.0
    fl, mp, ff = fbase[OUT_F_LAT], fbase[OUT_M_PIN], fbase[OUT_F_FRIC]
    evaluate_given_loads(t, y, P, th0, step, ptab, dptab, off, fl, mp, ff, o0)
    for k in range(2, 6):
        for i in range(y.shape[0]):
            yy[i] = y[i]
        dv = 1e-7 * max(abs(y[k]), 1e-3) if k >= 3 else 1e-7
        yy[k] += dv
        d = k - 3          # 0: e_t', 1: e_b' (film damping), else no film dependence
        if d == 0 or d == 1:
            evaluate_given_loads(t, yy, P, th0, step, ptab, dptab, off, fl + dv * fbase[OUT_DFLAT_DET + d],
                                 mp + dv * fbase[OUT_DMPIN_DET + d], ff + dv * fbase[OUT_DFFRIC_DET + d], o1)
        else:
            evaluate_given_loads(t, yy, P, th0, step, ptab, dptab, off, fl, mp, ff, o1)
        for i in range(3):
            J[3 + i, k] = (o1[i] - o0[i]) / dv
    if not displacement:
        return
    FP[FP_DERIV] = 0.0
    nt = n_theta(FP)
    if nt > 0:
        _theta_in(y, FP, fwork, nt)
    # displacement step: small against the film (~um) and far above round-off of e (~1e-21 m)
    de = 1e-4 * FP[FP_SIGMA]
    for k in range(2):
        for i in range(y.shape[0]):
            yy[i] = y[i]
        yy[k] += de
        evaluate_film(t, yy, P, th0, step, ptab, dptab, off, FP, fwork, fout, out)
        for i in range(3):
            J[3 + i, k] = (out[i] - f0[3 + i]) / de


@numba.njit(cache=True)
def _h_min(FP, e_t, e_b, side, fa, fb, s):
    # the rigid gap's exact minimum; the elastic skirt's from the film channels (film_min)
    return film_min(FP, e_t, e_b, side, fa, fb, s)


# ---- stepper: the Rosenbrock-W step and its Jacobian ------------------------------------------------

@numba.njit(cache=True, inline="always")
def _open_segment(t, args, ws, stats):
    """A new segment (the pressure table jumps): fresh slope ``ws.f0``, film channels ``ws.fbase`` and full
    Jacobian ``ws.J`` at ``(t, ws.y)``."""
    rhs(t, ws.y, args, ws.f0, True)
    for i in range(N_FILM_OUT):
        ws.fbase[i] = args.fout[i]
    jacobian(t, ws.y, ws.f0, ws.fbase, args, ws.J, ws.scratch, True)
    stats[S_FILM] += 3
    stats[S_JAC] += 1


@numba.njit(cache=True, inline="always")
def _ros_step(t, h, args, ws, stats):
    """One ROS34PW2 step from ``(t, ws.y)`` with slope ``ws.f0``: fills ``ws.y_new`` and the error ``ws.err``.

    Returns False if the iteration matrix ``I - h gamma J`` is singular (nothing is computed then).
    """
    y, J, T, W, piv, K, fs, tmp, ytmp = ws.y, ws.J, ws.T, ws.W, ws.piv, ws.K, ws.fs, ws.tmp, ws.ytmp
    if not factor_w(J, h, N_MECH, W, piv):
        return False
    stage_solve(0, ws.f0, h, J, T, N_MECH, W, piv, K, tmp)
    for i in range(1, N_STAGES):
        ti = stage_state(i, t, y, h, K, ytmp)
        rhs(ti, ytmp, args, fs, False)
        stats[S_FACT] += int(abs(args.fout[OUT_ITER_TS]) + abs(args.fout[OUT_ITER_ATS]))
        stage_solve(i, fs, h, J, T, N_MECH, W, piv, K, tmp)
    stats[S_FILM] += N_STAGES - 1
    finish(y, K, ws.y_new, ws.err)
    return True


@numba.njit(cache=True)
def _ros_step_m(t, h, args, ws, Km, stats):
    """One RODASP step (:data:`.stiff.RODASP`, stage increments in ``Km``) from ``(t, ws.y)`` with slope
    ``ws.f0``, Jacobian ``ws.J`` and time derivative ``ws.T``: fills ``ws.y_new`` and ``ws.err`` as
    :func:`_ros_step` (False if the iteration matrix is singular)."""
    y, J, T, W, piv, fs, tmp, ytmp = ws.y, ws.J, ws.T, ws.W, ws.piv, ws.fs, ws.tmp, ws.ytmp
    if not factor_w_m(J, h, _RP_GAMMA, N_MECH, W, piv):
        return False
    stage_solve_m(_RP_G, _RP_GAMMA_I, 0, ws.f0, h, J, T, N_MECH, W, piv, Km, tmp)
    for i in range(1, _RP_S):
        ti = stage_state_m(_RP_A, _RP_ALPHA, i, t, y, h, Km, ytmp)
        rhs(ti, ytmp, args, fs, False)
        stats[S_FACT] += int(abs(args.fout[OUT_ITER_TS]) + abs(args.fout[OUT_ITER_ATS]))
        stage_solve_m(_RP_G, _RP_GAMMA_I, i, fs, h, J, T, N_MECH, W, piv, Km, tmp)
    stats[S_FILM] += _RP_S - 1
    finish_m(_RP_B, _RP_BHAT, _RP_S, y, Km, ws.y_new, ws.err)
    return True


@numba.njit(cache=True)
def _time_derivative(t, args, ws, stats):
    """``ws.T = df/dt`` at ``(t, ws.y)`` by a forward difference over :data:`DT_T` (one film solve;
    for a Rosenbrock method that is not a W-method, :data:`.stiff.RODASP`)."""
    rhs(t + DT_T, ws.y, args, ws.fs, False)
    stats[S_FILM] += 1
    for i in range(ws.y.shape[0]):
        ws.T[i] = (ws.fs[i] - ws.f0[i]) / DT_T


@numba.njit(cache=True, inline="always")
def _step_end(t1, args, ws, stats, derivatives):
    """Slope ``ws.f2`` and film channels ``ws.fend`` at the accepted step's end ``(t1, ws.y_new)``.

    Solved with the film's damping derivatives if ``derivatives`` (the next Jacobian reads
    them; without, the damping channels are zero and the Jacobian is kept). Returns False if
    the film solver did not settle on a side.
    """
    fout = args.fout
    rhs(t1, ws.y_new, args, ws.f2, derivatives)
    stats[S_FILM] += 1
    stats[S_FACT] += int(abs(fout[OUT_ITER_TS]) + abs(fout[OUT_ITER_ATS]))
    if fout[OUT_ITER_TS] < 0.0 or fout[OUT_ITER_ATS] < 0.0:
        return False
    for i in range(N_FILM_OUT):
        ws.fend[i] = fout[i]
    return True


@numba.njit(cache=True, inline="always")
def _advance(ws):
    """The accepted step's end becomes the next step's start (state, slope, film channels)."""
    y, f0, fbase, y_new, f2, fend = ws.y, ws.f0, ws.fbase, ws.y_new, ws.f2, ws.fend
    for i in range(y.shape[0]):
        y[i] = y_new[i]
        f0[i] = f2[i]
    for i in range(N_FILM_OUT):
        fbase[i] = fend[i]


@numba.njit(cache=True, inline="always")
def _vel_due(since_vel, jac_vel_every):
    """Whether the step being accepted updates the Jacobian's velocity columns (its end then needs the
    film's damping derivatives): every ``jac_vel_every``-th accepted step of a segment."""
    return since_vel + 1 >= jac_vel_every


@numba.njit(cache=True, inline="always")
def _update_jacobian(t, args, ws, since_disp, since_vel, jac_disp_every, jac_vel_every, stats):
    """The next step's Jacobian ``ws.J`` at ``(t, ws.y)`` (W-method: a lagging one keeps the order).

    Velocity columns (exact film damping, no film solve) every ``jac_vel_every`` accepted steps,
    else ``J`` is kept whole; displacement columns (two film solves) at the first velocity update
    at least ``jac_disp_every`` steps after the last one. Returns the accepted steps since the
    last displacement and velocity updates. ``jac_vel_every = 1`` is the original schedule.
    """
    since_disp += 1
    if not _vel_due(since_vel, jac_vel_every):
        return since_disp, since_vel + 1
    full = since_disp >= jac_disp_every
    jacobian(t, ws.y, ws.f0, ws.fbase, args, ws.J, ws.scratch, full)
    if full:
        stats[S_FILM] += 2
        stats[S_JAC] += 1
        return 0, 0
    return since_disp, 0


# ---- per-cycle metrics: the film's pieces ---------------------------------------------------------

@numba.njit(cache=True)
def _new_cycle_metrics_wet(n_cycles, eval_mask):
    """The dry model's accumulators (:func:`.loop.new_cycle_metrics`) and the film minima,
    +inf on evaluated cycles (NaN else, as the other extrema)."""
    cyc = new_cycle_metrics(n_cycles, eval_mask, N_CYC)
    for c in range(n_cycles):
        if eval_mask[c]:
            for f in (_F_MIN, _F_MIN_TS, _F_MIN_ATS, _F_FILL):
                cyc[c, f] = np.inf
    return cyc


@numba.njit(cache=True, inline="always")
def _count_asperity_onsets(h_ts0, h_ats0, h_ts1, h_ats1, y1, h_asp, cyc, c):
    """Count the step's impacts in cycle c: a side's minimum film falling below ``h_asp`` (= 4 sigma).

    Differs from the dry :func:`.integrator._count_onsets` (a corner's penetration turning
    positive): the film has no corners, so the onset is the start of asperity contact on a
    side, judged at the step ends (the film minima are smooth, no event location), and
    booked at the top corner (A on TS, B on ATS) if the skirt top is the nearer end to that
    side at the step's end (state ``y1``: ``e_t = y1[0]``, ``e_b = y1[1]``), else at the bottom
    (C, D); docs/lubrication.md s.7.
    """
    e_t1 = y1[0]
    e_b1 = y1[1]
    if h_ts0 >= h_asp and h_ts1 < h_asp:
        cyc[c, C_ONSETS + (0 if e_t1 >= e_b1 else 2)] += 1.0
    if h_ats0 >= h_asp and h_ats1 < h_asp:
        cyc[c, C_ONSETS + (1 if e_t1 <= e_b1 else 3)] += 1.0


@numba.njit(cache=True, inline="always")
def _fold_film_minima(cyc, c, h_ts, h_ats):
    """Fold the two sides' minimum film thickness (m) into cycle c's minima."""
    cyc[c, _F_MIN_TS] = min(cyc[c, _F_MIN_TS], h_ts)
    cyc[c, _F_MIN_ATS] = min(cyc[c, _F_MIN_ATS], h_ats)


@numba.njit(cache=True, inline="always")
def _close_cycle_wet(cyc, c, y, w_start, duration, evaluated):
    """Cycle c's contact work (as the dry :func:`.loop.close_cycle`), then, if evaluated,
    its mean friction power (the friction energy's growth over ``duration`` s, W) and minimum film."""
    close_cycle(cyc, c, y, w_start)
    if evaluated:
        cyc[c, _F_POWER] = (y[10] - w_start[4]) / duration
        cyc[c, _F_MIN] = min(cyc[c, _F_MIN_TS], cyc[c, _F_MIN_ATS])
        if cyc[c, _F_FILL] == np.inf:
            cyc[c, _F_FILL] = 1.0          # no fill states (Swift-Stieber): the film counts as full


# ---- the output grid: the film's pieces -------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _film_point(tg, s, args, ws):
    """The kernel outputs ``ws.og`` at a grid point ``(tg, ws.yg)``, in :func:`~pistones.models.equations.evaluate_film`'s layout.

    Differs from the dry grid point's full kernel call: the film is solved only at the step
    ends, so its loads are interpolated linearly at the step fraction ``s`` (between ``ws.fbase`` and
    ``ws.fend``, into ``ws.lg``) and the rows evaluated with them (:func:`evaluate_given_loads`, no
    film solve). Fills ``og[0:11]`` (the corner slots with the equivalent corner loads) and the film
    channels the history and metrics read (minimum films at the interpolated state, side loads, friction).
    """
    fbase, fend, lg = ws.fbase, ws.fend, ws.lg
    q = 0
    for slot in _LOADS:
        lg[q] = (1.0 - s) * fbase[slot] + s * fend[slot]
        q += 1
    _film_point_rows(tg, s, args, ws)


@numba.njit(cache=True, inline="always")
def _film_point_rows(tg, s, args, ws):
    """:func:`_film_point` after its loads: the rows and film channels ``ws.og`` at ``(tg, ws.yg)`` from the
    loads in ``ws.lg`` (``_LOADS`` order), the minimum films from the step's ends at fraction ``s``."""
    P, th0, step, ptab, dptab, ctrl, FP = args.P, args.th0, args.step, args.ptab, args.dptab, args.ctrl, args.FP
    yg, lg, og = ws.yg, ws.lg, ws.og
    evaluate_given_loads(tg, yg, P, th0, step, ptab, dptab, ctrl[0], lg[0], lg[1], lg[2], og)
    og[3], og[4], og[5], og[6] = equivalent_corner_loads(lg[3], lg[4], lg[5], lg[6], P[I_LS], P[I_A])
    og[O_H_MIN_TS] = _h_min(FP, yg[0], yg[1], 0, ws.fbase, ws.fend, s)
    og[O_H_MIN_ATS] = _h_min(FP, yg[0], yg[1], 1, ws.fbase, ws.fend, s)
    og[O_W_TS] = lg[3]
    og[O_W_ATS] = lg[4]
    og[O_F_FRIC] = lg[2]


@numba.njit(cache=True, inline="always")
def _accumulate_film_point(cyc, c, yg, og, P):
    """Fold one evaluated grid point (outputs ``og`` of :func:`_film_point`) into cycle c's metrics.

    The motion's extrema as the dry model (:func:`.loop.accumulate_motion`); differs
    in ``max_penetration``: the skirt surface's nominal overlap with the liner ``-min h``
    (negative while a film remains), since the corners' ``|e| - c`` of the dry model means
    nothing for the barrel-shaped skirt; and the film minima.
    """
    accumulate_motion(cyc, c, yg, og, P)
    h_ts = og[O_H_MIN_TS]
    h_ats = og[O_H_MIN_ATS]
    cyc[c, C_PEN] = max(cyc[c, C_PEN], -min(h_ts, h_ats))
    _fold_film_minima(cyc, c, h_ts, h_ats)


@numba.njit(cache=True, inline="always")
def _store_film_point(hist, row, tg, yg, og):
    """Write one grid point in the order of :data:`CHANNELS_WET`: the dry channels, then the film's."""
    store_point(hist, row, tg, yg, og)
    q = N_CH_DRY
    for slot in _HIST_FILM:
        hist[row, q] = og[slot]
        q += 1


@numba.njit(cache=True, inline="always")
def _film_grid_points(jg, j_stop, t, h, args, ws, rec):
    """Evaluate and store the grid points ``jg <= j < j_stop`` of the accepted step from ``t`` (``ws.y``)
    of size ``h``; return ``j_stop``.

    The points as the dry :func:`.integrator._grid_points` takes them (``j_stop`` from
    :func:`.loop.grid_stop`); differs in how a point is evaluated: the state from the cubic
    Hermite interpolant of the step's ends, the outputs from :func:`_film_point`; recorded in
    the :class:`.loop.Recorder` ``rec``.
    """
    yg, og = ws.yg, ws.og
    eval_mask, store_mask, gpc, grid_dt = rec.eval_mask, rec.store_mask, rec.grid_per_cycle, rec.grid_dt
    for j in range(jg, j_stop):
        gc = j // gpc
        if eval_mask[gc] or store_mask[gc]:
            tg = j * grid_dt
            s = grid_fraction(tg, t, h)
            hermite(ws.y, ws.f0, ws.y_new, ws.f2, h, s, N_MECH, yg)
            _film_point(tg, s, args, ws)
            if eval_mask[gc]:
                _accumulate_film_point(rec.cyc, gc, yg, og, args.P)
            if store_mask[gc]:
                _store_film_point(rec.hist, rec.store_row[gc] + j - gc * gpc, tg, yg, og)
    return j_stop


@numba.njit(cache=True, inline="always")
def _cubic_loads(s, h, fhist, thist, n_hist, t, ws):
    """The grid point's film loads ``ws.lg`` at fraction ``s`` of the step ``[t, t + h]`` from the step's
    ends and up to two earlier step ends of the segment (``fhist[0]`` at ``thist[0]``, the nearer, and
    ``fhist[1]``): Lagrange through those ``n_hist + 2`` nodes (cubic with two, linear with none, as
    :func:`_film_point`). With the higher-order ``method`` 1 whose steps are longer: the linear
    interpolant's ``h^2 F''/8`` would otherwise dominate the grid's accelerations."""
    lg, fbase, fend = ws.lg, ws.fbase, ws.fend
    u = s
    if n_hist == 0:
        q = 0
        for slot in _LOADS:
            lg[q] = (1.0 - u) * fbase[slot] + u * fend[slot]
            q += 1
        return
    u1 = (thist[0] - t) / h
    if n_hist == 1:
        # quadratic through u1 < 0, 0, 1
        l1 = u * (u - 1.0) / (u1 * (u1 - 1.0))
        l2 = (u - u1) * (u - 1.0) / ((0.0 - u1) * (0.0 - 1.0))
        l3 = (u - u1) * u / ((1.0 - u1) * 1.0)
        q = 0
        for slot in _LOADS:
            lg[q] = l1 * fhist[0, slot] + l2 * fbase[slot] + l3 * fend[slot]
            q += 1
        return
    u0 = (thist[1] - t) / h
    l0 = (u - u1) * u * (u - 1.0) / ((u0 - u1) * u0 * (u0 - 1.0))
    l1 = (u - u0) * u * (u - 1.0) / ((u1 - u0) * u1 * (u1 - 1.0))
    l2 = (u - u0) * (u - u1) * (u - 1.0) / ((0.0 - u0) * (0.0 - u1) * (0.0 - 1.0))
    l3 = (u - u0) * (u - u1) * u / ((1.0 - u0) * (1.0 - u1) * 1.0)
    q = 0
    for slot in _LOADS:
        lg[q] = l0 * fhist[1, slot] + l1 * fhist[0, slot] + l2 * fbase[slot] + l3 * fend[slot]
        q += 1


@numba.njit(cache=True, inline="always")
def _lagrange4(u, u0, u1, n_hist, w):
    """Lagrange weights at ``u`` of the nodes ``(u0, u1, 0, 1)`` into ``w`` (``n_hist`` of the earlier nodes used:
    2 cubic, 1 quadratic through ``(u1, 0, 1)``, 0 linear through ``(0, 1)``; unused weights 0)."""
    if n_hist == 0:
        w[0] = 0.0
        w[1] = 0.0
        w[2] = 1.0 - u
        w[3] = u
    elif n_hist == 1:
        w[0] = 0.0
        w[1] = u * (u - 1.0) / (u1 * (u1 - 1.0))
        w[2] = (u - u1) * (u - 1.0) / u1
        w[3] = (u - u1) * u / (1.0 - u1)
    else:
        w[0] = (u - u1) * u * (u - 1.0) / ((u0 - u1) * u0 * (u0 - 1.0))
        w[1] = (u - u0) * u * (u - 1.0) / ((u1 - u0) * u1 * (u1 - 1.0))
        w[2] = -(u - u0) * (u - u1) * (u - 1.0) / (u0 * u1)
        w[3] = (u - u0) * (u - u1) * u / ((1.0 - u0) * (1.0 - u1))


@numba.njit(cache=True)
def _quadratures_m(t, h, y, y_new, f0, f2, dhist, thist, n_hist, w):
    """``method`` 1: the quadrature states (the work integrals and the friction energy, ``y[6:11]``) of the
    accepted step by the integral of the Lagrange interpolant of their rates through the step's ends and
    up to two earlier step ends (``dhist``, as :func:`_cubic_loads`), two-point Gauss (exact for the
    cubic): order 4, where RODASP's own explicit rule for these rows is of order 1 (its ``sum b_i
    alpha_i`` is not 1/2; ROS34PW2's is). Replaces ``y_new[6:11]``."""
    u1 = (thist[0] - t) / h
    u0 = (thist[1] - t) / h
    r = 0.5 / math.sqrt(3.0)
    for k in range(6, N_STATE):
        y_new[k] = y[k]
    for g in range(2):
        _lagrange4(0.5 - r if g == 0 else 0.5 + r, u0, u1, n_hist, w)
        for k in range(6, N_STATE):
            y_new[k] += 0.5 * h * (w[0] * dhist[1, k] + w[1] * dhist[0, k] + w[2] * f0[k] + w[3] * f2[k])


@numba.njit(cache=True)
def _film_grid_points_m(jg, j_stop, t, h, args, ws, rec, fhist, thist, n_hist):
    """:func:`_film_grid_points` with the film loads of :func:`_cubic_loads` (``method`` 1)."""
    yg, og = ws.yg, ws.og
    eval_mask, store_mask, gpc, grid_dt = rec.eval_mask, rec.store_mask, rec.grid_per_cycle, rec.grid_dt
    for j in range(jg, j_stop):
        gc = j // gpc
        if eval_mask[gc] or store_mask[gc]:
            tg = j * grid_dt
            s = grid_fraction(tg, t, h)
            hermite(ws.y, ws.f0, ws.y_new, ws.f2, h, s, N_MECH, yg)
            _cubic_loads(s, h, fhist, thist, n_hist, t, ws)
            _film_point_rows(tg, s, args, ws)
            if eval_mask[gc]:
                _accumulate_film_point(rec.cyc, gc, yg, og, args.P)
            if store_mask[gc]:
                _store_film_point(rec.hist, rec.store_row[gc] + j - gc * gpc, tg, yg, og)
    return j_stop


# ---- the mass-conserving film's bookkeeping: asperity share, liner-film supply (issue 21 items 2, 7) ----------

#: accumulator slots of :func:`_fill_open` .. :func:`_fill_close`
_A_WA, _A_W, _A_V0, _A_Q0, _A_E0, _A_DEF, _A_VL0 = range(7)


@numba.njit(cache=True, inline="always")
def _x_top(t, P, FP):
    """The skirt top's liner position (m, up from the crank axis) at ``t``."""
    return _crank(P[I_OMEGA] * t, P[I_OMEGA], P[I_R], P[I_L], P[I_D])[0] + FP[FP_A]


@numba.njit(cache=True)
def _supply_start(t, y, args, n_fill):
    """Liner-film supply: both ends' edge fill from the liner at the run's start (no-op otherwise)."""
    P, FP, fwork = args.P, args.FP, args.fwork
    if FP[FP_SUPPLY] > 0.0:
        lo = liner_slot(FP)
        set_edge_fill(FP, y[N_STATE:N_STATE + n_fill], y[0], y[1], _x_top(t, P, FP),
                      fwork[lo:lo + 2 * int(FP[FP_LINER_N])])


@numba.njit(cache=True)
def _supply_step(t, t_new, y, y_new, args, n_fill, acc):
    """Liner-film supply after an accepted step: the liner gives and takes the ends' oil of the step
    (:func:`~pistones.models.film.supply.liner_exchange`), then the ends' fill for the next step is
    set from the new liner in ``y_new``. Returns True if it changed the state (the caller re-solves
    the step end's film)."""
    P, FP, fwork = args.P, args.FP, args.fwork
    if FP[FP_SUPPLY] == 0.0:
        return False
    lo = liner_slot(FP)
    liner = fwork[lo:lo + 2 * int(FP[FP_LINER_N])]
    o = N_STATE + n_fill + 1
    q = np.empty(N_END_FLUX)
    for k in range(N_END_FLUX):
        q[k] = y_new[o + k] - y[o + k]
    xt = _x_top(t_new, P, FP)
    acc[_A_DEF] += liner_exchange(FP, liner, q, _x_top(t, P, FP), xt)
    set_edge_fill(FP, y_new[N_STATE:N_STATE + n_fill], y_new[0], y_new[1], xt, liner)
    return True


@numba.njit(cache=True)
def _fill_open(y, FP, fwork, n_fill, acc):
    """A cycle's start: the film's and the liner's oil and the inflow integrals, for the balances."""
    acc[_A_WA] = 0.0
    acc[_A_W] = 0.0
    acc[_A_V0] = film_oil_volume(FP, y[0], y[1], y[N_STATE:N_STATE + n_fill])
    acc[_A_Q0] = y[N_STATE + n_fill]
    acc[_A_E0] = 0.0
    if FP[FP_SUPPLY] > 0.0:
        lo = liner_slot(FP)
        acc[_A_VL0] = liner_oil_volume(FP, fwork[lo:lo + 2 * int(FP[FP_LINER_N])])
        for k in range(N_END_FLUX):
            acc[_A_E0] += y[N_STATE + n_fill + 1 + k]
        acc[_A_DEF] = 0.0


@numba.njit(cache=True, inline="always")
def _fill_step(h, fbase, fend, acc):
    """Fold an accepted step's side loads (trapezoid) into the asperity share's integrals."""
    acc[_A_WA] += 0.5 * h * (abs(fbase[OUT_WA_TS]) + abs(fbase[OUT_WA_ATS]) + abs(fend[OUT_WA_TS])
                             + abs(fend[OUT_WA_ATS]))
    acc[_A_W] += 0.5 * h * (abs(fbase[OUT_W_TS]) + abs(fbase[OUT_W_ATS]) + abs(fend[OUT_W_TS]) + abs(fend[OUT_W_ATS]))


@numba.njit(cache=True)
def _fill_close(cyc, c, y, FP, fwork, n_fill, acc):
    """An evaluated cycle's end: the film's oil balance, the asperity share of the side load and,
    with the liner-film supply, the whole oil balance (film, liner, side leakage) and the liner film."""
    v_end = film_oil_volume(FP, y[0], y[1], y[N_STATE:N_STATE + n_fill])
    q_in = y[N_STATE + n_fill] - acc[_A_Q0]
    cyc[c, _F_OIL] = abs((v_end - acc[_A_V0]) - q_in) / acc[_A_V0]
    cyc[c, _F_ASP] = acc[_A_WA] / acc[_A_W] if acc[_A_W] > 0.0 else 0.0
    for f in (_F_MASS, _F_LINER_V, _F_LINER_MIN, _F_LINER_MEAN, _F_LEAK):
        cyc[c, f] = 0.0                # no liner (flooded supply); filled below otherwise
    if FP[FP_SUPPLY] > 0.0:
        n = int(FP[FP_LINER_N])
        lo = liner_slot(FP)
        liner = fwork[lo:lo + 2 * n]
        vl_end = liner_oil_volume(FP, liner)
        q_ends = -acc[_A_E0]
        for k in range(N_END_FLUX):
            q_ends += y[N_STATE + n_fill + 1 + k]
        # oil through the sides' circumferential edges (<= 0: it leaves the tracked strips)
        side = q_in - q_ends
        total0 = acc[_A_V0] + acc[_A_VL0]
        cyc[c, _F_MASS] = abs((v_end - acc[_A_V0]) + (vl_end - acc[_A_VL0]) - side) / total0
        cyc[c, _F_LINER_V] = vl_end
        g_min = np.inf
        g_sum = 0.0
        for k in range(2 * n):
            g_min = min(g_min, liner[k])
            g_sum += liner[k]
        cyc[c, _F_LINER_MIN] = g_min
        cyc[c, _F_LINER_MEAN] = g_sum / (2 * n)
        cyc[c, _F_LEAK] = -side


# ---- the driver ---------------------------------------------------------------------------------------

@numba.njit(cache=True)
def integrate_wet(y0, args, schedule, options, jac_disp_every=JAC_DISP_EVERY, jac_vel_every=1, method=0,
                  with_t=True, grid_loads=3, quad_order=4):
    """Integrate the wet model over the schedule's segments; return (history, cycle_metrics, y_end, stats).

    Parameters
    ----------
    y0 : float array, shape (N_STATE,)
        Initial state (m, m, rad, their rates, the four work integrals and the friction energy, J).
    args : WetRhsInputs
        Packed parameters, pressure table and film vectors (:func:`make_args`); its offset
        ``ctrl`` is set segment by segment.
    schedule : .integrator.Schedule
        Segments and output grid (:func:`.integrator.cycle_schedule`), as for the dry model.
    options : .integrator.Options
        Tolerances (the error control reads the six mechanical states), step limits and the
        cycles evaluated / stored, as for the dry model.
    jac_disp_every : int
        Accepted steps between updates of the Jacobian's displacement columns.
    jac_vel_every : int
        Accepted steps between updates of its velocity columns (exact film damping, which
        needs the damping derivatives at the step's end, about a third of a film solve);
        1 (default): every step. Between updates the whole Jacobian is reused.
    method : int
        The stepper (:data:`WET_METHODS`): 0 (default) ROS34PW2, order 3(2), a W-method; 1 RODASP,
        order 4(3), six stages (five film solves an attempt), a Rosenbrock method that wants the
        exact Jacobian (``jac_disp_every = 1``) and ``df/dt`` (docs/convergence.md, ``convergence_wet_method``).
    with_t : bool
        With ``method`` 1: ``df/dt`` by a difference quotient at every step's start (one film
        solve, :func:`_time_derivative`); False leaves it out (``T = 0``, as ROS34PW2).
    grid_loads : int
        With ``method`` 1: the order of the output grid's film-load interpolant in time, 1 linear
        (as ROS34PW2), 2 quadratic or 3 cubic (default) through the step's ends and the segment's
        earlier step ends (:func:`_cubic_loads`).
    quad_order : int
        With ``method`` 1: the order of the quadrature states' rule (:func:`_quadratures_m`): 4
        (default; 3 or 2 with fewer earlier step ends) or 1, RODASP's own stages.

    Returns
    -------
    hist : ndarray, shape (n_stored_points, N_CH)     (``CHANNELS_WET``)
    cyc : ndarray, shape (n_cycles, N_CYC)            (``CYCLE_FIELDS_WET``; NaN for cycles not evaluated)
    y : ndarray, shape (N_STATE,)
    stats : int array, entries :data:`STATS_WET`
        status as the dry integrator (0 success, -1 too many steps, -2 step size underflow,
        -3 non-finite), plus :data:`STATUS_WET`.
    """
    # the three records of the loop: the right-hand side's inputs (``args``), the stepper, what is recorded
    ws = new_wet_stepper(y0)
    Km = np.empty((MAX_STAGES, y0.shape[0]))     # the stages of ``method`` 1 (ROS34PW2 uses ``ws.K``)
    fhist = np.zeros((2, N_FILM_OUT))              # method 1: film channels at the two step ends before the step
    thist = np.zeros(2)
    dhist = np.zeros((2, y0.shape[0]))             # method 1: the slopes there (the quadratures' rates)
    wq = np.zeros(4)
    # the four work integrals and the friction energy are closed per cycle
    rec = new_recorder(schedule, options, _new_cycle_metrics_wet(schedule.n_cycles, options.eval_mask), N_CH, 5,
                       len(STATS_WET))
    # unpacked once: the hot loop then reads plain locals
    P, FP, fwork, ctrl = args.P, args.FP, args.fwork, args.ctrl
    seg_t0, seg_t1, seg_off, seg_cycle, seg_j0, seg_j1, n_cycles, grid_dt, gpc = schedule
    rtol, atol, h_first, max_step, max_steps, eval_mask, store_mask = options
    y, y_new, err = ws.y, ws.y_new, ws.err
    hist, cyc, w_start, stats = rec.hist, rec.cyc, rec.w_start, rec.stats
    t_start = 0.0
    h = h_first
    c_cl = FP[FP_C]
    h_asp = LAMBDA_FIT_MAX * FP[FP_SIGMA]
    cur_cycle = -1
    rejected_last = False
    n_fill = n_theta(FP)
    acc = np.zeros(10)             # the mass-conserving film's balances (:func:`_fill_open`)
    if n_fill > 0:
        _supply_start(seg_t0[0], y, args, n_fill)

    for sgi in range(seg_t0.shape[0]):
        t = seg_t0[sgi]
        t_end = seg_t1[sgi]
        jg = seg_j0[sgi]
        ctrl[0] = seg_off[sgi]
        cyc_i = seg_cycle[sgi]
        if cyc_i != cur_cycle:
            open_cycle(w_start, y)
            acc[_A_WA] = 0.0
            acc[_A_W] = 0.0
            if n_fill > 0:
                _fill_open(y, FP, fwork, n_fill, acc)
            t_start = t
            cur_cycle = cyc_i
        need_grid = eval_mask[cyc_i] or store_mask[cyc_i]
        _open_segment(t, args, ws, stats)
        if method != 0 and with_t:
            _time_derivative(t, args, ws, stats)
        since_disp = 0
        since_vel = 0
        n_hist = 0
        while t < t_end:
            h, last, status = next_step(t, t_end, h, max_step, max_steps, stats)
            if status != 0:
                stats[S_STATUS] = status
                return hist, cyc, y, stats
            if not (_ros_step(t, h, args, ws, stats) if method == 0 else _ros_step_m(t, h, args, ws, Km, stats)):
                stats[S_STATUS] = -6
                return hist, cyc, y, stats
            en = error_norm(err, y, y_new, N_MECH, rtol, atol)
            if not math.isfinite(en):
                h, stop = reject_nonfinite(h, stats)
                if stop:
                    return hist, cyc, y, stats
                rejected_last = True        # as the dry loop: no step growth right after a rejection
                continue
            if en > 1.0:
                rejected_last = True
                h *= step_factor(en) if method == 0 else step_factor_m(en, _RP_EST)
                stats[S_REJECTED] += 1
                continue
            # ---- accepted
            if not _step_end(t + h, args, ws, stats, _vel_due(since_vel, jac_vel_every)):
                stats[S_STATUS] = -4
                return hist, cyc, y, stats
            t_new = t_end if last else t + h
            h_ts1 = _h_min(FP, y_new[0], y_new[1], 0, ws.fend, ws.fend, 1.0)
            h_ats1 = _h_min(FP, y_new[0], y_new[1], 1, ws.fend, ws.fend, 1.0)
            if min(h_ts1, h_ats1) < -c_cl:
                stats[S_STATUS] = -5
                return hist, cyc, y, stats
            _count_asperity_onsets(_h_min(FP, y[0], y[1], 0, ws.fbase, ws.fbase, 0.0),
                                   _h_min(FP, y[0], y[1], 1, ws.fbase, ws.fbase, 0.0), h_ts1, h_ats1, y_new,
                                   h_asp, cyc, cyc_i)
            if eval_mask[cyc_i]:
                _fold_film_minima(cyc, cyc_i, h_ts1, h_ats1)
                for k in range(N_STATE, N_STATE + n_fill):
                    if y_new[k] < cyc[cyc_i, _F_FILL]:
                        cyc[cyc_i, _F_FILL] = y_new[k]
            if need_grid:
                if method == 0:
                    jg = _film_grid_points(jg, grid_stop(jg, seg_j1[sgi], t_new, last, grid_dt), t, h, args, ws, rec)
                else:
                    jg = _film_grid_points_m(jg, grid_stop(jg, seg_j1[sgi], t_new, last, grid_dt), t, h, args, ws,
                                             rec, fhist, thist, min(n_hist, grid_loads - 1))
            if method != 0:
                if quad_order > 1:
                    _quadratures_m(t, t_new - t, y, y_new, ws.f0, ws.f2, dhist, thist, min(n_hist, quad_order - 2),
                                   wq)
                # the step's start joins the earlier step ends of the grid's load interpolant and the quadrature
                for i in range(N_FILM_OUT):
                    fhist[1, i] = fhist[0, i]
                    fhist[0, i] = ws.fbase[i]
                for i in range(N_STATE):
                    dhist[1, i] = dhist[0, i]
                    dhist[0, i] = ws.f0[i]
                thist[1] = thist[0]
                thist[0] = t
                n_hist = min(n_hist + 1, 2)
            _fill_step(t_new - t, ws.fbase, ws.fend, acc)
            if n_fill > 0:
                if _supply_step(t, t_new, y, y_new, args, n_fill, acc):
                    # the ends' new fill changes the film: the next step starts from its re-solved slope
                    if not _step_end(t_new, args, ws, stats, _vel_due(since_vel, jac_vel_every)):
                        stats[S_STATUS] = -4
                        return hist, cyc, y, stats
            _advance(ws)
            t = t_new
            stats[S_ACCEPTED] += 1
            fac = step_factor(en) if method == 0 else step_factor_m(en, _RP_EST)
            h *= min(1.0, fac) if rejected_last else fac
            rejected_last = False
            if t < t_end:
                since_disp, since_vel = _update_jacobian(t, args, ws, since_disp, since_vel, jac_disp_every,
                                                         jac_vel_every, stats)
                if method != 0 and with_t:
                    _time_derivative(t, args, ws, stats)
        if ends_cycle(seg_cycle, sgi):
            _close_cycle_wet(cyc, cyc_i, y, w_start, t - t_start, eval_mask[cyc_i])
            if n_fill > 0 and eval_mask[cyc_i]:
                # the oil balance: the film's change against what flowed in, over the film's oil
                _fill_close(cyc, cyc_i, y, FP, fwork, n_fill, acc)
            elif eval_mask[cyc_i]:
                cyc[cyc_i, _F_OIL] = 0.0        # no fill states (Swift-Stieber): nothing to balance
                # (the asperity share is computed but, as the balances, not packaged for this model)
                cyc[cyc_i, _F_ASP] = acc[_A_WA] / acc[_A_W] if acc[_A_W] > 0.0 else 0.0
                for f in (_F_MASS, _F_LINER_V, _F_LINER_MIN, _F_LINER_MEAN, _F_LEAK):
                    cyc[cyc_i, f] = 0.0
    return hist, cyc, y, stats
