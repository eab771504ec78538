"""The elastic (Winkler) skirt coupled into the wet run's film kernel (issue 21 item 3).

Checks, with the tolerances stated at each:

- a stiff skirt (``k = 1e16`` Pa/m) gives the rigid kernel's loads, the difference falling as ``1/k``;
- at a frozen skirt state the kernel's pressure and side load equal those of the standalone elastic
  solver :func:`pistones.models.film.ehl.solve_elastic` (dense Newton with a difference Jacobian,
  its own residual) on the same grid, Swift-Stieber and the kernel's mass-conserving form with a
  partly filled fill field;
- the kernel's damping derivative is the difference quotient of its own load;
- the Winkler node deflection under asperity pressure solves its equation;
- a short coupled run (mass-conserving, liner film, 200 deg from the start) is finite, closes the whole
  oil balance, and its film is thicker than the rigid run's where the pressure is high;
- at a captured state where the run at the estimated stiffness did not settle, the kernel's answer
  satisfies the complementarity (rebuilt here from the geometry and the stencil) and the Winkler law;
- the 200 deg run at the estimated stiffness completes; its oil balance does not close (a strict
  xfail: the quasi-static elasticity, docs/lubrication.md s.11.3.1).
"""
import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.film import ehl
from pistones.models.film import skirt as sk
from pistones.models.film import supply as sp

K = 7.6e10
K_RUN = 1e12
PW = default_params().with_values({"contact.model": "reynolds"})
C = PW.contact.clearance
#: (e_t, e_b, e_t', e_b', u): TS loaded by sliding down, with 8 of its 60 half-grid nodes cavitated; TS
#: loaded less and moving away, 53 of 60 cavitated
STATES = [(0.5 * C, 0.5 * C, 0.0, 0.0, 10.0), (0.6 * C, 0.6 * C, -0.01, -0.01, 10.0)]
#: and for the stiff-skirt check also squeeze and sliding up the skirt
STIFF_STATES = STATES + [(0.5 * C, -0.3 * C, 0.05, -0.02, 8.0), (0.5 * C, 0.0, 0.0, 0.0, -10.0)]


def _loads(params, state, comp=None, theta=None):
    P = sk.pack_film_params(params)
    if comp is not None:
        P[sk.FP_SKIRT_COMP] = comp
    w = sk.film_work(P)
    if theta is not None:
        t0 = sk.theta_offset(P)
        w[t0:t0 + theta.size] = theta.ravel()
    out = np.zeros(sk.N_OUT)
    sk.skirt_film_loads(*state, P, w, out)
    return out, w, P


@pytest.mark.parametrize("cav", ["swift-stieber", "mass-conserving"])
def test_stiff_skirt_gives_the_rigid_loads(cav):
    p = PW.with_values({"lube.cavitation": cav})
    for state in STIFF_STATES:
        rigid, _, _ = _loads(p, state)
        assert rigid[sk.OUT_ITER_TS] > 0 and rigid[sk.OUT_ITER_ATS] > 0
        errs = []
        for k in (1e16, 1e15):
            el, _, _ = _loads(p, state, 1.0 / k)
            assert el[sk.OUT_ITER_TS] > 0 and el[sk.OUT_ITER_ATS] > 0
            errs.append(np.array([abs(el[q] - rigid[q]) / abs(rigid[q]) for q in (sk.OUT_F_LAT, sk.OUT_M_PIN)]))
        # delta = p / k is ~1e-9 m against a ~10 um film at 1e16: a relative change below 1e-3 ...
        assert np.all(errs[0] < 1e-3), errs
        # ... that is the first-order term in 1/k (ten times larger at 1e15, within 20 %)
        assert np.all(np.abs(errs[1] / errs[0] - 10.0) < 2.0), errs


