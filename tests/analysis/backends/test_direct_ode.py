"""The compiled direct ODE: conservation, limits, convergence, an independent integrator."""
from __future__ import annotations


import numpy as np
import pytest
from scipy.integrate import solve_ivp

from helpers import conservative_params, short_run
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode.run import free_response, python_rhs, simulate
from pistones.analysis.metrics.objectives import onset_count
from pistones.models.energy import model_energy


def _energy(ds, params, nes):
    ke, pe = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, ds["e_t_dot"].values,
                          ds["e_b_dot"].values, ds["gamma_dot"].values, params, nes=nes, gravity=False)
    return ke + pe


@pytest.mark.parametrize("nes", [False, True])
def test_energy_conserved_through_impacts(nes):
    """Engine stopped, gravity and damping off: total energy drifts <= 1e-8 relative over 0.05 s.

    The initial state throws the skirt across the clearance, so the run goes through many
    Hertz impacts on both sides (and the pendulum swings through the cubic spring).
    """
    p = conservative_params()
    y0 = [0.0, 5e-6, 0.3 if nes else 0.0, 0.08, -0.05, 2.0 if nes else 0.0]
    ds = free_response(p, nes=nes, y0=y0, t_end=0.05, grid_dt=2e-6, rtol=1e-12, atol=1e-16)
    e = _energy(ds, p, nes)
    c = p.contact.clearance
    impacts = onset_count(ds["e_t"].values - c) + onset_count(-ds["e_t"].values - c)
    assert impacts > 20                       # the test really goes through many impacts
    drift = np.max(np.abs(e - e[0])) / e[0]
    assert drift <= 1e-8, drift


@pytest.mark.parametrize("nes", [False, True])
def test_energy_conserved_with_gravity(nes):
    """Gravity on: its potential (pendulum height, the CG's inverted-pendulum term) joins the energy."""
    p = conservative_params(**{"engine.gravity": 9.81})
    y0 = [0.0, 5e-6, 1.0 if nes else 0.0, 0.08, -0.05, 2.0 if nes else 0.0]
    ds = free_response(p, nes=nes, y0=y0, t_end=0.05, grid_dt=2e-6, rtol=1e-12, atol=1e-16)
    ke, pe = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, ds["e_t_dot"].values,
                          ds["e_b_dot"].values, ds["gamma_dot"].values, p, nes=nes, gravity=True)
    e = ke + pe
    assert np.max(np.abs(e - e[0])) / e[0] <= 1e-8
    if nes:   # the gravity potential really varies along the run, so the check has teeth
        _, pe0 = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, 0, 0, 0, p, nes=nes,
                              gravity=False)
        assert np.ptp(pe - pe0) > 1e3 * 1e-8 * e[0]      # 1000x the allowed drift


def test_energy_not_conserved_with_damping():
    """Sanity of the check above: contact damping on, the same state loses energy."""
    p = conservative_params(**{"contact.zeta": 0.003})
    ds = free_response(p, nes=False, y0=[0, 5e-6, 0, 0.08, -0.05, 0], t_end=0.05, grid_dt=2e-6, rtol=1e-10,
                       atol=1e-15)
    e = _energy(ds, p, False)
    assert e[-1] < e[0] * (1 - 1e-4)


def test_paper_appendix_energy_is_not_conserved():
    """docs/model.md s.7: the paper's Appendix A kinetic energy (no coupling terms) swings in a free run."""
    p = conservative_params()
    ds = free_response(p, nes=True, y0=[0.0, 5e-6, 0.3, 0.08, -0.05, 2.0], t_end=0.02, grid_dt=2e-6,
                       rtol=1e-11, atol=1e-15)
    pis = p.piston
    ls, a = pis.skirt_length, pis.a
    epd = (1 - a / ls) * ds["e_t_dot"].values + a / ls * ds["e_b_dot"].values
    bd = (ds["e_t_dot"].values - ds["e_b_dot"].values) / ls
    ke_a = 0.5 * ((pis.mass + p.m_t) * epd**2 + pis.i_pis * bd**2 + p.m_t * p.nes.length**2 * ds["gamma_dot"].values**2)
    _, pe = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, 0, 0, 0, p, gravity=False)
    e_a = ke_a + pe
    assert np.ptp(e_a) / e_a[0] > 1e-3


