"""The film content formulation of the Winkler skirt (models/film/content.py; issue 21 item 3).

Checks, with the tolerances stated at each:

- the compiled rates equal an independent numpy implementation (bisection for the dry gap and
  the floor's inverse, fluxes by slicing) on random states;
- oil conservation: ``sum_k A_k dc_k/dt`` equals the kernel's edge inflow to rounding;
- the node algebra: continuous across the full/cavitated switch, ``p >= 0``, ``0 <= theta <= 1``,
  ``p = k (c - h_r)`` where full without asperity pressure and floor, ``p`` increasing in ``c``;
- the analytic Jacobian equals central differences of the rates;
- steady state of issue 21's Winkler slider, time-marched by BDF: the shooting reference within
  1 %, the same discrete answer as the quasi-static Newton solver (``winkler_solve``), second order
  under refinement;
- the rigid limit of the starved slider (``theta_in = 0.62``): the load approaches the same grid's
  rigid mass-conserving answer as ``1/k`` and the closed form monotonically;
- a squeeze event on a 2-D patch at the estimated stiffness runs through, with the oil balanced to
  1e-9 (also one that presses the rigid gap 12 um into the liner, onto the asperities), at
  ``k = 1e13`` follows the rigid mass-conserving solver's film load, and at the estimated stiffness
  equals the backward-Euler march of the independent elastic solver ``ehl.solve_elastic``
  (mass-conserving, deflection rate included) to first order in its step, while the quasi-static film
  (the rigid gap's rate only) carries a quarter less at the rigid gap's turning point.
"""
import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.integrate import solve_ivp

from helpers import backward_euler_patch_load, random_content_case

from pistones.analysis.validation.film import (STARVED, _slider_grid, starved_exact, starved_solve, winkler_content_solve,
                                               winkler_reference, winkler_slider_cases, winkler_solve)
from pistones.models import default_params
from pistones.models.film import content as C
from pistones.models.film import skirt as sk
from pistones.models.film.ehl import solve_elastic
from pistones.models.film.masscons import solve_mass_conserving

K_EST = 7.6e10
_P = sk.pack_film_params(default_params().with_values({"contact.model": "reynolds"}))
KASP = float(_P[sk.FP_KASP])
SIGMA = float(_P[sk.FP_SIGMA])
ETA = float(_P[sk.FP_ETA])
HF = float(_P[sk.FP_HF])


def _fields(shape):
    return [np.zeros(shape) for _ in range(4)] + [np.zeros(C.N_CONTENT_OUT)]


def _random_case(rng, nx, ny, sym, k, kasp=KASP, hf=HF):
    return random_content_case(rng, nx, ny, sym, k, kasp, SIGMA, hf)


CASES = [(sym, k, u) for sym in (False, True) for k in (K_EST, 3e11, 1e13) for u in (6.0, -4.0)]


@pytest.mark.parametrize("sym,k,u", CASES)
def test_rates_equal_the_numpy_reference_and_conserve_oil(sym, k, u):
    rng = np.random.default_rng(int(k) % 1000 + (7 if sym else 3) + (1 if u > 0 else 0))
    for _ in range(3):
        c, hrn, hrx, hry, tbc, dx, dy = _random_case(rng, 7, 10, sym, k)
        p, h, th, dc, out = _fields(hrn.shape)
        C.content_rates(c, hrn, hrx, hry, tbc, dx, dy, ETA, u, 1.0 / k, KASP, 1.0 / SIGMA, HF, sym, 1.0,
                        np.ones(hrn.shape[0]), np.zeros(hrn.shape[1]), p, h, th, dc, out)
        pr, hr, thr, dcr, qin = C.content_rates_reference(c, hrn, hrx, hry, tbc, dx, dy, ETA, u, k, KASP, SIGMA, HF,
                                                          sym)
        full = th >= 1.0
        assert 0 < full.sum() and (~full).sum() > 0            # both branches are exercised
        # bisection to 1e-13 of the gap against Newton: fields within 1e-9 of their scale
        assert np.max(np.abs(p - pr)) <= 1e-9 * np.max(p)
        assert np.max(np.abs(h - hr)) <= 1e-9 * np.max(h)
        assert np.max(np.abs(th - thr)) <= 1e-9
        assert np.max(np.abs(dc - dcr)) <= 1e-8 * np.max(np.abs(dc))
        # oil conservation to rounding: the nodes' rates sum to the edge inflow
        idx = C.unknown_index(hrn.shape, sym)
        a = C.node_areas(hrn.shape, dx, dy, sym)
        rates = dc[idx >= 0] * a
        assert abs(rates.sum() - out[C.CO_QIN]) <= 1e-13 * np.abs(rates).sum()
        assert abs(out[C.CO_QIN] - qin) <= 1e-8 * np.abs(rates).sum()
        assert out[C.CO_V] == pytest.approx(float((c[idx >= 0] * a).sum()), rel=1e-14)


