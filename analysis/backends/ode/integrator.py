"""Direct ODE model of the piston (2-DOF) and piston + pendulum NES (3-DOF), compiled.

The equations of motion are the kernel :func:`pistones.models.equations.evaluate`
(docs/model.md s.3, s.4), shared with the NNM piston system and the energy.

numba caches a compiled function against its own source file only: after editing the kernel
(models/equations.py, models/kinematics.py, models/linkage.py, models/skirt.py) clear the cache
(``__pycache__/*.nbi``/``*.nbc`` or the ``NUMBA_CACHE_DIR``) or this module's loops keep
the old kernel (seen when the pin and crank offsets of issue 21 item 5 went in).

Integrator: Dormand-Prince 5(4) with scipy's coefficients, error control on the six
mechanical states (``atol`` in m for displacements, ``atol/L_t`` for the angle, and for
the rates ``atol`` times the frequency of the motion they carry, see
:func:`atol_vector`), 4th-order dense output.
Every change of a corner's contact state (penetration ``d`` crossing zero) is located
on the dense output by bisection and the step is truncated there, so no step straddles
the non-smooth onset of the Hertz law and the onset count is exact for the integrated
trajectory (crossings are searched at the step ends and three interior points; the
step is capped at ``MAX_STEP_DEG`` so a whole contact cannot hide inside one step).

Four quadrature states integrate the contact work (docs/model.md s.5, eq. 8) with the same
steps: ``ET_TS = int (f_A d_A' + f_C d_C') dt`` and ``ET_ATS`` likewise, plus the
loading-only parts (``d' > 0``). They do not enter the error norm.

:func:`integrate` reads the packed parameters and three records (:class:`Pressure`,
:class:`Schedule`, :class:`Options`; numba-compatible named tuples) and drives its compiled
pieces over three more: :class:`RhsInputs` (what the right-hand side reads: parameters,
pressure table, the segment's offset, the kernel's outputs), :class:`Stepper` (state, stages
and scratch) and the :class:`.loop.Recorder` (the output arrays, counters and what to
record). The pieces, inlined into it: the stepper (:func:`_rk_step`, :func:`_error_norm`,
:func:`_step_factor`), event location (:func:`_first_switch`, :func:`_redo_to_switch`),
per-cycle metrics (:func:`_count_onsets`, :func:`_accumulate_point`) and the output grid
(:func:`_grid_points`). The bookkeeping the wet integrator (:func:`.wet.integrate_wet`)
shares lives in :mod:`.loop` (step guard, grid walk, history rows, cycle open / close,
motion extrema, the history's and per-cycle table's layout): a change there changes both
models, check both stay bit-identical.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pistones.models.equations import I_C, N_OUT, evaluate
from pistones.models.pressure import PressureTable
from pistones.models.params import Params

from pistones.analysis.backends.ode.loop import (C_ONSETS, C_PEN, N_CH, N_MECH, S_ACCEPTED, S_FALLBACK, S_FEV,
                                                 S_REJECTED, S_STATUS, S_SWITCH, STATS, accumulate_motion,
                                                 close_cycle, ends_cycle, grid_fraction, grid_stop,
                                                 new_cycle_metrics, new_recorder, next_step, open_cycle,
                                                 reject_nonfinite, store_point)

#: largest step in crank angle (deg): keeps every contact longer than ~0.1 deg visible
#: to the crossing search (contacts here last several deg).
MAX_STEP_DEG = 0.5
#: relative overshoots past a located contact switch tried when truncating a step
SWITCH_OVERSHOOT = (1e-3, 1e-2, 1e-1)
#: PI controller of dopri5 (Hairer et al., Solving ODEs I, II.4): beta = 0.04, exponent 0.2 - 0.75 beta
PI_BETA = 0.04
PI_EXP = 0.2 - 0.75 * PI_BETA
#: weight of the skirt rates' tolerance relative to the contact frequency (see atol_vector):
#: the full frequency keeps the 3-DOF first power stroke within 5 nm of the rtol 1e-10
#: solution but the 2-DOF one only within 0.11 um; half keeps it within 0.05 um.
RATE_WEIGHT_SKIRT = 0.5
#: floor of the previous step's error norm in the PI controller (log of 1e-4, as dopri5)
LOG_ERR_FLOOR = math.log(1e-4)

# ---- state ------------------------------------------------------------------------------
N_STATE = 10          # the N_MECH = 6 mechanical states (e_t, e_b, gamma, rates) + W_TS, W_ATS, W_TS_load, W_ATS_load

# Dormand-Prince 5(4) tableau and dense-output matrix as in scipy.integrate RK45.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])


@numba.njit(cache=True)
def _deriv(t, y, rhs, dy):
    """``y' = f(t, y)`` into ``dy`` (``rhs``: :class:`RhsInputs`; the kernel's outputs left in ``rhs.work``)."""
    P, th0, step, ptab, dptab, ctrl, work = rhs
    evaluate(t, y, P, th0, step, ptab, dptab, ctrl[0], work)
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = work[0]
    dy[4] = work[1]
    dy[5] = work[2]
    dy[6] = work[11]
    dy[7] = work[12]
    dy[8] = work[13]
    dy[9] = work[14]


@numba.njit(cache=True)
def _dense(y_old, K, h, theta, n_comp, out):
    """4th-order Dormand-Prince dense output at fraction ``theta`` of the step."""
    t1 = theta
    t2 = t1 * theta
    t3 = t2 * theta
    t4 = t3 * theta
    for i in range(n_comp):
        acc = 0.0
        for s in range(7):
            if s != 1:                    # the second stage has no weight in the interpolant
                acc += K[s, i] * (_P[s, 0] * t1 + _P[s, 1] * t2 + _P[s, 2] * t3 + _P[s, 3] * t4)
        out[i] = y_old[i] + h * acc


@numba.njit(cache=True)
def _penetration(y, corner, c):
    if corner == 0:
        return y[0] - c
    if corner == 1:
        return -y[0] - c
    if corner == 2:
        return y[1] - c
    return -y[1] - c


@numba.njit(cache=True)
def _rk_step(t, y, h, rhs, K, ytmp, y_new):
    """One Dormand-Prince step from (t, y); K[0] must hold f(t, y). Fills K[1..6], y_new."""
    n = y.shape[0]
    for s in range(1, 6):
        # the right-hand side reads only the mechanical states (the work integrals are
        # pure quadratures), so the stage vectors need only those
        for i in range(N_MECH):
            acc = 0.0
            for j in range(s):
                acc += _A[s, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        _deriv(t + _C[s] * h, ytmp, rhs, K[s])
    for i in range(n):
        acc = 0.0
        for j in range(6):
            acc += _B[j] * K[j, i]
        y_new[i] = y[i] + h * acc
    _deriv(t + h, y_new, rhs, K[6])


# ---- the run as the compiled code reads it (numba-compatible records) ----------------------

class Pressure(NamedTuple):
    """The pressure table's arrays as the compiled code reads them (:func:`pressure_arrays`).

    Attributes
    ----------
    theta0_deg, step_deg : float
        First node and node spacing (deg).
    p, dp : float arrays, shape (n,)
        Pressure (Pa) and dp/dtheta (Pa/deg) on the nodes.
    """

    theta0_deg: float
    step_deg: float
    p: np.ndarray
    dp: np.ndarray


def pressure_arrays(table: PressureTable) -> Pressure:
    """The compiled code's view of a :class:`~pistones.models.pressure.PressureTable`."""
    return Pressure(table.theta0_deg, table.step_deg, table.p, table.dp)


