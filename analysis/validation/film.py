"""Validation of the Reynolds film solver against exact solutions (docs/lubrication.md).

Problems (each solved by :func:`pistones.models.film.reynolds.solve_reynolds`, the solver
the skirt kernel uses):

- **Infinitely long plane slider** (1-D Reynolds, no side leakage: the x-conductance is
  zero, so every grid line solves the 1-D problem): ``h = h_o (1 + K (1 - y/L))``,
  surface speed ``U`` along +y into the converging gap. Exact pressure and load per
  unit width::

      p(y) = 6 eta U L / h_o^2 * K s (1 - s) / ((2 + K) (1 + K (1 - s))^2),  s = y / L
      W'   = 6 eta U L^2 / (h_o^2 K^2) * (ln(1 + K) - 2 K / (2 + K))

  centre of pressure ``y_cp = int p y dy / W'`` from the closed-form ``p`` by adaptive
  quadrature (relative accuracy 1e-12).
- **Squeeze film between parallel rectangular plates** ``a x b`` (uniform gap ``h``,
  approach speed ``-dh/dt``): ``lap p = 12 eta (dh/dt) / h^3``, ``p = 0`` on the edges; the
  exact series ``W = sum_{m,n odd} 64 S a b / (pi^4 m^2 n^2 lambda_mn)``,
  ``lambda_mn = pi^2 (m^2/a^2 + n^2/b^2)``, ``S = -12 eta (dh/dt) / h^3``, whose long-plate
  limit (``b >> a``) is ``W = eta b a^3 (-dh/dt) / h^3``.
- **Starved plane slider** (mass-conserving cavitation, :func:`starved_exact`,
  docs/lubrication.md s.11): the infinitely wide slider of issue 21 (:data:`STARVED`) fed at
  the inlet with a fill fraction ``theta_in`` (inflow ``U theta_in h_in / 2``). Below
  ``theta_in = h*/h_in`` the film is partly filled from the inlet to a meniscus ``x_m``
  (``theta h = theta_in h_in``, no pressure) and full from there, where the full film's flux
  ``U H/2`` of the slider ``[x_m, L]`` (``H = 2 h_m h_out/(h_m + h_out)`` for the wedge) must
  take exactly the supply: ``h_m = theta_in h_in h_out / (2 h_out - theta_in h_in)``, and the
  load is the textbook slider's on ``[x_m, L]``.
- **Winkler slider** (the same slider flooded, on a Winkler layer ``h = h_rigid + p/k``):
  reference by shooting on the 1-D Reynolds ODE ``p' = 6 eta U (h - H)/h^3`` (``H`` found by
  root bracketing so that ``p(L) = 0``; DOP853 at rtol 1e-12), :func:`winkler_reference`. Opt-in
  (``winkler_slider_cases(solver="content")``): the film content formulation time-marched to steady
  state, :func:`winkler_content_solve` (docs/lubrication.md s.11.3.2).
- **Oscillatory squeeze** (time-dependent, mass-conserving; docs/lubrication.md s.3.1): the first example of
  Ausas, Jai & Buscaglia (J. Tribol. 131, 031702, 2009), marched by backward Euler on
  :func:`~pistones.models.film.masscons.solve_mass_conserving`, against the paper's closed-form cavitation
  front ``Sigma(t) = 1 - sqrt(p0 h^3/h')`` of the rupture phase (:func:`ausas_squeeze_cases`) and, after the
  front's peak, against a JFO front ODE derived here (:func:`ausas_reformation_cases`, not from the literature).
- **Grid refinement** on the squeeze problem: the slope of log(load error) against
  log(spacing) over four halvings is the observed order (2 for this scheme).

:func:`reduced_model_error` compares the skirt kernel's default (coarse, Richardson-
extrapolated) loads with a fine-grid solve over a fixed sample of skirt states.
"""
from __future__ import annotations

import functools

import math

import numpy as np
from scipy.integrate import quad

from pistones.models.film.ehl import solve_elastic
from pistones.models.film.masscons import solve_mass_conserving
from pistones.models.film.reynolds import solve_reynolds
from pistones.models.film import skirt as _skirt

__all__ = ["STARVED", "STARVED_THETA_IN", "WINKLER_K", "starved_exact", "starved_solve", "winkler_reference",
           "winkler_solve", "winkler_content_solve", "starved_slider_cases", "winkler_slider_cases", "film_validation", "film_validation_document", "FILM_TOLERANCE", "slider_exact", "slider_solve", "squeeze_exact", "squeeze_solve",
           "squeeze_long_limit", "convergence_study", "reduced_model_states", "reduced_model_error",
           "SLIDER", "SQUEEZE", "REDUCED_TOLERANCE", "AUSAS_SQUEEZE", "AUSAS_TIMES", "AUSAS_N",
           "AUSAS_SERIES", "AUSAS_SOURCE", "ausas_gap", "ausas_front_exact", "ausas_rupture_time_exact", "ausas_peak_time",
           "ausas_squeeze_solve", "ausas_squeeze_cases", "ausas_front_convergence",
           "AUSAS_REFORMATION_TIMES", "ausas_reformation_reference", "ausas_reformation_cases"]