def test_vanishing_pendulum_mass_reproduces_2dof():
    """epsilon -> 0 (with no spring or damper) leaves the piston's trajectory unchanged."""
    p = short_run(1, **{"nes.mass_ratio": 1e-7, "nes.k_t": 0.0, "nes.c_t": 0.0,
                        "solver.rtol": 1e-10, "solver.atol": 1e-14})
    r2 = simulate(p, nes=False, store="all")
    r3 = simulate(p, nes=True, store="all")
    window = r2.history["cycle_angle_deg"].values <= 150.0
    for var in ("e_t", "e_b"):
        diff = np.abs(r2.history[var].values - r3.history[var].values)[window]
        assert diff.max() < 2e-10, (var, diff.max())
    # and the pendulum did move, so the comparison is not vacuous
    assert np.abs(r3.history["gamma"].values).max() > 1e-3


def test_first_power_stroke_converges():
    """Trajectories over 0-150 deg converge as the tolerance tightens (reference rtol 1e-12)."""
    base = short_run(1)

    def traj(rtol):
        q = base.with_values({"solver.rtol": rtol, "solver.atol": rtol * 1e-4})
        h = simulate(q, nes=True, store="all").history
        w = h["cycle_angle_deg"].values <= 150.0
        return h["e_t"].values[w], h["e_b"].values[w]

    ref = traj(1e-12)
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        et, eb = traj(rtol)
        errs.append(max(np.abs(et - ref[0]).max(), np.abs(eb - ref[1]).max()))
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[2] < 1e-9, errs


def test_integrator_against_scipy_on_the_same_equations():
    """The compiled integrator against scipy DOP853 on the same right-hand side, 0-40 deg.

    This checks the integrator only (the equations are shared); the equations themselves
    are checked against an independent implementation below.
    """
    p = short_run(1)
    rhs = python_rhs(p, nes=True)
    t_end = 40.0 / 720.0 * p.engine.cycle_time
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(ode.N_STATE), method="DOP853", rtol=1e-11, atol=1e-15,
                    dense_output=True)
    q = p.with_values({"solver.rtol": 1e-11, "solver.atol": 1e-15})
    h = simulate(q, nes=True, store="all").history
    w = h["cycle_angle_deg"].values <= 40.0
    ref = sol.sol(h["time"].values[w])
    assert np.abs(h["e_t"].values[w]).max() > p.contact.clearance      # impacts happened in the window
    assert np.abs(h["e_t"].values[w] - ref[0]).max() < 1e-10
    assert np.abs(h["e_b"].values[w] - ref[1]).max() < 1e-10
    assert np.abs(h["gamma"].values[w] - ref[2]).max() < 1e-8


@pytest.mark.parametrize("nes", [False, True])
def test_against_an_independent_implementation(nes):
    """docs/model.md s.2-s.4 implemented from scratch (tests/independent_model.py), 0-30 deg at rtol 1e-11.

    Shares no model code: own kinematics, gas model, Hertz law and a general 3x3 solve.
    Agreement to 1e-11 m of eccentricity (~5e-7 of the clearance) through the first impacts,
    and the same contact work integrals to 1e-6 relative.
    """
    from independent_model import build

    p = short_run(1)
    # half an output step past the window: the last sample's time (accumulated on the grid) may
    # round to just beyond 30 deg, where the reference has no value (seen at engine.rpm x (1 + 1e-9))
    t_end = (30.0 + 0.5 * p.run.output_step_deg) / 720.0 * p.engine.cycle_time
    at, onsets, rhs = build(p, nes=nes)(t_end)
    q = p.with_values({"solver.rtol": 1e-11, "solver.atol": 1e-15})
    h = simulate(q, nes=nes, store="all").history
    w = h["cycle_angle_deg"].values <= 30.0
    ref = at(h["time"].values[w])
    assert sum(onsets) >= 1                                        # impacts inside the window
    assert np.abs(h["e_t"].values[w] - ref[0]).max() < 1e-11
    assert np.abs(h["e_b"].values[w] - ref[1]).max() < 1e-11
    if nes:
        assert np.abs(h["gamma"].values[w] - ref[2]).max() < 1e-9
    # accelerations from the independent equations at the independent states
    acc = np.array([rhs(t, ref[:, k])[3:5] for k, t in enumerate(h["time"].values[w])]).T
    assert np.abs(h["e_t_ddot"].values[w] - acc[0]).max() < 1e-6 * np.abs(acc[0]).max()
    assert np.abs(h["e_b_ddot"].values[w] - acc[1]).max() < 1e-6 * np.abs(acc[1]).max()


