"""The content film's wet run on a compiled Rosenbrock-W stepper (ROS34PW2), docs/lubrication.md s.11.3.4.

The same system as :func:`.content_run.integrate_dynamic`'s (its module docstring: the 11 wet states, the
contents of both skirt sides' fine half grids, the integrated edge inflow, the four end fluxes with the
liner-film supply; right-hand side :func:`.content_run.dynamic_rhs`), integrated by the four-stage W-method
ROS34PW2 of :mod:`.stiff` (order 3 with any matrix ``J`` in ``W = I - h gamma J``, embedded order 2, L-stable;
one linear solve per stage, no Newton iteration) in one compiled loop per schedule segment
(:func:`_segment`); Python walks the segments (cycle opening and closing, the oil balances, ``progress``,
Ctrl-C between segments) exactly as :func:`.content_run.integrate_dynamic` does, and returns the same
:class:`.content_run.DynamicRun`.

The linear solve (:func:`_factor`, :func:`_solve`). ``J`` is :func:`.content_run._jac_analytic`'s: the six
mechanical columns by differences, the content block exact. Rows of ``W``:

* the mechanical states (0..5): dense in the mechanical columns, rows 3..5 also in the contents (through
  :func:`~pistones.models.film.content_skirt.load_gradient`);
* the contents: per side an independent 60 x 60 block (a five-point stencil, bandwidth ``ny - 1`` = 15) plus
  the six mechanical columns;
* the quadratures (6..10) and the end fluxes: ``J`` rows zero, explicit on the same stages (as :mod:`.wet`);
* the inflow integral: its increment is set to the area-weighted sum of the content increments (what
  ``_jac_analytic``'s row for it is), so the film's oil minus the inflow, a linear invariant, holds to rounding.

Solved by the Schur complement on the mechanical states: each side's content block by a banded LU without
pivoting when ``W``'s block is row diagonally dominant (then elimination without pivoting is stable; the fill-in
stays in the band), else a dense LU with partial pivoting of that block (counted in ``stats["pivoted_lu"]``);
then the 6 x 6 Schur system by a dense LU. ``W`` is refactored at every step attempt (a few microseconds); ``J``
itself is re-evaluated every ``jac_every`` accepted steps (:data:`JAC_EVERY`; a W-method keeps its order with a
lagging ``J``) and at every segment start.

Error control as :func:`.content_run.integrate_dynamic`'s (scipy's RMS norm over every state with its atol
vector: the mechanical atol, ``atol_content`` on the contents and the inflow integral times the film area,
none on the quadratures and end fluxes), rtol ``solver.rtol``, the step cap ``wet.MAX_STEP_DEG``; the step
controller is :func:`.stiff.step_factor`'s (as the rigid wet run's), no growth right after a rejection. Dense
output for the output grid: the cubic Hermite interpolant (:func:`.stiff.hermite`) between the step's ends
and their slopes, then :func:`.content_run._grid_points`. Liner film: after each accepted step
:func:`~pistones.models.film.supply.liner_exchange` from the step's end fluxes, the new ahead-film
(:func:`~pistones.models.film.supply.ends_film`) and the slope at the step's end re-evaluated with it (the next step's first stage).
Deterministic: no threads, a fixed operation order.
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np

from pistones.models.equations import I_OMEGA
from pistones.models.film import content_skirt as cs
from pistones.models.film.skirt import FP_NC as FP_NC_, FP_NY as FP_NY_, FP_HALF_ARC as FP_HALF_ARC_, FP_R as FP_R_
from pistones.models.film.skirt import (FP_KMAT, FP_LS, N_OUT as N_FILM_OUT, OUT_F_FRIC, OUT_F_LAT, OUT_H_MIN_ATS,
                                        OUT_H_MIN_TS, OUT_M_PIN, OUT_W_ATS, OUT_W_TS, OUT_WA_ATS, OUT_WA_TS)
from pistones.models.film.supply import ends_film as _g_ends, liner_exchange
from pistones.models.params import Params
from pistones.models.pressure import PressureTable

from pistones.analysis.backends.ode import wet
from pistones.analysis.backends.ode.content_run import (HIST, N_MECH, STATUS, DynamicRun, _grid_points,
                                                        _jac_analytic, _step_end, close_segment, dynamic_rhs,
                                                        hist_row, oil_start, run_setup, segments)
from pistones.analysis.backends.ode.loop import open_cycle
from pistones.analysis.backends.ode.stiff import (A as RA, ALPHA as RALPHA, B as RB, BHAT as RBHAT, G as RG,
                                                  GAMMA, N_STAGES, error_norm, error_sum, hermite,
                                                  lu_factor, lu_solve, step_factor)
from pistones.analysis.backends.ode.wet import N_STATE, _x_top

#: accepted steps between evaluations of the whole Jacobian (and at every segment start); see
#: docs/lubrication.md s.11.3.4 for the measurement that chose it
JAC_EVERY = 16
#: whether a rejected step re-evaluates a Jacobian older than the step's start (see JAC_EVERY)
JAC_ON_REJECT = False
#: the compiled loop's counters (``stats`` of :func:`_segment`)
S_ACC, S_REJ, S_FILM, S_JAC, S_FACT, S_PIV, S_BOOK = range(7)
N_S = 7
#: which states bound the step (``esplit`` of :func:`_segment`, :func:`.stiff.error_sum` per group): finite-error attempts, those
#: whose mechanical part of the error norm is the larger, the sum of that part's share, and the same two over the
#: rejected attempts only
E_ATT, E_MECH, E_SHARE, E_REJ, E_REJ_MECH = range(5)
N_E = 5
#: :func:`_segment`'s return codes besides the statuses of :data:`.content_run.STATUS`
PAUSED = 1
#: step rows kept per call of :func:`_segment` (``step_rows``): the loop returns to Python when full
ROW_CAP = 4096
#: accepted steps per call of :func:`_segment` (~0.5-1 s of CPU with the liner film): the loop returns to Python
#: between, so that Ctrl-C stops a run promptly; the pause changes nothing in the result
PAUSE_STEPS = 2000


@numba.njit(cache=True)
def jacobian_cost(FP, nc):
    """Film solves of one :func:`.content_run._jac_analytic`: the six mechanical columns and the base point, and with a
    compliance matrix the ``nc`` content columns too."""
    return N_MECH + 1 + (nc if FP[FP_KMAT] > 0.0 else 0)


# ---- the structured linear algebra ----------------------------------------------------------------------------

@numba.njit(cache=True)
def _split_jacobian(Jd, nc, nu, Jmm, Jmc, Jcm, Jcc):
    """The dense Jacobian's blocks: mechanical x mechanical ``Jmm`` (6 x 6), the load rows 3..5 x contents ``Jmc``
    (3 x nc), contents x mechanical ``Jcm`` (nc x 6), each side's content block ``Jcc[s]`` (nu x nu)."""
    for r in range(N_MECH):
        for q in range(N_MECH):
            Jmm[r, q] = Jd[r, q]
    for r in range(3):
        for k in range(nc):
            Jmc[r, k] = Jd[3 + r, N_STATE + k]
    for k in range(nc):
        for q in range(N_MECH):
            Jcm[k, q] = Jd[N_STATE + k, q]
    for s in range(2):
        o = N_STATE + s * nu
        for i in range(nu):
            for j in range(nu):
                Jcc[s, i, j] = Jd[o + i, o + j]