#: slider case: outlet film (m), K = h_in/h_out - 1 (-), length (m), eta (Pa s), U (m/s)
SLIDER = dict(h_out=10e-6, k=1.0, length=0.025, eta=0.0056, u=8.0)
#: squeeze case: plate sides a (x, m), b (y, m), gap (m), dh/dt (m/s), eta (Pa s)
SQUEEZE = dict(a=0.02, b=0.04, h=20e-6, h_dot=-0.01, eta=0.0056)
#: issue 21's slider: length (m), inlet and outlet gaps (m), sum of the surface speeds (m/s), eta (Pa s)
STARVED = dict(length=0.01, h_in=10e-6, h_out=5e-6, u=10.0, eta=0.01)
STARVED_THETA_IN = (1.0, 0.62, 0.55)
WINKLER_K = (1e12, 3e11)
#: default validation resolution (intervals along the slider) of the starved and Winkler sliders,
#: and their refinement series (the starved slider's free boundary makes it first order)
STARVED_N = 1600
WINKLER_N = 400
STARVED_SERIES = (200, 400, 800, 1600)
WINKLER_SERIES = (100, 200, 400, 800)
#: acceptance of the issue-21 cases: relative load error, meniscus error over the slider length
SLIDER21_TOLERANCE = 0.01
#: grids of :func:`film_validation`: slider axial intervals, squeeze intervals along a (b gets 2x)
SLIDER_N = 64
SQUEEZE_N = 32
CONVERGENCE_N = (8, 16, 32, 64)
#: stated tolerance of the reduced (default) skirt model against the fine-grid solve,
#: as a fraction of the state's scale (see :func:`reduced_model_error`)
REDUCED_TOLERANCE = dict(f_lat=0.03, m_pin=0.02, w_side=0.03, f_fric=0.05)
#: acceptance of ``pistones validate --film``: relative errors on the headline grids, and the
#: observed order's band (the finite-volume scheme is second order)
FILM_TOLERANCE = dict(slider_load_rel_error=1e-3, slider_center_rel_error=1e-3, squeeze_load_rel_error=5e-3,
                      convergence_order=(1.8, 2.2))


# --------------------------------------------------------------------------- slider

def slider_exact(h_out, k, length, eta, u):
    """Exact load per unit width (N/m) and centre of pressure from the inlet (m)."""
    c0 = 6.0 * eta * u * length / h_out**2

    def p(y):
        s = y / length
        return c0 * k * s * (1.0 - s) / ((2.0 + k) * (1.0 + k * (1.0 - s)) ** 2)

    w = 6.0 * eta * u * length**2 / (h_out**2 * k**2) * (math.log1p(k) - 2.0 * k / (2.0 + k))
    m, _ = quad(lambda y: p(y) * y, 0.0, length, epsabs=0.0, epsrel=1e-13, limit=200)
    return w, m / w


def slider_solve(n, h_out, k, length, eta, u):
    """Load per unit width (N/m) and centre of pressure (m) from the solver, ``n`` intervals."""
    ny = int(n)
    nx = 2
    dy = length / ny
    y_face = (np.arange(ny) + 0.5) * dy
    hy_line = h_out * (1.0 + k * (1.0 - y_face / length))
    hy = np.tile(hy_line, (nx + 1, 1))
    # zero x-conductance: no side leakage, each grid line is the infinitely long slider
    hx = np.zeros((nx, ny + 1))
    ht = np.zeros((nx + 1, ny + 1))
    p, it = solve_reynolds(hx, hy, ht, 1.0, dy, eta, u, cavitation=True)
    if it < 0:
        raise RuntimeError("slider: active set did not settle")
    line = p[1]
    y = np.arange(ny + 1) * dy
    w = line.sum() * dy                      # trapezoid (p = 0 at both ends)
    return w, (line * y).sum() * dy / w


# --------------------------------------------------------------------------- starved and Winkler sliders

def _wedge(y):
    s = STARVED
    return s["h_in"] + (s["h_out"] - s["h_in"]) * y / s["length"]


def starved_exact(theta_in):
    """Closed form of the starved slider: load per width (N/m) and meniscus position from the inlet (m).

    ``theta_in >= h*/h_in`` (``h* = 2 h_in h_out / (h_in + h_out)``) with ``theta_in = 1`` is the
    flooded slider (meniscus at the inlet); ``0.5 < theta_in < h*/h_in`` is starved
    (module docstring). Between ``h*/h_in`` and 1 the inlet edge would have to push oil back
    into a partly filled supply, which the case of issue 21 does not probe.
    """
    s = STARVED
    hi, ho, L = s["h_in"], s["h_out"], s["length"]
    h_star = 2.0 * hi * ho / (hi + ho)
    if theta_in == 1.0:
        hm, xm = hi, 0.0
    elif ho < theta_in * hi < h_star:
        hm = theta_in * hi * ho / (2.0 * ho - theta_in * hi)
        xm = L * (hi - hm) / (hi - ho)
    else:
        raise ValueError(f"theta_in = {theta_in}: the closed form covers 1 and ({ho / hi:g}, {h_star / hi:.4g})")
    ell = L - xm
    k = hm / ho - 1.0
    w = 6.0 * s["eta"] * s["u"] * ell**2 / (ho**2 * k**2) * (math.log1p(k) - 2.0 * k / (2.0 + k))
    return w, xm


def _slider_grid(n, h=_wedge):
    L = STARVED["length"]
    dy = L / n
    y = np.arange(n + 1) * dy
    yf = (np.arange(n) + 0.5) * dy
    # two grid columns of no conductance across: each line is the infinitely wide slider
    return dy, y, np.tile(h(y), (3, 1)), np.zeros((2, n + 1)), np.tile(h(yf), (3, 1))


def starved_solve(n, theta_in):
    """The project's mass-conserving solver on ``n`` intervals: load per width (N/m) and meniscus (m).

    The meniscus is midway between the last cavitated node and the first pressurised one
    (0 when the film is full from the inlet).
    """
    s = STARVED
    dy, y, hn, hx, hy = _slider_grid(int(n))
    tbc = np.ones_like(hn)
    tbc[:, 0] = theta_in
    p, th, it = solve_mass_conserving(hx, hy, hn, 1.0, dy, s["eta"], s["u"], theta_bc=tbc)
    if it < 0:
        raise RuntimeError("starved slider: the partition did not settle")
    line = p[1]
    first = int(np.flatnonzero(line > 0.0)[0])
    xm = 0.0 if first == 1 and th[1, 1] == 1.0 else 0.5 * (y[first - 1] + y[first])
    return float(line.sum() * dy), float(xm)