@pytest.mark.parametrize("kasp,hf", [(0.0, 0.0), (KASP, 0.0), (KASP, HF), (0.0, HF)])
@pytest.mark.parametrize("hr", [-3e-6, 0.8e-6, 2e-6, 5e-6])
def test_node_algebra(kasp, hf, hr):
    k = K_EST
    comp, sig = 1.0 / k, 1.0 / SIGMA
    h0, c0 = C.dry_gap(hr, comp, kasp, sig, hf)
    if kasp == 0.0:
        assert h0 == hr
    # the dry wall: k (h_0 - h_r) = p_a(h_0)
    pa0 = kasp * sk.gt_f52_scalar(h0 * sig) if h0 * sig < 4.0 else 0.0
    assert k * (h0 - hr) == pytest.approx(pa0, rel=1e-10, abs=1e-6)
    if hf == 0.0 and h0 <= 0.0:
        return      # no floor, a closed dry gap: no content below it
    cs = np.concatenate([np.linspace(0.0, c0, 50)[1:], c0 * (1.0 + np.geomspace(1e-12, 3.0, 200))])
    st = np.array([C.node_state(c, hr, comp, kasp, sig, hf) for c in cs])
    p, h, th = st[:, 0], st[:, 1], st[:, 2]
    assert np.all(p >= 0.0)
    assert np.all((th >= 0.0) & (th <= 1.0))
    assert np.all(np.diff(p) >= 0.0) and np.all(np.diff(h) >= -1e-20)
    # continuity at the switch: just above c_0 the pressure and gap tend to the cavitated side's
    lo = C.node_state(c0 * (1.0 - 1e-12), hr, comp, kasp, sig, hf)
    up = C.node_state(c0 * (1.0 + 1e-12), hr, comp, kasp, sig, hf)
    # (the jump is bounded by the full branch's slopes over the 2e-12 c_0 step: no jump)
    assert lo[0] == 0.0 and up[0] <= 2.0 * up[4] * 2e-12 * c0 + 1e-9
    assert abs(up[1] - lo[1]) <= 2.0 * up[5] * 2e-12 * c0 + 1e-20
    assert abs(up[2] - lo[2]) <= 1e-11
    full = th >= 1.0
    if kasp == 0.0 and hf == 0.0:
        np.testing.assert_allclose(p[full], k * (cs[full] - hr), rtol=1e-12, atol=1e-6)
    # generally: k delta = p + p_a, and the full film's floored gap is the content
    pa = np.array([kasp * sk.gt_f52_scalar(x * sig) if x * sig < 4.0 else 0.0 for x in h])
    np.testing.assert_allclose(k * (h - hr), p + pa, rtol=1e-9, atol=1e-3)
    heff = np.array([sk._floored(x, hf) for x in h])
    np.testing.assert_allclose(heff[full], cs[full], rtol=1e-12)
    np.testing.assert_allclose((th * heff)[~full], cs[~full], rtol=1e-12)


