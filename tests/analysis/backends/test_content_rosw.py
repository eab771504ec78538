"""The content film's wet run on the compiled Rosenbrock-W stepper (analysis/backends/ode/content_rosw.py,
``integrate_dynamic(method="ROS34PW2")``): its structured linear solve against a dense solve, the first power stroke
against scipy's Radau under tightening (flooded and with the liner film), the oil balances over a cycle, the rigid
limit against the production rigid mass-conserving run. docs/lubrication.md s.11.3.4."""
import numpy as np
import pytest

from helpers import content_jacobian_at

from pistones.models import default_params
from pistones.models.equations import N_OUT_FILM, pack_params
from pistones.models.film import content_skirt as cs
from pistones.models.film.skirt import FP_NC, FP_NY, N_OUT, pack_film_params
from pistones.models.pressure import pressure_table
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import wet
from pistones.analysis.backends.ode.content_run import dynamic_rhs, integrate_dynamic, layout
from pistones.analysis.backends.ode.content_rosw import (GAMMA, N_S, _factor, _g_ends, _solve, _split_jacobian)
from pistones.analysis.backends.ode.wet import _x_top
from pistones.analysis.backends.ode.wet_run import run_wet

WET = {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.richardson": 0, "run.cycles": 1}


def _params(supply, k=None, **more):
    dyn = {"lube.skirt": "elastic", "lube.elasticity": "dynamic"}
    if k is not None:
        dyn["lube.skirt_stiffness"] = k
    return default_params().with_values({**WET, "lube.supply": supply, **dyn, **more})


def _first_half_turn(params):
    """The schedule's first segment (0..180 deg, to the pressure table's break), its grid evaluated and stored."""
    tab = pressure_table(params)
    s = ode.cycle_schedule(params, tab, 1)
    assert s.seg_t1[0] == pytest.approx(params.engine.cycle_time / 4.0)
    one = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t1[:1], seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                     seg_j0=s.seg_j0[:1], seg_j1=s.seg_j1[:1], n_cycles=1)
    return tab, one, int(s.seg_j1[0])


def _stroke(p, method, rtol, nes=True, max_step_deg=wet.MAX_STEP_DEG, atol_scale=1.0):
    """The first power stroke on the output grid (e_t, e_b, phi and the grid's time); ``atol_scale`` scales the
    default absolute tolerances (mechanical and contents)."""
    tab, one, n = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    r = integrate_dynamic(p, nes=nes, schedule=one, eval_mask=m, keep_mask=m, table=tab, rtol=rtol, method=method,
                          max_step_deg=max_step_deg, atol_mech=atol_scale * ode.atol_vector(p),
                          atol_content=atol_scale * 1e-13)
    assert r.status == 0, r.message
    return r, r.hist[:n]


def _rel_diff(a, b):
    """Largest difference over e_t, e_b and phi, each over its range in ``b``, on the same grid."""
    assert np.array_equal(a[:, 0], b[:, 0])
    return max(np.abs(a[:, c] - b[:, c]).max() / np.ptp(b[:, c]) for c in (1, 2, 3))


@pytest.fixture(scope="module")
def mid_stroke():
    """A state of a real run: 3-DOF, the liner film, ROS34PW2 at rtol 1e-5 to 108 deg (0.6 of the first segment),
    the kernel's arguments there (the ahead film of the skirt's position then) and the rates."""
    p = _params("liner-film")
    tab, one, _ = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    t = float(one.seg_t1[0]) * 0.6
    r = integrate_dynamic(p, nes=True, schedule=one, eval_mask=m, keep_mask=m, table=tab, rtol=1e-5,
                          method="ROS34PW2", t_stop=t)
    assert r.status == 0, r.message
    FP = pack_film_params(p, richardson=False)
    P = pack_params(p, True)
    g = _g_ends(FP, r.liner, _x_top(t, P, FP), np.zeros(4))
    extra = np.zeros(cs.N_EXTRA)
    args = (P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, float(one.seg_off[0]), FP, 1.0 / p.lube.skirt_stiffness,
            cs.content_work(FP), np.zeros(N_OUT), np.zeros(N_OUT_FILM), extra, g, True)
    f0 = np.zeros(r.y_end.size)
    dynamic_rhs(t, r.y_end, *args, f0)
    return p, FP, t, r.y_end.copy(), args, f0, extra.copy()


