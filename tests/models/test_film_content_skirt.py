"""The content film on the two skirt sides (models/film/content_skirt.py): rigid gap, conservation, rigid limit."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pistones.models import default_params
from pistones.models.film import content as C
from pistones.models.film import content_skirt as cs
from pistones.models.film import skirt as sk

BASE = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                     "lube.richardson": 0})
P = sk.pack_film_params(BASE)
CL = P[sk.FP_C]
CHANNELS = ("F_lat", "M_pin", "F_fric", "M_fric", "W_TS", "W_ATS", "M_TS", "M_ATS")


def _content_rhs(et, eb, u, comp):
    w = cs.content_work(P)
    out = np.zeros(sk.N_OUT)
    ex = np.zeros(3)

    def f(t, c):
        d = np.zeros_like(c)
        cs.content_skirt_loads(et, eb, u, P, comp, c, d, w, out, ex)
        return d
    return f, out, ex


def test_rigid_gap_is_skirt_films():
    m = int(P[sk.FP_NC]) // 2
    for et, eb in ((0.5 * CL, 0.5 * CL), (1.2 * CL, -0.3 * CL)):
        rig = sk.skirt_film(BASE, et, eb, 0.0, 0.0, 3.0, richardson=False)
        assert np.abs(cs.rigid_gaps(P, et, eb) - rig.h[:, :m + 1]).max() <= 1e-18


def test_rates_conserve_oil_and_match_the_kernel_per_side():
    # random partly filled contents: the wrapper's rates are the kernel's on each side and sum to the edge inflow
    rng = np.random.default_rng(3)
    et, eb, u, comp = 0.8 * CL, -0.4 * CL, -6.0, 1.0 / 7.6e10
    c = cs.initial_content(P, comp, et, eb) * rng.uniform(0.6, 1.4, cs.n_content(P))
    f, out, ex = _content_rhs(et, eb, u, comp)
    d = f(0.0, c)
    m, ny = int(P[sk.FP_NC]) // 2, int(P[sk.FP_NY])
    dx = P[sk.FP_R] * 2.0 * P[sk.FP_HALF_ARC] / (2 * m)
    area = np.tile(C.node_areas((m + 1, ny + 1), dx, P[sk.FP_LS] / ny, True), 2)
    # the whole side = twice the half grid
    assert abs(2.0 * np.sum(area * d) - ex[cs.CW_QIN]) <= 1e-12 * np.sum(np.abs(area * d))
    assert ex[cs.CW_V] == pytest.approx(2.0 * np.sum(area * c), rel=1e-14)
    assert 0 < ex[cs.CW_NFULL] < cs.n_content(P)
    # the reference implementation of content.py on side ATS's half grid
    hr = cs.rigid_gaps(P, et, eb)[1]
    w = cs.content_work(P)
    ref = C.content_rates_reference
    hrn, cc, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = cs._side_views(w, 1, m, ny)
    cs._side_gap(P, m, ny, np.pi, et, eb, hrn, hrx, hry, colw, arm)
    cc[1:, 1:ny] = c[m * (ny - 1):].reshape(m, ny - 1)
    pr, hh, tr, dr, qr = ref(cc, hr, hrx, hry, np.ones_like(hr), dx, P[sk.FP_LS] / ny, P[sk.FP_ETA], u, 1.0 / comp,
                             P[sk.FP_KASP], P[sk.FP_SIGMA], P[sk.FP_HF], sym=True)
    assert np.abs(dr[1:, 1:ny].ravel() - d[m * (ny - 1):]).max() <= 1e-9 * np.abs(dr).max()


@pytest.mark.parametrize("state", [(0.5, 0.5, 10.0), (1.2, -0.3, -8.0)])
def test_marched_content_tends_to_the_rigid_mass_conserving_steady_film(state):
    """Frozen piston state: the content marched to steady state at k = 1e14 and 1e15 against the rigid
    mass-conserving kernel (skirt_film_loads, Richardson off) whose fill is marched to its steady state too.
    Measured (docs/lubrication.md s.11.3.3): relative gaps <= 6.2e-3 at 1e14 (the moment, through the
    thrust side's pressure moment), <= 6.2e-4 at 1e15, each decade 10x closer: first order in 1/k."""
    et, eb, u = state[0] * CL, state[1] * CL, state[2]
    nt, t0 = sk.n_theta(P), sk.theta_offset(P)
    w = sk.film_work(P)
    out = np.zeros(sk.N_OUT)

    def fill_rate(t, th):
        w[t0:t0 + nt] = th
        sk.skirt_film_loads(et, eb, 0.0, 0.0, u, P, w, out)
        return w[t0 + nt:t0 + 2 * nt].copy()
    r = solve_ivp(fill_rate, (0.0, 0.02), np.ones(nt), method="LSODA", rtol=1e-9, atol=1e-12)
    assert r.status == 0
    fill_rate(0.0, r.y[:, -1])
    assert r.y[:, -1].min() < 0.9            # a cavitated zone, partly filled
    rigid = dict(zip(sk.OUT_NAMES, out.copy()))
    errs = []
    for k in (1e14, 1e15):
        f, o2, ex = _content_rhs(et, eb, u, 1.0 / k)
        c0 = cs.initial_content(P, 1.0 / k, et, eb)
        r2 = solve_ivp(f, (0.0, 0.05), c0, method="BDF", rtol=1e-10, atol=1e-16,
                       jac=lambda t, c: cs.content_block_jacobian(P, 1.0 / k, et, eb, u, c))
        assert r2.status == 0
        # steady: the largest rate times a cell's transit time (1.6e-4 s) is below 1e-9 of the clearance
        assert np.abs(f(0.0, r2.y[:, -1])).max() * 1.6e-4 < 1e-9 * CL
        errs.append(np.array([abs(o2[sk.OUT_NAMES.index(n)] - rigid[n]) / abs(rigid[n]) for n in CHANNELS]))
    assert errs[0].max() < 8e-3, dict(zip(CHANNELS, errs[0]))
    assert errs[1].max() < 8e-4, dict(zip(CHANNELS, errs[1]))
    # first order: the decade brings each channel off by more than 1e-4 at 1e14 5-20x closer (measured 9.9-10.0x)
    big = errs[0] > 1e-4
    ratio = errs[0][big] / errs[1][big]
    assert np.all((ratio > 5.0) & (ratio < 20.0)), ratio


def test_full_rigid_film_without_pressure_carries_no_load():
    # c = h_eff of the rigid gap everywhere (k = 1e14, no asperity contact at this state): p = 0, no lateral load
    et, eb = 0.3 * CL, 0.2 * CL
    f, out, ex = _content_rhs(et, eb, 5.0, 1e-14)
    f(0.0, cs.initial_content(P, 1e-14, et, eb))
    assert abs(out[sk.OUT_F_LAT]) < 1e-9 and abs(out[sk.OUT_M_TS]) < 1e-12
    assert out[sk.OUT_F_FRIC] != 0.0        # the Couette shear of the full film remains


@pytest.mark.parametrize("state", [(-1.7, 1.7), (-1.0, 1.7)])
def test_asperity_loads_tend_to_the_rigid_kernels(state):
    """Asperity contact without film pressure (u = 0, no squeeze, c = c_0): the wrapper's asperity-borne
    channels against skirt_film_loads (Richardson off) on the rigid gap, whose film then carries nothing
    either. The asperity pressure is nonzero on the edge nodes too, so this checks the sides, signs, the
    mirrored half grid's weights and the moment arms of every node. (-1.7, 1.7) c: both sides' rigid gap
    down to 1.6 um (< 4 sigma), symmetric; (-1.0, 1.7) c: the thrust side only. Measured: each channel off
    by 2.18e-4 / 2.18e-5 (symmetric state) and 1.0e-3 / 1.0e-4 (thrust side, its 1.34 um rigid gap) at
    k = 1e14 / 1e15, below the rigid kernel's (the wall's deflection p_a / k: first order)."""
    et, eb = state[0] * CL, state[1] * CL
    rig = sk.skirt_film_loads(et, eb, 0.0, 0.0, 0.0, P, sk.film_work(P), np.zeros(sk.N_OUT))
    assert rig[sk.OUT_WA_TS] > 1e-3 and rig[sk.OUT_WA_TS] == rig[sk.OUT_W_TS]     # asperity only
    names = [n for n in CHANNELS + ("Wa_TS", "Wa_ATS") if abs(rig[sk.OUT_NAMES.index(n)]) > 1e-6 * rig[sk.OUT_WA_TS]]
    assert {"W_TS", "Wa_TS", "M_TS", "M_pin"} <= set(names)
    errs = []
    for k in (1e14, 1e15):
        f, out, ex = _content_rhs(et, eb, 0.0, 1.0 / k)
        f(0.0, cs.initial_content(P, 1.0 / k, et, eb))
        errs.append(np.array([out[sk.OUT_NAMES.index(n)] / rig[sk.OUT_NAMES.index(n)] - 1.0 for n in names]))
        # no film pressure, no sliding: no friction; the channels without contact stay zero
        assert abs(out[sk.OUT_F_FRIC]) <= 1e-9 * rig[sk.OUT_WA_TS]
        for n in set(CHANNELS + ("Wa_TS", "Wa_ATS")) - set(names):
            assert abs(out[sk.OUT_NAMES.index(n)]) <= 1e-6 * rig[sk.OUT_WA_TS], n
    assert np.all(errs[1] < 0.0) and np.abs(errs[1]).max() < 3e-4, dict(zip(names, errs[1]))
    ratio = errs[0] / errs[1]
    assert np.all((ratio > 8.0) & (ratio < 12.0)), ratio


def _random_state(seed, et, eb, comp):
    rng = np.random.default_rng(seed)
    c0 = cs.initial_content(P, comp, et, eb)
    return c0, c0 * rng.uniform(0.6, 1.4, cs.n_content(P))


@pytest.mark.parametrize("et,eb,u", [(0.8 * CL, -0.4 * CL, -6.0), (1.9 * CL, 1.5 * CL, 8.0), (3.5 * CL, 1.0 * CL, 4.0)])
def test_load_gradient_is_the_loads_difference_quotient(et, eb, u):
    """load_gradient (analytic, node by node) against central differences of content_skirt_loads' F_lat, M_pin,
    F_fric at random partly filled contents, k = 7.6e10 (the third state in asperity contact). Measured within
    4e-10..2e-7 of each channel's largest entry (the Greenwood-Tripp slopes are central differences); asserted 1e-6.
    Nodes within 1e-3 of c_0 (the kink between the branches) are left out."""
    comp = 1.0 / 7.6e10
    c0, c = _random_state(3, et, eb, comp)
    w = cs.content_work(P)
    out, ex, d = np.zeros(sk.N_OUT), np.zeros(3), np.zeros_like(c)
    G = np.zeros((3, c.size))
    cs.load_gradient(et, eb, u, P, comp, c, w, G)
    sl = [sk.OUT_F_LAT, sk.OUT_M_PIN, sk.OUT_F_FRIC]
    Gd = np.zeros_like(G)
    for k in range(c.size):
        h = 1e-6 * c[k]
        cp, cm = c.copy(), c.copy()
        cp[k] += h
        cm[k] -= h
        cs.content_skirt_loads(et, eb, u, P, comp, cp, d, w, out, ex)
        a = out[sl].copy()
        cs.content_skirt_loads(et, eb, u, P, comp, cm, d, w, out, ex)
        Gd[:, k] = (a - out[sl]) / (2.0 * h)
    ok = np.abs(c / c0 - 1.0) > 1e-3
    for q in range(3):
        assert np.abs(G[q, ok] - Gd[q, ok]).max() <= 1e-6 * np.abs(Gd[q]).max(), q


def test_end_and_side_fluxes_add_up_to_the_edge_inflow_and_a_starved_end_takes_up_the_liners_oil():
    """The extra slots: the four end fluxes plus the side leakage are the kernel's edge inflow to rounding, the 3-slot
    call's outputs are the same bits; with the supply, a starved leading end (the film's content there far below
    c_0, so no pressure near it) takes up what the liner brings, U g per strip width (supply.strip_width), to 1e-12."""
    from pistones.models.film.supply import strip_width

    comp = 1.0 / 7.6e10
    et, eb, u = 0.8 * CL, -0.4 * CL, -6.0
    c0, c = _random_state(4, et, eb, comp)
    w = cs.content_work(P)
    out, out3 = np.zeros(sk.N_OUT), np.zeros(sk.N_OUT)
    ex, ex3 = np.zeros(cs.N_EXTRA), np.zeros(3)
    d, d3 = np.zeros_like(c), np.zeros_like(c)
    cs.content_skirt_loads(et, eb, u, P, comp, c, d, w, out, ex)
    cs.content_skirt_loads(et, eb, u, P, comp, c, d3, w, out3, ex3)
    assert np.array_equal(out, out3) and np.array_equal(d, d3) and np.array_equal(ex[:3], ex3)
    fl = ex[cs.CW_END:cs.CW_END + 4].sum() + ex[cs.CW_SIDE]
    assert abs(fl - ex[cs.CW_QIN]) <= 1e-12 * np.abs(ex[cs.CW_END:cs.CW_SIDE + 1]).sum()
    assert 0.0 < ex[cs.CW_THMIN] < 1.0
    # starved: every node at 20 % of c_0 (cavitated, p = 0); u < 0, so the bottom ends lead
    g = np.array([1e-7, 2e-7, 3e-7, 4e-7])
    cs.content_skirt_loads_supply(et, eb, u, P, comp, 0.2 * c0, d, w, out, ex, g)
    width = strip_width(P)
    for s in range(2):
        assert ex[cs.CW_END + 2 * s + 1] == pytest.approx(abs(u) * g[2 * s + 1] * width, rel=1e-12)