@pytest.mark.parametrize("sym,k,u", CASES[::2])
def test_jacobian_equals_differences(sym, k, u):
    rng = np.random.default_rng(11)
    c, hrn, hrx, hry, tbc, dx, dy = _random_case(rng, 6, 8, sym, k)
    args = (hrn, hrx, hry, tbc, dx, dy, ETA, u, 1.0 / k, KASP, 1.0 / SIGMA, HF, sym, 1.0)
    jac = np.zeros((5,) + hrn.shape)
    C.content_jacobian(c, *args, jac, np.zeros((6,) + hrn.shape))
    J = C.jacobian_matrix(jac, sym).toarray()
    idx = C.unknown_index(hrn.shape, sym)
    ii, jj = np.nonzero(idx >= 0)
    p, h, th, dc, out = _fields(hrn.shape)
    w1, w2 = np.ones(hrn.shape[0]), np.zeros(hrn.shape[1])
    jfd = np.zeros_like(J)
    for q in range(J.shape[0]):
        e = 1e-7 * c[ii[q], jj[q]]
        r = []
        for s in (1.0, -1.0):
            cc = c.copy()
            cc[ii[q], jj[q]] += s * e
            C.content_rates(cc, *args, w1, w2, p, h, th, dc, out)
            r.append(dc[idx >= 0].copy())
        jfd[:, q] = (r[0] - r[1]) / (2.0 * e)
    # central differences (no node crosses its switch at these steps): 1e-6 of the largest entry
    assert np.max(np.abs(J - jfd)) <= 1e-6 * np.max(np.abs(J))
    g, lam = C.stiffness_bound(jac, sym)
    assert lam <= g * (1.0 + 1e-12)


# --------------------------------------------------------------------------- the sliders, time-marched

def _march_slider(n, k, theta_in=1.0, t_end=0.05):
    """Issue 21's slider (10 mm, 10 -> 5 um, U = 10 m/s, eta = 0.01, no side leakage) on a Winkler layer
    from a film at rest to ``t_end`` by BDF with the analytic Jacobian (the validation's opt-in path)."""
    w, rate = winkler_content_solve(n, k, theta_in=theta_in, t_end=t_end)
    # steady: the content changes by less than 1e-6 of the inlet gap over the transit time 2 L / U
    assert rate * 2.0 * STARVED["length"] / STARVED["u"] <= 1e-6 * STARVED["h_in"]
    return w


@pytest.mark.parametrize("k", [1e12, 3e11])
def test_winkler_slider_steady_state(k):
    ref = winkler_reference(k)[0]
    ns = (100, 200, 400)
    loads = [_march_slider(n, k) for n in ns]
    errs = [abs(w / ref - 1.0) for w in loads]
    order = float(np.polyfit(np.log(1.0 / np.asarray(ns)), np.log(errs), 1)[0])
    print(f"k = {k:.0e}: loads {loads}, reference {ref:.6f}, rel errors {errs}, order {order:.2f}")
    # the 1 % at 400 intervals (measured 2.4e-5 and 6.9e-5), second order (observed 1.93 and 1.72, the
    # softer layer's successive error ratios 3.1 and 3.5 rising toward 4, as winkler_solve's)
    assert errs[-1] <= 0.01
    assert 1.6 <= order <= 2.2
    # the steady state is the quasi-static Newton solver's discrete solution (same fluxes, same faces)
    assert loads[-1] == pytest.approx(winkler_solve(ns[-1], k), rel=1e-6)


def test_validation_opt_in_content_rows():
    """``winkler_slider_cases(solver="content")``: the same rows as the default's, from the content film."""
    rows = winkler_slider_cases(solver="content")
    base = winkler_slider_cases()
    for r, b in zip(rows, base):
        assert r["k"] == b["k"] and r["exact_load_per_width"] == b["exact_load_per_width"]
        assert r["load_rel_error"] <= 0.01
        assert r["load_per_width"] == pytest.approx(b["load_per_width"], rel=1e-6)
        print(f"k = {r['k']:.0e}: content {r['load_per_width']:.4f} N/m (error {r['load_rel_error']:.2e}, order "
              f"{r['convergence']['order']:.2f}), newton {b['load_per_width']:.4f}")
    with pytest.raises(ValueError, match="solver"):
        winkler_slider_cases(solver="psor")


