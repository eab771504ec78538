"""The direct ODE with the lubricated skirt (``contact.model = "reynolds"``), compiled.

The equations of motion are the one kernel's rows (:func:`pistones.models.equations.evaluate_film`:
the film's lateral force, moment and friction in place of the four Hertz corners,
docs/lubrication.md s.4). The squeeze film makes them stiff (damping up to ~6e8 N s/m, against
which an explicit step would shrink to nanoseconds) but smooth, so they are integrated by the
linearly-implicit Rosenbrock-W method ROS34PW2 (order 3, :mod:`.stiff`) without contact events.

Jacobian (kept through rejections): the velocity columns use the film
kernel's exact squeeze-damping derivatives (the loads are linear in ``e_t', e_b'`` for a
fixed cavitated set) through the cheap rows :func:`~pistones.models.equations.evaluate_given_loads`;
the displacement columns are one-sided differences of the full film (two extra film solves,
every ``JAC_DISP_EVERY`` steps: the W-method keeps its order with a lagging Jacobian);
``df/dt`` is left out (``T = 0``), which the W-method tolerates at its order 3. Error control on
the six mechanical states with the dry model's weights (:func:`.integrator.atol_vector`).

Quadratures (no error control, same stages): the four contact-work integrals of the dry
model with the equivalent corner loads, and the friction energy ``int -F_fric x_pin' dt``.

Output grid: the state from the cubic Hermite interpolant of the step's ends (values and slopes); the film loads linearly interpolated
between the two step ends (where the film is solved), the accelerations from the rows at the
grid point with those loads. Steps are capped at ``MAX_STEP_DEG``, and the test suite bounds
the interpolation error against full film solves at the grid points.

``max_penetration`` is the largest nominal overlap of the skirt surface with the liner,
``-min h``, negative while a film remains. Impacts (docs/lubrication.md s.7): an onset is the start of asperity contact on a side, its
minimum film falling below ``4 sigma`` (where Greenwood-Tripp load begins) between two step
ends; it counts at the top corner (A on TS, B on ATS) if the skirt top is the nearer end to
that side, else at the bottom (C, D).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from pistones.models.equations import (I_A, I_C, I_CT, I_INV_LS, I_KT, I_LS, N_OUT_FILM, O_F_FRIC,
                                       O_H_MIN_ATS, O_H_MIN_TS, O_POWER, O_W_ATS, O_W_TS,
                                       equivalent_corner_loads, evaluate_film, evaluate_given_loads)
from pistones.models.film.asperity import LAMBDA_FIT_MAX
from pistones.models.film.geometry import min_film_thickness
from pistones.models.film.skirt import (FP_A, FP_C, FP_DERIV, FP_HALF_ARC, FP_LS, FP_RF, FP_SIGMA, FP_YC,
                                        N_OUT as N_FILM_OUT, OUT_DFFRIC_DET, OUT_DFLAT_DET, OUT_DMPIN_DET,
                                        OUT_F_FRIC, OUT_F_LAT, OUT_ITER_ATS, OUT_ITER_TS, OUT_M_ATS, OUT_M_PIN,
                                        OUT_M_TS, OUT_W_ATS, OUT_W_TS)

from pistones.analysis.backends.ode.integrator import CHANNELS, CYCLE_FIELDS, N_MECH
from pistones.analysis.backends.ode.stiff import (N_STAGES, error_norm, factor_w, finish, hermite, stage_solve,
                                                  stage_state, step_factor)

#: largest step in crank angle (deg), as the dry integrator; also bounds the load interpolation
MAX_STEP_DEG = 0.5
#: accepted steps between updates of the Jacobian's displacement columns (two film solves
#: each; the W-method keeps its order with a lagging Jacobian). Measured on the first 2-DOF
#: cycle at the default tolerance: every step 4481 steps / 28,976 film solves, every 3rd
#: 4476 / 22,957, every 12th 4465 / 20,642, the trajectory within 9e-12 m and the
#: severities within 1e-5 of every 3rd step
JAC_DISP_EVERY = 12

N_STATE = 11          # 6 mechanical, 4 contact-work integrals, friction energy
CHANNELS_WET = CHANNELS + ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric")
N_CH = len(CHANNELS_WET)
CYCLE_FIELDS_WET = CYCLE_FIELDS + ("min_film_thickness", "min_film_ts", "min_film_ats", "power_loss_mean")
N_CYC = len(CYCLE_FIELDS_WET)
_F_MIN, _F_MIN_TS, _F_MIN_ATS, _F_POWER = range(len(CYCLE_FIELDS), N_CYC)

#: status codes beyond the dry integrator's (0 success, -1 steps, -2 underflow, -3 non-finite)
STATUS_WET = {-4: "film solver did not settle", -5: "film collapse (nominal overlap deeper than the clearance)",
              -6: "singular iteration matrix"}

#: interpolated load slots (film output index): lateral force, moment, friction, side loads and moments
_LOADS = (OUT_F_LAT, OUT_M_PIN, OUT_F_FRIC, OUT_W_TS, OUT_W_ATS, OUT_M_TS, OUT_M_ATS)


@numba.njit(cache=True)
def rhs(t, y, args, dy, final):
    """``y' = f(t, y)`` of the wet model (``args`` from :func:`make_args`); film derivatives on if ``final``."""
    P, th0, step, ptab, dptab, ctrl, FP, fwork, fout, out = args
    FP[FP_DERIV] = 1.0 if final else 0.0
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