def _rigid_half_grid(P, e_t, e_b, et_d, eb_d):
    """The TS side's rigid raw film on the half grid, written here from the barrel geometry."""
    m = int(P[sk.FP_NC]) // 2
    ny = int(P[sk.FP_NY])
    half = P[sk.FP_HALF_ARC]
    dpsi = 2 * half / (2 * m)
    ls = P[sk.FP_LS]
    dx, dy = P[sk.FP_R] * dpsi, ls / ny
    c, rf, yc = P[sk.FP_C], P[sk.FP_RF], P[sk.FP_YC]

    def h(psi, y):
        return c - (e_t + (e_b - e_t) * y / ls) * np.cos(psi) + (y - yc) ** 2 / (2 * rf)

    psi_n = -half + np.arange(m + 1) * dpsi
    y_n = np.arange(ny + 1) * dy
    hn = h(psi_n[:, None], y_n[None, :])
    hx = h((-half + (np.arange(m) + 0.5) * dpsi)[:, None], y_n[None, :])
    hy = h(psi_n[:, None], ((np.arange(ny) + 0.5) * dy)[None, :])
    ht = -(et_d + (eb_d - et_d) * y_n[None, :] / ls) * np.cos(psi_n[:, None])
    w = np.where(np.arange(m + 1) == 0, 1.0, np.where(np.arange(m + 1) == m, 1.0, 2.0))[:, None] \
        * np.where((np.arange(ny + 1) == 0) | (np.arange(ny + 1) == ny), 0.5, 1.0)[None, :] * dx * dy
    return hn, hx, hy, ht, dx, dy, m, ny, w * np.cos(psi_n)[:, None]


@pytest.mark.parametrize("cav", ["swift-stieber", "mass-conserving"])
@pytest.mark.parametrize("state", STATES)
def test_kernel_equals_the_standalone_elastic_solver(cav, state):
    # one grid, no Richardson, a negligible film floor (the standalone solver has none)
    p = PW.with_values({"lube.cavitation": cav, "lube.film_floor": 1e-13, "lube.richardson": 0,
                        "lube.skirt": "elastic", "lube.skirt_stiffness": K})
    P = sk.pack_film_params(p)
    hn, hx, hy, ht, dx, dy, m, ny, wcos = _rigid_half_grid(P, *state[:4])
    assert hn.min() > 4.0 * p.friction.sigma             # no asperity load: the film alone
    theta = np.ones((m + 1, ny + 1))
    if cav == "mass-conserving":
        # partly filled patches: held cavitated, and carrying theta h downstream
        theta[1:3, 9:13] = 0.6
        theta[2:4, 1:3] = 0.8
    out, w, _ = _loads(p, state, theta=theta if cav == "mass-conserving" else None)
    nh = (m + 1) * (ny + 1)
    pk = w[:nh].reshape(m + 1, ny + 1)
    hk = w[nh:2 * nh].reshape(m + 1, ny + 1)
    pe, _, he, it = ehl.solve_elastic(hn, hx, hy, dx, dy, P[sk.FP_ETA], state[4], stiffness=K,
                                      cavitation="fill-rate" if cav == "mass-conserving" else "swift-stieber",
                                      theta_bc=theta, ht=ht, sym=True)
    assert it > 0 and out[sk.OUT_ITER_TS] > 0
    inner = pk[1:, 1:-1]
    assert (inner > 0).sum() >= 3 and (inner == 0).sum() >= 8      # both sets present
    # the two Newton solves stop at 1e-10 and 1e-12 of the peak pressure
    assert np.abs(pk - pe).max() < 1e-8 * pe.max()
    assert np.abs(hk - he).max() < 1e-12 * C
    assert abs(out[sk.OUT_W_TS] - (pe * wcos).sum()) < 1e-8 * abs(out[sk.OUT_W_TS])
    # deformation opened the film where it carries pressure
    assert np.all(he[pe > 0] > hn[pe > 0])


def test_damping_derivative_is_the_loads_difference_quotient():
    p = PW.with_values({"lube.skirt": "elastic", "lube.skirt_stiffness": K})
    e_t, e_b, et_d, eb_d, u = STIFF_STATES[2]
    out, w, P = _loads(p, STIFF_STATES[2])
    dv = 1e-6
    hi = np.zeros(sk.N_OUT)
    lo = np.zeros(sk.N_OUT)
    sk.skirt_film_loads(e_t, e_b, et_d + dv, eb_d, u, P, w.copy(), hi)
    sk.skirt_film_loads(e_t, e_b, et_d - dv, eb_d, u, P, w.copy(), lo)
    fd = (hi[sk.OUT_F_LAT] - lo[sk.OUT_F_LAT]) / (2 * dv)
    # exact for a fixed cavitated set: the central difference agrees to its truncation
    assert abs(out[sk.OUT_DFLAT_DET] - fd) < 1e-5 * abs(fd)
    rigid, _, _ = _loads(PW, STIFF_STATES[2])
    assert abs(out[sk.OUT_DFLAT_DET]) < 0.8 * abs(rigid[sk.OUT_DFLAT_DET])   # the softer film damps less