def winkler_reference(k):
    """Flooded slider on a Winkler layer by shooting: load per width (N/m) and ``H`` (m, the flux is ``U H/2``)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    s = STARVED
    c = 6.0 * s["eta"] * s["u"]

    def end(H):
        def f(x, y):
            h = _wedge(x) + y[0] / k
            return [c * (h - H) / h**3, y[0]]
        r = solve_ivp(f, (0.0, s["length"]), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=[1e-6, 1e-12])
        # a failed shot (the pressure so negative that the deformed gap closes) overshot: H too large
        return (r.y[0, -1] if r.success else -math.inf), r.y[1, -1], r.success

    h_star = brentq(lambda H: end(H)[0], s["h_out"], s["h_in"], xtol=1e-20, rtol=1e-15)
    p_end, w, ok = end(h_star)
    if not ok or not abs(p_end) <= 1e-4 * w / s["length"]:
        # the root lies where the shot fails (soft layers: the flux that zeroes the end pressure closes the gap on
        # the way), so the bracket ends at the failure's edge, not at a root
        raise ValueError(f"winkler_reference: the shooting finds no root at k = {k:g} Pa/m (end pressure {p_end:.3g} Pa "
                         f"at the bracket's end{'' if ok else ', the shot failed there'}); use a stiffer layer")
    return float(w), float(h_star)


def winkler_solve(n, k):
    """The project's elastic film solver (Newton, :func:`pistones.models.film.ehl.solve_elastic`): load per width (N/m)."""
    s = STARVED
    dy, _, hn, hx, hy = _slider_grid(int(n))
    p, _, _, it = solve_elastic(hn, hx, hy, 1.0, dy, s["eta"], s["u"], stiffness=k)
    if it < 0:
        raise RuntimeError("Winkler slider: Newton did not converge")
    return float(p[1].sum() * dy)


def winkler_content_solve(n, k, theta_in=1.0, t_end=0.05, rtol=1e-8):
    """The slider on a Winkler layer by the film content formulation (:mod:`pistones.models.film.content`,
    docs/lubrication.md s.11.3.2), time-marched to steady state: load per width (N/m) and the largest
    ``|dc/dt|`` at ``t_end`` (m/s).

    From the film at rest (``c = theta_in h_rigid``, inlet fill ``theta_in``) by BDF with the kernel's
    analytic Jacobian over ``t_end`` (s; 25 transit times ``2 L / U``). Opt-in: the validation's
    default (``winkler_solve``, the quasi-static Newton solve) is unchanged; at steady state both
    solve the same discrete equations.
    """
    from scipy.integrate import solve_ivp

    from pistones.models.film import content as _content

    s = STARVED
    dy, _, hn, hx, hy = _slider_grid(int(n))
    shape = hn.shape
    tbc = np.ones(shape)
    tbc[:, 0] = theta_in
    mask = _content.unknown_index(shape, False) >= 0
    p, h, th, dc = (np.zeros(shape) for _ in range(4))
    out = np.zeros(_content.N_CONTENT_OUT)
    w1, w2 = np.ones(shape[0]), np.zeros(shape[1])
    cf = np.zeros(shape)
    jac = np.zeros((5,) + shape)
    work = np.zeros((6,) + shape)
    # no asperities, no floor, no cross conductance: issue 21's infinitely wide slider
    args = (hn, hx, hy, tbc, 1.0, dy, s["eta"], s["u"], 1.0 / k, 0.0, 0.0, 0.0, False, 0.0)

    def f(t, c):
        cf[mask] = c
        _content.content_rates(cf, *args, w1, w2, p, h, th, dc, out)
        return dc[mask].copy()

    def jfun(t, c):
        cf[mask] = c
        _content.content_jacobian(cf, *args, jac, work)
        return _content.jacobian_matrix(jac, False)

    r = solve_ivp(f, (0.0, t_end), (theta_in * hn)[mask], method="BDF", jac=jfun, rtol=rtol, atol=1e-9 * s["h_in"])
    if r.status != 0:
        raise RuntimeError(f"Winkler slider (content film): the march failed: {r.message}")
    rate = float(np.max(np.abs(f(t_end, r.y[:, -1]))))
    return float(p[1].sum() * dy), rate


def _order(ns, errs):
    hs = 1.0 / np.asarray(ns, dtype=float)
    e = np.asarray(errs, dtype=float)
    return float(np.polyfit(np.log(hs), np.log(e), 1)[0])


def starved_slider_cases():
    """``starved_slider`` of film_validation.json: one row per ``theta_in``, with exact values and errors."""
    rows = []
    for th in STARVED_THETA_IN:
        w_ex, xm_ex = starved_exact(th)
        w, xm = starved_solve(STARVED_N, th)
        errs = [abs(starved_solve(n, th)[0] / w_ex - 1.0) for n in STARVED_SERIES]
        rows.append({"theta_in": th, "load_per_width": w, "meniscus_x": xm,
                     "exact_load_per_width": w_ex, "exact_meniscus_x": xm_ex,
                     "load_rel_error": abs(w / w_ex - 1.0),
                     "meniscus_error_over_length": abs(xm - xm_ex) / STARVED["length"],
                     "intervals": STARVED_N,
                     "convergence": {"n": list(STARVED_SERIES), "rel_error": errs,
                                     "order": _order(STARVED_SERIES, errs) if min(errs) > 0 else None}})
    return rows


def winkler_slider_cases(solver="newton"):
    """``winkler_slider`` of film_validation.json: one row per stiffness ``k`` (Pa/m).

    ``solver``: ``"newton"`` (the default, what ``pistones validate --film`` writes: the quasi-static
    elastic solve :func:`winkler_solve`) or ``"content"`` (opt-in: the film content formulation marched
    to steady state, :func:`winkler_content_solve`).
    """
    if solver == "newton":
        solve = winkler_solve
    elif solver == "content":
        def solve(n, k):
            return winkler_content_solve(n, k)[0]
    else:
        raise ValueError(f"solver must be 'newton' or 'content', not {solver!r}")
    rows = []
    for k in WINKLER_K:
        w_ex, h_star = winkler_reference(k)
        w = solve(WINKLER_N, k)
        errs = [abs(solve(n, k) / w_ex - 1.0) for n in WINKLER_SERIES]
        rows.append({"k": k, "load_per_width": w, "exact_load_per_width": w_ex, "exact_flux_film": h_star,
                     "load_rel_error": abs(w / w_ex - 1.0), "intervals": WINKLER_N,
                     "convergence": {"n": list(WINKLER_SERIES), "rel_error": errs,
                                     "order": _order(WINKLER_SERIES, errs)}})
    return rows


# --------------------------------------------------------------------------- Ausas' oscillatory squeeze