@numba.njit(cache=True)
def _band_lu(A, n, bw):
    """In-place LU without pivoting of the band matrix ``A`` (dense storage, half bandwidth ``bw``); the fill-in
    stays inside the band. Returns False on a zero pivot."""
    for k in range(n):
        d = A[k, k]
        if d == 0.0:
            return False
        inv = 1.0 / d
        hi = min(k + bw + 1, n)
        for i in range(k + 1, hi):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, hi):
                    A[i, j] -= f * A[k, j]
    return True


@numba.njit(cache=True)
def _band_solve(LU, n, bw, b):
    """Solve with :func:`_band_lu`'s factors in place on ``b``."""
    for i in range(n):
        acc = b[i]
        for j in range(max(0, i - bw), i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, min(i + bw + 1, n)):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]


@numba.njit(cache=True)
def _side_solve(Wc, s, nu, bw, piv, pivoted, b):
    if pivoted[s]:
        lu_solve(Wc[s], nu, piv[s], b)
    else:
        _band_solve(Wc[s], nu, bw, b)


@numba.njit(cache=True)
def _factor(h, nu, bw, Jmm, Jmc, Jcm, Jcc, Wc, pivc, pivoted, Z, S, pivs, stats):
    """Factor ``W = I - h gamma J`` by blocks: each side's content block (banded without pivoting if row
    diagonally dominant, else dense with partial pivoting), ``Z = Wcc^-1 Wcm`` and the 6 x 6 Schur complement
    ``S = Wmm - Wmc Z`` (dense LU). Returns False if singular."""
    hg = h * GAMMA
    col = np.empty(nu)
    for s in range(2):
        dominant = True
        for i in range(nu):
            off = 0.0
            for j in range(max(0, i - bw), min(nu, i + bw + 1)):
                w = -hg * Jcc[s, i, j]
                if i == j:
                    w += 1.0
                Wc[s, i, j] = w
                if i != j:
                    off += abs(w)
            if abs(Wc[s, i, i]) <= off:
                dominant = False
        if not dominant:
            # the dense pivoted LU reads the whole block: clear what lies outside the band
            for i in range(nu):
                for j in range(nu):
                    if abs(i - j) > bw:
                        Wc[s, i, j] = 0.0
        if dominant:
            pivoted[s] = False
            if not _band_lu(Wc[s], nu, bw):
                return False
        else:
            pivoted[s] = True
            stats[S_PIV] += 1
            if not lu_factor(Wc[s], nu, pivc[s]):
                return False
        for q in range(N_MECH):
            nz = False
            for i in range(nu):
                col[i] = -hg * Jcm[s * nu + i, q]
                nz = nz or col[i] != 0.0
            if nz:           # (the contents' rates read the positions only: most columns are zero)
                _side_solve(Wc, s, nu, bw, pivc, pivoted, col)
            for i in range(nu):
                Z[s * nu + i, q] = col[i]
    for r in range(N_MECH):
        for q in range(N_MECH):
            S[r, q] = -hg * Jmm[r, q]
        S[r, r] += 1.0
    nc = 2 * nu
    for r in range(3):
        for q in range(N_MECH):
            acc = 0.0
            for k in range(nc):
                acc += Jmc[r, k] * Z[k, q]
            S[3 + r, q] += hg * acc
    stats[S_FACT] += 1
    return lu_factor(S, N_MECH, pivs)


