"""NNM continuation: exact periods, linear limit, Kerschen 2009 branches, folds, Floquet, CLI."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from pistones.analysis.cli.main import main
from pistones.models.params import ParameterError
from pistones.nnm.backbone import compute_branch
from pistones.nnm.continuation import StepControl, continue_branch, fold_indices, newton
from pistones.nnm.shooting import ShootingProblem, integrate_orbit, linear_start
from pistones.nnm.systems import Duffing, Kerschen2DOF, Pendulum, make_system


def test_duffing_periods_match_elliptic_integral():
    sysm = Duffing()
    b = compute_branch(sysm, energy_min=1e-4, energy_max=10.0)
    assert b.success and b.n_points > 10 and b.energy[-1] == pytest.approx(10.0, rel=1e-9)
    exact = sysm.exact_period(np.abs(b.q0[:, 0]))
    assert np.max(np.abs(b.period / exact - 1)) <= 1e-8
    assert np.all(b.stable)
    # conservative: every multiplier on the unit circle
    assert np.max(np.abs(np.abs(b.multipliers) - 1)) < 1e-4


def test_pendulum_periods_match_elliptic_integral():
    sysm = Pendulum()
    b = compute_branch(sysm, energy_min=1e-4, energy_max=1.5)
    exact = sysm.exact_period(np.abs(b.q0[:, 0]))
    assert np.max(np.abs(b.period / exact - 1)) <= 1e-8
    # softening: the period grows monotonically with energy
    assert np.all(np.diff(b.period) > 0)


@pytest.mark.parametrize("mode, omega", [(1, 1.0), (2, math.sqrt(3.0))])
def test_linear_limit_is_the_eigenfrequency(mode, omega):
    sysm = Kerschen2DOF()
    w, _ = sysm.linear_modes()
    assert w == pytest.approx([1.0, math.sqrt(3.0)], rel=1e-12)
    b = compute_branch(sysm, mode=mode, energy_min=1e-9, energy_max=1e-8)
    # frequency shift ~ k3 A^2 ~ 1e-8 at this energy
    assert b.frequency_rad_s[0] == pytest.approx(omega, rel=1e-7)


def _interp_on_branch(b, x1):
    """x2(0) on the branch where x1(0) = x1 (x1 increases monotonically along both branches)."""
    q = b.q0
    assert np.all(np.diff(q[:, 0]) > 0)
    return float(np.interp(x1, q[:, 0], q[:, 1]))


@pytest.mark.slow
def test_kerschen_branches_pass_through_published_initial_conditions():
    # Kerschen, Peeters, Golinval, Vakakis, MSSP 23 (2009) 170-194 (Part I), NNM motions of
    # the 2-DOF benchmark: in-phase [x1 x2] = [3.319 11.134], out-of-phase [-10.188 0.262],
    # velocities zero. Our branches start with the largest entry positive, so the
    # out-of-phase point appears as its mirror image [10.188 -0.262] (the system is odd).
    sysm = Kerschen2DOF()
    inphase = compute_branch(sysm, mode=1, energy_min=1e-2, energy_max=120.0)
    assert inphase.success
    assert _interp_on_branch(inphase, 3.319) == pytest.approx(11.134, rel=1e-3)
    out = compute_branch(sysm, mode=2, energy_min=1e-2, energy_max=1500.0)
    assert out.success
    assert _interp_on_branch(out, 10.188) == pytest.approx(-0.262, abs=1e-3)
    # independent check: a direct integration (no variational equations) of a branch point
    # returns to its start after one period
    for b in (inphase, out):
        i = b.n_points - 2
        _, z = integrate_orbit(sysm, b.q0[i], b.v0[i], b.period[i], n_points=3)
        scale = np.max(np.abs(b.q0[i]))
        assert np.max(np.abs(z[:, -1] - z[:, 0])) <= 1e-7 * scale * max(1.0, b.frequency_rad_s[i])
        assert np.max(np.abs(z[:, 1] - z[:, 0])) > 0.1 * scale  # not a trivial orbit


def test_monodromy_matches_finite_differences():
    sysm = Kerschen2DOF()
    q0, v0, t0, scale, w, j = linear_start(sysm, 0, 2.0)
    prob = ShootingProblem(sysm, scale, w, j)
    x = prob.to_scaled(q0, v0, t0) + np.array([0.01, -0.02, 0.03, 0.01, 0.005])
    r, jac = prob.residual(x)
    fd = np.zeros_like(jac)
    h = 1e-6
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        fd[:, k] = (prob.residual(x + e)[0] - prob.residual(x - e)[0]) / (2 * h)
    assert np.max(np.abs(jac - fd)) <= 1e-6 * max(1.0, np.max(np.abs(jac)))


def test_arclength_passes_folds_of_a_circle():
    # r(x, lam) = x^2 + lam^2 - 1: folds in lam at (0, +-1); natural continuation in lam stops there
    def residual(z):
        return np.array([z[0] ** 2 + z[1] ** 2 - 1.0]), np.array([[2 * z[0], 2 * z[1]]])

    res = continue_branch(residual, np.array([1.0, 0.0]), direction=np.array([0.0, 1.0]),
                          step=StepControl(ds0=0.1, ds_max=0.2, max_relative_step=None, max_steps=60, tol=1e-12))
    lam = res.x[:, 1]
    assert res.success
    assert np.max(np.abs(np.hypot(res.x[:, 0], res.x[:, 1]) - 1)) < 1e-10
    folds = fold_indices(lam)
    assert len(folds) >= 2  # passed lam = 1 and lam = -1
    assert lam.max() == pytest.approx(1.0, abs=0.02) and lam.min() == pytest.approx(-1.0, abs=0.02)


def test_branch_passes_a_period_fold():
    # a pendulum with a weak cubic spring softens first (period grows), then the k_t g^4 term
    # takes over and the period falls: the branch turns in T, which the arclength step passes
    sysm = make_system("grounded-pendulum", {"nes.k_t": "0.002"})
    b = compute_branch(sysm, energy_min=1e-5, energy_max=0.08)
    assert b.success and b.energy[-1] == pytest.approx(0.08, rel=1e-9)
    assert len(fold_indices(b.period)) == 1
    assert np.all(np.diff(b.energy) > 0)


def test_newton_min_norm_on_underdetermined_system():
    def residual(z):
        return np.array([z[0] + 2 * z[1] - 3.0]), np.array([[1.0, 2.0]])

    res = newton(residual, np.zeros(2))
    assert res.success and res.x == pytest.approx([0.6, 1.2], abs=1e-12)


def test_unknown_system_parameter_is_refused():
    with pytest.raises(ParameterError):
        make_system("duffing", {"k4": "1"})
    with pytest.raises(ParameterError):
        make_system("duffing", {"nes.k_t": "1"})
    with pytest.raises(ParameterError):
        make_system("grounded-pendulum", {"nes.kt": "1"})
    assert make_system("duffing", {"k3": "2"}).k3 == 2.0


def test_cli_nnm_writes_branch_csv(tmp_path):
    rc = main(["nnm", "--system", "duffing", "--energy-range", "1e-3:1", "--set", "k3=0.5", "--out", str(tmp_path)])
    assert rc == 0
    with open(tmp_path / "branch.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {"energy", "period", "frequency_rad_s", "frequency_hz", "stable"} <= set(rows[0])
    e = np.array([float(r["energy"]) for r in rows])
    f = np.array([float(r["frequency_hz"]) for r in rows])
    t = np.array([float(r["period"]) for r in rows])
    assert e[0] == pytest.approx(1e-3) and e[-1] == pytest.approx(1.0)
    assert f * t == pytest.approx(np.ones_like(f), rel=1e-12)
    assert (tmp_path / "fep.png").stat().st_size > 0


@pytest.mark.parametrize("argv", [
    ["nnm", "--system", "duffing", "--set", "k9=1"],
    ["nnm", "--system", "duffing", "--energy-range", "1:0.1"],
    ["nnm", "--system", "grounded-pendulum", "--set", "nes.k_t=-1"],
    ["nnm", "--system", "duffing", "--mode", "2"],
])
def test_cli_nnm_bad_input_exits_2(tmp_path, argv):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "branch.csv").exists()