#: the oscillatory squeeze of Ausas, Jai & Buscaglia (J. Tribol. 131, 031702, 2009, s.3), dimensionless as there:
#: ``2 d(theta h)/dt = d/dx(h^3 dp/dx)`` on ``0 <= x <= 1`` (no sliding), ``p = p0`` at both ends,
#: ``h(t) = h_mean + h_amp cos(omega t)``, full film at ``t = 0``. ``eta = 1/6`` turns the project's
#: ``d/dx(h^3/(12 eta) dp/dx) = d(theta h)/dt`` into that equation.
AUSAS_SQUEEZE = dict(length=1.0, p0=0.025, h_mean=0.375, h_amp=0.125, omega=4.0 * math.pi, eta=1.0 / 6.0)
#: where the published closed form is compared: times of the rupture phase (the cavity growing, up to the
#: peak of the front at t = 0.3148)
AUSAS_TIMES = (0.26, 0.28, 0.30)
#: default validation resolution (intervals on [0, 1]) and time step per spacing (dt = 0.2 dx: 400
#: intervals, dt = 5e-4; the paper's run: 450 nodes, dt = 6.6e-4), and the refinement series (dx and dt
#: halved together; backward Euler in time makes it first order)
AUSAS_N = 400
AUSAS_DT_PER_DX = 0.2
AUSAS_SERIES = (100, 200, 400, 800, 1600)
AUSAS_SOURCE = ("Ausas, Jai & Buscaglia, 'A mass-conserving algorithm for dynamical lubrication problems with "
                "cavitation', J. Tribol. 131(3), 031702 (2009), s.3 'oscillatory squeeze flow': h(t) = 0.125 cos(4 pi t) "
                "+ 0.375 (their eq. 19), p = p0 = 0.025 at x = 0 and 1, exact cavitation front during the rupture phase "
                "Sigma(t) = 1 - sqrt(p0 h^3 / h') (their eq. 21). Problem data and formula as transcribed in the public "
                "repository Daos711/GPU_reynolds (reynolds_solver/cavitation/ausas/benchmark_squeeze.py, commit "
                "355b821421190d6f2e1e608d224fab7a344f456d); the paper itself was not readable here. The formula is "
                "re-derived in docs/lubrication.md s.3.1 from the JFO rupture conditions p = dp/dx = 0.")


def ausas_gap(t):
    """Film thickness ``h(t)`` of the oscillatory squeeze (dimensionless)."""
    a = AUSAS_SQUEEZE
    return a["h_mean"] + a["h_amp"] * math.cos(a["omega"] * t)


def ausas_gap_rate(t):
    """``dh/dt`` of the oscillatory squeeze."""
    a = AUSAS_SQUEEZE
    return -a["h_amp"] * a["omega"] * math.sin(a["omega"] * t)


def ausas_rupture_time_exact():
    """First rupture of the film: the mid-plane pressure ``p0 - h'/(4 h^3)`` reaches 0, ``4 p0 h^3 = h'``."""
    from scipy.optimize import brentq

    p0 = AUSAS_SQUEEZE["p0"]
    return float(brentq(lambda t: 4.0 * p0 * ausas_gap(t) ** 3 - ausas_gap_rate(t), 0.25 + 1e-9, 0.26,
                        xtol=1e-15, rtol=1e-15))


def ausas_peak_time():
    """End of the rupture phase: the closed-form front ``Sigma(t)`` at its largest (``h^3/h'`` smallest)."""
    from scipy.optimize import minimize_scalar

    r = minimize_scalar(lambda t: ausas_gap(t) ** 3 / ausas_gap_rate(t), bounds=(0.2501, 0.4999), method="bounded",
                        options={"xatol": 1e-12})
    return float(r.x)


def ausas_front_exact(t):
    """The published rupture-phase front ``Sigma(t) = 1 - sqrt(p0 h^3 / h')`` (right edge of the cavity ``[1 - Sigma,
    Sigma]``); ``ValueError`` outside the rupture phase, where it does not hold."""
    if not ausas_rupture_time_exact() < t <= ausas_peak_time():
        raise ValueError(f"t = {t}: the closed form holds in the rupture phase "
                         f"({ausas_rupture_time_exact():.6f}, {ausas_peak_time():.4f}] only")
    return 1.0 - math.sqrt(AUSAS_SQUEEZE["p0"] * ausas_gap(t) ** 3 / ausas_gap_rate(t))