class Schedule(NamedTuple):
    """Segments of a run and its output grid (:func:`cycle_schedule`).

    Attributes
    ----------
    seg_t0, seg_t1, seg_off : float arrays, shape (n_seg,)
        Segment start and end times (s) and pressure-table offset (deg). The integrator
        never steps across a segment end (forcing discontinuities).
    seg_cycle : int array, shape (n_seg,)
        Cycle index of each segment.
    seg_j0, seg_j1 : int arrays, shape (n_seg,)
        The output grid points ``seg_j0 <= j < seg_j1`` belong to the segment (decided by
        index, so a point on a discontinuity always takes the same side).
    n_cycles : int
    grid_dt : float
        Output spacing (s); grid point ``j`` sits at ``j * grid_dt`` and belongs to cycle
        ``j // grid_per_cycle``.
    grid_per_cycle : int
    """

    seg_t0: np.ndarray
    seg_t1: np.ndarray
    seg_off: np.ndarray
    seg_cycle: np.ndarray
    seg_j0: np.ndarray
    seg_j1: np.ndarray
    n_cycles: int
    grid_dt: float
    grid_per_cycle: int


class Options(NamedTuple):
    """What a run computes and how accurately (see :func:`integrate`).

    Attributes
    ----------
    rtol : float
        Relative tolerance (-).
    atol : float array, shape (N_MECH,)
        Absolute tolerances of the mechanical states (:func:`atol_vector`; m, rad, m/s, rad/s).
    h_first, max_step : float
        First and largest step (s).
    max_steps : int
        Step attempts after which the run stops (status -1).
    eval_mask, store_mask : bool arrays, shape (n_cycles,)
        Cycles whose grid is evaluated (per-cycle metrics) / stored in the history.
    """

    rtol: float
    atol: np.ndarray
    h_first: float
    max_step: float
    max_steps: int
    eval_mask: np.ndarray
    store_mask: np.ndarray



