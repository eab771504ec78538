"""A prototype coupled run of the piston on the Winkler skirt with the deflection as a state (the content film).

docs/lubrication.md s.11.3.3. Outside the production wet integrator (:mod:`.wet`): the content
states are stiff (s.11.3.2: up to ~4e5 1/s at the estimated stiffness, ~1e8 1/s at 1e14 Pa/m), so
the whole system is integrated implicitly by scipy's ``solve_ivp`` (BDF by default, or Radau) with a
dense Jacobian by one-sided differences of the compiled right-hand side (all columns; 127 states at
the default grid, one column costs one right-hand side of ~10 us).

State: the wet run's six mechanical states (``e_t, e_b, gamma`` and their rates; the start from
:func:`.wet_run.initial_state`, zero), then the content of both skirt sides' fine half grids
(:func:`pistones.models.film.content_skirt.n_content`; start: a just-full film at zero pressure,
``c = c_0``, the analogue of the mass-conserving run's full fill), then the integrated edge inflow
(m^3) for the oil balance. Right-hand side: the mechanical rows of the one kernel,
:func:`pistones.models.equations.evaluate_given_loads` (the 2-DOF or 3-DOF rows with the parameter
vector of :func:`~pistones.models.equations.pack_params`, the pressure table and its segments of
:func:`.integrator.cycle_schedule`), with the loads of
:func:`~pistones.models.film.content_skirt.content_skirt_loads` (lateral force, moment about the
pin, friction), plus the content rates. Not included: the Richardson half grid, the liner-film
supply (flooded edges), the contact-work quadratures and the per-cycle metrics of the wet run.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from pistones.models.equations import I_D, I_L, I_OMEGA, I_R, evaluate_given_loads, pack_params
from pistones.models.film import content_skirt as cs
from pistones.models.film.skirt import (N_OUT as N_FILM_OUT, OUT_F_FRIC, OUT_F_LAT, OUT_H_MIN_ATS, OUT_H_MIN_TS,
                                        OUT_M_PIN, OUT_W_ATS, OUT_W_TS, OUT_WA_ATS, OUT_WA_TS, pack_film_params)
from pistones.models.kinematics import slider_crank
from pistones.models.params import Params
from pistones.models.pressure import pressure_table

from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import wet_run

N_MECH = 6
#: the pin's kinematics, compiled here from the public function (equations' own copy is private)
_crank = numba.njit(cache=True, inline="always")(slider_crank)
#: the history's channels (one row per accepted solver step)
HIST = ("t", "crank_angle_deg", "e_t", "e_b", "e_t_dot", "e_b_dot", "e_t_ddot", "e_b_ddot", "h_min_TS", "h_min_ATS",
        "F_lat", "M_pin", "F_fric", "W_TS", "W_ATS", "Wa_TS", "Wa_ATS", "oil_volume", "oil_inflow", "n_full")


@numba.njit(cache=True)
def content_rhs(t, y, P, th0, step, ptab, dptab, off, FP, comp, work, fout, out, extra, dy):
    """``dy = f(t, y)`` of the coupled run (module docstring); ``fout`` the film channels, ``out`` the rows'."""
    nc = y.shape[0] - N_MECH - 1
    # the piston speed x_pin' (the operations of equations._drive, so the same bits)
    xd = _crank(P[I_OMEGA] * t, P[I_OMEGA], P[I_R], P[I_L], P[I_D])[1]
    cs.content_skirt_loads(y[0], y[1], xd, FP, comp, y[N_MECH:N_MECH + nc], dy[N_MECH:N_MECH + nc], work, fout, extra)
    evaluate_given_loads(t, y, P, th0, step, ptab, dptab, off, fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC],
                         out)
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = out[0]
    dy[4] = out[1]
    dy[5] = out[2]
    dy[N_MECH + nc] = extra[cs.CW_QIN]


@numba.njit(cache=True)
def content_jac(t, y, f0, P, th0, step, ptab, dptab, off, FP, comp, work, fout, out, extra, scale, J):
    """Dense Jacobian by one-sided differences of :func:`content_rhs` (column ``k`` stepped by the absolute
    ``scale[k]``, set per state kind in :func:`run_content`); ``f0`` the rates at ``y``."""
    n = y.shape[0]
    yy = y.copy()
    d = np.empty(n)
    for k in range(n):
        hk = scale[k]
        yy[k] = y[k] + hk
        content_rhs(t, yy, P, th0, step, ptab, dptab, off, FP, comp, work, fout, out, extra, d)
        for i in range(n):
            J[i, k] = (d[i] - f0[i]) / hk
        yy[k] = y[k]


@dataclass
class ContentRunResult:
    """What :func:`run_content` returns: ``hist`` (dict of arrays, :data:`HIST`), the solver's counts, the
    status per segment, wall time, and the oil balance ``(V(t) - V(0)) - (Q(t) - Q(0))`` over ``V(0)``."""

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

    def oil_balance_rel(self):
        """``max_t |V(t) - V(0) - (Q(t) - Q(0))| / V(0)``: the oil in the film against the integrated edge inflow."""
        h = self.hist
        v, q = h["oil_volume"], h["oil_inflow"]
        return np.abs((v - v[0]) - (q - q[0])).max() / v[0]

    def at(self, t):
        """The state at times ``t`` (s) from the segments' dense outputs (shape ``(n_state, len(t))``)."""
        t = np.atleast_1d(np.asarray(t, float))
        res = np.full((self.sol[0].n if hasattr(self.sol[0], "n") else len(self.sol[0](0.0)), t.size), np.nan)
        for (t0, t1), s in zip(self.segments, self.sol):
            m = (t >= t0) & (t <= t1)
            if m.any():
                res[:, m] = s(t[m])
        return res


