"""The content film as the direct ODE's wet run (lube.elasticity = "dynamic", analysis/backends/ode/content_run.py):
the rigid limit against the production rigid mass-conserving run, flooded and with the liner film, its oil balance,
the per-cycle metrics, the CLI. docs/lubrication.md s.11.3.4."""
import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.film.skirt import pack_film_params
from pistones.models.pressure import pressure_table
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode import wet
from pistones.analysis.backends.ode.content_run import integrate_dynamic, layout
from pistones.analysis.backends.ode.wet_run import run_wet, simulate_wet

WET = {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.richardson": 0, "run.cycles": 1}


def _params(supply, **more):
    return default_params().with_values({**WET, "lube.supply": supply, **more})


def _first_half_turn(params):
    """The schedule's first segment (0..180 deg, to the pressure table's break), its grid evaluated and stored."""
    tab = pressure_table(params)
    s = ode.cycle_schedule(params, tab, 1)
    assert s.seg_t1[0] == pytest.approx(params.engine.cycle_time / 4.0)
    one = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t1[:1], seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                     seg_j0=s.seg_j0[:1], seg_j1=s.seg_j1[:1], n_cycles=1)
    return tab, one, int(s.seg_j1[0])


def _rigid(supply):
    p = _params(supply)
    tab, one, n = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    hist, cyc, y, st = run_wet(p, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab)
    assert st[0] == 0
    return hist[:n]


def _dynamic(supply, k, nes=False, max_step_deg=wet.MAX_STEP_DEG):
    p = _params(supply, **{"lube.skirt": "elastic", "lube.elasticity": "dynamic", "lube.skirt_stiffness": k})
    tab, one, n = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    r = integrate_dynamic(p, nes=nes, schedule=one, eval_mask=m, keep_mask=m, table=tab, rtol=1e-6,
                          max_step_deg=max_step_deg)
    assert r.status == 0, r.message
    return r, r.hist[:n]


@pytest.mark.parametrize("supply", ["flooded", "liner-film"])
def test_rigid_limit_follows_the_rigid_mass_conserving_run(supply):
    """0..180 deg, 2-DOF, on the output grid: e_t, e_b of the dispatched run's engine against the production rigid
    mass-conserving wet run (rtol 1e-8, Richardson off, the same supply). First order in 1/k.

    Measured (max |de| over e_t, e_b, m; the range of e_t is 2.9e-5 m): flooded 1.116e-6, 1.177e-7, 1.176e-8 at
    k = 1e13, 1e14, 1e15; liner film (steps capped at 0.1 deg) 1.50e-6, 1.58e-7, 1.40e-8 on Radau, 1.50e-6, 1.57e-7,
    1.62e-8 on ROS34PW2 (the liner film's default since 22cdf87). The liner film's exchange
    after each accepted step holds the ends' fill over the step, first order in the step: at the default 0.5 deg cap
    the 1e15 run sits 4.2e-8 off (1.8e-8 with BDF's step sequence), so the supply's runs here use 0.1 deg."""
    ref = _rigid(supply)
    errs = []
    for k in (1e13, 1e14, 1e15):
        _, h = _dynamic(supply, k, max_step_deg=0.1 if supply == "liner-film" else wet.MAX_STEP_DEG)
        assert np.array_equal(h[:, 0], ref[:, 0])
        errs.append(max(np.abs(h[:, 1] - ref[:, 1]).max(), np.abs(h[:, 2] - ref[:, 2]).max()))
    print(supply, errs)
    assert np.ptp(ref[:, 1]) > 2e-5          # the skirt crosses the clearance: a real trajectory to follow
    assert errs[0] < 2e-6 and errs[1] < 2e-7 and errs[2] < 2e-8, errs
    assert 7.0 < errs[0] / errs[1] < 13.0 and 7.0 < errs[1] / errs[2] < 13.0, errs


def _dyn_params(supply, k, **more):
    return _params(supply, **{"lube.skirt": "elastic", "lube.elasticity": "dynamic", "lube.skirt_stiffness": k,
                              "solver.rtol": 1e-6, **more})