class RhsInputs(NamedTuple):
    """What the right-hand side reads besides ``(t, y)``: the compiled code's record of the model (:func:`rhs_inputs`).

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
    work : float array, shape (N_OUT,)
        The kernel's outputs at the last evaluation (accelerations, corner loads, ...).
    """

    P: np.ndarray
    th0: float
    step: float
    ptab: np.ndarray
    dptab: np.ndarray
    ctrl: np.ndarray
    work: np.ndarray


@numba.njit(cache=True)
def rhs_inputs(P, pressure):
    """The :class:`RhsInputs` of packed parameters ``P`` and a :class:`Pressure` (offset 0)."""
    return RhsInputs(P, pressure.theta0_deg, pressure.step_deg, pressure.p, pressure.dp, np.zeros(1),
                     np.empty(N_OUT))


class Stepper(NamedTuple):
    """The Dormand-Prince stepper's state and workspace (:func:`new_stepper`): the state ``y``, the step's
    end ``y_new``, the stages ``K`` (7 x n), a stage argument ``ytmp``, a dense-output point ``yg``, the full
    step kept while a truncated one is tried (``Ksave``, ``ysave``) and the switch search's scratch
    (``samp``: skirt positions at four points of the step, ``search``: the corners searched)."""

    y: np.ndarray
    y_new: np.ndarray
    ytmp: np.ndarray
    yg: np.ndarray
    K: np.ndarray
    Ksave: np.ndarray
    ysave: np.ndarray
    samp: np.ndarray
    search: np.ndarray


@numba.njit(cache=True)
def new_stepper(y0):
    """A :class:`Stepper` starting from a copy of ``y0``."""
    n = y0.shape[0]
    return Stepper(y0.copy(), np.empty(n), np.empty(n), np.empty(n), np.empty((7, n)), np.empty((7, n)),
                   np.empty(n), np.empty((4, 2)), np.zeros(4, dtype=np.bool_))


# ---- stepper: error norm and step-size control ---------------------------------------------

@numba.njit(cache=True, inline="always")
def _error_norm(y, y_new, K, h, rtol, atol):
    """RMS of the embedded error estimate over the mechanical states, scaled by the tolerances."""
    err = 0.0
    for i in range(N_MECH):
        e = 0.0
        for s in range(7):
            e += _E[s] * K[s, i]
        e *= h
        sc = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
        err += (e / sc) ** 2
    return math.sqrt(err / N_MECH)


