"""Tests of the lubricated-skirt film (models/film/, analysis/validation/film.py).

Exact references: the infinitely long plane slider and the squeeze film between parallel
rectangular plates (closed form / series, analysis/validation/film.py), a Couette film,
scipy quadrature of the asperity pressure; independent methods: projected SOR against
the active-set LCP solve, a full-domain solve against the kernel's symmetric half.
"""
import math

import numpy as np
import pytest
from scipy.integrate import dblquad

from pistones.analysis.validation import film as fv
from pistones.models import ParameterError, default_params, load_params
from pistones.models.film import (film_thickness, gt_f52, min_film_thickness, reduced_modulus,
                                  asperity_pressure_coefficient, skirt_film, solve_reynolds)
from pistones.models.film import skirt as sk
from pistones.models.film.asperity import F52_FIT, LAMBDA_FIT_JOIN, LAMBDA_FIT_MAX, gt_integral
from pistones.models.film.reynolds import lcp_residual, reynolds_coefficients

P = default_params()
C = P.contact.clearance
SIG = P.friction.sigma


def loads(params=P, *state, **grid):
    return skirt_film(params, *state, **grid).loads


# --------------------------------------------------------------------------- exact solutions

def test_slider_exact_load_and_centre():
    # 64 axial intervals: second-order error ~4e-4 (load), ~1.4e-4 (centre)
    w_ex, c_ex = fv.slider_exact(**fv.SLIDER)
    w, c = fv.slider_solve(64, **fv.SLIDER)
    assert w == pytest.approx(w_ex, rel=1e-3)
    assert c == pytest.approx(c_ex, rel=5e-4)
    # and the error falls by ~16 for 4x finer (order 2)
    w4, _ = fv.slider_solve(256, **fv.SLIDER)
    assert abs(w4 / w_ex - 1) < abs(w / w_ex - 1) / 10


def test_squeeze_plates_exact_series_and_long_limit():
    ex = fv.squeeze_exact(**fv.SQUEEZE)
    assert fv.squeeze_solve(32, **fv.SQUEEZE) == pytest.approx(ex, rel=3e-3)
    # long plates: the series tends to W = eta b a^3 (-dh/dt) / h^3, with the end
    # correction of order a/b (1.3 % at b = 50 a)
    long = dict(fv.SQUEEZE, b=50 * fv.SQUEEZE["a"])
    ratio = fv.squeeze_exact(**long) / fv.squeeze_long_limit(**long)
    assert 0.98 < ratio < 1.0
    assert fv.squeeze_solve(16, **long) == pytest.approx(fv.squeeze_exact(**long), rel=1e-2)


def test_convergence_order_is_two():
    study = fv.convergence_study()
    assert 1.8 <= study["order"] <= 2.2
    assert all(1.8 <= o <= 2.2 for o in study["orders"])


def test_film_validation_keys():
    out = fv.film_validation()
    assert set(out) == {"slider_load_rel_error", "slider_center_rel_error",
                        "squeeze_load_rel_error", "convergence_order"}
    assert out["slider_load_rel_error"] < 1e-3 and out["squeeze_load_rel_error"] < 3e-3


def test_couette_film_shear():
    # uniform gap (no barrel, centred skirt): no pressure, shear eta U / c over the area
    par = P.with_values({"friction.radius": 1e12, "friction.sigma": 1e-9, "lube.film_floor": 1e-15},
                        bounds=False)   # a flat, smooth skirt on purpose: the exact Couette film
    u = 7.0
    L = loads(par, 0.0, 0.0, 0.0, 0.0, u)
    area = 2 * math.radians(par.lube.arc_deg) * 0.5 * par.engine.bore * par.piston.skirt_length
    assert L["W_TS"] == pytest.approx(0.0, abs=1e-6)
    assert L["F_fric"] == pytest.approx(-par.friction.eta0 * u / C * area, rel=1e-9)
    assert L["power"] == pytest.approx(par.friction.eta0 * u**2 / C * area, rel=1e-9)


# --------------------------------------------------------------------------- cavitation

def _barrel_case(n=24, ny=48, u=8.0):
    # a converging-diverging gap along the sliding direction: full Sommerfeld gives a
    # nearly antisymmetric pressure with a negative lobe
    a, b, h0, rf = 0.03, 0.025, 10e-6, 5.0
    y_n = np.arange(ny + 1) * b / ny
    y_f = (np.arange(ny) + 0.5) * b / ny
    hx = np.tile(h0 + (y_n - b / 2) ** 2 / (2 * rf), (n, 1))
    hy = np.tile(h0 + (y_f - b / 2) ** 2 / (2 * rf), (n + 1, 1))
    ht = np.zeros((n + 1, ny + 1))
    return hx, hy, ht, a / n, b / ny, 0.0056, u