def test_winkler_node_deflection_with_asperity_pressure():
    P = sk.pack_film_params(PW)
    sig, kasp = 1.0 / P[sk.FP_SIGMA], P[sk.FP_KASP]
    from pistones.models.film.asperity import gt_f52_scalar

    for h_r in (3e-6, 1e-6, 0.0, -2e-6):
        for pf in (0.0, 2e6):
            d, dd = sk.winkler_deflection(pf, h_r, 1.0 / K, kasp, sig)
            assert abs(K * d - pf - kasp * gt_f52_scalar((h_r + d) * sig)) < 1e-9 * max(K * d, 1.0)
            e = 1.0
            d2, _ = sk.winkler_deflection(pf + e, h_r, 1.0 / K, kasp, sig)
            assert abs((d2 - d) / e - dd) < 1e-6 * dd
            assert d >= pf / K


def _short_run(p, deg=200.0):
    """The coupled wet run from the first firing TDC for ``deg`` crank degrees (as test_film_supply.py)."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.models.pressure import pressure_table
    from pistones.analysis.backends.ode.wet_run import initial_state
    from pistones.models.equations import pack_params

    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    end = s.seg_t0[0] + deg / 720.0 * p.engine.cycle_time
    part = s._replace(seg_t0=s.seg_t0[:1], seg_t1=np.array([end]), seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                      seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1], n_cycles=1)
    FP = sk.pack_film_params(p)
    fwork = sk.film_work(FP)
    args = wet.make_args(pack_params(p, False), tab, FP, fwork)
    y0 = initial_state(FP)
    no = np.zeros(1, dtype=np.bool_)
    max_step = wet.MAX_STEP_DEG / 720.0 * p.engine.cycle_time
    opts = ode.Options(p.solver.rtol, ode.atol_vector(p), 1e-3 * max_step, max_step, 10 ** 6, no, no)
    fwork0 = fwork.copy()
    _, _, y, st = wet.integrate_wet(y0, args, part, opts)
    return FP, fwork0, fwork, args, y0, y, st, end


def _side_fields(args, FP, t, y):
    """Both sides' pressure and raw film on the fine half grid after one right-hand side at ``(t, y)``."""
    from pistones.analysis.backends.ode import wet

    dy = np.zeros(y.shape[0])
    wet.rhs(t, y, args, dy, True)
    _, _, nh = sk._layout(FP)
    w = args[7]             # the film work array: per side (TS, ATS) the fine grid's pressure, film, asperity
    return (np.concatenate([w[:nh], w[3 * nh:4 * nh]]), np.concatenate([w[nh:2 * nh], w[4 * nh:5 * nh]]))


def test_short_coupled_run_conserves_oil_and_opens_the_film():
    pl = PW.with_values({"run.cycles": 1, "run.stat_cycles": 1, "lube.cavitation": "mass-conserving",
                         "lube.supply": "liner-film", "lube.liner_film": 2e-6})
    # a 13 times stiffer wall than the estimate: at 7.6e10 Pa/m the run completes now but does not
    # close the oil balance (test_short_coupled_run_at_the_estimated_stiffness_conserves_oil below)
    pe = pl.with_values({"lube.skirt": "elastic", "lube.skirt_stiffness": K_RUN})
    FP, fw0, fw, args, y0, y, st, t_end = _short_run(pe)
    assert st[0] == 0 and np.all(np.isfinite(y))
    nt = sk.n_theta(FP)
    n = int(FP[sk.FP_LINER_N])
    o = sp.liner_slot(FP)
    # the whole oil balance, counted from the states and the liner (as the rigid test in
    # test_film_supply.py): the film's oil in the rigid gap, sum theta h_rigid dA, is what the
    # quasi-static elastic film transports (its elastic pocket is not: docs/lubrication.md s.11.3)
    v0 = sk.film_oil_volume(FP, y0[0], y0[1], y0[11:11 + nt]) + sp.liner_oil_volume(FP, fw0[o:o + 2 * n])
    v1 = sk.film_oil_volume(FP, y[0], y[1], y[11:11 + nt]) + sp.liner_oil_volume(FP, fw[o:o + 2 * n])
    leak = y[11 + nt] - y[12 + nt:16 + nt].sum()
    assert leak <= 0.0
    resid = abs(v1 - v0 - leak) / v0
    assert resid < 1e-4, resid
    assert y[11:11 + nt].min() < 1.0
    # the film at the run's end: against the rigid gap at the same state, and against the rigid run's
    pk, hk = _side_fields(args, FP, t_end, y)
    FPr, _, _, argsr, _, yr, str_, _ = _short_run(pl)
    assert str_[0] == 0
    p_same, h_same = _side_fields(argsr, FPr, t_end, y)
    pr, hr = _side_fields(argsr, FPr, t_end, yr)
    high = pk > 0.5 * pk.max()
    assert pk.max() > 1e5 and high.sum() >= 1
    # the coupled run's film is the deformed one: the rigid gap plus at least p / k
    assert np.all(hk[high] >= h_same[high] + pk[high] / K_RUN * (1 - 1e-12))
    print("end film where p is high: elastic", hk[high].min(), "rigid run", hr[high].min())
    assert hk[high].min() > hr[high].min()