@numba.njit(cache=True, inline="always")
def _step_factor(log_err, log_err_old, rejected_last):
    """Next-step factor of an accepted step: PI control with Lund stabilisation (dopri5).

    In logarithms: one log and one exp per step instead of two powers.
    """
    fac = math.exp(PI_EXP * log_err - PI_BETA * log_err_old)
    factor = 1.0 / max(0.1, min(5.0, fac / 0.9))
    if rejected_last:          # dopri5: no growth right after a rejection
        factor = min(factor, 1.0)
    return factor


# ---- event location: contact switches inside an accepted step ------------------------------

@numba.njit(cache=True, inline="always")
def _switch_candidates(y, y_new, K, h, c_cl, search):
    """Mark the corners whose penetration can change sign inside the step; return how many.

    A corner's penetration d can change sign inside the step only where an end is closer
    to zero than its rate and acceleration can carry it within the step (Taylor from
    either end: |d| >= |d_end| - |d'_end| h - 0.5 max|d''| h^2 on the whole step; max|d''|
    from the seven stage accelerations, doubled for safety). Most steps are far from a
    switch and skip the dense-output search.
    """
    amax_t = 0.0
    amax_b = 0.0
    for s in range(7):
        amax_t = max(amax_t, abs(K[s, 3]))
        amax_b = max(amax_b, abs(K[s, 4]))
    n_search = 0
    for corner in range(4):
        d0 = _penetration(y, corner, c_cl)
        d1 = _penetration(y_new, corner, c_cl)
        if corner < 2:
            r0 = abs(y[3]) * h
            r1 = abs(y_new[3]) * h
            ah2 = amax_t * h * h
        else:
            r0 = abs(y[4]) * h
            r1 = abs(y_new[4]) * h
            ah2 = amax_b * h * h
        if (d0 > 0.0) == (d1 > 0.0) and (abs(d0) > r0 + ah2 or abs(d1) > r1 + ah2):
            search[corner] = False
        else:
            search[corner] = True
            n_search += 1
    return n_search


@numba.njit(cache=True, inline="always")
def _first_switch(y, y_new, K, h, c_cl, search, samp, yg):
    """Fraction of the step at which the first corner changes contact state (2.0: none).

    Crossings are searched at three interior points and the end of the dense output, then
    bisected; the returned fraction lies on the far side of the switch.
    """
    theta_hit = 2.0
    if _switch_candidates(y, y_new, K, h, c_cl, search) == 0:
        return theta_hit
    # skirt positions at three interior points and the end, shared by the corners
    for k in range(3):
        _dense(y, K, h, 0.25 * (k + 1), 2, yg)
        samp[k, 0] = yg[0]
        samp[k, 1] = yg[1]
    samp[3, 0] = y_new[0]
    samp[3, 1] = y_new[1]
    for corner in range(4):
        if not search[corner]:
            continue
        in_prev = _penetration(y, corner, c_cl) > 0.0
        lo = 0.0
        hi = 1.0
        found = False
        for k in range(4):
            if (_penetration(samp[k], corner, c_cl) > 0.0) != in_prev:
                hi = 0.25 * (k + 1)
                found = True
                break
            lo = 0.25 * (k + 1)
        if found:
            # bisection on the dense output; keep ``hi`` on the far side
            for _ in range(60):
                if hi - lo < 1e-13:
                    break
                mid = 0.5 * (lo + hi)
                _dense(y, K, h, mid, 2, yg)
                if (_penetration(yg, corner, c_cl) > 0.0) != in_prev:
                    hi = mid
                else:
                    lo = mid
            if hi < theta_hit:
                theta_hit = hi
    return theta_hit