def test_starved_slider_rigid_limit():
    n = 100
    w_ex = starved_exact(0.62)[0]
    w_mc = starved_solve(n, 0.62)[0]
    ks = (3e11, 1e12, 1e13, 1e14, 1e15)
    loads = [_march_slider(n, k, theta_in=0.62) for k in ks]
    d_mc = [abs(w / w_mc - 1.0) for w in loads]
    d_ex = [abs(w / w_ex - 1.0) for w in loads]
    print(f"starved slider theta_in 0.62, {n} intervals: loads {loads} at k {ks}; rigid mass-conserving {w_mc:.3f}, "
          f"closed form {w_ex:.3f}; off the rigid {d_mc}, off the closed form {d_ex}")
    # each steady state is the discrete solution of the steady elastic mass-conserving problem, solved
    # independently by ehl.solve_elastic (Newton on its partition; measured agreement 4e-10)
    dy, _, hn, hx, hy = _slider_grid(n)
    tbc = np.ones_like(hn)
    tbc[:, 0] = 0.62
    for k, w in zip(ks[:3], loads[:3]):
        p, _, _, it = solve_elastic(hn, hx, hy, 1.0, dy, STARVED["eta"], STARVED["u"], stiffness=k,
                                    cavitation="mass-conserving", theta_bc=tbc)
        assert it > 0
        assert w == pytest.approx(float(p[1].sum() * dy), rel=1e-7)
    # monotonically toward the rigid discrete answer and the closed form
    assert all(a > b for a, b in zip(d_mc, d_mc[1:]))
    assert all(a > b for a, b in zip(d_ex, d_ex[1:]))
    # first order in 1/k from 1e13 on: each decade cuts the gap to the rigid answer by 5x or more (measured 5.4, 9.2)
    assert d_mc[3] <= d_mc[2] / 5.0 and d_mc[4] <= d_mc[3] / 5.0
    assert d_mc[4] <= 0.015
    # and to the closed form within the grid's own error (4.0 % at 100 intervals) + 1.5 %
    assert d_ex[4] <= abs(w_mc / w_ex - 1.0) + 0.015


# --------------------------------------------------------------------------- a squeeze event on a 2-D patch

LX = LY = 8e-3
NP = 24
R_PATCH = 0.5
U_PATCH = 0.5


def _patch_gap(h_mean, h_amp, period, n=NP):
    def gap(x, y, t):
        return h_mean + h_amp * math.cos(2.0 * math.pi * t / period) + ((x - 0.5 * LX) ** 2 + (y - 0.5 * LY) ** 2) / (
            2.0 * R_PATCH)
    dx, dy = LX / n, LY / n
    xs, ys = np.arange(n + 1) * dx, np.arange(n + 1) * dy
    xf, yf = xs[:-1] + 0.5 * dx, ys[:-1] + 0.5 * dy

    def films(t):
        return gap(xs[:, None], ys[None, :], t), gap(xf[:, None], ys[None, :], t), gap(xs[:, None], yf[None, :], t)
    return films, dx, dy