def ausas_squeeze_solve(n, times=AUSAS_TIMES, dt=None):
    """March the oscillatory squeeze with the project's mass-conserving solver on ``n`` intervals.

    Backward Euler steps of ``dt`` (default ``AUSAS_DT_PER_DX / n``) from the full film at ``t = 0``, each
    solved exactly by :func:`~pistones.models.film.masscons.solve_mass_conserving` (two grid columns without
    cross conductance: the 1-D problem) with the previous step's ``theta h``. The solver's edges are
    ``p = 0``; the ends' ``p = p0`` enters as the known Poiseuille flux ``(h^3/dx^2) p0`` into the first
    interior node at each end, passed through the old-mass input (``theta_h_old`` raised there by
    ``h^3 p0 dt / (12 eta dx^2)``): the discrete equations are then exactly the scheme's with ``p = p0`` on
    the end nodes, whatever the partition.

    The front at each time of ``times`` (rounded to the step) is the right end of the cavity: with ``j_c``
    the last cavitated node, the pressure rises as ``(x - Sigma)^2`` beyond it, so ``sqrt(p)`` through the
    next two nodes (the end node at ``p0``) is extrapolated to zero.

    Returns
    -------
    dict
        ``front`` (time -> Sigma; None while the film is full), ``last_cavitated`` (time -> position of the
        last cavitated node, the front's measure in the reformation phase), ``rupture_time`` (first step with a
        cavitated node; None if none), ``dt``, ``steps``, ``max_factorisations`` (largest active-set count of
        a step), and the last step's line: ``x``, ``pressure`` (``p0`` on the end nodes), ``theta``.
    """
    a = AUSAS_SQUEEZE
    n = int(n)
    dx = a["length"] / n
    dt = AUSAS_DT_PER_DX * dx if dt is None else float(dt)
    p0, eta = a["p0"], a["eta"]
    x = np.arange(n + 1) * dx
    hx = np.zeros((2, n + 1))
    p = np.zeros((3, n + 1))
    th = np.ones((3, n + 1))
    theta_h = np.full((3, n + 1), ausas_gap(0.0))
    want = {int(round(t / dt)): t for t in times}
    steps = max(want)
    front, last_cav, t_rup, most = {}, {}, None, 0
    for k in range(1, steps + 1):
        t = k * dt
        h = ausas_gap(t)
        hn = np.full((3, n + 1), h)
        hy = np.full((3, n), h)
        old = theta_h.copy()
        edge = h**3 / dx**2 * p0 * dt / (12.0 * eta)
        old[:, 1] += edge
        old[:, n - 1] += edge
        p, th, it = solve_mass_conserving(hx, hy, hn, 1.0, dx, eta, 0.0, dt=dt, theta_h_old=old, p0=p, theta0=th,
                                          max_iter=20 * n)
        if it < 0:
            raise RuntimeError(f"oscillatory squeeze: the partition did not settle at t = {t:g}")
        most = max(most, it)
        theta_h = th * hn
        line = p[1].copy()
        line[0] = line[-1] = p0
        cav = np.flatnonzero(line[1:-1] <= 0.0) + 1
        if cav.size and t_rup is None:
            t_rup = t
        if k in want and not cav.size:
            front[want[k]] = None
            last_cav[want[k]] = None
        elif k in want:
            jc = int(cav.max())
            last_cav[want[k]] = float(x[jc])
            s1, s2 = math.sqrt(line[jc + 1]), math.sqrt(line[min(jc + 2, n)])
            if jc + 1 >= n or s2 <= s1:
                front[want[k]] = float(0.5 * (x[jc] + x[jc + 1]))
            else:
                front[want[k]] = float(x[jc + 1] - s1 * dx / (s2 - s1))
    return {"front": front, "last_cavitated": last_cav, "rupture_time": t_rup, "dt": dt, "steps": steps,
            "max_factorisations": most,
            "x": x, "pressure": line, "theta": th[1].copy()}


#: times of the reformation phase (after the front's peak, plates still separating) where the solver's front is
#: compared with the JFO front derived here (:func:`ausas_reformation_reference`; not from the literature)
AUSAS_REFORMATION_TIMES = (0.35, 0.40, 0.45, 0.49)


@functools.lru_cache(maxsize=1)
def _ausas_series():
    return {n: ausas_squeeze_solve(n, times=AUSAS_TIMES + AUSAS_REFORMATION_TIMES) for n in AUSAS_SERIES}


def _ausas_rupture_branch_time(front):
    """The time at which the rupture-phase front passed ``front`` (the inverse of :func:`ausas_front_exact`)."""
    from scipy.optimize import brentq

    tr, tp = ausas_rupture_time_exact(), ausas_peak_time()
    if front >= ausas_front_exact(tp):
        return tp
    return float(brentq(lambda t: ausas_front_exact(t) - front, tr + 1e-12, tp, xtol=1e-15))


def ausas_reformation_reference(times=AUSAS_REFORMATION_TIMES):
    """The JFO cavitation front after its peak, **derived here, not from the literature**.

    In the cavity the oil does not move (no sliding, ``p = 0``): a point the rupture front passed at ``t_r``
    keeps ``theta h = h(t_r)``. On the full strip ``[Sigma, 1]``, ``p = (h'/h^3)(x - Sigma)^2 + A (x - Sigma)``
    with ``A = (p0 - (h'/h^3)(1 - Sigma)^2) / (1 - Sigma)`` (``p(Sigma) = 0``, ``p(1) = p0``), and the mass balance
    across the moving front, ``Sigma' (h - h(t_r(Sigma))) = -h^3 A / 2``, moves it (``A = 0`` in the rupture phase,
    where it reproduces the closed form). Integrated from the peak ``(t_p, Sigma_max)`` (DOP853, rtol 1e-11)
    while the plates still separate (``t < 0.5``, so no point of the cavity refills). The Swift-Stieber front
    (the closed form continued past ``t_p``) lies 0.022 below it at ``t = 0.45``.

    Returns
    -------
    dict
        time -> Sigma.
    """
    from scipy.integrate import solve_ivp

    if not all(ausas_peak_time() < t < 0.5 for t in times):
        raise ValueError(f"times {times}: the reformation reference covers ({ausas_peak_time():.4f}, 0.5)")
    p0 = AUSAS_SQUEEZE["p0"]
    tp = ausas_peak_time()

    def rhs(t, y):
        s = y[0]
        h = ausas_gap(t)
        a = (p0 - ausas_gap_rate(t) / h**3 * (1.0 - s) ** 2) / (1.0 - s)
        return [-(h**3) * a / (2.0 * (h - ausas_gap(_ausas_rupture_branch_time(s))))]

    # at the peak both A and h - h(t_r) vanish; a step of 1e-7 past it is exact to O(1e-14) in Sigma
    sol = solve_ivp(rhs, (tp + 1e-7, max(times)), [ausas_front_exact(tp)], method="DOP853", rtol=1e-11, atol=1e-13,
                    dense_output=True)
    if sol.status != 0:
        raise RuntimeError(f"reformation reference: {sol.message}")
    return {t: float(sol.sol(t)[0]) for t in times}