def test_dispatched_run_with_the_liner_film_conserves_oil():
    """simulate_wet with lube.elasticity = dynamic, one 2-DOF cycle at the estimated stiffness with the liner film:
    a SimulationResult with the wet run's history channels and the mass-conserving run's cycle metrics; the film's
    own balance and the whole one (film + liner - side leakage) close to rounding: measured ~1e-15
    (asserted 1e-12), with oil leaving sideways (1.5e-9 m^3) and the liner changing (mean 2 -> 4.1 um)."""
    from pistones.analysis.backends.result import FILL_METRICS, FILM_METRICS, SUPPLY_METRICS

    p = _dyn_params("liner-film", 7.6e10)
    r = simulate_wet(p)
    assert r.success, r.message
    assert set(wet.CHANNELS_WET) <= set(r.history.data_vars)
    cm = r.cycle_metrics
    for key in (*FILM_METRICS, *FILL_METRICS, *SUPPLY_METRICS, "power_loss_mean", "et_acc_max", "noi_top", "et_ts"):
        assert key in cm and np.isfinite(cm[key].values).all(), key
    assert float(cm["oil_balance_rel_residual"][0]) < 1e-12
    assert float(cm["mass_balance_rel_residual"][0]) < 1e-12
    assert float(cm["oil_side_leakage"][0]) > 1e-10
    assert float(cm["liner_film_mean"][0]) != pytest.approx(p.lube.liner_film, rel=1e-3)
    assert 0.0 < float(cm["min_fill_fraction"][0]) < 1.0
    assert 0.0 < float(cm["asperity_share"][0]) < 1.0
    assert r.stats["liner_deficit"] == 0.0
    # the history's film minimum is the kernel's deformed gap, which the per-cycle minimum folds
    h = r.history
    assert float(cm["min_film_ts"][0]) <= float(h["h_min_TS"].min()) + 1e-15
    st = r.film_state
    assert st["liner"].shape == (2, st["liner_x"].size) and "content_end" in st and "y_end" not in st
    # the end state is the liner's and the film's: their oil is what the cycle's balance ends on
    from pistones.models.film.skirt import pack_film_params
    from pistones.models.film.supply import liner_oil_volume

    FP = pack_film_params(p, richardson=False)
    assert liner_oil_volume(FP, st["liner"].ravel()) == pytest.approx(float(cm["liner_oil_volume"][0]), rel=1e-14)