def _march_patch(k, films, dx, dy, t_end, n_out=81, kasp=KASP, hf=HF):
    """The content film on the patch (flooded edges) through ``[0, t_end]`` by BDF, the edge inflow
    integrated as one more state (its Jacobian row the areas times the rates' rows)."""
    shape = films(0.0)[0].shape
    mask = C.unknown_index(shape, False) >= 0
    area = C.node_areas(shape, dx, dy, False)
    tbc = np.ones(shape)
    p, h, th, dc, out = _fields(shape)
    w1, w2 = np.ones(shape[0]), np.zeros(shape[1])
    cf = np.zeros(shape)
    jac = np.zeros((5,) + shape)
    work = np.zeros((6,) + shape)
    par = (tbc, dx, dy, ETA, U_PATCH, 1.0 / k, kasp, 1.0 / SIGMA, hf, False, 1.0)

    def f(t, z):
        cf[mask] = z[:-1]
        C.content_rates(cf, *films(t), *par, w1, w2, p, h, th, dc, out)
        return np.append(dc[mask], out[C.CO_QIN])

    def jfun(t, z):
        cf[mask] = z[:-1]
        C.content_jacobian(cf, *films(t), *par, jac, work)
        m = C.jacobian_matrix(jac, False)
        return sp.bmat([[m, None], [sp.csr_matrix(area[None, :] @ m), sp.csr_matrix((1, 1))]], format="csc")

    c0 = np.vectorize(lambda x: C.dry_gap(x, 1.0 / k, kasp, 1.0 / SIGMA, hf)[1])(films(0.0)[0])[mask]
    ts = np.linspace(0.0, t_end, n_out)
    r = solve_ivp(f, (0.0, t_end), np.append(c0, 0.0), method="BDF", jac=jfun, rtol=1e-7,
                  atol=np.append(np.full(c0.size, 1e-12), 1e-20), t_eval=ts)
    assert r.status == 0, r.message
    rows = []
    for q in range(r.t.size):
        f(r.t[q], r.y[:, q])
        rows.append((out[C.CO_W], out[C.CO_WA], out[C.CO_V], out[C.CO_HMIN], r.y[-1, q], float(np.min(films(r.t[q])[0]))))
    return r.t, np.array(rows)


#: (h_mean, h_amp, period): the rigid gap's minimum approaching to 1.5 um (below the asperity onset 4 sigma =
#: 2.16 um) and back in 40 ms; and pressed 12 um into the liner and back in 0.4 s (slowly enough that the
#: squeeze film thins onto the asperities: the soft wall spreads it, in 4 ms it stays 6.6 um thick)
EVENTS = {"gentle": (8.5e-6, 7e-6, 0.04), "overlap": (2e-6, 14e-6, 0.4)}


@pytest.mark.parametrize("event", sorted(EVENTS))
def test_squeeze_event_at_the_estimated_stiffness(event):
    films, dx, dy = _patch_gap(*EVENTS[event])
    t, rows = _march_patch(K_EST, films, dx, dy, EVENTS[event][2])
    w, wa, vol, hmin, qin, hrig = rows.T
    assert np.all(np.isfinite(rows))
    assert hrig.min() < 4.0 * SIGMA
    # the oil: content change = inflow through the edges, to 1e-9 of the oil
    bal = np.abs(vol - vol[0] - qin) / vol[0]
    print(f"{event}: peak film load {w.max():.4g} N, asperity {wa.max():.4g} N, thinnest film {hmin.min() * 1e6:.3f} um "
          f"(rigid {hrig.min() * 1e6:.2f} um), oil balance {bal.max():.2e}")
    assert bal.max() <= 1e-9
    assert w.max() > 0.0
    if event == "overlap":
        # the rigid gap closes: the wall is held off the liner by film and asperities (film 1.16 um, 2.1 sigma)
        assert hrig.min() < 0.0 and 0.0 < hmin.min() < 4.0 * SIGMA and wa.max() > 0.0


def test_squeeze_event_stiff_wall_follows_the_rigid_mass_conserving_film():
    h_mean, h_amp, period = EVENTS["gentle"]
    films, dx, dy = _patch_gap(h_mean, h_amp, period)
    t, rows = _march_patch(1e13, films, dx, dy, period)
    w = rows[:, 0]
    # the rigid mass-conserving film (backward Euler, 1,600 steps) for the same motion
    nsteps = 1600
    dt = period / nsteps
    hn, hx, hy = films(0.0)
    tho = hn.copy()
    p = np.zeros(hn.shape)
    th = np.ones(hn.shape)
    wx = np.ones(NP + 1)
    wx[0] = wx[-1] = 0.5
    tm, wm = [0.0], [0.0]
    for s in range(1, nsteps + 1):
        hn, hx, hy = films(s * dt)
        p, th, it = solve_mass_conserving(hx, hy, hn, dx, dy, ETA, U_PATCH, theta_bc=1.0, dt=dt, theta_h_old=tho,
                                          p0=p, theta0=th)
        assert it > 0
        tho = th * hn
        tm.append(s * dt)
        wm.append(float((wx[:, None] * wx[None, :] * p).sum() * dx * dy))
    wm = np.interp(t, tm, wm)
    d = np.max(np.abs(w - wm)) / np.max(wm)
    print(f"k = 1e13 against the rigid mass-conserving film: peak {w.max():.4g} / {np.max(wm):.4g} N, largest "
          f"difference {d:.3%} of the peak")
    # measured 2.8 % (at the thinnest film, t = T/2; 0.3 % at k = 1e14: the wall's 1/k)
    assert d <= 0.04