def ausas_reformation_cases():
    """``ausas_squeeze_reformation`` of film_validation.json: the solver's front (the last cavitated node) after the
    peak against :func:`ausas_reformation_reference` (derived here, not from the literature), with the Swift-Stieber
    front beside it."""
    tol = SLIDER21_TOLERANCE
    runs = _ausas_series()
    ref = ausas_reformation_reference()
    rows = []
    for t in AUSAS_REFORMATION_TIMES:
        val = runs[AUSAS_N]["last_cavitated"][t]
        errs = [abs(runs[n]["last_cavitated"][t] / ref[t] - 1.0) for n in AUSAS_SERIES]
        ss = 1.0 - math.sqrt(AUSAS_SQUEEZE["p0"] * ausas_gap(t) ** 3 / ausas_gap_rate(t))
        rows.append({"quantity": "reformation_front", "t": t, "value": val, "reference": ref[t],
                     "rel_error": abs(val / ref[t] - 1.0), "error_over_length": abs(val - ref[t]),
                     "within_1pct": bool(abs(val / ref[t] - 1.0) <= tol and abs(val - ref[t]) <= tol),
                     "swift_stieber_front": ss, "intervals": AUSAS_N, "dt": runs[AUSAS_N]["dt"],
                     "reference_kind": "derived here, not from the literature (JFO front ODE, "
                                       "docs/lubrication.md s.3.1)",
                     "source": "derived here (analysis/validation/film.ausas_reformation_reference)",
                     "convergence": {"n": list(AUSAS_SERIES), "dt": [runs[n]["dt"] for n in AUSAS_SERIES],
                                     "rel_error": errs, "order": _order(AUSAS_SERIES, errs) if min(errs) > 0 else None}})
    return rows


def ausas_squeeze_cases():
    """``ausas_squeeze`` of film_validation.json: the published closed form beside the solver, one row per time
    of :data:`AUSAS_TIMES` (the cavitation front) and one for the rupture time, each with its refinement series."""
    tol = SLIDER21_TOLERANCE
    runs = _ausas_series()
    dts = [runs[n]["dt"] for n in AUSAS_SERIES]
    rows = []

    def conv(errs):
        return {"n": list(AUSAS_SERIES), "dt": dts, "rel_error": errs,
                "order": _order(AUSAS_SERIES, errs) if min(errs) > 0 else None}

    for t in AUSAS_TIMES:
        ref = ausas_front_exact(t)
        val = runs[AUSAS_N]["front"][t]
        rel = abs(val / ref - 1.0)
        rows.append({"quantity": "cavitation_front", "t": t, "value": val, "reference": ref, "rel_error": rel,
                     "error_over_length": abs(val - ref) / AUSAS_SQUEEZE["length"],
                     "within_1pct": bool(rel <= tol and abs(val - ref) / AUSAS_SQUEEZE["length"] <= tol),
                     "intervals": AUSAS_N, "dt": runs[AUSAS_N]["dt"],
                     "reference_kind": "published closed form (Ausas et al. 2009, eq. 21)", "source": AUSAS_SOURCE,
                     "convergence": conv([abs(runs[n]["front"][t] / ref - 1.0) for n in AUSAS_SERIES])})
    ref = ausas_rupture_time_exact()
    val = runs[AUSAS_N]["rupture_time"]
    rel = abs(val / ref - 1.0)
    rows.append({"quantity": "rupture_time", "t": None, "value": val, "reference": ref, "rel_error": rel,
                 "within_1pct": bool(rel <= tol), "intervals": AUSAS_N, "dt": runs[AUSAS_N]["dt"],
                 "reference_kind": "root of 4 p0 h^3 = h' (the published front at Sigma = 1/2)", "source": AUSAS_SOURCE,
                 "convergence": conv([abs(runs[n]["rupture_time"] / ref - 1.0) for n in AUSAS_SERIES])})
    return rows


def ausas_front_convergence(rows):
    """The fronts' RMS relative error over the rows' times per grid of the series, and its observed order."""
    errs = np.array([r["convergence"]["rel_error"] for r in rows if r["quantity"] != "rupture_time"])
    rms = np.sqrt(np.mean(errs**2, axis=0)).tolist()
    return {"n": list(AUSAS_SERIES), "dt": rows[0]["convergence"]["dt"], "front_rms_rel_error": rms,
            "order": _order(AUSAS_SERIES, rms)}


# --------------------------------------------------------------------------- squeeze

def squeeze_exact(a, b, h, h_dot, eta, terms=401):
    """Exact squeeze load (N) of ``a x b`` parallel plates from the double series.

    ``terms`` odd indices up to ``terms`` in each direction; the tail is below 1e-10
    relative for the default.
    """
    s = -12.0 * eta * h_dot / h**3
    m = np.arange(1, terms + 1, 2, dtype=float)[:, None]
    n = np.arange(1, terms + 1, 2, dtype=float)[None, :]
    lam = math.pi**2 * (m**2 / a**2 + n**2 / b**2)
    return float((64.0 * s * a * b / (math.pi**4 * m**2 * n**2 * lam)).sum())


def squeeze_long_limit(a, b, h, h_dot, eta):
    """Long-plate limit ``W = eta b a^3 (-dh/dt) / h^3`` (N), ``a`` the short side."""
    return eta * b * a**3 * (-h_dot) / h**3


def squeeze_solve(n, a, b, h, h_dot, eta, cavitation=True):
    """Squeeze load (N) from the solver on ``n x round(n b/a)`` intervals."""
    nx = int(n)
    ny = max(2, int(round(n * b / a)))
    hx = np.full((nx, ny + 1), h)
    hy = np.full((nx + 1, ny), h)
    ht = np.full((nx + 1, ny + 1), h_dot)
    p, it = solve_reynolds(hx, hy, ht, a / nx, b / ny, eta, 0.0, cavitation=cavitation)
    if it < 0:
        raise RuntimeError("squeeze: active set did not settle")
    return float(p.sum() * (a / nx) * (b / ny))


def convergence_study(ns=CONVERGENCE_N, case=None):
    """Observed order of the squeeze load error under grid halving.

    Returns
    -------
    dict
        ``n`` (intervals along a), ``rel_error`` per grid, ``order`` (least-squares slope
        of log error against log spacing) and ``orders`` between successive grids.
    """
    case = dict(SQUEEZE if case is None else case)
    exact = squeeze_exact(**case)
    err = np.array([abs(squeeze_solve(n, **case) / exact - 1.0) for n in ns])
    hs = 1.0 / np.asarray(ns, dtype=float)
    order = float(np.polyfit(np.log(hs), np.log(err), 1)[0])
    orders = np.log(err[:-1] / err[1:]) / np.log(hs[:-1] / hs[1:])
    return {"n": list(map(int, ns)), "rel_error": err.tolist(), "order": order, "orders": orders.tolist()}


# --------------------------------------------------------------------------- reduced model