def make_args(P, table, FP, fwork, offset=0.0):
    """The ``args`` tuple of :func:`rhs` (packed parameters, pressure table, film vectors)."""
    return (P, table.theta0_deg, table.step_deg, table.p, table.dp, np.array([float(offset)]), FP, fwork,
            np.zeros(N_FILM_OUT), np.zeros(N_OUT_FILM))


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
def _h_min(FP, e_t, e_b, side):
    psi_c = 0.0 if side == 0 else math.pi
    return min_film_thickness(psi_c, FP[FP_HALF_ARC], e_t, e_b, FP[FP_C], FP[FP_LS], FP[FP_RF], FP[FP_YC])


@numba.njit(cache=True)
def integrate_wet(y0, args, seg_t0, seg_t1, seg_off, seg_cycle, seg_j0, seg_j1, n_cycles, grid_dt,
                  grid_per_cycle, eval_mask, store_mask, rtol, atol, h_first, max_step, max_steps,
                  jac_disp_every=JAC_DISP_EVERY):
    """Integrate the wet model over the segments (same meaning as :func:`.integrator.integrate`).

    Returns
    -------
    hist : ndarray, shape (n_stored_points, N_CH)     (``CHANNELS_WET``)
    cyc : ndarray, shape (n_cycles, N_CYC)            (``CYCLE_FIELDS_WET``)
    y : ndarray, shape (N_STATE,)
    jac_disp_every : int
        Accepted steps between updates of the Jacobian's displacement columns (the
        velocity columns, exact and cheap, are updated every step).
    stats : int array [status, accepted, rejected, film solves, displacement-column updates, 0]
        status as the dry integrator, plus ``STATUS_WET``.
    """
    P, th0, step, ptab, dptab, ctrl, FP, fwork, fout, out = args
    n = y0.shape[0]
    n_store = 0
    for c in range(n_cycles):
        if store_mask[c]:
            n_store += grid_per_cycle
    hist = np.empty((n_store, N_CH))
    cyc = np.full((n_cycles, N_CYC), np.nan)
    for c in range(n_cycles):
        for f in range(5, 9):
            cyc[c, f] = 0.0
        if eval_mask[c]:
            cyc[c, 0] = -np.inf
            cyc[c, 1] = np.inf
            cyc[c, 2] = -np.inf
            cyc[c, 3] = np.inf
            cyc[c, 4] = -np.inf
            for f in range(13, 16):
                cyc[c, f] = 0.0
            for f in (_F_MIN, _F_MIN_TS, _F_MIN_ATS):
                cyc[c, f] = np.inf
    store_row = np.full(n_cycles, -1, dtype=np.int64)
    r = 0
    for c in range(n_cycles):
        if store_mask[c]:
            store_row[c] = r
            r += grid_per_cycle
    w_start = np.zeros(5)
    t_start = 0.0

    y = y0.copy()
    y_new = np.empty(n)
    f0 = np.empty(n)
    fs = np.empty(n)
    f2 = np.empty(n)
    K = np.empty((N_STAGES, n))
    tmp = np.empty(n)
    ytmp = np.empty(n)
    err = np.empty(n)
    T = np.zeros(n)
    J = np.zeros((N_MECH, N_MECH))
    W = np.zeros((N_MECH, N_MECH))
    piv = np.zeros(N_MECH, dtype=np.int64)
    scratch = np.empty((3, max(n, N_OUT_FILM)))
    fbase = np.empty(N_FILM_OUT)
    fend = np.empty(N_FILM_OUT)
    yg = np.empty(n)
    og = np.empty(N_OUT_FILM)
    lg = np.empty(len(_LOADS))
    stats = np.zeros(6, dtype=np.int64)
    h = h_first
    c_cl = FP[FP_C]
    h_asp = LAMBDA_FIT_MAX * FP[FP_SIGMA]
    ls, a = P[I_LS], P[I_A]
    cur_cycle = -1
    rejected_last = False

    for sgi in range(seg_t0.shape[0]):
        t = seg_t0[sgi]
        t_end = seg_t1[sgi]
        jg = seg_j0[sgi]
        ctrl[0] = seg_off[sgi]
        cyc_i = seg_cycle[sgi]
        if cyc_i != cur_cycle:
            for q in range(5):
                w_start[q] = y[6 + q]
            t_start = t
            cur_cycle = cyc_i
        need_grid = eval_mask[cyc_i] or store_mask[cyc_i]
        # a new segment (the pressure table jumps): fresh right-hand side and Jacobian
        rhs(t, y, args, f0, True)
        stats[3] += 1
        for i in range(N_FILM_OUT):
            fbase[i] = fout[i]
        jacobian(t, y, f0, fbase, args, J, scratch, True)
        since_disp = 0
        stats[3] += 2
        stats[4] += 1
        while t < t_end:
            if stats[1] + stats[2] >= max_steps:
                stats[0] = -1
                return hist, cyc, y, stats
            h = min(h, max_step)
            last = False
            if t + h >= t_end or t_end - (t + h) < 1e-8 * h:
                h = t_end - t
                last = True
            if h <= 1e-15 * max(abs(t), 1e-3):
                stats[0] = -2
                return hist, cyc, y, stats
            if not factor_w(J, h, N_MECH, W, piv):
                stats[0] = -6
                return hist, cyc, y, stats
            stage_solve(0, f0, h, J, T, N_MECH, W, piv, K, tmp)
            for i in range(1, N_STAGES):
                ti = stage_state(i, t, y, h, K, ytmp)
                rhs(ti, ytmp, args, fs, False)
                stage_solve(i, fs, h, J, T, N_MECH, W, piv, K, tmp)
            stats[3] += N_STAGES - 1
            finish(y, K, y_new, err)
            en = error_norm(err, y, y_new, N_MECH, rtol, atol)
            if not math.isfinite(en):
                if h < 1e-14:
                    stats[0] = -3
                    return hist, cyc, y, stats
                h *= 0.2
                stats[2] += 1
                continue
            if en > 1.0:
                rejected_last = True
                h *= step_factor(en)
                stats[2] += 1
                continue
            # ---- accepted: the end's slope (with the film's damping derivatives, for the next Jacobian)
            rhs(t + h, y_new, args, f2, True)
            stats[3] += 1
            if fout[OUT_ITER_TS] < 0.0 or fout[OUT_ITER_ATS] < 0.0:
                stats[0] = -4
                return hist, cyc, y, stats
            for i in range(N_FILM_OUT):
                fend[i] = fout[i]
            t_new = t_end if last else t + h
            h_ts0 = _h_min(FP, y[0], y[1], 0)
            h_ats0 = _h_min(FP, y[0], y[1], 1)
            h_ts1 = _h_min(FP, y_new[0], y_new[1], 0)
            h_ats1 = _h_min(FP, y_new[0], y_new[1], 1)
            if min(h_ts1, h_ats1) < -c_cl:
                stats[0] = -5
                return hist, cyc, y, stats
            # asperity-contact onsets; top corner if the skirt top is nearer that side
            if h_ts0 >= h_asp and h_ts1 < h_asp:
                cyc[cyc_i, 5 if y_new[0] >= y_new[1] else 7] += 1.0
            if h_ats0 >= h_asp and h_ats1 < h_asp:
                cyc[cyc_i, 6 if y_new[0] <= y_new[1] else 8] += 1.0
            if eval_mask[cyc_i]:
                cyc[cyc_i, _F_MIN_TS] = min(cyc[cyc_i, _F_MIN_TS], h_ts1)
                cyc[cyc_i, _F_MIN_ATS] = min(cyc[cyc_i, _F_MIN_ATS], h_ats1)
            # ---- output grid points up to t_new
            while need_grid and jg < seg_j1[sgi]:
                tg = jg * grid_dt
                if tg > t_new and not last:
                    break
                gc = jg // grid_per_cycle
                if eval_mask[gc] or store_mask[gc]:
                    s = (tg - t) / h if h > 0.0 else 0.0
                    s = min(1.0, max(0.0, s))
                    hermite(y, f0, y_new, f2, h, s, N_MECH, yg)
                    q = 0
                    for slot in _LOADS:
                        lg[q] = (1.0 - s) * fbase[slot] + s * fend[slot]
                        q += 1
                    evaluate_given_loads(tg, yg, P, th0, step, ptab, dptab, ctrl[0], lg[0], lg[1], lg[2], og)
                    fA, fB, fC, fD = equivalent_corner_loads(lg[3], lg[4], lg[5], lg[6], ls, a)
                    hts = _h_min(FP, yg[0], yg[1], 0)
                    hats = _h_min(FP, yg[0], yg[1], 1)
                    if eval_mask[gc]:
                        cyc[gc, 0] = max(cyc[gc, 0], og[0])
                        cyc[gc, 1] = min(cyc[gc, 1], og[0])
                        cyc[gc, 2] = max(cyc[gc, 2], og[1])
                        cyc[gc, 3] = min(cyc[gc, 3], og[1])
                        # the skirt surface's nominal overlap with the liner (negative: a film remains);
                        # the corners' |e| - c of the dry model means nothing for the barrel-shaped skirt
                        cyc[gc, 4] = max(cyc[gc, 4], -min(hts, hats))
                        rel = yg[2] - (yg[0] - yg[1]) * P[I_INV_LS]
                        rel_rate = yg[5] - (yg[3] - yg[4]) * P[I_INV_LS]
                        cyc[gc, 13] = max(cyc[gc, 13], abs(yg[2]))
                        cyc[gc, 14] = max(cyc[gc, 14], abs(P[I_KT] * rel * rel * rel))
                        cyc[gc, 15] = max(cyc[gc, 15], abs(P[I_CT] * rel_rate))
                        cyc[gc, _F_MIN_TS] = min(cyc[gc, _F_MIN_TS], hts)
                        cyc[gc, _F_MIN_ATS] = min(cyc[gc, _F_MIN_ATS], hats)
                    if store_mask[gc]:
                        row = store_row[gc] + jg - gc * grid_per_cycle
                        hist[row, 0] = tg
                        for i in range(6):
                            hist[row, 1 + i] = yg[i]
                        hist[row, 7] = og[0]
                        hist[row, 8] = og[1]
                        hist[row, 9] = og[2]
                        hist[row, 10] = fA
                        hist[row, 11] = fB
                        hist[row, 12] = fC
                        hist[row, 13] = fD
                        hist[row, 14] = og[7]
                        hist[row, 15] = og[8]
                        hist[row, 16] = og[9]
                        hist[row, 17] = og[10]
                        hist[row, 18] = hts
                        hist[row, 19] = hats
                        hist[row, 20] = lg[3]
                        hist[row, 21] = lg[4]
                        hist[row, 22] = lg[2]
                jg += 1
            for i in range(n):
                y[i] = y_new[i]
                f0[i] = f2[i]
            for i in range(N_FILM_OUT):
                fbase[i] = fend[i]
            t = t_new
            stats[1] += 1
            h *= min(1.0, step_factor(en)) if rejected_last else step_factor(en)
            rejected_last = False
            if t < t_end:
                since_disp += 1
                full = since_disp >= jac_disp_every
                jacobian(t, y, f0, fbase, args, J, scratch, full)
                if full:
                    since_disp = 0
                    stats[3] += 2
                    stats[4] += 1
        if sgi == seg_t0.shape[0] - 1 or seg_cycle[sgi + 1] != cyc_i:
            for q in range(4):
                cyc[cyc_i, 9 + q] = y[6 + q] - w_start[q]
            if eval_mask[cyc_i]:
                cyc[cyc_i, _F_POWER] = (y[10] - w_start[4]) / (t - t_start)
                cyc[cyc_i, _F_MIN] = min(cyc[cyc_i, _F_MIN_TS], cyc[cyc_i, _F_MIN_ATS])
    return hist, cyc, y, stats