def test_squeeze_event_at_the_estimated_stiffness_equals_an_implicit_elastic_solver():
    """The dynamics at the estimated stiffness against :func:`.ehl.solve_elastic`'s mass-conserving mode, an
    independent solver of the same physics (dense Newton on its own residual with the deformed ``theta h`` in
    its backward-Euler time term: the deflection's rate included), without asperities and floor (it has
    neither), on a 12 x 12 patch; and what the quasi-static film of 11.3.1 (the rigid gap's rate in the
    squeeze term, Swift-Stieber) makes of the same event."""
    n = 12
    h_mean, h_amp, period = EVENTS["gentle"]
    films, dx, dy = _patch_gap(h_mean, h_amp, period, n)
    t, rows = _march_patch(K_EST, films, dx, dy, period, kasp=0.0, hf=0.0)
    w = rows[:, 0]
    wx = np.ones(n + 1)
    wx[0] = wx[-1] = 0.5
    diffs = []
    for nsteps in (200, 400, 800):
        tm, wm = backward_euler_patch_load(films, period, nsteps, dx, dy, ETA, U_PATCH, stiffness=K_EST)
        diffs.append(float(np.max(np.abs(np.interp(t, tm, wm) - w)) / np.max(w)))
    # quasi-static elasticity: Swift-Stieber with the rigid gap's rate
    wq = []
    p = None
    for tt in t:
        hn, hx, hy = films(tt)
        ht = np.full(hn.shape, -h_amp * 2.0 * math.pi / period * math.sin(2.0 * math.pi * tt / period))
        p, _, _, it = solve_elastic(hn, hx, hy, dx, dy, ETA, U_PATCH, stiffness=K_EST, ht=ht, p0=p)
        assert it > 0
        wq.append(float((wx[:, None] * wx[None, :] * p).sum() * dx * dy))
    wq = np.array(wq)
    mid = int(np.argmin(np.abs(t - 0.5 * period)))
    print(f"k = 7.6e10, 12 x 12: backward Euler (200, 400, 800 steps) off the content film by {diffs} of the peak "
          f"{np.max(w):.4g} N; at the thinnest rigid gap the content film carries {w[mid]:.4g} N, the quasi-static "
          f"one {wq[mid]:.4g} N")
    # backward Euler's first order: each halving of dt halves the difference (measured 1.00 %, 0.51 %, 0.26 %)
    assert diffs[1] <= 0.6 * diffs[0] and diffs[2] <= 0.6 * diffs[1]
    assert diffs[2] <= 0.005
    # the deflection's rate matters: at the rigid gap's turning point (its rate zero) the relaxing wall still
    # squeezes (measured 2.47 N against the quasi-static 1.87 N)
    assert w[mid] > 1.2 * wq[mid]


@pytest.mark.parametrize("calls", ["0", "-3"])
def test_stiffness_script_refuses_bad_calls_with_exit_2(calls):
    # scripts/content_film_stiffness.py: --calls < 1 divided by zero (or timed nothing) after the setup
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "scripts" / "content_film_stiffness.py"
    r = subprocess.run([sys.executable, str(script), "--calls", calls], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "--calls" in r.stderr
    assert r.stdout == ""