def test_inflow_rate_is_the_area_weighted_content_rate_with_the_liner_film(mid_stroke):
    """What ROS34PW2's inflow rule rests on (its increment set to the area-weighted sum of the content increments,
    so that the oil balance closes by construction and no longer tests the film): with the liner-film supply, the
    kernel's edge inflow rate (the inflow state's rate) is the whole sides' area-weighted sum of the content rates
    (node areas of models.film.content, an independent set of weights), and the film's oil the same sum of the
    contents, at a real mid-stroke state. Measured 4e-15 of sum |A dc/dt|; asserted 1e-12."""
    from pistones.models.film import content as C
    from pistones.models.film.skirt import FP_HALF_ARC, FP_LS, FP_R

    p, FP, t, y, args, f0, extra = mid_stroke
    lay = layout(FP, True)
    m_, ny = int(FP[FP_NC]) // 2, int(FP[FP_NY])
    dx = FP[FP_R] * 2.0 * FP[FP_HALF_ARC] / (2 * m_)
    area = 2.0 * np.tile(C.node_areas((m_ + 1, ny + 1), dx, FP[FP_LS] / ny, True), 2)
    dc, c = f0[lay["content"]], y[lay["content"]]
    assert area.size == dc.size
    assert np.abs(area * dc).sum() > 0.0 and f0[lay["inflow"]] != 0.0
    assert abs(f0[lay["inflow"]] - area @ dc) <= 1e-12 * np.abs(area * dc).sum()
    assert extra[cs.CW_V] == pytest.approx(area @ c, rel=1e-14)


def test_schur_solve_matches_a_dense_solve(mid_stroke):
    """The block solve of W = I - h gamma J (banded content blocks, the 6 x 6 Schur complement) against numpy's dense
    solve of the same W on the implicit states, at a state of a real run (the liner film, its ahead film) and a
    step from 1e-7 s to 1e-3 s (at 1e-3 s a content block is no longer diagonally dominant: the pivoted branch):
    agreement to 1e-10 of the solution. (W is badly scaled, positions against velocities against contents: its
    condition number is ~3e4 at 1e-7 s and ~2e10 at 1e-4 s; both solves are backward stable, measured ~1e-15.)"""
    p, FP, t, y, args, f0, _ = mid_stroke
    n = y.size
    nc = cs.n_content(FP)
    nu = nc // 2
    ny = int(FP[FP_NY])
    _, Jd = content_jacobian_at(FP, t, y, args)
    blocks = (np.zeros((6, 6)), np.zeros((3, nc)), np.zeros((nc, 6)), np.zeros((2, nu, nu)))
    _split_jacobian(Jd, nc, nu, *blocks)
    impl = np.r_[0:6, 11:11 + nc]
    Ji = Jd[np.ix_(impl, impl)]
    assert np.abs(Ji[np.ix_(range(3), range(6, 6 + nc))]).max() == 0.0     # rows 0..2: no content dependence
    # the full J's other columns (quadratures, inflow, end fluxes) are zero: no rate reads those states, so the full
    # W is block lower triangular and its implicit states' solve is this one (the explicit rows stay explicit)
    for k in [*range(6, 11), *range(11 + nc, n)]:
        yk, fk = y.copy(), np.zeros(n)
        yk[k] += 1e-3 * max(1.0, abs(y[k]))
        dynamic_rhs(t, yk, *args, fk)
        assert np.array_equal(fk, f0), k
    rng = np.random.default_rng(3)
    branches = set()
    for h in (1e-7, 1e-5, 1e-4, 1e-3):
        Wc, pivc, piv = np.zeros((2, nu, nu)), np.zeros((2, nu), np.int64), np.zeros(2, np.bool_)
        Z, S, ps, st = np.zeros((nc, 6)), np.zeros((6, 6)), np.zeros(6, np.int64), np.zeros(N_S, np.int64)
        assert _factor(h, nu, ny - 1, *blocks, Wc, pivc, piv, Z, S, ps, st)
        b = rng.standard_normal(6 + nc)
        bm, bc = b[:6].copy(), b[6:].copy()
        _solve(h, nu, ny - 1, blocks[1], Wc, pivc, piv, Z, S, ps, bm, bc)
        W = np.eye(6 + nc) - h * GAMMA * Ji
        x = np.linalg.solve(W, b)
        got = np.r_[bm, bc]
        assert np.abs(got - x).max() <= 1e-10 * np.abs(x).max(), (h, np.abs(got - x).max())
        branches.update(bool(v) for v in piv)
    assert branches == {False, True}          # both the banded and the pivoted block solve were exercised