#: a film state where the coupled run at the estimated stiffness stopped before the Winkler-pad starts
#: (docs/lubrication.md s.11.3.1): the kernel's inputs (e_t, e_b, e_t', e_b', u) of the failed call and
#: its work array (both grids' fill fractions, the liner film, the failed iterate as warm start), taken
#: from the default 1-cycle 2-DOF run (mass-conserving, liner film, k = 7.6e10) at commit 0a77c1a
HARD_STATE = __import__("pathlib").Path(__file__).with_name("data") / "elastic_hard_state.json"


def _fixture_work(d, P):
    """The fixture's work array: it holds the slots before the kernel's scratch tail (taken before the tail
    existed; the tail is rewritten by every call), so the tail is appended."""
    w = d["work"].copy()
    if w.size == sk.film_work(P).size - sk._tail_size(P):
        w = np.concatenate([w, np.zeros(sk._tail_size(P))])
    return w


def test_hard_state_settles_and_satisfies_the_complementarity():
    pe = PW.with_values({"lube.cavitation": "mass-conserving", "lube.supply": "liner-film",
                         "lube.skirt": "elastic", "lube.skirt_stiffness": K})
    P = sk.pack_film_params(pe)
    d = {k: np.array(v) for k, v in __import__("json").loads(HARD_STATE.read_text()).items() if k != "about"}
    w = _fixture_work(d, P)
    assert w.size == sk.film_work(P).size, "the fixture belongs to another film grid or layout"
    state = tuple(d["state"])
    out = np.zeros(sk.N_OUT)
    sk.skirt_film_loads(*state, P, w, out)
    assert out[sk.OUT_ITER_TS] > 0 and out[sk.OUT_ITER_ATS] > 0
    # the TS side's fine half grid, checked here from the rigid geometry and the Reynolds stencil
    m, ny, nh = sk._layout(P)
    p = w[:nh].reshape(m + 1, ny + 1)
    h = w[nh:2 * nh].reshape(m + 1, ny + 1)
    pa = w[2 * nh:3 * nh].reshape(m + 1, ny + 1)
    t0 = sk.theta_offset(P)
    theta = w[t0:t0 + nh].reshape(m + 1, ny + 1)
    hn, hx, hy, ht, dx, dy, _, _, _ = _rigid_half_grid(P, *state[:4])
    assert hn.min() < -C                       # the rigid skirt overlaps the liner by more than the clearance
    delta = h - hn
    # the Winkler layer: k delta = p + p_a(h) at every node, to rounding
    assert np.abs(K * delta - p - pa).max() < 1e-9 * p.max()
    # the deformed film's faces (the mean deflection of their nodes) and floor, as the kernel's s.1 / s.11.3.1
    hf = P[sk.FP_HF]
    fl = np.vectorize(lambda v: sk._floored(v, hf))
    hxd = fl(hx + 0.5 * (delta[:-1] + delta[1:]))
    hyd = fl(hy + 0.5 * (delta[:, :-1] + delta[:, 1:]))
    htd = ht * np.vectorize(lambda v: sk._floored_slope(v, hf))(h)
    from pistones.models.film.reynolds import coefficients_into, lcp_residual
    shp = (m + 1, ny + 1)
    aw, ae, as_, an, f = (np.zeros(shp) for _ in range(5))
    eta, u = P[sk.FP_ETA], state[4]
    coefficients_into(hxd, hyd, htd, dx, dy, eta, u, True, aw, ae, as_, an, f)
    # the mass-conserving right-hand side: upwind theta h in the Couette flux, theta dh/dt (s.11.2.1)
    tcl = np.minimum(theta, 1.0)
    for i in range(1, m + 1):
        half = 0.5 if i == m else 1.0
        for j in range(1, ny):
            tn, ts = (tcl[i, j], tcl[i, j - 1]) if u >= 0 else (tcl[i, j + 1], tcl[i, j])
            f[i, j] = -half * (6 * eta * u * (tn * hyd[i, j] - ts * hyd[i, j - 1]) / dy + 12 * eta * tcl[i, j] * htd[i, j])
    r = lcp_residual(p, aw, ae, as_, an, f, True)
    d_p = aw + ae + as_ + an
    inner = (slice(1, m + 1), slice(1, ny))
    pi, ri, di, thi = p[inner], r[inner], d_p[inner], theta[inner]
    held = thi < 1.0
    # the new branch: every full node carries pressure (the wall pad), the partly filled ones are held
    assert held.sum() >= 1 and (pi > 0).sum() >= 10
    assert np.all(pi >= 0.0) and np.all(pi[held] == 0.0)
    # the complementarity min(p, r / a_P) = 0 on the free nodes, to the solver's tolerance and rounding
    phi = np.minimum(pi, ri / di)[~held]
    assert np.abs(phi).max() < 1e-9 * p.max() + 1e-5, np.abs(phi).max()
    # the wall carries the sunk skirt: the deformed film is open (a few sigma and more) and the side load large
    assert h.min() > 0.0 and out[sk.OUT_W_TS] > 1e3
    # the same answer with the fine grid's warm start wiped (both sides from zero pressure)
    w2 = _fixture_work(d, P)
    for s in range(2):
        w2[s * 3 * nh:s * 3 * nh + nh] = 0.0
    out2 = np.zeros(sk.N_OUT)
    sk.skirt_film_loads(*state, P, w2, out2)
    assert out2[sk.OUT_ITER_TS] > 0
    assert abs(out2[sk.OUT_F_LAT] - out[sk.OUT_F_LAT]) < 1e-8 * abs(out[sk.OUT_F_LAT])