def reduced_model_states(params, n=30, seed=1):
    """A fixed sample of skirt states ``(e_t, e_b, e_t', e_b', U)`` (m, m, m/s, m/s, m/s).

    Eccentricities uniform in ``[-c, c]``, every third state with one end within
    ``[-4 sigma, +1 sigma]`` of touching (asperity contact); rates normal with
    0.02 m/s spread; sliding speed uniform in +-12 m/s (the piston's peak at 3000 rpm is
    about 10 m/s).
    """
    c = params.contact.clearance
    sig = params.friction.sigma
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        et, eb = rng.uniform(-c, c, 2)
        if k % 3 == 0:
            v = rng.choice([-1.0, 1.0]) * (c + rng.uniform(-4.0 * sig, sig))
            if k % 2:
                et = v
            else:
                eb = v
        etd, ebd = rng.normal(0.0, 0.02, 2)
        out.append((float(et), float(eb), float(etd), float(ebd), float(rng.uniform(-12.0, 12.0))))
    return out


def _loads(params, states, **grid):
    P = _skirt.pack_film_params(params, **grid)
    work = _skirt.film_work(P)
    out = np.zeros(_skirt.N_OUT)
    rows = []
    for s in states:
        _skirt.skirt_film_loads(*s, P, work, out)
        rows.append(out.copy())
    return np.array(rows)


def reduced_model_error(params, *, states=None, fine=(32, 64), fine_richardson=True):
    """Largest errors of the default skirt model against a fine-grid solve.

    The reference is the 32 x 64 grid extrapolated with 16 x 32 (its own error, against
    96 x 192 without extrapolation, was at most 0.05 % for forces and moments and 0.12 %
    for friction on the default sample).

    Errors are scaled per state by ``W = W_TS + W_ATS + 1 N`` (lateral force and side
    loads), ``W L_s / 2`` (moment about the pin) and ``|F_fric| + 1 mN`` (friction).

    Returns
    -------
    dict
        ``f_lat``, ``m_pin``, ``w_side``, ``f_fric`` (-), the default grid and Richardson
        flag, the fine grid, and ``n_states``.
    """
    states = reduced_model_states(params) if states is None else states
    ref = _loads(params, states, n_circ=fine[0], n_axial=fine[1], richardson=fine_richardson)
    red = _loads(params, states)
    o = _skirt
    w = np.abs(ref[:, o.OUT_W_TS]) + np.abs(ref[:, o.OUT_W_ATS]) + 1.0
    d = np.abs(red - ref)
    return {
        "f_lat": float(np.max(d[:, o.OUT_F_LAT] / w)),
        "m_pin": float(np.max(d[:, o.OUT_M_PIN] / (w * 0.5 * params.piston.skirt_length))),
        "w_side": float(np.max(np.maximum(d[:, o.OUT_W_TS], d[:, o.OUT_W_ATS]) / w)),
        "f_fric": float(np.max(d[:, o.OUT_F_FRIC] / (np.abs(ref[:, o.OUT_F_FRIC]) + 1e-3))),
        "grid": [int(params.lube.n_circ), int(params.lube.n_axial)],
        "richardson": bool(params.lube.richardson),
        "fine_grid": list(fine),
        "fine_richardson": bool(fine_richardson),
        "n_states": len(states),
    }


# --------------------------------------------------------------------------- entry

def film_validation() -> dict:
    """The four headline numbers of the film solver's validation.

    Returns
    -------
    dict
        ``slider_load_rel_error`` and ``slider_center_rel_error`` (:data:`SLIDER`,
        ``SLIDER_N`` intervals), ``squeeze_load_rel_error`` (:data:`SQUEEZE`,
        ``SQUEEZE_N`` x ``2 SQUEEZE_N`` intervals, against the exact series) and
        ``convergence_order`` (:func:`convergence_study`); all dimensionless.
    """
    w_ex, c_ex = slider_exact(**SLIDER)
    w, cp = slider_solve(SLIDER_N, **SLIDER)
    sq_ex = squeeze_exact(**SQUEEZE)
    sq = squeeze_solve(SQUEEZE_N, **SQUEEZE)
    return {
        "slider_load_rel_error": float(abs(w / w_ex - 1.0)),
        "slider_center_rel_error": float(abs(cp / c_ex - 1.0)),
        "squeeze_load_rel_error": float(abs(sq / sq_ex - 1.0)),
        "convergence_order": float(convergence_study()["order"]),
    }


#: the coupled run of ``mass_balance_rel_residual``: 3-DOF (the parameter set's NES design), 2 cycles, both
#: evaluated, the mass-conserving film fed by the liner film (docs/lubrication.md s.11.2.2)
MASS_BALANCE_RUN = {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.supply": "liner-film",
                    "run.cycles": 2, "run.stat_cycles": 2}


@functools.lru_cache(maxsize=2)
def mass_balance_case(params) -> dict:
    """``mass_balance_rel_residual`` of issue 21: the whole oil balance of a 2-cycle 3-DOF wet run with the
    liner-film supply (:data:`MASS_BALANCE_RUN` over ``params``), the larger of its two cycles, with the
    run's per-cycle oil figures beside it (m^3, -)."""
    import time

    from pistones.analysis.backends.ode.wet_run import simulate_wet

    p = params.with_values(MASS_BALANCE_RUN)
    t0 = time.process_time()
    r = simulate_wet(p, nes=True, store="none")
    cpu = time.process_time() - t0
    cm = r.cycle_metrics
    per = {k: [float(v) for v in cm[k].values] for k in ("mass_balance_rel_residual", "oil_balance_rel_residual",
                                                         "liner_oil_volume", "liner_film_min", "liner_film_mean",
                                                         "oil_side_leakage", "min_fill_fraction", "min_film_thickness")}
    return {"mass_balance_rel_residual": max(per["mass_balance_rel_residual"]) if r.success else float("nan"),
            "success": bool(r.success), "message": r.message, "settings": dict(MASS_BALANCE_RUN),
            "nes": {"mass_ratio": p.nes.mass_ratio, "k_t": p.nes.k_t, "c_t": p.nes.c_t},
            "liner_film_initial": p.lube.liner_film, "per_cycle": per, "steps": r.stats.get("steps"),
            "film_solves": r.stats.get("film_solves"), "cpu_s": cpu,
            "definition": "|change of (film oil + liner oil) - oil through the sides' circumferential edges| / "
                          "(film oil + liner oil) at the cycle's start; the larger of the two cycles"}