@numba.njit(cache=True, inline="always")
def _redo_to_switch(t, h_full, theta_hit, rhs, ws, stats):
    """Truncate an accepted step (``ws.y`` to ``ws.y_new``) just past its first switch and redo it;
    return ``(h, switched)``.

    The redone step is smaller than an accepted one, so its error needs no new check. Its
    end differs from the interpolant by ~ the local error, so the overshoot past the
    located switch grows until the redone end really has switched; only if none does (a
    grazing contact) is the full step kept (``K`` and ``y_new`` restored, ``h = h_full``).
    """
    y, y_new, ytmp, K, Ksave, ysave = ws.y, ws.y_new, ws.ytmp, ws.K, ws.Ksave, ws.ysave
    n = y.shape[0]
    c_cl = rhs.P[I_C]
    for i in range(n):
        ysave[i] = y_new[i]
        for s in range(7):
            Ksave[s, i] = K[s, i]
    switched = False
    h_try = h_full
    for ov in SWITCH_OVERSHOOT:
        h_try = h_full * min(1.0, theta_hit * (1.0 + ov))
        if h_try >= h_full:
            break
        _rk_step(t, y, h_try, rhs, K, ytmp, y_new)
        stats[S_FEV] += 6
        for corner in range(4):
            if (_penetration(y, corner, c_cl) > 0.0) != (_penetration(y_new, corner, c_cl) > 0.0):
                switched = True
        if switched:
            break
    if switched:
        stats[S_SWITCH] += 1
        return h_try, True
    stats[S_FALLBACK] += 1
    for i in range(n):
        y_new[i] = ysave[i]
        for s in range(7):
            K[s, i] = Ksave[s, i]
    return h_full, False


# ---- per-cycle metrics ------------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _count_onsets(y, y_new, c_cl, cyc, c):
    """Count the contact onsets (penetration from d <= 0 to d > 0) of the step y -> y_new in cycle c."""
    for corner in range(4):
        if _penetration(y, corner, c_cl) <= 0.0 and _penetration(y_new, corner, c_cl) > 0.0:
            cyc[c, C_ONSETS + corner] += 1.0


@numba.njit(cache=True, inline="always")
def _accumulate_point(cyc, c, yg, work, P):
    """Fold one evaluated grid point (state ``yg``, kernel outputs ``work``) into cycle c's extrema.

    The motion's extrema (:func:`.loop.accumulate_motion`) and the corners' deepest penetration
    ``max(|e_t|, |e_b|) - c``.
    """
    accumulate_motion(cyc, c, yg, work, P)
    pen = max(abs(yg[0]), abs(yg[1])) - P[I_C]
    cyc[c, C_PEN] = max(cyc[c, C_PEN], pen)


# ---- storage on the output grid -----------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def _grid_points(jg, j_stop, t, h, rhs, ws, rec):
    """Evaluate and store the grid points ``jg <= j < j_stop`` of the accepted step from ``t`` (``ws.y``)
    of size ``h``; return ``j_stop``.

    ``j_stop`` from :func:`.loop.grid_stop`. Each point of an evaluated or stored cycle is
    interpolated on the dense output and run through the kernel, then folded into its cycle's
    metrics and/or stored in the :class:`.loop.Recorder` ``rec``.
    """
    P, th0, step, ptab, dptab, ctrl, work = rhs
    y, K, yg = ws.y, ws.K, ws.yg
    eval_mask, store_mask, gpc, grid_dt = rec.eval_mask, rec.store_mask, rec.grid_per_cycle, rec.grid_dt
    n = y.shape[0]
    for j in range(jg, j_stop):
        gc = j // gpc
        if eval_mask[gc] or store_mask[gc]:
            tg = j * grid_dt
            _dense(y, K, h, grid_fraction(tg, t, h), n, yg)
            evaluate(tg, yg, P, th0, step, ptab, dptab, ctrl[0], work)
            if eval_mask[gc]:
                _accumulate_point(rec.cyc, gc, yg, work, P)
            if store_mask[gc]:
                store_point(rec.hist, rec.store_row[gc] + j - gc * gpc, tg, yg, work)
    return j_stop


# ---- the driver ---------------------------------------------------------------------------------

