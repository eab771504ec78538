"""The prototype coupled run with the content film (analysis/backends/ode/content_run.py): oil balance, rigid limit."""
import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.pressure import pressure_table
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode.content_run import run_content
from pistones.analysis.backends.ode.wet_run import run_wet

BASE = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                     "lube.supply": "flooded", "lube.richardson": 0, "run.cycles": 1})


def test_oil_is_conserved_at_the_estimated_stiffness():
    """k = 7.6e10, the first 60 deg: the oil in the film changes by the integrated edge inflow.
    BDF keeps this linear invariant to the Newton iteration's rounding: measured ~1e-15 of the oil
    (asserted 1e-10), while the oil itself changes by more than 1 %."""
    r = run_content(BASE, deg_end=60.0, rtol=1e-6)
    assert r.success, r.message
    v = r.hist["oil_volume"]
    assert abs(v[-1] - v[0]) / v[0] > 1e-2 or np.ptp(v) / v[0] > 1e-2
    assert r.oil_balance_rel() < 1e-10
    # the film carries load and the wall deflects: the thinnest film is the deformed gap's
    assert np.abs(r.hist["F_lat"]).max() > 100.0


def _production_first_half_turn():
    # the production wet run (rigid, mass-conserving, flooded, no Richardson) over its first segment, 0..180 deg
    tab = pressure_table(BASE)
    s = ode.cycle_schedule(BASE, tab, 1)
    assert s.seg_t1[0] == pytest.approx(BASE.engine.cycle_time / 4.0)
    one = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t1[:1], seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                     seg_j0=s.seg_j0[:1], seg_j1=s.seg_j1[:1], n_cycles=1)
    m = np.ones(1, np.bool_)
    hist, cyc, y, st = run_wet(BASE, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab)
    assert st[0] == 0
    n = int(s.seg_j1[0])
    return hist[:n, 0], hist[:n, 1], hist[:n, 2]


def test_stiff_wall_follows_the_rigid_mass_conserving_run():
    """0..180 deg (first power stroke up to the pressure table's break), 2-DOF: e_t, e_b of the content run
    against the production rigid mass-conserving wet run (rtol 1e-8). Measured: max |de| = 1.116e-6,
    1.177e-7, 1.177e-8 m at k = 1e13, 1e14, 1e15 (the range of e_t is 2.9e-5 m), the same to four digits
    at rtol 1e-8 (1e13) and 1e-7 (1e14): the 1/k of the wall, first order. Asserted at 1e13 and 1e14: below 1.5e-6 and 1.5e-7 m,
    ratio 7-13."""
    t, et, eb = _production_first_half_turn()
    errs = []
    for k in (1e13, 1e14):
        r = run_content(BASE, k=k, deg_end=180.0, rtol=1e-6, dense=True)
        assert r.success, r.message
        Y = r.at(t)
        errs.append(max(np.abs(Y[0] - et).max(), np.abs(Y[1] - eb).max()))
    assert errs[0] < 1.5e-6 and errs[1] < 1.5e-7, errs
    assert 7.0 < errs[0] / errs[1] < 13.0, errs
    assert np.ptp(et) > 2e-5          # the skirt crosses the clearance: a real trajectory to follow