def film_validation_document(params=None) -> dict:
    """``film_validation.json`` of ``pistones validate --film``: every check with its case and verdict.

    The four headline keys of :func:`film_validation` at the top level, issue 21's
    ``starved_slider`` (:func:`starved_slider_cases`), ``winkler_slider``
    (:func:`winkler_slider_cases`) and ``ausas_squeeze`` (:func:`ausas_squeeze_cases`, the published
    dynamic case) lists, plus ``cases`` (the
    problem data, SI), ``tolerance`` (:data:`FILM_TOLERANCE`), ``checks`` (per key: value,
    tolerance, ``passed``), ``convergence`` (:func:`convergence_study`), ``reduced_model``
    (:func:`reduced_model_error` of ``params`` against :data:`REDUCED_TOLERANCE`, with its
    ``passed``) and ``passed`` (all of them).

    Parameters
    ----------
    params : Params, optional
        The parameter set of the reduced-model check (default: the default set).
    """
    from pistones.models.params import default_params

    params = default_params() if params is None else params
    head = film_validation()
    conv = convergence_study()
    checks = {}
    for key, value in head.items():
        tol = FILM_TOLERANCE[key]
        ok = tol[0] <= value <= tol[1] if isinstance(tol, tuple) else value <= tol
        checks[key] = {"value": value, "tolerance": list(tol) if isinstance(tol, tuple) else tol, "passed": bool(ok)}
    red = reduced_model_error(params)
    red["tolerance"] = dict(REDUCED_TOLERANCE)
    red["passed"] = all(red[k] <= v for k, v in REDUCED_TOLERANCE.items())
    starved = starved_slider_cases()
    winkler = winkler_slider_cases()
    tol21 = SLIDER21_TOLERANCE
    checks["starved_slider"] = {
        "value": max(max(r["load_rel_error"], r["meniscus_error_over_length"]) for r in starved),
        "tolerance": tol21, "passed": all(r["load_rel_error"] <= tol21 and r["meniscus_error_over_length"] <= tol21
                                          for r in starved)}
    checks["winkler_slider"] = {"value": max(r["load_rel_error"] for r in winkler), "tolerance": tol21,
                                "passed": all(r["load_rel_error"] <= tol21 for r in winkler)}
    ausas = ausas_squeeze_cases()
    checks["ausas_squeeze"] = {"value": max(max(r["rel_error"], r.get("error_over_length", 0.0)) for r in ausas),
                               "tolerance": tol21, "passed": all(r["within_1pct"] for r in ausas)}
    reform = ausas_reformation_cases()
    checks["ausas_squeeze_reformation"] = {"value": max(max(r["rel_error"], r["error_over_length"]) for r in reform),
                                           "tolerance": tol21, "passed": all(r["within_1pct"] for r in reform)}
    mb = mass_balance_case(params)
    checks["mass_balance_rel_residual"] = {"value": mb["mass_balance_rel_residual"], "tolerance": tol21,
                                           "passed": bool(mb["success"] and mb["mass_balance_rel_residual"] <= tol21)}
    w_ex, c_ex = slider_exact(**SLIDER)
    return {**head,
            "mass_balance_rel_residual": mb["mass_balance_rel_residual"],
            "starved_slider": starved,
            "winkler_slider": winkler,
            "ausas_squeeze": ausas,
            "ausas_squeeze_reformation": reform,
            "schema": "pistones.film_validation/1",
            "cases": {"slider": {**SLIDER, "intervals": SLIDER_N, "exact_load_per_width": w_ex,
                                 "exact_center_from_inlet": c_ex},
                      "squeeze": {**SQUEEZE, "intervals": [SQUEEZE_N, 2 * SQUEEZE_N],
                                  "exact_load": squeeze_exact(**SQUEEZE),
                                  "long_plate_limit": squeeze_long_limit(**SQUEEZE)},
                      "starved_slider": {**STARVED, "theta_in": list(STARVED_THETA_IN), "intervals": STARVED_N,
                                         "inflow": "U theta_in h_in / 2", "boundary": "p = 0 at both ends"},
                      "winkler_slider": {**STARVED, "k": list(WINKLER_K), "intervals": WINKLER_N, "theta_in": 1.0,
                                         "reference": "shooting on p' = 6 eta U (h - H)/h^3, h = h_rigid + p/k "
                                                      "(DOP853 rtol 1e-12, H by brentq)"},
                      "ausas_squeeze": {**AUSAS_SQUEEZE, "intervals": AUSAS_N, "dt": AUSAS_DT_PER_DX / AUSAS_N,
                                        "times": list(AUSAS_TIMES), "rupture_time_exact": ausas_rupture_time_exact(),
                                        "rupture_phase_end": ausas_peak_time(),
                                        "equation": "2 d(theta h)/dt = d/dx(h^3 dp/dx) (eta = 1/6 in the project's form), "
                                                    "p = p0 at x = 0 and 1, h(t) = h_mean + h_amp cos(omega t), theta = 1 "
                                                    "at t = 0",
                                        "reference": "Sigma(t) = 1 - sqrt(p0 h^3 / h'), the cavity [1 - Sigma, Sigma]",
                                        "source": AUSAS_SOURCE, "convergence": ausas_front_convergence(ausas),
                                        "reformation": {"times": list(AUSAS_REFORMATION_TIMES),
                                                        "reference": "derived here, not from the literature: the JFO "
                                                                     "front ODE Sigma' (h - h(t_r(Sigma))) = -h^3 A/2",
                                                        "convergence": ausas_front_convergence(reform)}},
                      "mass_balance": mb},
            "tolerance": {k: (list(v) if isinstance(v, tuple) else v) for k, v in FILM_TOLERANCE.items()},
            "checks": checks, "convergence": conv, "reduced_model": red,
            "passed": bool(all(c["passed"] for c in checks.values()) and red["passed"])}