def run_content(params: Params, *, k=None, nes=False, cycles=1, deg_end=None, method="BDF", rtol=1e-6,
                atol_mech=None, atol_content=1e-13, max_step_deg=None, dense=False, progress=None):
    """Integrate the coupled content-film run (module docstring).

    ``k`` the skirt's Winkler stiffness (Pa/m; default ``lube.skirt_stiffness``), ``nes`` the 3-DOF rows,
    ``cycles`` engine cycles, or up to ``deg_end`` crank degrees from the start; ``method`` of
    ``solve_ivp`` (``"BDF"`` or ``"Radau"``), ``rtol``, ``atol_mech`` the six mechanical absolute
    tolerances (default :func:`.integrator.atol_vector`, the wet run's), ``atol_content`` the contents'
    (m; the inflow integral's is this times the film's area), ``max_step_deg`` a step cap (crank
    degrees; none by default), ``dense`` keep the dense output (:meth:`ContentRunResult.at`),
    ``progress`` a callable taking the crank angle reached (deg) at each segment's end.
    """
    from scipy.integrate import solve_ivp

    k = float(params.lube.skirt_stiffness if k is None else k)
    if not (k > 0.0 and math.isfinite(k)):
        raise ValueError(f"skirt stiffness must be finite and > 0 Pa/m, got {k!r}")
    comp = 1.0 / k
    P = pack_params(params, nes)
    FP = pack_film_params(params, richardson=False)
    table = pressure_table(params)
    sched = ode.cycle_schedule(params, table, cycles)
    omega = params.engine.omega
    nc = cs.n_content(FP)
    n = N_MECH + nc + 1
    y = np.zeros(n)
    y[:N_MECH] = wet_run.initial_state(FP)[:N_MECH]
    y[N_MECH:N_MECH + nc] = cs.initial_content(FP, comp, y[0], y[1])
    work = cs.content_work(FP)
    fout = np.zeros(N_FILM_OUT)
    out = np.zeros(32)
    extra = np.zeros(3)
    dy = np.zeros(n)
    J = np.zeros((n, n))
    # the film's area (both whole sides), for the inflow integral's tolerance
    area = 2.0 * 2.0 * params.engine.bore / 2.0 * math.radians(params.lube.arc_deg) * params.piston.skirt_length
    atol = np.empty(n)
    atol[:N_MECH] = ode.atol_vector(params) if atol_mech is None else atol_mech
    atol[N_MECH:N_MECH + nc] = atol_content
    atol[-1] = atol_content * area
    # difference steps: ~sqrt(eps) of the state's scale
    scale = np.empty(n)
    scale[:3] = 1e-11
    scale[3:6] = 1e-8
    scale[N_MECH:N_MECH + nc] = 1e-14 if k > 5e12 else 1e-13
    scale[-1] = 1e-20
    th0, stp, ptab, dptab = table.theta0_deg, table.step_deg, table.p, table.dp
    t_stop = math.inf if deg_end is None else math.radians(deg_end) / omega
    rows = []
    nfev = njev = nlu = steps = 0
    sols, segs = [], []
    ok, msg = True, "success"
    t_wall = time.perf_counter()

    def record(t, Y, off):
        for j in range(Y.shape[1]):
            content_rhs(t[j], Y[:, j], P, th0, stp, ptab, dptab, off, FP, comp, work, fout, out, extra, dy)
            rows.append((t[j], math.degrees(omega * t[j]), Y[0, j], Y[1, j], Y[3, j], Y[4, j], out[0], out[1],
                         fout[OUT_H_MIN_TS], fout[OUT_H_MIN_ATS], fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC],
                         fout[OUT_W_TS], fout[OUT_W_ATS], fout[OUT_WA_TS], fout[OUT_WA_ATS], extra[cs.CW_V],
                         Y[-1, j], extra[cs.CW_NFULL]))

    record(np.array([sched.seg_t0[0]]), y[:, None], sched.seg_off[0])
    for sg in range(sched.seg_t0.shape[0]):
        t0, t1, off = float(sched.seg_t0[sg]), float(min(sched.seg_t1[sg], t_stop)), float(sched.seg_off[sg])
        if t1 <= t0:
            break

        def f(t, yv, off=off):
            d = np.empty(n)
            content_rhs(t, yv, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, out, extra, d)
            return d

        def jac(t, yv, off=off):
            f0 = f(t, yv)
            content_jac(t, yv, f0, P, th0, stp, ptab, dptab, off, FP, comp, work, fout, out, extra, scale, J)
            return J.copy()

        kw = {} if max_step_deg is None else {"max_step": math.radians(max_step_deg) / omega}
        r = solve_ivp(f, (t0, t1), y, method=method, rtol=rtol, atol=atol, jac=jac, dense_output=dense, **kw)
        nfev += r.nfev
        njev += r.njev
        nlu += r.nlu
        steps += r.t.size - 1
        if dense:
            sols.append(r.sol)
            segs.append((t0, float(r.t[-1])))
        record(r.t[1:], r.y[:, 1:], off)
        y = r.y[:, -1].copy()
        if progress is not None:
            progress(math.degrees(omega * r.t[-1]))
        if r.status != 0:
            ok, msg = False, f"solve_ivp stopped at {math.degrees(omega * r.t[-1]):.2f} deg: {r.message}"
            break
        if t1 >= t_stop:
            break
    wall = time.perf_counter() - t_wall
    hist = {name: np.array([row[i] for row in rows]) for i, name in enumerate(HIST)}
    return ContentRunResult(hist=hist, nfev=nfev, njev=njev, nlu=nlu, steps=steps, wall_s=wall, success=ok,
                            message=msg, sol=sols, segments=segs, k=k)