@numba.njit(cache=True)
def _solve(h, nu, bw, Jmc, Wc, pivc, pivoted, Z, S, pivs, bm, bc):
    """Solve ``W x = b`` in place (``bm`` the six mechanical components, ``bc`` the contents), factors of
    :func:`_factor`."""
    hg = h * GAMMA
    for s in range(2):
        _side_solve(Wc, s, nu, bw, pivc, pivoted, bc[s * nu:(s + 1) * nu])
    nc = 2 * nu
    for r in range(3):
        acc = 0.0
        for k in range(nc):
            acc += Jmc[r, k] * bc[k]
        bm[3 + r] += hg * acc
    lu_solve(S, N_MECH, pivs, bm)
    for k in range(nc):
        acc = 0.0
        for q in range(N_MECH):
            acc += Z[k, q] * bm[q]
        bc[k] -= acc


@numba.njit(cache=True)
def _jac_times(nu, bw, Jmm, Jmc, Jcm, Jcc, v, om, oc):
    """``J v`` on the implicit components (``v`` the full state layout): ``om`` the mechanical rows, ``oc`` the
    contents."""
    nc = 2 * nu
    for r in range(N_MECH):
        acc = 0.0
        for q in range(N_MECH):
            acc += Jmm[r, q] * v[q]
        om[r] = acc
    for r in range(3):
        acc = 0.0
        for k in range(nc):
            acc += Jmc[r, k] * v[N_STATE + k]
        om[3 + r] += acc
    for s in range(2):
        o = N_STATE + s * nu
        for i in range(nu):
            acc = 0.0
            for q in range(N_MECH):
                acc += Jcm[s * nu + i, q] * v[q]
            for j in range(max(0, i - bw), min(nu, i + bw + 1)):
                acc += Jcc[s, i, j] * v[o + j]
            oc[s * nu + i] = acc