@pytest.mark.slow
def test_cli_simulate_dynamic_writes_the_standard_outputs(tmp_path):
    """`pistones simulate --backend ode --nes` with lube.elasticity = dynamic and the liner film (one cycle, the film
    grid 8 x 8, rtol 1e-6 to stay small): exit 0, summary.json with the film block and the balances, the history,
    the film figures (film_fill.png and film_maps.png from the content film's extra cycle, liner_film.png). ~30 s."""
    import json

    from pistones.analysis.cli.main import main

    out = tmp_path / "o"
    sets = ["contact.model=reynolds", "lube.cavitation=mass-conserving", "lube.skirt=elastic",
            "lube.elasticity=dynamic", "lube.supply=liner-film", "solver.rtol=1e-6", "lube.n_circ=8", "lube.n_axial=8"]
    args = ["simulate", "--backend", "ode", "--nes", "--cycles", "1", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["success"] and doc["model"] == "3dof-nes"
    m = doc["metrics"]
    assert m["mass_balance_rel_residual"] < 1e-12 and m["oil_balance_rel_residual"] < 1e-12
    assert 0.0 < m["min_film_thickness"] < doc["params"]["contact"]["clearance"]
    assert "liner_film_end" in doc["film"] and doc["solver"]["integrator"] == "ros34pw2"
    assert doc["solver"]["content_atol"] == doc["params"]["solver"]["content_atol"] == 1e-13
    for f in ("timeseries.nc", "film_fill.png", "film_maps.png", "liner_film.png", "film_history.png",
              "eccentricities.png"):
        assert (out / f).stat().st_size > 0, f


@pytest.mark.slow
def test_cycle_metrics_at_a_stiff_wall_are_the_rigid_runs():
    """One 2-DOF flooded cycle, Richardson off: the dynamic run at k = 1e15 (rtol 1e-6) against the production rigid
    mass-conserving run (rtol 1e-8). Measured relative gaps: contact works 6e-5..2e-4, friction power 7e-5, smallest
    fill 2.8e-4, thinnest film 1.2e-3 (the content film's is its smallest node, the rigid run's the surface's exact
    minimum). The acceleration peaks differ by 7-13 % (the rigid run's switching cells, docs/lubrication.md
    s.11.2.1: not converged in its grid) and are not compared. ~20-40 s."""
    base = _params("flooded")
    rig = simulate_wet(base)
    dyn = simulate_wet(_dyn_params("flooded", 1e15))
    assert rig.success and dyn.success
    a, b = rig.cycle_metrics, dyn.cycle_metrics
    for key, tol in (("et_ts", 1e-3), ("et_ats", 1e-3), ("et_ts_loading", 1e-3), ("et_ats_loading", 1e-3),
                     ("power_loss_mean", 1e-3), ("min_fill_fraction", 2e-3), ("min_film_thickness", 3e-3),
                     ("min_film_ts", 3e-3), ("min_film_ats", 3e-3)):
        assert float(b[key][0]) == pytest.approx(float(a[key][0]), rel=tol), key
    for key in ("noi_top", "noi_bottom", "asperity_share"):
        assert float(b[key][0]) == float(a[key][0]) == 0.0, key
    assert float(a["oil_balance_rel_residual"][0]) > 1e-7 > 1e-12 > float(b["oil_balance_rel_residual"][0])


def test_negative_content_is_kept_as_oil_not_clamped():
    """A content below zero (the implicit solver's overshoot within its atol, 1e-13 m against c_0 ~ 1e-5 m) is read as
    it is: the node is cavitated with p = 0 and the fill c / c_0 (negative), so the state stays the oil the balance
    counts (a clamp would make the rates disagree with the state's oil). On a starved run (0.05 um of liner film,
    0..180 deg, the estimate) the smallest fill stays above -1e-6."""
    from pistones.models.film import content as C

    p, h, th, c0 = C.node_state(-1e-13, 8e-6, 1.0 / 7.6e10, 0.0, 1.0 / 0.54e-6, 0.0)[:4]
    assert p == 0.0 and th == pytest.approx(-1e-13 / c0, rel=1e-12)
    params = _dyn_params("liner-film", 7.6e10, **{"lube.liner_film": 5e-8})
    tab, one, n = _first_half_turn(params)
    m = np.ones(1, np.bool_)
    r = integrate_dynamic(params, nes=False, schedule=one, eval_mask=m, keep_mask=m, table=tab)
    assert r.status == 0, r.message
    lay = layout(pack_film_params(params, richardson=False), True)
    assert r.cyc[0, wet.CYCLE_FIELDS_WET.index("min_fill_fraction")] > -1e-6
    assert r.y_end[lay["content"]].min() > -1e-12


def test_rigid_limit_3dof():
    """The same limit with the pendulum (3-DOF, flooded), 0..180 deg: max |de_t|, |de_b| = 4.4e-7, 1.1e-6 m at
    k = 1e13 and 4.4e-8, 1.2e-7 m at 1e14, the pendulum angle 2.2e-5 and 2.3e-6 rad (its range 1.3e-3 rad): first
    order in 1/k (asserted: below 2e-6 / 2e-7 m and 5e-5 / 5e-6 rad, ratios 7-13)."""
    p = _params("flooded")
    tab, one, n = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    hist, cyc, y, st = run_wet(p, nes=True, schedule=one, eval_mask=m, keep_mask=m, table=tab)
    assert st[0] == 0
    ref = hist[:n]
    e, g = [], []
    for k in (1e13, 1e14):
        _, h = _dynamic("flooded", k, nes=True)
        e.append(max(np.abs(h[:, 1] - ref[:, 1]).max(), np.abs(h[:, 2] - ref[:, 2]).max()))
        g.append(np.abs(h[:, 3] - ref[:, 3]).max())
    assert np.ptp(ref[:, 3]) > 1e-3
    assert e[0] < 2e-6 and e[1] < 2e-7 and g[0] < 5e-5 and g[1] < 5e-6, (e, g)
    assert 7.0 < e[0] / e[1] < 13.0 and 7.0 < g[0] / g[1] < 13.0, (e, g)
