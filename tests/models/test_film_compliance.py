"""The compliance matrix in the dynamic (content) film (models/film/content.py ``matrix_fields``,
models/film/profile.py ``compliance_half_grid``; issue 21 item 3; docs/lubrication.md s.11.3.5).

Checks, with the tolerances stated at each:

- a diagonal matrix ``I / k`` gives the Winkler nodes' fields (:func:`.content.node_state`) and rates to rounding,
  with asperities and floor;
- a coupled matrix without asperities and floor is a linear complementarity problem: its pressures equal scipy's
  NNLS of the same problem (an independent active-set solver) to 1e-12; with asperities and floor the wall law
  ``h = h_r + C (p + p_a(h))`` holds to rounding and every node is full with ``p >= 0`` or cavitated with its
  content inside its gap; a warm start from another state's solution gives the same fields;
- the half grid's fold equals the whole side's solve for a mirror-symmetric state;
- a squeeze event on a 2-D patch with a coupled wall equals :func:`.ehl.solve_elastic`'s backward-Euler march
  with the same compliance (mass-conserving, the deflection's rate in its time term) to first order in its step;
- the folding refuses a matrix that is not mirror-symmetric, one line naming it.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import nnls

from helpers import backward_euler_patch_load, random_content_case

from pistones.models import default_params
from pistones.models.film import content as C
from pistones.models.film import skirt as sk
from pistones.models.film.profile import compliance_half_grid, spread_compliance
from pistones.models.params import ParameterError

_P = sk.pack_film_params(default_params().with_values({"contact.model": "reynolds"}))
KASP, SIGMA, ETA, HF = (float(_P[i]) for i in (sk.FP_KASP, sk.FP_SIGMA, sk.FP_ETA, sk.FP_HF))
K_EST = 7.6e10


def _random_case(rng, nx, ny, sym, k, kasp=KASP, hf=HF):
    return random_content_case(rng, nx, ny, sym, k, kasp, SIGMA, hf)


def _coupled(shape, dx, dy, k, share=0.6, length=1.5e-3):
    """A coupled, positive definite wall on a patch: the Winkler diagonal with ``share`` of it spread by a
    Gaussian of width ``length`` (rows not normalised: symmetric)."""
    n = shape[0] * shape[1]
    i, j = np.divmod(np.arange(n), shape[1])
    d2 = ((i[:, None] - i[None, :]) * dx) ** 2 + ((j[:, None] - j[None, :]) * dy) ** 2
    return ((1.0 - share) * np.eye(n) + share * np.exp(-d2 / (2.0 * length**2))) / k


def _fields(shape):
    return [np.zeros(shape) for _ in range(4)] + [np.zeros(C.N_CONTENT_OUT)]


def _pa(kasp, h):
    return np.array([kasp * sk.gt_f52_scalar(x / SIGMA) if x / SIGMA < 4.0 else 0.0 for x in h.ravel()])


@pytest.mark.parametrize("sym", [False, True])
@pytest.mark.parametrize("k", [K_EST, 1e13])
def test_diagonal_matrix_is_the_winkler_wall(sym, k):
    rng = np.random.default_rng(5 + int(sym))
    for _ in range(3):
        c, hrn, hrx, hry, tbc, dx, dy = _random_case(rng, 6, 9, sym, k)
        colw, arm = np.linspace(0.5, 1.0, hrn.shape[0]), np.linspace(0.02, -0.02, hrn.shape[1])
        p, h, th, dc, out = _fields(hrn.shape)
        C.content_rates(c, hrn, hrx, hry, tbc, dx, dy, ETA, 6.0, 1.0 / k, KASP, 1.0 / SIGMA, HF, sym, 1.0, colw, arm,
                        p, h, th, dc, out)
        pm, hm, thm, dcm, outm = _fields(hrn.shape)
        wk, iwk, prev = C.matrix_scratch(hrn.size)
        passes = C.content_rates_matrix(c, hrn, hrx, hry, tbc, dx, dy, ETA, 6.0, np.eye(hrn.size) * k, KASP,
                                        1.0 / SIGMA, HF, sym, 1.0, colw, arm, pm, hm, thm, dcm, outm, wk, iwk, prev)
        assert passes > 0
        assert 0 < (th >= 1.0).sum() < th.size
        # the same algebra by another route (a Newton on the node's dry gap against an LU step): rounding
        np.testing.assert_allclose(pm, p, rtol=0, atol=1e-12 * p.max())
        np.testing.assert_allclose(hm, h, rtol=1e-12)
        np.testing.assert_allclose(thm, th, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dcm, dc, rtol=0, atol=1e-12 * np.abs(dc).max())
        np.testing.assert_allclose(outm, out, rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize("sym", [False, True])
@pytest.mark.parametrize("kasp,hf", [(0.0, 0.0), (KASP, HF)])
def test_coupled_wall_solves_its_complementarity_problem(sym, kasp, hf):
    rng = np.random.default_rng(17 + int(sym) + (2 if kasp else 0))
    for trial in range(4):
        c, hrn, hrx, hry, tbc, dx, dy = _random_case(rng, 6, 9, sym, K_EST, kasp=kasp, hf=hf)
        Cm = _coupled(hrn.shape, dx, dy, K_EST)
        G = np.linalg.inv(Cm)
        wk, iwk, prev = C.matrix_scratch(hrn.size)
        p, h, th, _, _ = _fields(hrn.shape)
        th[:] = tbc
        assert C.matrix_fields(c, hrn, G, kasp, 1.0 / SIGMA, hf, sym, p, h, th, wk, iwk, prev) > 0
        unk = (C.unknown_index(hrn.shape, sym) >= 0).ravel()
        pv, hv, cv = p.ravel(), h.ravel(), c.ravel()
        full = unk & (th.ravel() >= 1.0)
        assert 0 < full.sum() < unk.sum()
        # the wall law over every node, to rounding of the gaps
        resid = hv - hrn.ravel() - Cm @ (pv + _pa(kasp, h))
        assert np.abs(resid).max() <= 1e-12 * np.abs(hv).max()
        heff = np.array([sk._floored(x, hf) for x in hv])
        assert np.all(pv >= 0.0) and np.all(pv[~full] == 0.0)
        np.testing.assert_allclose(heff[full], cv[full], rtol=1e-13)
        assert np.all(cv[unk & ~full] <= heff[unk & ~full] * (1.0 + 1e-13))
        np.testing.assert_allclose(th.ravel()[unk & ~full], (cv / heff)[unk & ~full], rtol=1e-13)
        if kasp == 0.0 and hf == 0.0:
            # LCP(C_uu, h_r - c) = min 1/2 p'Mp + q'p, p >= 0 = NNLS with M = L L'
            M = Cm[np.ix_(unk, unk)]
            q = hrn.ravel()[unk] - cv[unk]
            L = np.linalg.cholesky(M)
            x, _ = nnls(L.T, -np.linalg.solve(L, q))
            assert np.abs(x - pv[unk]).max() <= 1e-12 * x.max()
        # a warm start from another state's solution: the same answer (Newton to 1e-14 of the largest gap)
        c2 = _random_case(rng, 6, 9, sym, K_EST, kasp=kasp, hf=hf)[0]
        p2, h2, th2, _, _ = _fields(hrn.shape)
        wk2, iwk2, prev2 = C.matrix_scratch(hrn.size)
        C.matrix_fields(c2, hrn, G, kasp, 1.0 / SIGMA, hf, sym, p2, h2, th2, wk2, iwk2, prev2)
        assert C.matrix_fields(c, hrn, G, kasp, 1.0 / SIGMA, hf, sym, p2, h2, th2, wk2, iwk2, prev2) > 0
        np.testing.assert_allclose(h2, h, rtol=0, atol=1e-13 * np.abs(h).max())
        np.testing.assert_allclose(p2, p, rtol=0, atol=1e-9 * p.max())


def test_half_grid_fold_equals_the_whole_side():
    """A mirror-symmetric state on a whole side (``sym = False``, the side's edges all edges) and its half
    (``sym = True``, the axis a symmetry line) with :func:`compliance_half_grid`: the same fields, to rounding."""
    params = default_params().with_values({"lube.n_circ": 8, "lube.n_axial": 10})
    Cw = spread_compliance(params, 8.6e-3, 0.7)
    nc, ny = 8, 10
    m = nc // 2
    rng = np.random.default_rng(3)
    y = np.linspace(0.0, 1.0, ny + 1)
    x = np.abs(np.arange(nc + 1) - m) / m
    hr = 1.5e-6 + 6e-6 * (x[:, None] ** 2 + (y[None, :] - 0.4) ** 2)
    c = hr * rng.uniform(0.7, 1.5, (m + 1, ny + 1))[np.r_[0:m + 1, m - 1:-1:-1]]
    G = compliance_half_grid(Cw, nc, ny)
    for kasp in (0.0, KASP):
        pw, hw, thw, _, _ = _fields(hr.shape)
        assert C.matrix_fields(c, hr, np.linalg.inv(Cw), kasp, 1.0 / SIGMA, HF, False, pw, hw, thw,
                               *C.matrix_scratch(hr.size)) > 0
        ph, hh, thh, _, _ = _fields((m + 1, ny + 1))
        assert C.matrix_fields(c[:m + 1].copy(), hr[:m + 1].copy(), G, kasp, 1.0 / SIGMA, HF, True, ph, hh, thh,
                               *C.matrix_scratch((m + 1) * (ny + 1))) > 0
        assert (thw[:m + 1] >= 1.0).sum() > 0
        np.testing.assert_allclose(hh, hw[:m + 1], rtol=1e-11)
        np.testing.assert_allclose(ph, pw[:m + 1], rtol=0, atol=1e-10 * pw.max())
        np.testing.assert_array_equal(thh[1:, 1:-1] >= 1.0, thw[1:m + 1, 1:-1] >= 1.0)


def test_fold_refuses_a_matrix_that_is_not_mirror_symmetric():
    params = default_params().with_values({"lube.n_circ": 4, "lube.n_axial": 4})
    Cw = spread_compliance(params, 8.6e-3, 0.5)
    Cw[0, 1] *= 1.01
    with pytest.raises(ParameterError, match="^bad.npz: not mirror-symmetric") as e:
        compliance_half_grid(Cw, 4, 4, name="bad.npz")
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="share"):
        spread_compliance(params, 8.6e-3, 1.0)


# --------------------------------------------------------------------------- a squeeze event on a coupled patch

LX = LY = 8e-3
R_PATCH, U_PATCH = 0.5, 0.5


def _patch(n, h_mean, h_amp, period):
    dx = dy = LX / n

    def gap(x, y, t):
        return h_mean + h_amp * math.cos(2.0 * math.pi * t / period) + ((x - 0.5 * LX) ** 2 + (y - 0.5 * LY) ** 2) / (
            2.0 * R_PATCH)
    xs = np.arange(n + 1) * dx
    xf = xs[:-1] + 0.5 * dx

    def films(t):
        return gap(xs[:, None], xs[None, :], t), gap(xf[:, None], xs[None, :], t), gap(xs[:, None], xf[None, :], t)
    return films, dx, dy


def test_squeeze_event_on_a_coupled_wall_equals_an_implicit_elastic_solver():
    """The content film on a coupled wall (12 x 12 patch, no asperities or floor: the independent solver has
    neither) against :func:`.ehl.solve_elastic` with the same compliance matrix, mass-conserving backward Euler
    (its Newton on its own residual, the deformed ``theta h`` in the time term): the difference halves with each
    halving of its step."""
    n, period = 12, 0.04
    films, dx, dy = _patch(n, 8.5e-6, 7e-6, period)
    shape = (n + 1, n + 1)
    Cm = _coupled(shape, dx, dy, K_EST, share=0.6, length=2 * dx)
    G = np.linalg.inv(Cm)
    mask = C.unknown_index(shape, False) >= 0
    tbc = np.ones(shape)
    p, h, th, dc, out = _fields(shape)
    cf = np.zeros(shape)
    wk, iwk, prev = C.matrix_scratch(cf.size)
    w1, w2 = np.ones(n + 1), np.zeros(n + 1)

    def f(t, z):
        cf[mask] = z
        C.content_rates_matrix(cf, *films(t), tbc, dx, dy, ETA, U_PATCH, G, 0.0, 1.0 / SIGMA, 0.0, False, 1.0, w1, w2,
                               p, h, th, dc, out, wk, iwk, prev)
        return dc[mask].copy()

    # the start: just full at t = 0 (the dry wall is the rigid gap without asperities)
    ts = np.linspace(0.0, period, 81)
    r = solve_ivp(f, (0.0, period), films(0.0)[0][mask], method="BDF", rtol=1e-7, atol=1e-13, t_eval=ts)
    assert r.status == 0, r.message
    w = []
    for q in range(ts.size):
        f(ts[q], r.y[:, q])
        w.append(out[C.CO_W])
    w = np.array(w)
    assert w.max() > 0.0
    diffs = []
    for nsteps in (100, 200, 400):
        tm, wm = backward_euler_patch_load(films, period, nsteps, dx, dy, ETA, U_PATCH, compliance=Cm)
        diffs.append(float(np.max(np.abs(np.interp(ts, tm, wm) - w)) / np.max(w)))
    # the coupling matters: the Winkler wall of the same diagonal compliance carries another load
    kd = 1.0 / float(np.diag(Cm).mean())

    def fw(t, z):
        cf[mask] = z
        C.content_rates(cf, *films(t), tbc, dx, dy, ETA, U_PATCH, 1.0 / kd, 0.0, 1.0 / SIGMA, 0.0, False, 1.0, w1, w2,
                        p, h, th, dc, out)
        return dc[mask].copy()
    rw = solve_ivp(fw, (0.0, period), films(0.0)[0][mask], method="BDF", rtol=1e-7, atol=1e-13, t_eval=ts)
    ww = []
    for q in range(ts.size):
        fw(ts[q], rw.y[:, q])
        ww.append(out[C.CO_W])
    d_wink = float(np.max(np.abs(np.array(ww) - w)) / np.max(w))
    print(f"coupled wall, 12 x 12: backward Euler (100, 200, 400 steps) off the content film by {diffs} of the "
          f"peak {np.max(w):.4g} N; the Winkler wall of the same diagonal off it by {d_wink:.3f}")
    # first order in the step (measured 0.89 %, 0.45 %, 0.22 %; the Winkler wall 146 %)
    assert diffs[1] <= 0.6 * diffs[0] and diffs[2] <= 0.6 * diffs[1]
    assert diffs[2] <= 0.01
    assert d_wink >= 20.0 * diffs[2]