def test_liner_film_cycle_conserves_oil():
    """One 2-DOF cycle with the liner film at the estimated stiffness on ROS34PW2 through simulate_dynamic: the film's
    own oil balance (the inflow integral's increments are the content increments' area-weighted sum, a linear
    invariant) and the whole balance (film + liner - side leakage) close to rounding (asserted 1e-12), with oil
    leaving sideways and the liner film changing."""
    from pistones.analysis.backends.ode.content_run import simulate_dynamic

    p = _params("liner-film", **{"solver.rtol": 1e-6})
    r = simulate_dynamic(p, method="ROS34PW2")
    assert r.success, r.message
    cm = r.cycle_metrics
    assert float(cm["oil_balance_rel_residual"][0]) < 1e-12
    assert float(cm["mass_balance_rel_residual"][0]) < 1e-12
    assert float(cm["oil_side_leakage"][0]) > 1e-10
    assert float(cm["liner_film_mean"][0]) != pytest.approx(p.lube.liner_film, rel=1e-3)
    assert r.stats["integrator"] == "ros34pw2" and r.stats["liner_deficit"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("k", [None, 1e13])
def test_flooded_first_stroke_converges_to_radau(k):
    """0..180 deg, 3-DOF, flooded, on the output grid, at the estimated stiffness and at 1e13 Pa/m: ROS34PW2 at rtol
    1e-7 and 1e-9 against Radau at 1e-10 (the reference), the absolute tolerances scaled with rtol (at rtol 1e-9 the
    default atol would bound the steps, and the error would stall at ~1e-6). The difference (largest over e_t, e_b,
    phi, each over its range) falls in proportion to the tolerance, as a tolerance-proportional order-3 method's
    should: measured at the estimated stiffness 2.1e-5, 2.1e-6, 2.1e-7, 2.1e-8 at rtol 1e-7 .. 1e-10 (Radau's own
    1e-9 against 1e-10: 1.3e-8). Asserted: a 30-fold fall over the two decades, and below 1e-6 at 1e-9."""
    p = _params("flooded", k)
    _, ref = _stroke(p, "Radau", 1e-10, atol_scale=1e-2)
    d = [_rel_diff(_stroke(p, "ROS34PW2", rt, atol_scale=rt / 1e-8)[1], ref) for rt in (1e-7, 1e-9)]
    print("flooded", k, d)
    assert d[1] < d[0] / 30.0, d
    assert d[1] < 1e-6, d


@pytest.mark.slow
def test_liner_film_first_stroke_converges_to_radau():
    """0..180 deg, 3-DOF, the liner film at the estimated stiffness, rtol 1e-8. The liner is exchanged after every
    accepted step (the ends' fill held over a step), a splitting error of first order in the step, so each method's
    trajectory depends on its step sequence, and tightening rtol alone does not make the two meet; capping the steps
    does. Measured, the largest difference over e_t, e_b, phi over each one's range, ROS34PW2 against Radau at equal
    caps of 0.1, 0.05, 0.025 deg: over 0..90 deg 2.3e-3, 4.3e-4, 1.6e-4 (converging); over the whole stroke 2.5e-2,
    2.2e-3, 1.6e-3, largest at 180 deg, where each method differs from itself under halving the cap by more (Radau
    0.05 against 0.025 deg: 5.8e-3; 0.1 against 0.05: 3.3e-2). Asserted: over 0..90 deg the difference falls at least
    twofold from 0.1 to 0.05 deg and is below 1e-3 there; over the whole stroke, at 0.05 deg, it is smaller than
    Radau's own change from 0.1 to 0.05 deg."""
    p = _params("liner-film")
    a, b = {}, {}
    for cap in (0.1, 0.05):
        a[cap] = _stroke(p, "ROS34PW2", 1e-8, max_step_deg=cap)[1]
        b[cap] = _stroke(p, "Radau", 1e-8, max_step_deg=cap)[1]
    half = slice(0, a[0.1].shape[0] // 2)
    d90 = [_rel_diff(a[c][half], b[c][half]) for c in (0.1, 0.05)]
    whole = _rel_diff(a[0.05], b[0.05])
    radau_own = _rel_diff(b[0.1], b[0.05])
    print("liner film", d90, whole, radau_own)
    assert d90[1] < 0.5 * d90[0], d90
    assert d90[1] < 1e-3, d90
    assert whole < radau_own, (whole, radau_own)


def _rigid(supply):
    p = default_params().with_values({**WET, "lube.supply": supply})
    tab, one, n = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    hist, cyc, y, st = run_wet(p, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab)
    assert st[0] == 0
    return hist[:n]


@pytest.mark.parametrize("supply", ["flooded", "liner-film"])
def test_rigid_limit_follows_the_rigid_mass_conserving_run(supply):
    """0..180 deg, 2-DOF, at k = 1e15 Pa/m: e_t, e_b of ROS34PW2 (rtol 1e-6) against the production rigid
    mass-conserving wet run (as tests/analysis/backends/test_wet_dynamic.py's, which measures the scipy path at
    1.18e-8 flooded and 1.40e-8 with the liner film, steps capped at 0.1 deg there; first order in 1/k) within the
    same 2e-8 m (the range of e_t is 2.9e-5 m)."""
    ref = _rigid(supply)
    p = _params(supply, 1e15)
    _, h = _stroke(p, "ROS34PW2", 1e-6, nes=False, max_step_deg=0.1 if supply == "liner-film" else wet.MAX_STEP_DEG)
    err = max(np.abs(h[:, 1] - ref[:, 1]).max(), np.abs(h[:, 2] - ref[:, 2]).max())
    print(supply, err)
    assert np.ptp(ref[:, 1]) > 2e-5
    assert err < 2e-8, err


def test_method_names():
    """ROS34PW2 refuses what it does not offer (scipy's dense output), and an unknown method names the three."""
    p = _params("flooded")
    tab, one, _ = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    with pytest.raises(ValueError, match="dense output"):
        integrate_dynamic(p, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab, method="ROS34PW2",
                          dense=True)
    with pytest.raises(ValueError, match="ROS34PW2"):
        integrate_dynamic(p, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab, method="RK45")


def test_pauses_change_nothing(monkeypatch):
    """The compiled loop returns to Python every PAUSE_STEPS accepted steps (Ctrl-C, progress) and resumes with its
    Jacobian, step size and rejection flag: 0..180 deg flooded at rtol 1e-5 paused every 50 steps against never,
    the same steps, rejections, Jacobians and film solves, the end state and the grid's history equal (to 1e-14
    relative: the same operations in the same order)."""
    from pistones.analysis.backends.ode import content_rosw

    p = _params("flooded")
    out = []
    for pause in (10 ** 9, 50):
        monkeypatch.setattr(content_rosw, "PAUSE_STEPS", pause)
        r, h = _stroke(p, "ROS34PW2", 1e-5)
        out.append((r, h))
    (a, ha), (b, hb) = out
    assert a.stats["steps"] > 200
    for key in ("steps", "rejected", "jacobians", "film_solves"):
        assert a.stats[key] == b.stats[key], key
    np.testing.assert_allclose(b.y_end, a.y_end, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(hb, ha, rtol=1e-14, atol=1e-300)


def test_step_rows_through_run_content(monkeypatch):
    """run_content (the prototype API, one row per accepted step) on ROS34PW2, the rows buffer refilled every 64 rows
    against once: the same rows, one per step plus the start, times increasing, and the film's oil against the
    inflow integral balanced to rounding along the steps (1e-12 asserted)."""
    from pistones.analysis.backends.ode import content_rosw
    from pistones.analysis.backends.ode.content_run import run_content

    p = _params("liner-film")
    r1 = run_content(p, nes=True, deg_end=60.0, method="ROS34PW2", rtol=1e-5)
    monkeypatch.setattr(content_rosw, "ROW_CAP", 64)
    r2 = run_content(p, nes=True, deg_end=60.0, method="ROS34PW2", rtol=1e-5)
    assert r1.success and r2.success
    assert r1.steps > 64 and r1.hist["t"].size == r1.steps + 1
    assert np.all(np.diff(r1.hist["t"]) > 0.0)
    for key in r1.hist:
        np.testing.assert_allclose(r2.hist[key], r1.hist[key], rtol=1e-14, atol=0.0, err_msg=key)
    assert r1.oil_balance_rel() < 1e-12


def test_a_singular_iteration_matrix_is_reported_as_such(monkeypatch):
    """A W whose factorisation fails stops the run with the wet runs' status -6 ("singular iteration matrix", as
    the rigid wet integrator reports it), not as a step size underflow. The compiled loop's Python twin
    (``_segment.py_func``) runs with ``_factor`` made to fail at the first attempt."""
    from pistones.analysis.backends.ode import content_rosw

    monkeypatch.setattr(content_rosw, "_segment", content_rosw._segment.py_func)
    monkeypatch.setattr(content_rosw, "_factor", lambda *a: False)
    p = _params("flooded")
    tab, one, _ = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    r = integrate_dynamic(p, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab, method="ROS34PW2")
    assert r.status == -6, (r.status, r.message)
    assert r.message == "singular iteration matrix"
    assert r.stats["steps"] == 0


def test_fixed_steps_show_order_three():
    """The compiled stepper's order, independently of the controller: flooded, 3-DOF, 0..30 deg, the error test made
    moot (rtol 1e8, every step accepted) so that the steps are the cap's (0.2, 0.1, 0.05, 0.025 deg; the start-up
    steps scale with it), with the Jacobian lagging 16 steps as in production. The differences between successive
    caps fall eightfold, order 3, in the implicit states (e_t, e_b, phi, the contents) and in the explicitly
    integrated work integral alike (a W-method with those rows of J zero): measured ratios 7.8-7.9 (the contents, their largest difference, 8.7-8.8).
    Asserted: each ratio within 6.5..9.5. (With the liner film the exchange between steps is a first-order
    splitting on the liner's grid, and no clean order shows, docs/lubrication.md s.11.3.4.)"""
    p = _params("flooded")
    tab, one, _ = _first_half_turn(p)
    no = np.zeros(1, np.bool_)
    t_stop = np.radians(20.0) / p.engine.omega
    ys = []
    for cap in (0.2, 0.1, 0.05, 0.025):
        r = integrate_dynamic(p, nes=True, schedule=one, eval_mask=no, keep_mask=no, table=tab, method="ROS34PW2",
                              rtol=1e8, atol_mech=1e8 * ode.atol_vector(p), atol_content=1e-3, max_step_deg=cap,
                              t_stop=t_stop)
        assert r.status == 0 and r.stats["rejected"] == 0, r.message
        ys.append(r.y_end)
    content = layout(pack_film_params(p, richardson=False), False)["content"]
    for name, pick in (("e_t", lambda y: y[0]), ("e_b", lambda y: y[1]), ("phi", lambda y: y[2]),
                       ("work", lambda y: y[6]), ("contents", lambda y: y[content])):
        d = [np.abs(pick(ys[i]) - pick(ys[i + 1])).max() for i in range(3)]
        ratios = [d[0] / d[1], d[1] / d[2]]
        print(name, d, ratios)
        assert all(6.5 < q < 9.5 for q in ratios), (name, d, ratios)


def test_error_split_names_the_states_that_bound_the_steps():
    """``stats``' error split (which states' part of the error norm is the larger, a diagnostic): the
    shares lie in [0, 1]; with the mechanical states taken out of the norm (atol 1e30) their share is 0 to
    rounding and the steps are the contents'; with the contents taken out (atol 1e30, the inflow integral's
    with it) it is 1 and no attempt is bound by the film; the split changes no step (the same run twice with
    and without the diagnostics is not available, so: the default run's counts equal a rerun's)."""
    p = _params("liner-film")
    tab, one, _ = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    t_stop = np.radians(20.0) / p.engine.omega

    def run(atol_mech=None, atol_content=None):
        r = integrate_dynamic(p, nes=True, schedule=one, eval_mask=m, keep_mask=m, table=tab, method="ROS34PW2",
                              atol_mech=atol_mech, atol_content=atol_content, t_stop=t_stop)
        assert r.status == 0, r.message
        return r.stats

    base = run()
    assert base["steps"] > 50
    for key in ("error_mech_bound", "error_mech_share"):
        assert 0.0 < base[key] < 1.0, (key, base[key])
    assert base["rejected"] == 0 or 0.0 <= base["rejected_mech_bound"] <= 1.0
    no_mech = run(atol_mech=np.full(6, 1e30))
    assert no_mech["error_mech_bound"] == 0.0 and no_mech["error_mech_share"] < 1e-12
    no_film = run(atol_content=1e30)
    assert no_film["error_mech_bound"] == 1.0 and no_film["error_mech_share"] > 1.0 - 1e-12
    again = run()
    for key in ("steps", "rejected", "film_solves", "error_mech_bound", "error_mech_share"):
        assert again[key] == base[key], key