# ---- the compiled segment loop --------------------------------------------------------------------------------

@numba.njit(cache=True)
def _segment(t, t_end, full_seg, jg, j_end, ci, evaluated, need_grid, y, f0, fbase, hbox,
             P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, liner,
             acc, cyc, hist, store_row, eval_mask, keep_mask, gpc, grid_dt,
             rtol, atol, max_step, max_attempts, h_asp, c_cl, jac_every, jac_on_reject, scale, wA,
             Jd, jac5, scratch6, Gl, Jmm, Jmc, Jcm, Jcc, ctl, stats, esplit, rows, max_rows, pause_steps):
    """Integrate from ``(t, y)`` (slope ``f0``, film channels ``fbase`` there) to ``t_end`` with ROS34PW2
    (module docstring), doing each accepted step's bookkeeping as :func:`.content_run.integrate_dynamic` does.

    ``hbox[0]`` the step size to try (updated); ``stats`` the counters (``S_*``); ``esplit`` (``E_*``) which
    states' error bound each finite-error attempt (:func:`.stiff.error_sum` per group; diagnostics only, no step depends on it); ``rows`` (``max_rows`` x 20)
    the step rows (:data:`.content_run.HIST`) if ``max_rows > 0``; ``Jmm``, ``Jmc``, ``Jcm``, ``Jcc`` the
    Jacobian's blocks and ``ctl`` (steps since the Jacobian, whether the last attempt was rejected, whether a
    fresh Jacobian is due) carry over between calls, so that a pause changes nothing. Returns
    ``(t, jg, n_rows, code)``: code 0 the segment's end reached, :data:`PAUSED` the rows buffer is full or
    ``pause_steps`` steps were accepted in this call (call again from ``t``: Ctrl-C and progress get their
    chance), else a negative status (:data:`.content_run.STATUS`).
    """
    n = y.shape[0]
    nc = wA.shape[0]
    m, ny = int(FP[FP_NC_]) // 2, int(FP[FP_NY_])
    nu = m * (ny - 1)
    # the five-point stencil's band; a compliance matrix couples a whole side: its block is dense
    bw = nu - 1 if FP[FP_KMAT] > 0.0 else ny - 1
    # the film solves of one Jacobian (_jac_analytic: the mechanical columns and the base point; the contents' too)
    jac_cost = jacobian_cost(FP, nc)
    iq = N_STATE + nc
    e0 = iq + 1
    ne = n - e0
    Wc = np.zeros((2, nu, nu))
    pivc = np.zeros((2, nu), dtype=np.int64)
    pivoted = np.zeros(2, dtype=np.bool_)
    Z = np.zeros((nc, N_MECH))
    S = np.zeros((N_MECH, N_MECH))
    pivs = np.zeros(N_MECH, dtype=np.int64)
    K = np.zeros((N_STAGES, n))
    ytmp = np.empty(n)
    fi = np.empty(n)
    tmp = np.zeros(n)
    om = np.empty(N_MECH)
    oc = np.empty(nc)
    bm = np.empty(N_MECH)
    bc = np.empty(nc)
    y_new = np.empty(n)
    err = np.empty(n)
    f1 = np.empty(n)
    fend = np.empty(N_FILM_OUT)
    dscr = np.zeros(n)
    ya = np.empty(n)
    n_rows = 0
    n_acc = 0
    h = hbox[0]
    if ctl[2] != 0:
        # the Jacobian at the segment's start
        _jac_analytic(t, y, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, scale, Jd,
                      jac5, scratch6, Gl)
        stats[S_FILM] += jac_cost
        stats[S_JAC] += 1
        _split_jacobian(Jd, nc, nu, Jmm, Jmc, Jcm, Jcc)
        ctl[0] = 0
        ctl[1] = 0
        ctl[2] = 0
    since = ctl[0]
    rejected_last = ctl[1] != 0
    while t < t_end:
        if (max_rows > 0 and n_rows >= max_rows) or n_acc >= pause_steps:
            hbox[0] = h
            ctl[0] = since
            ctl[1] = 1 if rejected_last else 0
            return t, jg, n_rows, PAUSED
        if stats[S_ACC] + stats[S_REJ] >= max_attempts:
            hbox[0] = h
            return t, jg, n_rows, -1
        h = min(h, max_step)
        last = False
        if t + h >= t_end or t_end - (t + h) < 1e-8 * h:
            h = t_end - t
            last = True
        if h <= 1e-15 * max(abs(t), 1e-3):
            hbox[0] = h
            return t, jg, n_rows, -2
        if not _factor(h, nu, bw, Jmm, Jmc, Jcm, Jcc, Wc, pivc, pivoted, Z, S, pivs, stats):
            hbox[0] = h
            return t, jg, n_rows, -6          # singular iteration matrix (as the rigid wet run's)
        # ---- the four stages
        for i in range(N_STAGES):
            if i == 0:
                for c in range(n):
                    fi[c] = f0[c]
            else:
                ti = t + RALPHA[i] * h
                for c in range(n):
                    a = y[c]
                    for j in range(i):
                        a += RA[i, j] * K[j, c]
                    ytmp[c] = a
                dynamic_rhs(ti, ytmp, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                            fi)
                stats[S_FILM] += 1
            for c in range(n):
                K[i, c] = h * fi[c]
            if i > 0:
                for c in range(n):
                    a = 0.0
                    for j in range(i):
                        a += RG[i, j] * K[j, c]
                    tmp[c] = a
                _jac_times(nu, bw, Jmm, Jmc, Jcm, Jcc, tmp, om, oc)
                for r in range(N_MECH):
                    K[i, r] += h * om[r]
                for k in range(nc):
                    K[i, N_STATE + k] += h * oc[k]
            for r in range(N_MECH):
                bm[r] = K[i, r]
            for k in range(nc):
                bc[k] = K[i, N_STATE + k]
            _solve(h, nu, bw, Jmc, Wc, pivc, pivoted, Z, S, pivs, bm, bc)
            for r in range(N_MECH):
                K[i, r] = bm[r]
            qa = 0.0
            for k in range(nc):
                K[i, N_STATE + k] = bc[k]
                qa += wA[k] * bc[k]
            K[i, iq] = qa              # the inflow integral: the film's oil increment, exactly
        for c in range(n):
            a = y[c]
            e = 0.0
            for j in range(N_STAGES):
                a += RB[j] * K[j, c]
                e += (RB[j] - RBHAT[j]) * K[j, c]
            y_new[c] = a
            err[c] = e
        en = error_norm(err, y, y_new, n, rtol, atol)
        if math.isfinite(en):
            # the mechanical states' part and the contents' with the inflow integral (the quadratures and
            # end fluxes carry no error control)
            e_m = error_sum(err, y, y_new, 0, N_MECH, rtol, atol)
            e_f = error_sum(err, y, y_new, N_STATE, iq + 1, rtol, atol)
            share = e_m / (e_m + e_f) if e_m + e_f > 0.0 else 0.0
            esplit[E_ATT] += 1.0
            esplit[E_SHARE] += share
            if e_m > e_f:
                esplit[E_MECH] += 1.0
            if en > 1.0:
                esplit[E_REJ] += 1.0
                if e_m > e_f:
                    esplit[E_REJ_MECH] += 1.0
        if not math.isfinite(en):
            if h < 1e-14:
                hbox[0] = h
                return t, jg, n_rows, -3
            stats[S_REJ] += 1
            h *= 0.2
            rejected_last = True
            continue
        if en > 1.0:
            stats[S_REJ] += 1
            h *= step_factor(en)
            rejected_last = True
            if jac_on_reject and since > 0:
                _jac_analytic(t, y, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                              scale, Jd, jac5, scratch6, Gl)
                stats[S_FILM] += jac_cost
                stats[S_JAC] += 1
                _split_jacobian(Jd, nc, nu, Jmm, Jmc, Jcm, Jcc)
                since = 0
            continue
        # ---- accepted: the step's end (the edge fill of the step)
        t_new = t_end if last else t + h
        for c in range(n):
            if not math.isfinite(y_new[c]):
                hbox[0] = h
                return t, jg, n_rows, -3
        dynamic_rhs(t_new, y_new, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, f1)
        stats[S_FILM] += 1
        for c in range(N_FILM_OUT):
            fend[c] = fout[c]
        h_min = _step_end(y, y_new, fbase, fend, t_new - t, cyc, ci, evaluated, extra[cs.CW_THMIN], h_asp, acc)
        if h_min < -c_cl:
            for c in range(n):
                y[c] = y_new[c]
            hbox[0] = h
            return t_new, jg, n_rows, -5
        if max_rows > 0:
            rr = rows[n_rows]
            rr[0] = t_new
            rr[1] = math.degrees(P[I_OMEGA] * t_new)
            rr[2] = y_new[0]
            rr[3] = y_new[1]
            rr[4] = y_new[3]
            rr[5] = y_new[4]
            rr[6] = og[0]
            rr[7] = og[1]
            rr[8] = fout[OUT_H_MIN_TS]
            rr[9] = fout[OUT_H_MIN_ATS]
            rr[10] = fout[OUT_F_LAT]
            rr[11] = fout[OUT_M_PIN]
            rr[12] = fout[OUT_F_FRIC]
            rr[13] = fout[OUT_W_TS]
            rr[14] = fout[OUT_W_ATS]
            rr[15] = fout[OUT_WA_TS]
            rr[16] = fout[OUT_WA_ATS]
            rr[17] = extra[cs.CW_V]
            rr[18] = y_new[iq]
            rr[19] = extra[cs.CW_NFULL]
            n_rows += 1
        hs = t_new - t
        if need_grid and j_end > jg:
            j_stop = jg
            if last and full_seg:
                j_stop = j_end
            else:
                while j_stop < j_end and j_stop * grid_dt <= t_new:
                    j_stop += 1
            if j_stop > jg:
                nq = j_stop - jg
                js = np.arange(jg, j_stop)
                ts = js * grid_dt
                Y = np.empty((n, nq))
                for q in range(nq):
                    s_ = (ts[q] - t) / hs
                    s_ = min(1.0, max(0.0, s_))
                    hermite(y, f0, y_new, f1, hs, s_, n, ytmp)
                    for c in range(n):
                        Y[c, q] = ytmp[c]
                _grid_points(ts, Y, js, gpc, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g,
                             supply, dscr, cyc, hist, store_row, eval_mask, keep_mask)
                stats[S_BOOK] += nq
                jg = j_stop
        for c in range(n):
            ya[c] = y[c]
            y[c] = y_new[c]
        if supply:
            # the liner gives and takes the ends' oil of the step, then the ends' fill for the next step
            q = np.empty(ne)
            for k in range(ne):
                q[k] = y_new[e0 + k] - ya[e0 + k]
            acc[5] += liner_exchange(FP, liner, q, _x_top(t, P, FP), _x_top(t_new, P, FP))
            _g_ends(FP, liner, _x_top(t_new, P, FP), g)
            dynamic_rhs(t_new, y, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply, f0)
            stats[S_FILM] += 1
            for c in range(N_FILM_OUT):
                fbase[c] = fout[c]
        else:
            for c in range(n):
                f0[c] = f1[c]
            for c in range(N_FILM_OUT):
                fbase[c] = fend[c]
        t = t_new
        stats[S_ACC] += 1
        n_acc += 1
        fac = step_factor(en)
        h *= min(1.0, fac) if rejected_last else fac
        rejected_last = False
        since += 1
        if t < t_end and since >= jac_every:
            _jac_analytic(t, y, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                          scale, Jd, jac5, scratch6, Gl)
            stats[S_FILM] += jac_cost
            stats[S_JAC] += 1
            _split_jacobian(Jd, nc, nu, Jmm, Jmc, Jcm, Jcc)
            since = 0
    hbox[0] = h
    return t, jg, n_rows, 0