@__import__("functools").lru_cache(maxsize=1)
def _estimate_run():
    """The 200 deg coupled run at the estimated stiffness (mass-conserving, 2 um liner film), run once."""
    pe = PW.with_values({"run.cycles": 1, "run.stat_cycles": 1, "lube.cavitation": "mass-conserving",
                         "lube.supply": "liner-film", "lube.liner_film": 2e-6, "lube.skirt": "elastic",
                         "lube.skirt_stiffness": K})
    return pe, _short_run(pe)


def test_short_coupled_run_at_the_estimated_stiffness_completes():
    # before the Winkler-pad starts this run stopped with "film solver did not settle" (status -4)
    pe, (FP, fw0, fw, args, y0, y, st, t_end) = _estimate_run()
    assert st[0] == 0 and np.all(np.isfinite(y))
    nt = sk.n_theta(FP)
    assert y[11:11 + nt].min() >= 0.0 and y[11:11 + nt].max() < 1.0 + 1e-3
    pk, hk = _side_fields(args, FP, t_end, y)
    assert pk.min() >= 0.0 and pk.max() > 1e5 and hk.min() > 0.0


@pytest.mark.xfail(strict=True, reason="quasi-static elasticity: the deflection's rate is not in the squeeze "
                   "term, so the oil the deflecting wall moves is not transported; at the estimated stiffness the "
                   "skirt sinks into the wall and the balance is off by ~22 % over 200 deg "
                   "(docs/lubrication.md s.11.3.1)")
def test_short_coupled_run_at_the_estimated_stiffness_conserves_oil():
    pe, (FP, fw0, fw, args, y0, y, st, t_end) = _estimate_run()
    assert st[0] == 0
    nt = sk.n_theta(FP)
    n = int(FP[sk.FP_LINER_N])
    o = sp.liner_slot(FP)
    v0 = sk.film_oil_volume(FP, y0[0], y0[1], y0[11:11 + nt]) + sp.liner_oil_volume(FP, fw0[o:o + 2 * n])
    v1 = sk.film_oil_volume(FP, y[0], y[1], y[11:11 + nt]) + sp.liner_oil_volume(FP, fw[o:o + 2 * n])
    leak = y[11 + nt] - y[12 + nt:16 + nt].sum()
    assert leak <= 0.0
    resid = abs(v1 - v0 - leak) / v0
    print("oil balance residual at the estimate, 200 deg:", resid)
    # the same tolerance as the stiff wall's run above
    assert resid < 1e-4, resid
