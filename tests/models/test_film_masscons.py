"""Mass-conserving cavitation (Elrod-Adams / JFO complementarity) and the elastic (Winkler) film.

Against the closed form of the starved plane slider (docs/lubrication.md s.11), an
independent Elrod-Adams Gauss-Seidel solve, the flooded Swift-Stieber solver where the two
models must coincide, the discrete mass balance of a time step, and, for the elastic film, a
shooting solution of the 1-D Reynolds ODE on the Winkler layer.
"""
import math

import re

import numpy as np
import pytest

from pistones.analysis.validation.film import (STARVED, starved_exact, starved_solve, winkler_reference,
                                               winkler_solve)
from pistones.models.film.ehl import solve_elastic
from pistones.models.film.masscons import solve_elrod_gs, solve_mass_conserving
from pistones.models.film.reynolds import solve_reynolds


def line_grid(n, h):
    L = STARVED["length"]
    dy = L / n
    y = np.arange(n + 1) * dy
    yf = (np.arange(n) + 0.5) * dy
    return dy, np.tile(h(y), (3, 1)), np.zeros((2, n + 1)), np.tile(h(yf), (3, 1))


def wedge(y):
    s = STARVED
    return s["h_in"] + (s["h_out"] - s["h_in"]) * y / s["length"]


@pytest.mark.parametrize("theta_in", [1.0, 0.62, 0.55])
def test_starved_slider_against_closed_form(theta_in):
    w_ex, xm_ex = starved_exact(theta_in)
    w, xm = starved_solve(1600, theta_in)
    assert w == pytest.approx(w_ex, rel=0.01)
    assert abs(xm - xm_ex) <= 0.01 * STARVED["length"]
    if theta_in == 1.0:
        assert xm == 0.0 and w == pytest.approx(w_ex, rel=1e-5)
    else:
        # the free boundary makes the scheme first order: the error halves with the spacing
        e1 = abs(starved_solve(200, theta_in)[0] / w_ex - 1)
        e2 = abs(starved_solve(400, theta_in)[0] / w_ex - 1)
        assert 1.8 < e1 / e2 < 2.2


def test_starved_closed_form_hand_values():
    # theta_in h_in = 6.2 um = 2 h_m h_out / (h_m + h_out) -> h_m = 6.2 * 5 / (10 - 6.2) um,
    # x_m = L (h_in - h_m) / (h_in - h_out)
    hm = 6.2e-6 * 5e-6 / (10e-6 - 6.2e-6)
    assert starved_exact(0.62)[1] == pytest.approx(0.01 * (10e-6 - hm) / 5e-6, rel=1e-12)
    # flooded: the textbook slider, K = 1
    w1 = 6 * 0.01 * 10 * 0.01**2 / (5e-6**2) * (math.log(2) - 2 / 3)
    assert starved_exact(1.0) == (pytest.approx(w1, rel=1e-12), 0.0)
    # starving lowers the load
    assert starved_exact(0.55)[0] < starved_exact(0.62)[0] < starved_exact(1.0)[0]


def test_mass_conserving_against_elrod_gauss_seidel():
    n = 80
    dy, hn, hx, hy = line_grid(n, wedge)
    tbc = np.ones_like(hn)
    tbc[:, 0] = 0.62
    p, th, it = solve_mass_conserving(hx, hy, hn, 1.0, dy, STARVED["eta"], STARVED["u"], theta_bc=tbc)
    assert it > 0
    pg, tg, itg = solve_elrod_gs(hy[1], hn[1], dy, STARVED["eta"], STARVED["u"], theta_in=0.62, tol=1e-14)
    assert itg > 0
    np.testing.assert_allclose(p[1], pg, atol=1e-8 * p.max())
    np.testing.assert_allclose(th[1], tg, atol=1e-8)
    # complementarity
    assert p.min() >= 0 and th.max() <= 1.0
    assert np.all(p[1] * (1 - th[1]) == 0)
    assert th[1, 1:-1].min() < 1.0         # there is a cavitated (starved) inlet zone


def test_flooded_converging_film_equals_swift_stieber_2d():
    # a converging 2-D gap with side leakage never cavitates: both models give the same discrete
    # solution (the same K and f)
    nx, ny, a, b = 8, 16, 0.02, 0.01
    x = np.linspace(0, a, nx + 1)
    y = np.linspace(0, b, ny + 1)
    h = lambda X, Y: 8e-6 - 3e-6 * Y / b + 1e-6 * ((X - a / 2) / a) ** 2
    hn = h(x[:, None], y[None, :])
    hx = h(0.5 * (x[1:] + x[:-1])[:, None], y[None, :])
    hy = h(x[:, None], 0.5 * (y[1:] + y[:-1])[None, :])
    p_ss, _ = solve_reynolds(hx, hy, np.zeros_like(hn), a / nx, b / ny, 0.01, 5.0)
    p_mc, th, _ = solve_mass_conserving(hx, hy, hn, a / nx, b / ny, 0.01, 5.0)
    assert p_ss.max() > 1e5
    np.testing.assert_allclose(p_mc, p_ss, rtol=0, atol=1e-11 * p_ss.max())
    assert np.all(th == 1.0)
    # the symmetric half (east edge a symmetry line) gives the same field on that half
    m = nx // 2
    p_h, _, _ = solve_mass_conserving(hx[:m], hy[:m + 1], hn[:m + 1], a / nx, b / ny, 0.01, 5.0, sym=True)
    np.testing.assert_allclose(p_h, p_mc[:m + 1], rtol=0, atol=1e-10 * p_ss.max())