@numba.njit(cache=True)
def integrate(y0, P, pressure, schedule, options):
    """Integrate over the schedule's segments; return (history, cycle_metrics, y_end, stats).

    Parameters
    ----------
    y0 : float array, shape (N_STATE,)
        Initial state (m, m, rad, their rates, and the four work integrals, J).
    P : float array, shape (N_PARAM,)
        Packed parameters (:func:`pistones.models.equations.pack_params`).
    pressure : Pressure
        The pressure table (:func:`pressure_arrays`).
    schedule : Schedule
        Segments and output grid (:func:`cycle_schedule`).
    options : Options
        Tolerances, step limits and the cycles evaluated / stored.

    Returns
    -------
    hist : ndarray, shape (n_stored_points, N_CH)
    cyc : ndarray, shape (n_cycles, N_CYC)   (NaN for cycles not evaluated)
    y : ndarray, shape (N_STATE,)
    stats : int array, entries :data:`STATS`
        status 0 = success, -1 = too many steps, -2 = step size underflow, -3 = non-finite.
    """
    # the three records of the loop: the right-hand side's inputs, the stepper, what is recorded
    rhs = rhs_inputs(P, pressure)
    ws = new_stepper(y0)
    rec = new_recorder(schedule, options, new_cycle_metrics(schedule.n_cycles, options.eval_mask), N_CH, 4,
                       len(STATS))
    # unpacked once: the hot loop then reads plain locals (no record access, no reference counting)
    seg_t0, seg_t1, seg_off, seg_cycle, seg_j0, seg_j1, n_cycles, grid_dt, gpc = schedule
    rtol, atol, h_first, max_step, max_steps, eval_mask, store_mask = options
    y, y_new, ytmp, yg, K, samp, search = ws.y, ws.y_new, ws.ytmp, ws.yg, ws.K, ws.samp, ws.search
    hist, cyc, w_start, stats = rec.hist, rec.cyc, rec.w_start, rec.stats
    ctrl = rhs.ctrl
    n = y0.shape[0]
    c_cl = P[I_C]
    rejected_last = False
    h = h_first
    log_err_old = LOG_ERR_FLOOR
    cur_cycle = -1

    for sgi in range(seg_t0.shape[0]):
        t = seg_t0[sgi]
        t_end = seg_t1[sgi]
        jg = seg_j0[sgi]
        ctrl[0] = seg_off[sgi]
        cyc_i = seg_cycle[sgi]
        if cyc_i != cur_cycle:
            open_cycle(w_start, y)
            cur_cycle = cyc_i
        _deriv(t, y, rhs, K[0])
        stats[S_FEV] += 1
        # a cycle neither evaluated nor stored has no grid work at all
        need_grid = eval_mask[cyc_i] or store_mask[cyc_i]
        while t < t_end:
            h, last, status = next_step(t, t_end, h, max_step, max_steps, stats)
            if status != 0:
                stats[S_STATUS] = status
                return hist, cyc, y, stats
            _rk_step(t, y, h, rhs, K, ytmp, y_new)
            stats[S_FEV] += 6
            err = _error_norm(y, y_new, K, h, rtol, atol)
            if not math.isfinite(err):
                h, stop = reject_nonfinite(h, stats)
                if stop:
                    return hist, cyc, y, stats
                rejected_last = True
                continue
            log_err = math.log(err) if err > 0.0 else -1e300
            if err > 1.0:
                h /= min(5.0, math.exp(PI_EXP * log_err) / 0.9)
                stats[S_REJECTED] += 1
                rejected_last = True
                continue
            # ---- accepted: look for contact switches inside the step
            theta_hit = _first_switch(y, y_new, K, h, c_cl, search, samp, yg)
            factor = _step_factor(log_err, log_err_old, rejected_last)
            rejected_last = False
            log_err_old = max(log_err, LOG_ERR_FLOOR)
            if theta_hit < 1.0 - 1e-9:
                h_full = h
                h, switched = _redo_to_switch(t, h_full, theta_hit, rhs, ws, stats)
                if switched:
                    last = False
                    # the next step starts at a non-smooth point: take the size the
                    # accepted full step asked for, but no more than it was
                    factor = min(factor, 1.0) * h_full / h
            t_new = t_end if last else t + h
            _count_onsets(y, y_new, c_cl, cyc, cyc_i)
            if need_grid:
                jg = _grid_points(jg, grid_stop(jg, seg_j1[sgi], t_new, last, grid_dt), t, h, rhs, ws, rec)
            for i in range(n):
                y[i] = y_new[i]
                K[0, i] = K[6, i]
            t = t_new
            stats[S_ACCEPTED] += 1
            h = h * factor
        # end of segment: close the cycle's work integrals when the next segment is a new cycle
        if ends_cycle(seg_cycle, sgi):
            close_cycle(cyc, cyc_i, y, w_start)
    return hist, cyc, y, stats


