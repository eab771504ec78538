"""The content film as the direct ODE's wet run (lube.elasticity = "dynamic", analysis/backends/ode/content_run.py):
the rigid limit against the production rigid mass-conserving run, flooded and with the liner film, its oil balance,
the per-cycle metrics, the CLI. docs/lubrication.md s.11.3.4."""
import math

import numpy as np
import pytest

from pistones.models import default_params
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

    Measured (max |de| over e_t, e_b, m; the range of e_t is 2.9e-5 m): flooded 1.116e-6, 1.177e-7, 1.179e-8 at
    k = 1e13, 1e14, 1e15; liner film (steps capped at 0.1 deg) 1.49e-6, 1.57e-7, 1.37e-8. The liner film's exchange
    after each accepted step holds the ends' fill over the step, first order in the step: at the default 0.5 deg cap
    the 1e15 run sits 4.2e-8 off (1.6e-8 with BDF's step sequence), so the supply's runs here use 0.1 deg."""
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
    own balance and the whole one (film + liner - side leakage) close to rounding: measured 2.1e-15 and 1.1e-15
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
