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
  root bracketing so that ``p(L) = 0``; DOP853 at rtol 1e-12), :func:`winkler_reference`.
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
           "winkler_solve", "starved_slider_cases", "winkler_slider_cases", "film_validation", "film_validation_document", "FILM_TOLERANCE", "slider_exact", "slider_solve", "squeeze_exact", "squeeze_solve",
           "squeeze_long_limit", "convergence_study", "reduced_model_states", "reduced_model_error",
           "SLIDER", "SQUEEZE", "REDUCED_TOLERANCE"]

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
        return r.y[0, -1], r.y[1, -1]

    h_star = brentq(lambda H: end(H)[0], s["h_out"], s["h_in"], xtol=1e-20, rtol=1e-15)
    return float(end(h_star)[1]), float(h_star)


def winkler_solve(n, k):
    """The project's elastic film solver (Newton, :func:`pistones.models.film.ehl.solve_elastic`): load per width (N/m)."""
    s = STARVED
    dy, _, hn, hx, hy = _slider_grid(int(n))
    p, _, _, it = solve_elastic(hn, hx, hy, 1.0, dy, s["eta"], s["u"], stiffness=k)
    if it < 0:
        raise RuntimeError("Winkler slider: Newton did not converge")
    return float(p[1].sum() * dy)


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


def winkler_slider_cases():
    """``winkler_slider`` of film_validation.json: one row per stiffness ``k`` (Pa/m)."""
    rows = []
    for k in WINKLER_K:
        w_ex, h_star = winkler_reference(k)
        w = winkler_solve(WINKLER_N, k)
        errs = [abs(winkler_solve(n, k) / w_ex - 1.0) for n in WINKLER_SERIES]
        rows.append({"k": k, "load_per_width": w, "exact_load_per_width": w_ex, "exact_flux_film": h_star,
                     "load_rel_error": abs(w / w_ex - 1.0), "intervals": WINKLER_N,
                     "convergence": {"n": list(WINKLER_SERIES), "rel_error": errs,
                                     "order": _order(WINKLER_SERIES, errs)}})
    return rows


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
    ``starved_slider`` (:func:`starved_slider_cases`) and ``winkler_slider``
    (:func:`winkler_slider_cases`) lists, plus ``cases`` (the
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
    mb = mass_balance_case(params)
    checks["mass_balance_rel_residual"] = {"value": mb["mass_balance_rel_residual"], "tolerance": tol21,
                                           "passed": bool(mb["success"] and mb["mass_balance_rel_residual"] <= tol21)}
    w_ex, c_ex = slider_exact(**SLIDER)
    return {**head,
            "mass_balance_rel_residual": mb["mass_balance_rel_residual"],
            "starved_slider": starved,
            "winkler_slider": winkler,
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
                      "mass_balance": mb},
            "tolerance": {k: (list(v) if isinstance(v, tuple) else v) for k, v in FILM_TOLERANCE.items()},
            "checks": checks, "convergence": conv, "reduced_model": red,
            "passed": bool(all(c["passed"] for c in checks.values()) and red["passed"])}