def schedule_window(s, t0, t1):
    """The part of schedule ``s`` (:func:`cycle_schedule`) between times ``t0`` and ``t1`` as a one-cycle schedule
    without grid points (its segments clipped to the window), or None when the window holds no segment: for
    integrating a run on to chosen instants (the film snapshots)."""
    keep = (s.seg_t1 > t0) & (s.seg_t0 < t1)
    if not (t1 > t0 and keep.any()):
        return None
    return s._replace(seg_t0=np.maximum(s.seg_t0[keep], t0), seg_t1=np.minimum(s.seg_t1[keep], t1),
                      seg_off=s.seg_off[keep], seg_cycle=s.seg_cycle[keep], seg_j0=s.seg_j0[keep],
                      seg_j1=s.seg_j0[keep], n_cycles=1)


def cycle_schedule(params: Params, table: PressureTable, cycles: int) -> Schedule:
    """Split each 720-deg cycle at the pressure table's discontinuity ``theta_b``."""
    T = params.engine.cycle_time
    tb = table.theta_break_deg
    gpc = int(round(720.0 / params.run.output_step_deg))
    # grid points with theta < theta_b belong to the first segment (integer arithmetic,
    # so the point on the discontinuity always takes the right-hand value)
    kb = min(gpc, int(math.ceil(tb / params.run.output_step_deg - 1e-9)))
    t0, t1, off, cyc, j0, j1 = [], [], [], [], [], []
    for c in range(cycles):
        if tb < 720.0:
            t0 += [T * c, T * (c + tb / 720.0)]
            t1 += [T * (c + tb / 720.0), T * (c + 1)]
            off += [720.0 * c, 720.0 * (c + 1)]
            cyc += [c, c]
            j0 += [c * gpc, c * gpc + kb]
            j1 += [c * gpc + kb, (c + 1) * gpc]
        else:
            t0.append(T * c)
            t1.append(T * (c + 1))
            off.append(720.0 * c)
            cyc.append(c)
            j0.append(c * gpc)
            j1.append((c + 1) * gpc)
    i64 = np.int64
    return Schedule(np.array(t0), np.array(t1), np.array(off), np.array(cyc, dtype=i64), np.array(j0, dtype=i64),
                    np.array(j1, dtype=i64), cycles, T / gpc, gpc)


def contact_frequency(params: Params) -> float:
    """Linearised Hertz contact frequency at a penetration of one clearance (rad/s).

    ``sqrt(1.5 k_H sqrt(c) / (m_pis + m_pin))``, the same linearisation as the contact
    damping ``c_H`` (docs/model.md); about 19,000 rad/s (62x the crank speed) by default.
    """
    m = params.piston.mass
    return math.sqrt(1.5 * params.k_hertz * math.sqrt(params.contact.clearance) / m)


def atol_vector(params: Params) -> np.ndarray:
    """Absolute tolerances of the six mechanical states (see module docstring).

    Displacements get ``atol`` (m; the angle ``atol/L_t``). A rate is weighted by the
    frequency of the fastest motion it carries, so that its error allowance means the
    same displacement error: the skirt rates (ringing against the Hertz contact) by
    ``RATE_WEIGHT_SKIRT * contact_frequency``, the pendulum rate (driven by the skirt's
    accelerations) by ``contact_frequency / L_t``. Weighting the rates by the crank speed
    instead asked for rates ~60x more accurate than the displacements and set 90 % of
    the step sizes (docs/convergence.md, "Error weights").
    """
    a = params.solver.atol
    wc = contact_frequency(params)
    lt = params.nes.length
    ws = RATE_WEIGHT_SKIRT * wc
    return np.array([a, a, a / lt, a * ws, a * ws, a * wc / lt])