def test_time_step_conserves_oil_exactly():
    # one backward-Euler step of a separating, sliding, starved film: the oil in the control
    # volumes changes by dt times (inflow - outflow) through the two ends
    n = 60
    eta, u, dt = 0.01, 10.0, 2e-5
    L = STARVED["length"]
    dy, hn0, hx, hy0 = line_grid(n, wedge)
    tbc = np.ones_like(hn0)
    tbc[:, 0] = 0.7
    p0, th0, _ = solve_mass_conserving(hx, hy0, hn0, 1.0, dy, eta, u, theta_bc=tbc)
    grow = 1.5e-6          # the gap opens by this much over the step (squeeze away)
    dy, hn1, hx, hy1 = line_grid(n, lambda y: wedge(y) + grow * y / L)
    p1, th1, it = solve_mass_conserving(hx, hy1, hn1, 1.0, dy, eta, u, theta_bc=tbc, dt=dt, theta_h_old=th0 * hn0,
                                        p0=p0, theta0=th0)
    assert it > 0 and (th1[1, 1:-1] < 1).sum() > (th0[1, 1:-1] < 1).sum()
    v0 = (th0[1, 1:-1] * hn0[1, 1:-1]).sum() * dy
    v1 = (th1[1, 1:-1] * hn1[1, 1:-1]).sum() * dy
    line_p, line_t, h_f = p1[1], th1[1], hy1[1]

    def flux(jf, up):     # flow per width through face jf (between nodes jf, jf + 1), along +y
        return u / 2 * line_t[up] * h_f[jf] - h_f[jf] ** 3 / (12 * eta) * (line_p[jf + 1] - line_p[jf]) / dy

    q_in, q_out = flux(0, 0), flux(n - 1, n - 1)
    assert (v1 - v0) == pytest.approx(dt * (q_in - q_out), rel=1e-10, abs=1e-22)


@pytest.mark.parametrize("k", [1e12, 3e11])
def test_winkler_slider_against_shooting(k):
    w_ref, h_star = winkler_reference(k)
    assert STARVED["h_out"] < h_star < STARVED["h_in"]
    w = winkler_solve(400, k)
    assert w == pytest.approx(w_ref, rel=1e-3)
    # second order in the spacing
    e1 = abs(winkler_solve(100, k) / w_ref - 1)
    e2 = abs(winkler_solve(200, k) / w_ref - 1)
    assert 3.0 < e1 / e2 < 5.0
    # the elastic skirt carries less than the rigid one at the same rigid gap
    assert w < starved_exact(1.0)[0]


@pytest.mark.parametrize("k", [1e11, 7.6e10])
def test_winkler_shooting_refuses_a_layer_it_cannot_shoot(k):
    """On soft layers the shot that zeroes the end pressure closes the gap on the way (the solver fails): the
    reference says so instead of returning the failure's edge (346 N/m at 7.6e10 against the discrete 1,880)."""
    with pytest.raises(ValueError, match=re.escape(f"no root at k = {k:g}")):
        winkler_reference(k)
    assert winkler_solve(64, k) > 0.0            # the discrete solver still answers there


@pytest.mark.parametrize("cavitation", ["swift-stieber", "mass-conserving"])
def test_elastic_solver_rigid_limit_and_models(cavitation):
    n = 100
    dy, hn, hx, hy = line_grid(n, wedge)
    p_r, _ = solve_reynolds(hx, hy, np.zeros_like(hn), 1.0, dy, 0.01, 10.0)
    p, th, h, it = solve_elastic(hn, hx, hy, 1.0, dy, 0.01, 10.0, stiffness=math.inf, cavitation=cavitation)
    assert it > 0
    np.testing.assert_allclose(p, p_r, rtol=0, atol=1e-9 * p_r.max())
    # a compliance matrix equal to the Winkler law gives the Winkler answer
    k = 1e12
    comp = np.eye(hn.size) / k
    pw, _, hw, _ = solve_elastic(hn, hx, hy, 1.0, dy, 0.01, 10.0, stiffness=k, cavitation=cavitation)
    pc, _, hc, _ = solve_elastic(hn, hx, hy, 1.0, dy, 0.01, 10.0, compliance=comp, cavitation=cavitation)
    np.testing.assert_allclose(pc, pw, rtol=0, atol=1e-9 * pw.max())
    np.testing.assert_allclose(hw, hn + pw / k, rtol=1e-12)
    with pytest.raises(ValueError, match="does not match"):
        solve_elastic(hn, hx, hy, 1.0, dy, 0.01, 10.0, compliance=np.eye(5))


def test_elastic_starved_equals_rigid_mass_conserving_when_stiff():
    n = 200
    dy, hn, hx, hy = line_grid(n, wedge)
    tbc = np.ones_like(hn)
    tbc[:, 0] = 0.62
    p, th, _, it = solve_elastic(hn, hx, hy, 1.0, dy, 0.01, 10.0, cavitation="mass-conserving", theta_bc=tbc)
    p2, th2, _ = solve_mass_conserving(hx, hy, hn, 1.0, dy, 0.01, 10.0, theta_bc=tbc)
    assert it > 0
    np.testing.assert_allclose(p, p2, rtol=0, atol=1e-10 * p2.max())
    np.testing.assert_allclose(th, th2, rtol=0, atol=1e-10)