def test_script_refuses_bad_input_with_exit_2(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[3] / "scripts" / "elastic_content_run.py"
    out = tmp_path / "r.json"
    for args in (["--cycles", "0"], ["--k", "-1"], ["--k", "inf"], ["--k", "1e20"], ["--rigid-k", "nan"],
                 ["--rtol", "2"], ["--atol-content", "inf"], ["--set", "lube.skirt_stiffness=-1", "--bench"],
                 ["--set", "nonsense", "--bench"]):
        r = subprocess.run([sys.executable, str(script), *args, "--out", str(out)], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and args[0] in r.stderr
        assert not out.exists()
    # an --out whose directory does not exist is refused before any run
    r = subprocess.run([sys.executable, str(script), "--out", str(tmp_path / "missing" / "r.json")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--out" in r.stderr, r.stderr
    assert not (tmp_path / "missing").exists()


@pytest.mark.parametrize("k", [0.0, -1.0, float("inf"), float("nan")])
def test_run_content_refuses_a_stiffness_it_cannot_use(k):
    # 1/k = 0 would divide by zero in the kernel's p = (h - h_r) / (1/k)
    with pytest.raises(ValueError, match="stiffness"):
        run_content(BASE, k=k, deg_end=1.0)


def test_inflow_tolerance_counts_the_film_area_once():
    """The inflow integral's atol is the contents' times both whole sides' area: the sum of the unknown and edge
    control volumes of the four half grids (content.node_areas with the edges' half cells), 2 R arc L_s."""
    from pistones.analysis.backends.ode.content_run import film_area
    from pistones.models.film import content as C
    from pistones.models.film import skirt as sk

    FP = sk.pack_film_params(BASE, richardson=False)
    m, ny = int(FP[sk.FP_NC]) // 2, int(FP[sk.FP_NY])
    dx = FP[sk.FP_R] * 2.0 * FP[sk.FP_HALF_ARC] / (2 * m)
    dy = FP[sk.FP_LS] / ny
    # a half grid's nodes own (m dx) x (ny dy): interior dx dy, edges and the axis half, corners a quarter
    wi = np.r_[0.5, np.ones(m - 1), 0.5]
    wj = np.r_[0.5, np.ones(ny - 1), 0.5]
    half = float(np.outer(wi, wj).sum()) * dx * dy
    assert film_area(FP) == pytest.approx(4.0 * half, rel=1e-14)
    assert film_area(FP) == pytest.approx(2.0 * 0.5 * BASE.engine.bore * np.radians(BASE.lube.arc_deg)
                                          * BASE.piston.skirt_length, rel=1e-12)


def test_at_returns_the_state_from_the_dense_output():
    """ContentRunResult.at: the full state (n_state rows) inside the run, NaN outside; at the last step the state is
    the run's end."""
    r = run_content(BASE, deg_end=2.0, dense=True)
    t_end = r.hist["t"][-1]
    Y = r.at([0.5 * t_end, t_end, 2.0 * t_end])
    assert Y.shape == (r.n_state, 3)
    assert np.allclose(Y[:, 1], r.run.y_end, rtol=1e-12, atol=1e-300) and np.isnan(Y[:, 2]).all()


@pytest.mark.parametrize("supply", ["flooded", "liner-film"])
def test_analytic_jacobian_agrees_with_the_differenced_one(supply):
    """_jac_analytic against _jac_dense (every column by one-sided differences of dynamic_rhs) at the state 20 deg
    into a 3-DOF run (grid 8 x 8, the estimated stiffness): the mechanical columns are the same differences (bit for
    bit, but for the inflow row, which the analytic one sums from the content rows); the content block, the
    mechanical rows' content columns and the inflow row agree to the differences' truncation. Measured relative
    to each block's largest entry: 8e-8, 1.4e-6..2.0e-6, 4e-8..1.6e-7 (asserted 1e-6, 2e-5, 1e-6)."""
    from pistones.analysis.backends.ode.content_run import (_g_ends, _jac_analytic, _jac_dense, _x_top, dynamic_rhs,
                                                            integrate_dynamic)
    from pistones.models.equations import N_OUT_FILM, pack_params
    from pistones.models.film import content_skirt as cs
    from pistones.models.film.skirt import N_OUT, pack_film_params

    p = BASE.with_values({"lube.skirt": "elastic", "lube.elasticity": "dynamic", "lube.supply": supply,
                          "solver.rtol": 1e-6, "lube.n_circ": 8, "lube.n_axial": 8})
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    t1 = 20.0 / 720.0 * p.engine.cycle_time
    no = np.zeros(1, bool)
    r = integrate_dynamic(p, nes=True, schedule=ode.schedule_window(s, 0.0, t1), eval_mask=no, keep_mask=no,
                          table=tab)
    assert r.status == 0, r.message
    y = r.y_end
    FP, P = pack_film_params(p, richardson=False), pack_params(p, True)
    g = np.zeros(4)
    if supply == "liner-film":
        _g_ends(FP, r.liner, _x_top(t1, P, FP), g)
    n, nc = y.size, cs.n_content(FP)
    args = (P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, float(s.seg_off[0]), FP, 1.0 / p.lube.skirt_stiffness,
            cs.content_work(FP), np.zeros(N_OUT), np.zeros(N_OUT_FILM), np.zeros(cs.N_EXTRA), g,
            supply == "liner-film")
    f0 = np.zeros(n)
    dynamic_rhs(t1, y, *args, f0)
    scale = np.ones(n)
    scale[:3], scale[3:6], scale[11:11 + nc] = 1e-11, 1e-8, 1e-13
    Jd, Ja = np.full((n, n), np.nan), np.full((n, n), np.nan)        # both fill every entry
    _jac_dense(t1, y, f0, *args, scale, 11 + nc, Jd)
    _jac_analytic(t1, y, f0, *args, scale, Ja, np.zeros((5, 5, 9)), np.zeros((6, 5, 9)), np.zeros((3, nc)))
    iq = 11 + nc
    keep = np.arange(n) != iq
    assert np.array_equal(Jd[keep, :6], Ja[keep, :6])
    c = slice(11, 11 + nc)

    def rel(a, b):
        return np.abs(a - b).max() / np.abs(b).max()

    assert rel(Jd[c, c], Ja[c, c]) < 1e-6
    for row in (3, 4, 5):
        assert rel(Jd[row, c], Ja[row, c]) < 2e-5
    assert rel(Jd[iq], Ja[iq]) < 1e-6
    assert np.all(Jd[:, 6:11] == 0.0) and np.all(Ja[:, 6:11] == 0.0)      # nothing depends on the quadratures


@pytest.mark.parametrize("catol", [None, 1e-11])
def test_contents_tolerance_is_solver_content_atol(catol):
    """The contents' atol (and the inflow integral's, times the film area) is ``solver.content_atol`` unless the caller
    passes one; docs/convergence.md ("The content film's tolerance") studies its value."""
    from pistones.analysis.backends.ode.content_run import film_area, layout, run_setup
    from pistones.models.film import skirt as sk

    p = BASE.with_values({"lube.skirt": "elastic", "lube.elasticity": "dynamic",
                          **({} if catol is None else {"solver.content_atol": catol})})
    want = 1e-13 if catol is None else catol
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, 1)
    one = np.ones(1, np.bool_)
    kw = dict(nes=False, schedule=sched, eval_mask=one, keep_mask=one, table=tab, k=None, y0=None, liner0=None,
              atol_mech=None, rtol=None, max_step_deg=0.5, max_steps=None)
    S = run_setup(p, atol_content=None, **kw)
    FP = sk.pack_film_params(p, richardson=False)
    lay = layout(FP, False)
    assert np.all(S.atol[lay["content"]] == want)
    assert S.atol[lay["inflow"]] == pytest.approx(want * film_area(FP), rel=1e-15)
    assert np.all(run_setup(p, atol_content=3e-12, **kw).atol[lay["content"]] == 3e-12)
