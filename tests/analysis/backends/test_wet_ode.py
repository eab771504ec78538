"""The lubricated skirt in the direct ODE (contact.model = "reynolds"): stepper, signs, coupling, outputs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models import equations as eq
from pistones.models.film import skirt as sk
from pistones.models.kinematics import slider_crank

from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import stiff, wet
from pistones.analysis.backends.ode.loop import S_ACCEPTED, S_REJECTED, S_STATUS
from pistones.models.pressure import pressure_table

WET = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1, "run.stat_cycles": 1})


# --------------------------------------------------------------------------- the stepper

def _prothero_robinson(lam):
    # y' = lam (y - sin t) + cos t, y(0) = 0: exact y = sin t for any lam
    def fun(t, y):
        return np.array([lam * (y[0] - math.sin(t)) + math.cos(t)])

    def jac(t, y):
        return np.array([[lam]]), np.array([-lam * math.cos(t) - math.sin(t)])

    return fun, jac


def _errors(fun, jac, steps, **kw):
    return np.array([abs(stiff.solve_fixed(fun, jac, 0.0, [0.0], 1.0, n, **kw)[0][0] - math.sin(1.0)) for n in steps])


def test_ros34pw2_order_three_on_a_nonstiff_problem():
    fun, jac = _prothero_robinson(-1.0)
    err = _errors(fun, jac, (20, 40, 80, 160))
    order = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(order - 3.0) < 0.1), order


def test_w_method_keeps_its_order_with_a_wrong_jacobian_and_no_time_derivative():
    # the property the wet model relies on (differenced displacement columns, T = 0)
    fun, _ = _prothero_robinson(-1.0)

    def rough(t, y):
        return np.array([[-0.5]]), np.zeros(1)

    err = _errors(fun, rough, (20, 40, 80, 160), with_t=False)
    order = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(order - 3.0) < 0.1), order


def test_ros34pw2_is_accurate_and_stable_on_a_very_stiff_problem():
    # lam h = -1e6 .. -1e8: L-stability keeps it bounded; Prothero-Robinson's known order
    # reduction leaves second order, with errors far below h^3 of the smooth solution
    for lam in (-1e6, -1e9):
        fun, jac = _prothero_robinson(lam)
        err = _errors(fun, jac, (20, 40, 80))
        order = np.log2(err[:-1] / err[1:])
        assert err.max() < 1e-9 and np.all(order > 1.7), (lam, err, order)


def test_lu_matches_numpy():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6)) + 6 * np.eye(6)
    b = rng.normal(size=6)
    LU = A.copy()
    piv = np.zeros(6, dtype=np.int64)
    assert stiff.lu_factor(LU, 6, piv)
    x = b.copy()
    stiff.lu_solve(LU, 6, piv, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12)


# --------------------------------------------------------------------------- the kernel and the signs

def _kernel_setup(params=WET, nes=True):
    P = eq.pack_params(params, nes)
    tab = pressure_table(params)
    FP = sk.pack_film_params(params)
    return P, tab, FP, sk.film_work(FP), np.zeros(sk.N_OUT), np.zeros(eq.N_OUT_FILM)


def test_split_kernel_is_the_dry_kernel():
    # evaluate_given_loads with the Hertz resultants reproduces evaluate's rows bit for bit
    P, tab, *_ = _kernel_setup(default_params())
    rng = np.random.default_rng(0)
    c = default_params().contact.clearance
    for _ in range(20):
        y = np.zeros(ode.N_STATE)
        y[:6] = rng.normal(size=6) * [1.3 * c, 1.3 * c, 0.2, 0.05, 0.05, 5.0]
        t = rng.uniform(0, 0.01)
        dry = np.zeros(eq.N_OUT)
        eq.evaluate(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0, dry)
        fa, fb, fc, fd = dry[3:7]
        ls, a = default_params().piston.skirt_length, default_params().piston.a
        sum_f, m_c = -fa + fb - fc + fd, (-fa + fb) * a - (-fc + fd) * (ls - a)
        out = np.zeros(eq.N_OUT)
        eq.evaluate_given_loads(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0, sum_f, m_c, 0.0, out)
        assert np.array_equal(out[[0, 1, 2, 7, 8, 9, 10]], dry[[0, 1, 2, 7, 8, 9, 10]])


def test_friction_enters_the_rod_force_with_minus_tan_phi():
    # 2-DOF: the side force is (F_G - F_fric + m G) tan(phi) exactly (with the pendulum its
    # inertia term also moves, through gamma'')
    P, tab, FP, fw, fo, out = _kernel_setup(nes=False)
    p = WET
    c = p.contact.clearance
    y = np.zeros(wet.N_STATE)
    y[:6] = [0.6 * c, -0.4 * c, 0.02, 0.01, -0.02, 1.0]
    for t in (0.002, 0.011, 0.023, 0.031):              # up and down strokes, both rod sides
        eq.evaluate_film(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0, FP, fw, fo, out)
        _, xd, _, tphi = slider_crank(p.engine.omega * t, p.engine.omega, p.engine.crank_radius, p.engine.conrod)
        ff = out[eq.O_F_FRIC]
        # friction opposes the sliding; the power it takes is positive
        assert ff * xd < 0.0 and out[eq.O_POWER] == pytest.approx(-ff * xd) and out[eq.O_POWER] > 0.0
        ref = np.zeros(eq.N_OUT)
        eq.evaluate_given_loads(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0,
                                fo[sk.OUT_F_LAT], fo[sk.OUT_M_PIN], 0.0, ref)
        # side force R_x tan(phi) changes by exactly -F_fric tan(phi) (docs/lubrication.md s.4)
        assert out[8] - ref[8] == pytest.approx(-ff * tphi, rel=1e-9, abs=1e-9)
        # moving up, friction is +F_f tan(phi): the paper's -/+ F_f tan(phi) with F_f >= 0
        assert math.copysign(1.0, out[8] - ref[8]) == math.copysign(1.0, xd * tphi)


def test_friction_moment_tilts_the_top_toward_the_loaded_side_when_moving_up():
    # skirt pressed on TS over its whole length, piston moving up: friction on the TS
    # surface pulls it down, so the top tilts toward TS: M_fric > 0 (docs/lubrication.md s.4)
    FP = sk.pack_film_params(WET)
    fw = sk.film_work(FP)
    fo = np.zeros(sk.N_OUT)
    c = WET.contact.clearance
    sk.skirt_film_loads(0.9 * c, 0.9 * c, 0.0, 0.0, 8.0, FP, fw, fo)
    assert fo[sk.OUT_F_FRIC] < 0.0 and fo[sk.OUT_M_FRIC] > 0.0
    # M_fric ~ (B/2)(-F_f,TS + F_f,ATS) weighted by cos(psi) over the 70 deg arcs (arc mean 0.94)
    lever = 0.5 * WET.engine.bore * (-fo[sk.OUT_FF_TS] + fo[sk.OUT_FF_ATS])
    assert 0.9 * lever < fo[sk.OUT_M_FRIC] < lever
    sk.skirt_film_loads(0.9 * c, 0.9 * c, 0.0, 0.0, -8.0, FP, fw, fo)      # moving down: reversed
    assert fo[sk.OUT_F_FRIC] > 0.0 and fo[sk.OUT_M_FRIC] < 0.0


def test_equivalent_corner_loads_have_the_film_resultants():
    FP = sk.pack_film_params(WET)
    fw = sk.film_work(FP)
    fo = np.zeros(sk.N_OUT)
    c = WET.contact.clearance
    ls, a = WET.piston.skirt_length, WET.piston.a
    for s in ((0.8 * c, 0.3 * c, 0.01, -0.02, 6.0), (-0.7 * c, 0.9 * c, -0.01, 0.0, -3.0)):
        sk.skirt_film_loads(*s, FP, fw, fo)
        fa, fb, fc, fd = eq.equivalent_corner_loads(fo[sk.OUT_W_TS], fo[sk.OUT_W_ATS], fo[sk.OUT_M_TS],
                                                    fo[sk.OUT_M_ATS], ls, a)
        assert -fa + fb - fc + fd == pytest.approx(fo[sk.OUT_F_LAT], rel=1e-12, abs=1e-9)
        m_lat = fo[sk.OUT_M_PIN] - fo[sk.OUT_M_FRIC]
        assert (-fa + fb) * a - (-fc + fd) * (ls - a) == pytest.approx(m_lat, rel=1e-10, abs=1e-9)
        assert min(fa, fb, fc, fd) > -1e-6 * (fo[sk.OUT_W_TS] + fo[sk.OUT_W_ATS])


def test_jacobian_velocity_columns_match_finite_differences_of_the_full_model():
    P, tab, FP, fw, fo, out = _kernel_setup()
    args = wet.make_args(P, tab, FP, fw)
    c = WET.contact.clearance
    y = np.zeros(wet.N_STATE)
    y[:6] = [0.7 * c, -0.2 * c, 0.01, 0.004, -0.003, 0.5]
    t = 0.004
    f0 = np.zeros(wet.N_STATE)
    wet.rhs(t, y, args, f0, True)
    fbase = args[8].copy()
    J = np.zeros((6, 6))
    wet.jacobian(t, y, f0, fbase, args, J, np.zeros((3, eq.N_OUT_FILM)))
    for k in range(6):
        d = 1e-7 * max(abs(y[k]), 1e-3) if k >= 3 else 1e-10
        yp, ym = y.copy(), y.copy()
        yp[k] += d
        ym[k] -= d
        fp, fm = np.zeros(wet.N_STATE), np.zeros(wet.N_STATE)
        wet.rhs(t, yp, args, fp, False)
        wet.rhs(t, ym, args, fm, False)
        col = (fp[:6] - fm[:6]) / (2 * d)
        np.testing.assert_allclose(J[:, k], col, rtol=2e-3, atol=1e-6 * np.abs(col).max() + 1e-9)


# --------------------------------------------------------------------------- runs

@pytest.fixture(scope="module")
def wet_run_2dof():
    from pistones.analysis.backends.ode.run import simulate

    return simulate(WET, nes=False, store="all")


def test_wet_run_outputs(wet_run_2dof):
    res = wet_run_2dof
    assert res.success, res.message
    h = res.history
    for k in ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric"):
        assert k in h and h[k].attrs["units"] and np.isfinite(h[k].values).all()
    s = res.summary()
    film = s["film"]
    assert film["min_film_thickness"] == pytest.approx(min(float(h["h_min_TS"].min()), float(h["h_min_ATS"].min())), rel=1e-3)
    assert 0.0 < film["min_film_thickness"] < WET.contact.clearance
    # the coupled friction's mean power equals the history's -F_fric x_pin' averaged over the cycle
    p_grid = float(np.mean(-h["F_fric"].values * h["x_pin_dot"].values))
    assert film["power_loss_mean"] == pytest.approx(p_grid, rel=2e-3)
    assert s["metrics"]["power_loss_mean"] > 0.0
    assert s["plausibility"]["lambda_min"] > 0.0


@pytest.mark.slow
def test_wet_first_power_stroke_matches_scipy_radau(wet_run_2dof):
    from scipy.integrate import solve_ivp

    from pistones.analysis.backends.ode.wet_run import python_rhs_wet

    h = wet_run_2dof.history
    m = h["crank_angle_deg"].values <= 60.0
    t = h["time"].values[m]
    f, jac = python_rhs_wet(WET, nes=False)
    r = solve_ivp(f, (0.0, t[-1]), np.zeros(6), method="Radau", rtol=1e-10, atol=0.01 * ode.atol_vector(WET),
                  jac=jac, dense_output=True)
    assert r.success
    ref = r.sol(t)
    # rtol 1e-8, atol 1e-12 m: the measured gap over the whole stroke is 1.3e-11 m
    for i, k in enumerate(("e_t", "e_b")):
        assert np.abs(h[k].values[m] - ref[i]).max() < 5e-11, k


def test_wet_grid_interpolation_against_full_film_solves(wet_run_2dof):
    # the grid's accelerations use film loads interpolated between step ends; compare with
    # the full kernel at the grid states
    h = wet_run_2dof.history
    P, tab, FP, fw, fo, out = _kernel_setup(nes=False)
    idx = np.arange(0, h.sizes["crank_angle_deg"], 37)
    err, scale = [], []
    for j in idx:
        y = np.zeros(wet.N_STATE)
        y[:6] = [h[k].values[j] for k in ("e_t", "e_b", "gamma", "e_t_dot", "e_b_dot", "gamma_dot")]
        t = h["time"].values[j]
        off = 0.0 if h["crank_angle_deg"].values[j] < 180.0 else 720.0
        eq.evaluate_film(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, off, FP, fw, fo, out)
        err.append([h["e_t_ddot"].values[j] - out[0], h["e_b_ddot"].values[j] - out[1],
                    h["W_TS"].values[j] - out[eq.O_W_TS], h["F_fric"].values[j] - out[eq.O_F_FRIC]])
        scale.append([abs(out[0]), abs(out[1]), abs(out[eq.O_W_TS]), abs(out[eq.O_F_FRIC])])
    err, scale = np.abs(np.array(err)), np.array(scale)
    top = scale.max(axis=0)
    # measured: accelerations within 1 % of their range, loads within 0.1 %
    assert np.all(err.max(axis=0) <= [0.01 * top[0], 0.01 * top[1], 1e-3 * top[2], 1e-3 * top[3]]), err.max(axis=0) / top


def test_wet_run_is_deterministic():
    from pistones.analysis.backends.ode.wet_run import run_wet

    p = WET.with_values({"solver.rtol": 1e-5, "solver.atol": 1e-9})
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one = np.ones(1, np.bool_)
    a = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab)
    b = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1], equal_nan=True)


def test_atol_vector_override_is_the_default_when_equal_and_acts_when_not():
    """``run_wet(atol_vector=...)`` (the error-weights study's, docs/convergence.md): the parameters' own vector gives
    the same run bit for bit; loosening the skirt rates' tolerance takes fewer steps; a malformed vector is
    refused naming it."""
    from pistones.analysis.backends.ode.wet_run import run_wet

    p = WET.with_values({"solver.rtol": 1e-5, "solver.atol": 1e-9})
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one = np.ones(1, np.bool_)
    w = ode.atol_vector(p)
    a = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab)
    b = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab, atol_vector=w)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1], equal_nan=True)
    loose = w.copy()
    loose[3:5] *= 1e3
    c = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab, atol_vector=loose)
    assert c[3][S_ACCEPTED] < a[3][S_ACCEPTED]
    with pytest.raises(ValueError, match="atol_vector"):
        run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab, atol_vector=w[:5])
    with pytest.raises(ValueError, match="atol_vector"):
        run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab, atol_vector=loose * np.inf)
    with pytest.raises(ValueError, match="not both"):
        run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=one, table=tab, atol=1e-9, atol_vector=w)


def test_failed_wet_run_is_recorded(monkeypatch):
    from pistones.analysis.backends.ode import wet_run

    monkeypatch.setattr(wet_run, "MAX_STEPS_PER_CYCLE", 50)
    res = wet_run.simulate_wet(WET, nes=False)
    assert not res.success and res.message == "too many steps"
    assert np.isnan(res.cycle_metrics["min_film_thickness"].values).all()


def test_cache_key_keeps_wet_runs_apart():
    from pistones.analysis.study.cache import task_inputs, task_key

    dry = default_params()
    keys = {task_key(task_inputs(p, nes=nes, backend="ode", code="c", pressure="wiebe", model_sha=None))
            for p in (dry, dry.with_values({"contact.model": "reynolds"}),
                      dry.with_values({"contact.model": "reynolds", "lube.n_axial": 32}),
                      dry.with_values({"contact.model": "reynolds", "lube.arc_deg": 60.0}))
            for nes in (False, True)}
    assert len(keys) == 8


def test_film_block_covers_the_cycles_of_metrics_stats():
    """The film block's mean power is metrics_stats' mean (same cycles, transient left out),
    and its minimum film is the smallest of exactly those cycles' values."""
    from pistones.analysis.backends.ode.run import simulate

    res = simulate(WET.with_values({"run.cycles": 3, "run.stat_cycles": 2}), nes=False, store="none")
    s = res.summary()
    film, stats = s["film"], s["metrics_stats"]
    assert film["cycles"] == stats["cycles"] == [2, 3]
    assert film["power_loss_mean"] == pytest.approx(stats["power_loss_mean"]["mean"], rel=1e-12)
    per = film["min_film_thickness_per_cycle"]
    assert sorted(per) == [1, 2, 3]                    # every evaluated cycle is listed
    assert film["min_film_thickness"] == min(per[2], per[3])
    assert s["plausibility"]["min_film_thickness"] == min(per.values())   # the check sees all of them


# --------------------------------------------------------------------------- issue 26: tolerance key, Jacobian reuse

def _short_wet(p, deg=60.0):
    """The first ``deg`` of the first cycle: schedule, masks and table for :func:`run_wet`."""
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    n = int(round(deg / p.run.output_step_deg))
    short = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t0[:1] + n * s.grid_dt, seg_off=s.seg_off[:1],
                       seg_cycle=s.seg_cycle[:1], seg_j0=s.seg_j0[:1], seg_j1=s.seg_j0[:1] + n + 1)
    return short, tab


