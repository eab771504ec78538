"""The rotor absorber (issue 22 item 3): a centroidal rotor on the pin with the pendulum's spring and damper.

Checked against things independent of the kernel's rows: the Exudyn component model (its own
multibody assembly of the same parts) over the first power stroke, the exact mechanical energy
(conserved with c_t = 0 and the contact elastic; with c_t > 0 the energy lost equals the
damper's work integrated from the history), and the closed-form Floquet multipliers of a
constant-coefficient rotor, ``1`` and ``exp(-c_t T / I_r)``.
"""
import math

import numpy as np
import pytest

from pistones.analysis.backends.ode.run import free_response
from pistones.models import default_params
from pistones.models.energy import model_energy
from pistones.models.equations import I_INV_IR, I_ROTOR, pack_params
from pistones.models.floquet import monodromy

ROTOR = {"nes.absorber": "rotor"}


def _free(extra, y0, t_end=0.03):
    p = default_params().with_values({**ROTOR, "contact.zeta": 0.0, "engine.gravity": 0.0, **extra})
    h = free_response(p, nes=True, y0=y0, t_end=t_end, grid_dt=2e-6, rtol=1e-11, atol=1e-13)
    ke, pe = model_energy(h.e_t.values, h.e_b.values, h.gamma.values, h.e_t_dot.values, h.e_b_dot.values,
                          h.gamma_dot.values, p)
    return p, h, ke + pe


def test_default_is_the_pendulum_and_rotor_packs_its_inertia():
    p = default_params()
    assert p.nes.absorber == "pendulum" and pack_params(p, True)[I_ROTOR] == 0.0
    q = p.with_values(ROTOR)
    P = pack_params(q, True)
    assert P[I_ROTOR] == 1.0
    assert P[I_INV_IR] == pytest.approx(1.0 / (q.m_t * q.nes.rotor_gyration ** 2), rel=1e-15)
    assert pack_params(q, False)[I_ROTOR] == 0.0          # the 2-DOF model has no absorber


def test_rotor_conserves_energy_without_damping():
    # the piston rings between the liner's sides (elastic Hertz, zeta = 0) and drives the rotor
    # through the cubic spring; with c_t = 0 nothing dissipates
    _, h, E = _free({"nes.c_t": 0.0}, [30e-6, -25e-6, 0.2, 0.0, 0.0, 40.0])
    assert np.ptp(h.gamma.values - (h.e_t.values - h.e_b.values) / 0.04) > 0.05   # it really swings relative
    assert abs(E - E[0]).max() <= 1e-6 * E[0]


def test_rotor_energy_loss_is_the_dampers_work():
    p, h, E = _free({"nes.c_t": 0.02}, [30e-6, -25e-6, 0.2, 0.0, 0.0, 40.0])
    beta_dot = (h.e_t_dot.values - h.e_b_dot.values) / p.piston.skirt_length
    rel = h.gamma_dot.values - beta_dot
    t = h.time.values
    power = p.nes.c_t * rel ** 2
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])   # trapezoid
    lost = E[0] - E
    assert lost[-1] > 0.05 * E[0]                     # the damper takes a good part of the energy
    # trapezoid on a 2 us grid: error ~ dt^2 |P''| T / 12, far below 1e-4 of the loss here
    assert abs(lost - work).max() <= 1e-4 * lost[-1]


@pytest.mark.parametrize("c_t", [0.0, 0.005, 0.02, 0.04, 0.2])
@pytest.mark.parametrize("rpm", [1500.0, 6000.0, 12000.0])
def test_rotor_multipliers_are_the_closed_form(c_t, rpm):
    p = default_params().with_values(ROTOR)
    eps = 12.5
    i_r = eps / 100.0 * p.piston.mass * p.nes.rotor_gyration ** 2
    T = 60.0 / rpm
    res = monodromy(eps, c_t, rpm, p)
    mu = sorted(abs(res.multipliers), reverse=True)
    assert mu[0] == pytest.approx(1.0, abs=1e-12)
    assert mu[1] == pytest.approx(math.exp(-c_t * T / i_r), rel=1e-9, abs=1e-14)
    assert res.max_multiplier <= 1.0 + 1e-12
    # the pendulum of the same mass and inertia at the same speed is a different (Hill) system
    pend = monodromy(eps, c_t, rpm, default_params())
    assert abs(pend.max_multiplier - res.max_multiplier) > 1e-3


def test_rotor_first_power_stroke_ode_matches_exudyn():
    pytest.importorskip("exudyn")
    from pistones.analysis.backends.exudyn.run import ROTOR_SCRIPT, shipped_script
    from pistones.analysis.validation.backends import TRAJECTORY_TOL, compare, tight

    p = tight(default_params()).with_values({**ROTOR, "nes.mass_ratio": 12.5, "nes.k_t": 80.0, "nes.c_t": 0.02})
    assert shipped_script(p, True) == ROTOR_SCRIPT
    c = compare(p, nes=True, exudyn_step=0.005, formulation="components")
    # measured when written: e_t, e_b ~1.3e-8 m, gamma ~4e-8 rad, F_side ~1e-9 N (no swing term to omit)
    assert c.max_abs_diff["e_t"] <= TRAJECTORY_TOL and c.max_abs_diff["e_b"] <= TRAJECTORY_TOL
    assert c.max_abs_diff["gamma"] < 1e-6
    assert c.max_abs_diff["F_side"] < 1e-3
    assert c.passed