def _error_stats(esplit) -> dict:
    """``stats`` entries of which states bound the steps (:data:`E_ATT` ...): ``error_mech_bound`` the share of
    finite-error attempts whose mechanical part of the error norm exceeds the film contents' (with the inflow
    integral), ``error_mech_share`` the mean share of the mechanical part in the norm's sum of squares,
    ``rejected_mech_bound`` the first over the rejected attempts (None where there were none)."""
    att, rej = float(esplit[E_ATT]), float(esplit[E_REJ])
    return {"error_mech_bound": float(esplit[E_MECH] / att) if att else None,
            "error_mech_share": float(esplit[E_SHARE] / att) if att else None,
            "rejected_mech_bound": float(esplit[E_REJ_MECH] / rej) if rej else None}


def integrate_rosw(params: Params, *, nes: bool, schedule, eval_mask, keep_mask, table: PressureTable, k=None,
                   rtol=None, atol_mech=None, atol_content=None, max_step_deg=wet.MAX_STEP_DEG, t_stop=math.inf,
                   step_rows=False, dense=False, progress=None, y0=None, liner0=None, max_steps=None,
                   jacobian="analytic", jac_every=None, jac_on_reject=None) -> DynamicRun:
    """:func:`.content_run.integrate_dynamic` with ``method = "ROS34PW2"`` (module docstring; the same arguments
    and the same :class:`.content_run.DynamicRun`). ``dense`` (scipy's dense output) is not offered here;
    ``jacobian`` must be ``"analytic"``; ``jac_every`` accepted steps between Jacobians (default
    :data:`JAC_EVERY`). ``max_steps`` counts step attempts (accepted and rejected)."""
    if dense:
        raise ValueError("dense output: method 'ROS34PW2' keeps none (use 'BDF' or 'Radau')")
    if jacobian != "analytic":
        raise ValueError(f"jacobian {jacobian!r}: method 'ROS34PW2' uses the analytic one")
    jac_every = JAC_EVERY if jac_every is None else int(jac_every)
    jac_on_reject = JAC_ON_REJECT if jac_on_reject is None else bool(jac_on_reject)
    if jac_every < 1:
        raise ValueError(f"jac_every {jac_every!r}: must be >= 1")
    S = run_setup(params, nes=nes, schedule=schedule, eval_mask=eval_mask, keep_mask=keep_mask, table=table, k=k, y0=y0,
                  liner0=liner0, atol_mech=atol_mech, atol_content=atol_content, rtol=rtol,
                  max_step_deg=max_step_deg, max_steps=max_steps)
    supply, comp, P, FP, n, nc, iq, ends, omega = S.supply, S.comp, S.P, S.FP, S.n, S.nc, S.iq, S.ends, S.omega
    y, liner, g, work, fout, og, extra, m_, ny_ = S.y, S.liner, S.g, S.work, S.fout, S.og, S.extra, S.m, S.ny
    Jd, jac5, scratch6, Gl, th0, stp, ptab, dptab = S.Jd, S.jac5, S.scratch6, S.Gl, S.th0, S.stp, S.ptab, S.dptab
    atol, scale, max_step, max_steps, h_asp, c_cl = S.atol, S.scale, S.max_step, S.max_steps, S.h_asp, S.c_cl
    hist = S.hist
    store_row, cyc, w_start, acc, fbase, gpc, grid_dt = S.store_row, S.cyc, S.w_start, S.acc, S.fbase, S.gpc, S.grid_dt
    rtol = float(S.rtol)
    nu = m_ * (ny_ - 1)
    # the inflow integral's weights: 2 A_k (both whole sides from the half grids, the symmetry column halved)
    dA = FP[FP_R_] * 2.0 * FP[FP_HALF_ARC_] / (2 * m_) * (FP[FP_LS] / ny_)
    kk = np.arange(nc) % nu
    wA = 2.0 * dA * np.where(kk // (ny_ - 1) == m_ - 1, 0.5, 1.0)
    stats = np.zeros(N_S, dtype=np.int64)
    esplit = np.zeros(N_E)
    rows = []
    rbuf = np.zeros((ROW_CAP if step_rows else 1, len(HIST)))
    status, message = 0, "success"
    oil0 = {}
    f0 = np.zeros(n)
    dy = np.zeros(n)

    def evaluate(t, yv, off, out=None):
        dynamic_rhs(t, yv, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, og, extra, g, supply,
                    dy if out is None else out)
        stats[S_BOOK] += 1

    if supply:
        _g_ends(FP, liner, _x_top(float(schedule.seg_t0[0]), P, FP), g)
    cur_cycle = -1
    t_cycle0 = float(schedule.seg_t0[0])
    t_wall = time.perf_counter()
    evaluate(float(schedule.seg_t0[0]), y, float(schedule.seg_off[0]))
    if step_rows:
        t00 = float(schedule.seg_t0[0])
        rows.append(hist_row(t00, y, omega, og, fout, extra, iq))
    hbox = np.array([1e-3 * (max_step if math.isfinite(max_step) else float(schedule.grid_dt))])
    nu2 = nc // 2
    Jmm, Jmc, Jcm, Jcc = np.zeros((N_MECH, N_MECH)), np.zeros((3, nc)), np.zeros((nc, N_MECH)), np.zeros((2, nu2, nu2))
    ctl = np.zeros(3, dtype=np.int64)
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
        evaluate(t0, y, off, f0)
        fbase[:] = fout
        jg = int(schedule.seg_j0[sg])
        full_seg = t1 >= float(schedule.seg_t1[sg])
        j_end = int(schedule.seg_j1[sg])
        t = t0
        ctl[2] = 1                 # a fresh Jacobian at the segment's start
        while True:
            t, jg, n_rows, code = _segment(
                t, t1, full_seg, jg, j_end, ci, evaluated, need_grid, y, f0, fbase, hbox, P, th0, stp, ptab, dptab,
                off, FP, comp, work, fout, og, extra, g, supply, liner, acc, cyc, hist, store_row, eval_mask,
                keep_mask, gpc, grid_dt, rtol, atol, max_step, max_steps, h_asp, c_cl, jac_every, jac_on_reject,
                scale, wA, Jd, jac5, scratch6, Gl, Jmm, Jmc, Jcm, Jcc, ctl, stats, esplit, rbuf, ROW_CAP if step_rows else 0,
                PAUSE_STEPS)
            if step_rows:
                rows.extend(tuple(float(v) for v in r) for r in rbuf[:n_rows])
            if code != PAUSED:
                break
        if code < 0:
            status = code
            message = STATUS[code] if code != -2 else (f"ROS34PW2 stopped at {math.degrees(omega * t):.3f} deg: "
                                                       f"{STATUS[-2]}")
            break
        if progress is not None:
            progress(math.degrees(omega * t1))
        close_segment(S, schedule, sg, ci, t1, y, off, t_cycle0, evaluated, oil0, evaluate)
        if t1 >= t_stop:
            break
    st = {"integrator": "ros34pw2", "steps": int(stats[S_ACC]), "rejected": int(stats[S_REJ]),
          "film_solves": int(stats[S_FILM] + stats[S_BOOK]),
          "rhs_evaluations": int(stats[S_FILM] - jacobian_cost(FP, nc) * stats[S_JAC]),
          "jacobians": int(stats[S_JAC]), "factorisations": int(stats[S_FACT]), "pivoted_lu": int(stats[S_PIV]),
          "liner_deficit": float(acc[5]), **_error_stats(esplit), "wall_s": time.perf_counter() - t_wall}
    return DynamicRun(hist=hist, cyc=cyc, y_end=y, liner=liner, status=status, message=message, stats=st,
                      steps_rows=rows, sol=[], segments=[])