def test_cavitation_complementarity_and_difference_from_sommerfeld():
    case = _barrel_case()
    p, it = solve_reynolds(*case, cavitation=True)
    assert it > 0
    assert p.min() >= 0.0
    coef = reynolds_coefficients(*case)
    r = lcp_residual(p, *coef)
    scale = np.abs(coef[4]).max()
    assert r[1:-1, 1:-1].min() > -1e-10 * scale           # outflow >= 0
    assert np.abs(p * r).max() < 1e-10 * scale * p.max()  # p r = 0
    full, _ = solve_reynolds(*case, cavitation=False)
    assert full.min() < -0.5 * full.max()                 # Sommerfeld's negative lobe
    w_full, w_cav = full.sum(), p.sum()
    assert abs(w_full) < 0.05 * w_cav                     # symmetric gap: ~no net load
    assert (p > 0).sum() < 0.7 * p[1:-1, 1:-1].size       # a real cavitated region
    # an independent method: projected SOR to a tight tolerance
    q, n_psor = solve_reynolds(*case, cavitation=True, method="psor", max_iter=100000, tol=1e-13)
    assert n_psor > 0
    np.testing.assert_allclose(q, p, atol=1e-8 * p.max())


def test_active_set_result_independent_of_warm_start():
    case = _barrel_case()
    p_cold, _ = solve_reynolds(*case)
    rng = np.random.default_rng(3)
    p_warm, _ = solve_reynolds(*case, p0=rng.uniform(-1, 1, p_cold.shape) * p_cold.max())
    np.testing.assert_allclose(p_warm, p_cold, rtol=0, atol=1e-10 * p_cold.max())


# --------------------------------------------------------------------------- skirt kernel

def test_half_grid_kernel_matches_full_domain_solve():
    # the kernel solves half a side with a symmetry line; solve the whole TS side here
    par = P.with_values({"lube.film_floor": 1e-15})
    e_t, e_b, etd, ebd, u = 0.6 * C, 0.2 * C, 0.01, -0.005, 6.0
    nc, ny = 16, 24
    res = skirt_film(par, e_t, e_b, etd, ebd, u, n_circ=nc, n_axial=ny, richardson=False)
    R = 0.5 * par.engine.bore
    half = 0.5 * math.radians(par.lube.arc_deg)
    ls, rf, yc = par.piston.skirt_length, par.friction.radius, par.lube.crown
    psi_n = np.linspace(-half, half, nc + 1)
    psi_f = 0.5 * (psi_n[1:] + psi_n[:-1])
    y_n = np.linspace(0, ls, ny + 1)
    y_f = 0.5 * (y_n[1:] + y_n[:-1])
    hx = film_thickness(psi_f[:, None], y_n[None, :], e_t, e_b, C, ls, rf, yc)
    hy = film_thickness(psi_n[:, None], y_f[None, :], e_t, e_b, C, ls, rf, yc)
    ht = -(etd + (ebd - etd) * y_n[None, :] / ls) * np.cos(psi_n[:, None])
    p, _ = solve_reynolds(hx, hy, ht, R * (psi_n[1] - psi_n[0]), y_n[1], par.friction.eta0, u)
    np.testing.assert_allclose(res.pressure[0], p, rtol=0, atol=1e-9 * p.max())
    wgt = np.outer(np.r_[0.5, np.ones(nc - 1), 0.5], np.r_[0.5, np.ones(ny - 1), 0.5]) * R * (psi_n[1] - psi_n[0]) * y_n[1]
    w_ts = (wgt * (p + res.asperity_pressure[0]) * np.cos(psi_n)[:, None]).sum()
    assert res.loads["W_TS"] == pytest.approx(w_ts, rel=1e-10)