def test_cli_rotor_stability_simulate_and_bad_input(tmp_path):
    import json
    import subprocess
    import sys

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "pistones.analysis.cli", *args], capture_output=True, text=True)

    r = cli("stability", "--absorber", "rotor", "--mass-ratios", "5,12.5", "--ct", "0:0.02:0.01", "--rpm", "3000",
            "--no-plots", "--quiet", "--out", str(tmp_path / "s"))
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "s" / "stability.json").read_text())
    assert doc["n_unstable"] == 0
    r = cli("simulate", "--backend", "ode", "--absorber", "rotor", "--cycles", "1", "--no-plots",
            "--out", str(tmp_path / "sim"))
    assert r.returncode == 0, r.stderr
    r = cli("simulate", "--absorber", "disc", "--cycles", "1", "--out", str(tmp_path / "bad"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "disc" in r.stderr
    assert not (tmp_path / "bad").exists()
    r = cli("simulate", "--set", "nes.rotor_gyration=-1", "--cycles", "1", "--out", str(tmp_path / "bad"))
    assert r.returncode == 2 and "nes.rotor_gyration" in r.stderr and not (tmp_path / "bad").exists()


def test_rows_with_given_loads_are_the_rotor_equations():
    # the rows the lubricated skirt's integrator uses (evaluate_given_loads, shared _motion):
    # the rotor's own row is I_r gamma'' = -T exactly, the piston rows see m + m_t and +T
    from pistones.models.equations import evaluate_given_loads
    from pistones.models.laws import torsion_torque
    from pistones.models.pressure import pressure_table

    p = default_params().with_values(ROTOR)
    P = pack_params(p, True)
    tab = pressure_table(p)
    y = np.zeros(16)
    y[:6] = [3e-6, -2e-6, 0.05, 0.01, -0.02, 7.0]
    out = np.zeros(32)
    t = 0.3 * p.engine.cycle_time
    evaluate_given_loads(t, y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.0, 120.0, -0.4, 3.0, out)
    ls, a = p.piston.skirt_length, p.piston.a
    beta, betad = (y[0] - y[1]) / ls, (y[3] - y[4]) / ls
    T = torsion_torque(y[2] - beta, y[5] - betad, p.nes.k_t, p.nes.c_t)
    assert out[2] == pytest.approx(-T / (p.m_t * p.nes.rotor_gyration ** 2), rel=1e-13)
    # the piston rows: (m + m_t) e_p'' + m_pis (a-b) beta'' = b1, m_pis (a-b) e_p'' + I beta'' = b2
    from pistones.models.kinematics import slider_crank
    _, _, xdd, tphi = slider_crank(p.engine.omega * t, p.engine.omega, p.engine.crank_radius, p.engine.conrod)
    G = p.engine.gravity + xdd
    m, mab = p.piston.mass, p.piston.m_pis * (p.piston.a - p.piston.b)
    b1 = 120.0 + (out[7] - 3.0 + (m + p.m_t) * G) * tphi
    b2 = -0.4 + mab * G * beta + T
    ep_dd, beta_dd = np.linalg.solve([[m + p.m_t, mab], [mab, p.piston.i_pis]], [b1, b2])
    lam = a / ls
    assert (1 - lam) * out[0] + lam * out[1] == pytest.approx(ep_dd, rel=1e-10)
    assert (out[0] - out[1]) / ls == pytest.approx(beta_dd, rel=1e-10)


def test_cli_rotor_sweep_records_the_absorber(tmp_path):
    import json
    import subprocess
    import sys

    import xarray as xr

    r = subprocess.run([sys.executable, "-m", "pistones.analysis.cli", "sweep", "--absorber", "rotor",
                        "--mass-ratios", "12.5", "--kt", "80:80:1", "--ct", "0.02:0.02:0.01", "--cycles", "2",
                        "--eval-cycles", "2", "--workers", "1", "--keep-history", "none", "--quiet",
                        "--out", str(tmp_path / "sw")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from pistones.analysis.backends.ode.run import simulate

    with xr.open_dataset(tmp_path / "sw" / "sweep.nc") as ds:
        assert json.loads(ds.attrs["params"])["nes.absorber"] == "rotor"
        grid = ds["et_ts"].values.ravel()
    # the grid point is the rotor run (same inputs, same numbers), not the pendulum's
    d = default_params()
    base = d.with_values({"nes.mass_ratio": 12.5, "nes.k_t": 80.0, "nes.c_t": 0.02, "run.cycles": 2,
                          "run.stat_cycles": 2, "solver.rtol": d.solver.sweep_rtol, "solver.atol": d.solver.sweep_atol})
    # as the sweep runs a design (analysis/study/sweep.py, _simulate)
    rotor = simulate(base.with_values(ROTOR), nes=True, store="none", evaluate="stats").cycle_metrics["et_ts"].values
    pend = simulate(base, nes=True, store="none", evaluate="stats").cycle_metrics["et_ts"].values
    np.testing.assert_array_equal(grid, rotor)
    assert not np.array_equal(grid, pend)