def test_factorisations_count_at_least_one_per_side_and_grid_of_every_stage_and_step_end():
    from pistones.analysis.backends.ode.wet_run import run_wet

    one, none = np.ones(1, np.bool_), np.zeros(1, np.bool_)
    sched, tab = _short_wet(WET, 20.0)
    st = run_wet(WET, nes=False, schedule=sched, eval_mask=one, keep_mask=none, table=tab)[3]
    counted = 3 * (st[S_ACCEPTED] + st[S_REJECTED]) + st[S_ACCEPTED]     # stages, step ends
    assert 4 * counted <= st[wet.S_FACT] <= 4 * 3 * counted        # 2 sides x 2 grids, warm-started


def test_reused_jacobian_reaches_the_same_metrics_within_the_tolerance():
    """W-method Jacobian reuse (velocity columns every 3rd step, issue 26 item 3): a different
    step sequence, the same first-cycle metrics to within the tolerance's own error (measured:
    8.5e-5 relative at most over 3 cycles, the 1e-8 run against 1e-10 errs by up to 4e-4)."""
    from pistones.analysis.backends.ode.wet_run import run_wet

    p = WET
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one, none = np.ones(1, np.bool_), np.zeros(1, np.bool_)
    a = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=none, table=tab)
    b = run_wet(p, nes=True, schedule=sched, eval_mask=one, keep_mask=none, table=tab, jac_vel_every=3)
    assert a[3][S_STATUS] == 0 and b[3][S_STATUS] == 0
    assert a[3][S_ACCEPTED] != b[3][S_ACCEPTED]            # really another step sequence
    f = wet.CYCLE_FIELDS_WET
    for k in ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "et_ts", "et_ats", "power_loss_mean",
              "min_film_thickness", "gamma_amplitude"):
        i = f.index(k)
        assert abs(b[1][0, i] - a[1][0, i]) <= 1e-3 * abs(a[1][0, i]), k
    assert np.abs(b[2][:2] - a[2][:2]).max() < 1e-9                # end state within 1 nm