def test_side_force_against_the_independent_model():
    """The direct ODE's ``F_side`` (pendulum-swing term included) is the independent model's, 0-30 deg.

    Exudyn-free: only the independent model's axial balance (tests/independent_model.py)
    checks the ODE's side force. Compared on the ODE's grid with the independent states
    there (the integrators agree to 1e-11 m): within 1e-9 of the peak side force (3.8 kN;
    measured 1.8e-7 N). The swing part over the window (up to 0.04 N) is asserted to exceed
    100 times that tolerance, so a dropped or wrongly signed swing term fails.
    """
    from independent_model import build

    p = short_run(1)
    t_end = 30.0 / 720.0 * p.engine.cycle_time
    q = p.with_values({"solver.rtol": 1e-11, "solver.atol": 1e-15})
    at, _, rhs = build(q, nes=True)(t_end)
    h = simulate(q, nes=True, store="all").history
    w = h["cycle_angle_deg"].values <= 30.0
    ts = h["time"].values[w]
    ref = at(ts)
    side, swing = np.array([rhs.side_force(t, ref[:, k]) for k, t in enumerate(ts)]).T
    tol = 1e-9 * np.abs(side).max()
    assert np.abs(swing).max() > 100 * tol
    assert np.abs(h["F_side"].values[w] - side).max() < tol
    assert np.abs(h["F_side"].values[w] - side).max() < tol


def test_in_loop_metrics_match_history_metrics():
    """Onset counts and work from the compiled loop agree with the sampled-history functions."""
    from pistones.analysis.metrics.objectives import cycle_metrics_from_history

    p = short_run(2)
    r = simulate(p, nes=True, store="all")
    hm = cycle_metrics_from_history(r.history, p.contact.clearance)
    for c in (1, 2):
        a, b = r.cycle_metrics.sel(cycle=c), hm.sel(cycle=c)
        # sampled onsets can only miss contacts shorter than the 0.1-deg grid
        for k in ("noi_top", "noi_bottom"):
            assert 0 <= float(a[k]) - float(b[k]) <= 2
        # the in-loop work is a quadrature on the integrator's steps; the sampled trapezoid
        # converges only linearly at contact onsets. The net transfers are small differences
        # of the loading and unloading work (ATS: ~1/60 of it), so their sampling gap is
        # bounded relative to the loading work: measured 0.12 % of it (4 % of the net ATS,
        # 3 % even at rtol 1e-11), 2e-4 relative for TS
        for k in ("et_ts_loading", "et_ats_loading"):
            assert float(a[k]) == pytest.approx(float(b[k]), rel=0.02, abs=2e-6)
        for k, gross in (("et_ts", "et_ts_loading"), ("et_ats", "et_ats_loading")):
            assert abs(float(a[k]) - float(b[k])) <= max(0.02 * abs(float(b[k])), 0.005 * float(b[gross]))


def test_deterministic():
    p = short_run(2)
    a = simulate(p, nes=True, store="all")
    b = simulate(p, nes=True, store="all")
    assert a.history.identical(b.history)
    assert a.cycle_metrics.identical(b.cycle_metrics)