def test_symmetry_zero_lateral_load():
    # centred skirt: the two sides are mirror images, with or without sliding
    for u in (0.0, 9.0):
        L = loads(P, 0.0, 0.0, 0.0, 0.0, u)
        assert L["F_lat"] == pytest.approx(0.0, abs=1e-9 * (L["W_TS"] + 1.0))
        assert L["M_pin"] == pytest.approx(0.0, abs=1e-11 * (L["W_TS"] + 1.0))
    still = loads(P, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert still["W_TS"] == 0.0 and still["W_ATS"] == 0.0 and still["F_fric"] == 0.0


def test_sign_conventions():
    # skirt displaced toward TS while sliding: the TS film carries more, the net
    # lateral film force pushes toward ATS (negative)
    L = loads(P, 0.5 * C, 0.5 * C, 0.0, 0.0, 8.0)
    assert L["W_TS"] > L["W_ATS"] > 0 and L["F_lat"] < 0
    # squeezing toward TS (no sliding): a negative force as well
    S = loads(P, 0.0, 0.0, 0.01, 0.01, 0.0)
    assert S["F_lat"] < 0 and S["W_TS"] > 0 and S["W_ATS"] == 0.0
    # toward ATS: positive; piston moving up (u > 0): friction down, power positive
    A = loads(P, -0.5 * C, -0.5 * C, 0.0, 0.0, 8.0)
    assert A["F_lat"] > 0
    assert L["F_fric"] < 0 and L["power"] > 0
    assert loads(P, 0.5 * C, 0.5 * C, 0.0, 0.0, -8.0)["F_fric"] > 0
    # tilted so that only the top TS edge touches (asperities, above the pin): the
    # lateral force there is negative, so is its moment
    top = loads(P, C + 16e-6, 0.0, 0.0, 0.0, 0.0)
    assert top["W_TS"] > 0 and top["M_pin"] - top["M_fric"] < 0


def test_vanishing_film_gives_only_asperity_load():
    # no oil (eta -> 0): everything the skirt feels is the Greenwood-Tripp pressure,
    # checked against scipy quadrature of p_a(h(psi, y)) over the TS side
    par = P.with_values({"friction.eta0": 1e-30})
    e_t, e_b = C + 0.5 * SIG, C - 1.0 * SIG
    L = loads(par, e_t, e_b, 0.02, -0.01, 8.0, n_circ=64, n_axial=128)
    assert L["Wa_TS"] == pytest.approx(L["W_TS"], rel=1e-12)
    k = asperity_pressure_coefficient(par.friction.roughness_group, par.friction.slope_ratio,
                                      reduced_modulus(par.contact.e_mod, par.lube.poisson))
    R, ls, rf, yc = 0.5 * par.engine.bore, par.piston.skirt_length, par.friction.radius, par.lube.crown
    half = 0.5 * math.radians(par.lube.arc_deg)

    # the asperity function is positive exactly below Lambda = 4: integrate it over the
    # y-interval where h < 4 sigma, found per psi; written here independently of the kernel's
    # table (the polynomial to the join, the scaled exact integral beyond)
    lam0 = LAMBDA_FIT_MAX
    lj = LAMBDA_FIT_JOIN
    e4, ej = gt_integral(2.5, 4.0), gt_integral(2.5, lj)
    fj = float(np.polyval(F52_FIT, lj))

    def y_limits(psi):
        cp = math.cos(psi)
        kk = (e_b - e_t) / ls
        qa, qb = 1 / (2 * rf), -kk * cp - yc / rf
        qc = C - e_t * cp + yc**2 / (2 * rf) - lam0 * SIG
        disc = qb * qb - 4 * qa * qc
        if disc <= 0:
            return 0.0, 0.0
        lo, hi = (-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)
        return min(max(lo, 0.0), ls), min(max(hi, 0.0), ls)

    def integrand(y, psi):
        lam = film_thickness(psi, y, e_t, e_b, C, ls, rf, yc) / SIG
        if lam <= lj:
            f = float(np.polyval(F52_FIT, lam))
        else:
            f = fj * (gt_integral(2.5, lam) - e4) / (ej - e4)
        return k * f * math.cos(psi) * R

    w_ex, _ = dblquad(integrand, -half, half, lambda psi: y_limits(psi)[0],
                      lambda psi: y_limits(psi)[1], epsrel=1e-9)
    assert w_ex > 10.0
    assert L["W_TS"] == pytest.approx(w_ex, rel=2e-3)
    assert L["F_lat"] == pytest.approx(-w_ex, rel=2e-3)
    # and at standstill the film carries nothing even with oil: again only asperities
    S = loads(P, e_t, e_b, 0.0, 0.0, 0.0)
    assert S["W_TS"] == pytest.approx(S["Wa_TS"], rel=1e-12)


def test_min_film_thickness_exact():
    rng = np.random.default_rng(5)
    ls, rf, yc = P.piston.skirt_length, P.friction.radius, P.lube.crown
    half = 0.5 * math.radians(P.lube.arc_deg)
    for _ in range(20):
        e_t, e_b = rng.uniform(-1.2 * C, 1.2 * C, 2)
        for pc in (0.0, math.pi):
            psi = np.linspace(pc - half, pc + half, 401)[:, None]
            y = np.linspace(0, ls, 2001)[None, :]
            brute = film_thickness(psi, y, e_t, e_b, C, ls, rf, yc).min()
            exact = min_film_thickness(pc, half, e_t, e_b, C, ls, rf, yc)
            assert exact <= brute + 1e-15
            assert exact == pytest.approx(brute, abs=1e-10)


def test_reduced_model_against_fine_solve():
    err = fv.reduced_model_error(P)
    for key, tol in fv.REDUCED_TOLERANCE.items():
        assert err[key] <= tol, (key, err[key], tol)
    assert err["richardson"] and err["grid"] == [8, 16]


def test_warm_start_does_not_change_kernel_result():
    Pk = sk.pack_film_params(P)
    work = sk.film_work(Pk)
    out = np.zeros(sk.N_OUT)
    states = fv.reduced_model_states(P, n=12)
    first = [sk.skirt_film_loads(*s, Pk, work, out).copy() for s in states]
    again = [sk.skirt_film_loads(*s, Pk, work, out).copy() for s in states[::-1]][::-1]
    keep = [i for i, name in enumerate(sk.OUT_NAMES) if not name.startswith("iter")]
    np.testing.assert_allclose(np.array(again)[:, keep], np.array(first)[:, keep], rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- parameters

def test_lube_parameters_and_contact_model():
    p = default_params()
    assert p.contact.model == "hertz"
    for key in ("lube.arc_deg", "lube.crown", "lube.poisson", "lube.n_circ", "lube.n_axial"):
        assert p.info[key].source
    assert p.info["lube.arc_deg"].estimate and p.info["lube.arc_deg"].unit == "deg"
    assert p.lube.crown == pytest.approx(0.5 * p.piston.skirt_length)
    assert load_params(overrides=["contact.model=reynolds"]).contact.model == "reynolds"
    with pytest.raises(ParameterError, match="contact.model = 'wet'"):
        load_params(overrides=["contact.model=wet"])
    with pytest.raises(ParameterError, match="lube.n_circ"):
        load_params(overrides=["lube.n_circ=7", "lube.richardson=0"])
    with pytest.raises(ParameterError, match="lube.crown"):
        load_params(overrides=["lube.crown=0.05"])


def test_squeeze_damping_derivatives_match_finite_differences():
    # the loads are linear in (e_t', e_b') for a fixed cavitated set: the analytic
    # derivatives must equal central differences with a step far below any set change
    Pk = sk.pack_film_params(P)
    work = sk.film_work(Pk)
    out = np.zeros(sk.N_OUT)
    pairs = ((sk.OUT_F_LAT, sk.OUT_DFLAT_DET), (sk.OUT_M_PIN, sk.OUT_DMPIN_DET),
             (sk.OUT_F_FRIC, sk.OUT_DFFRIC_DET))
    for s in fv.reduced_model_states(P, n=9):
        base = sk.skirt_film_loads(*s, Pk, work, out).copy()
        assert base[sk.OUT_DFLAT_DET] + base[sk.OUT_DFLAT_DEB] <= 0.0   # squeeze resists
        for d in range(2):
            sp, sm = list(s), list(s)
            sp[2 + d] += 1e-6
            sm[2 + d] -= 1e-6
            fd = (sk.skirt_film_loads(*sp, Pk, work, out).copy()
                  - sk.skirt_film_loads(*sm, Pk, work, out).copy()) / 2e-6
            for value, deriv in pairs:
                assert base[deriv + d] == pytest.approx(fd[value], rel=1e-6, abs=1e-9 * abs(base[sk.OUT_DFLAT_DET]))
    # switched off: the same loads, zero derivative channels
    Pn = sk.pack_film_params(P, derivatives=False)
    plain = sk.skirt_film_loads(*s, Pn, sk.film_work(Pn), np.zeros(sk.N_OUT))
    rest = [i for i in range(sk.N_OUT) if i not in sk.DAMPING_CHANNELS]
    np.testing.assert_allclose(plain[rest], base[rest], rtol=1e-12, atol=1e-12)
    assert not plain[list(sk.DAMPING_CHANNELS)].any()


def test_film_map_plot_returns_figure():
    import matplotlib
    matplotlib.use("Agg")
    from pistones.analysis.plots.film import plot_film_maps

    results = [skirt_film(P, 0.8 * C, 0.3 * C, 0.0, 0.0, 8.0), skirt_film(P, -0.5 * C, 0.9 * C, 0.0, 0.01, -5.0)]
    fig = plot_film_maps(results, labels=["a", "b"])
    assert len(fig.axes) >= 8
    with pytest.raises(ValueError, match="labels"):
        plot_film_maps(results, labels=["only one"])


def test_cli_runs_the_wet_direct_ode(tmp_path):
    """The direct ODE couples the film (summary.json gains its block).

    (The Exudyn backend couples it too: tests/analysis/backends/test_exudyn_film.py.)
    """
    import json

    from pistones.analysis.cli.main import main

    out = tmp_path / "ode"
    assert main(["simulate", "--backend", "ode", "--set", "contact.model=reynolds", "--set", "solver.rtol=1e-5",
                 "--set", "solver.atol=1e-9", "--cycles", "1", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["success"] and doc["params"]["contact"]["model"] == "reynolds"
    assert doc["film"]["min_film_thickness"] > 0.0 and doc["film"]["power_loss_mean"] > 0.0
