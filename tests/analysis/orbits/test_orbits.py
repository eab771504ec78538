"""Periodic orbits of the piston model on the 720-deg engine cycle (pistones.analysis.orbits).

At a damped contact (contact.zeta = 0.1) the dry model's response is periodic: the tests
converge its orbit, check the residual, and check the dominant Floquet multiplier of the
finite-difference monodromy against a direct simulation (a small perturbation along its
eigenvector, integrated cycle by cycle: its growth per cycle is the multiplier). Only the
first few cycles from a converged orbit are compared, where the trajectory is not chaotic.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pistones.analysis.cli.main import main
from pistones.analysis.orbits.piston import PistonFlow
from pistones.analysis.orbits.study import find_orbit, problem_for, small_basin
from pistones.models.params import ParameterError, default_params
from pistones.nnm.forced import floquet, relative_residual

DAMPED = {"contact.zeta": 0.1, "nes.mass_ratio": 12.5, "nes.k_t": 80.0}


@pytest.fixture(scope="module")
def near_critical():
    """The 3-DOF orbit at c_t = 0.0145 (just above the fold near 0.0141): dominant multiplier ~0.78."""
    flow = PistonFlow(default_params().with_values({**DAMPED, "nes.c_t": 0.0145}), True, "nes.c_t")
    return flow, find_orbit(flow, 0.0145, settle=15)


def test_dry_orbit_residual_below_1e8(near_critical):
    flow, orbit = near_critical
    assert orbit.converged
    prob = problem_for(flow)
    assert relative_residual(prob, prob.to_scaled(orbit.z0, orbit.parameter)) < 1e-8
    assert orbit.residual < 1e-8
    assert orbit.stable and 0.5 < abs(orbit.multipliers[0]) < 1.0


def test_dry_dominant_multiplier_against_direct_simulation(near_critical):
    """The orbit pushed by 1e-4 (scaled) along the dominant eigenvector: the deviation after 3 and
    4 cycles has the ratio mu_1 within 2 % (the other multipliers are below 0.02, so after 3
    cycles their share is < 1e-5 of it; the quadratic remainder is ~1e-4 relative)."""
    flow, orbit = near_critical
    mu1 = orbit.multipliers[0]
    assert abs(mu1.imag) < 1e-9
    v = np.real(orbit.eigenvectors[:, 0])
    sc = flow.z_scale()
    z = orbit.z0 + 1e-4 * sc * v / np.max(np.abs(v))
    base = orbit.z0
    dev = []
    for _ in range(4):
        z = flow(z, orbit.parameter)
        dev.append((z - base) / sc)
    ratio = (dev[3] @ v) / (dev[2] @ v)
    assert ratio == pytest.approx(mu1.real, rel=2e-2)


def test_dry_finite_difference_monodromy_converges_with_step(near_critical):
    """Forward differences with steps 1e-5 and 1e-6 (scaled): the dominant multiplier agrees within 1 %."""
    flow, orbit = near_critical
    x = problem_for(flow).to_scaled(orbit.z0, orbit.parameter)
    mus = []
    for h in (1e-5, 1e-6):
        prob = problem_for(flow, fd_step=h)
        mus.append(floquet(prob.monodromy(x))[0][0])
    assert abs(mus[0] - mus[1]) < 1e-2 * abs(mus[1])


def test_two_dof_orbit():
    """The 2-DOF model at a damped contact: a stable orbit, four multipliers, residual < 1e-8."""
    flow = PistonFlow(default_params().with_values({"contact.zeta": 0.1}), False, "engine.rpm")
    orbit = find_orbit(flow, settle=8)
    assert orbit.converged and orbit.residual < 1e-8
    assert orbit.multipliers.shape == (4,) and orbit.stable


def test_unknown_parameter_refused():
    with pytest.raises(ParameterError, match="continuation parameter"):
        PistonFlow(default_params(), True, "nes.length")
    with pytest.raises(ParameterError, match="3-DOF"):
        PistonFlow(default_params(), False, "nes.c_t")


def test_small_basin_flag():
    assert small_basin(0.2) and not small_basin(0.8)
    assert small_basin(0.6, threshold=0.7)


@pytest.mark.parametrize("argv, fragment", [
    (["--design", "12.5:80:0.02", "--continue", "ct", "--range", "0.03:0.05"], "does not bracket"),
    (["--design", "12.5:80:0.02", "--continue", "ct"], "needs --range"),
    (["--design", "12.5:80", "--continue", "ct", "--range", "0.01:0.03"], "EPS:KT:CT"),
    (["--design", "12.5:80:0.02", "--continue", "ct", "--range", "0.01:0.03", "--dof", "2"], "3-DOF"),
    (["--design", "12.5:80:0.02", "--continue", "rpm", "--range", "abc"], "expected A:B"),
    (["--design", "12.5:80:0.02", "--set", "contact.model=elastic"], "contact.model"),
])
def test_cli_bad_input_exits_2_nothing_written(tmp_path, capsys, argv, fragment):
    out = tmp_path / "o"
    assert main(["orbits", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not out.exists()


def test_cli_unknown_continuation_parameter_exits_2(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["orbits", "--design", "12.5:80:0.02", "--continue", "k_t", "--range", "1:100", "--out", str(tmp_path)])
    assert exc.value.code == 2


def test_cli_writes_outputs(tmp_path):
    """A short run at a damped contact: every output, the csv header, the basin flag field."""
    out = tmp_path / "o"
    rc = main(["orbits", "--design", "12.5:80:0.03", "--set", "contact.zeta=0.1", "--continue", "ct",
               "--range", "0.025:0.035", "--points", "3", "--brute", "2", "--samples", "2", "--transient", "2",
               "--basins", "2", "--settle", "2", "--quiet", "--out", str(out)])
    assert rc == 0
    import xarray as xr

    with xr.open_dataset(out / "orbits.nc", engine="h5netcdf") as ds:
        assert ds.sizes["point"] >= 3 and ds.sizes["multiplier"] == 6
        assert set(ds["dominant_coordinate"].values.ravel()) <= {"e_t", "e_b", "gamma", "e_t_dot", "e_b_dot",
                                                                 "gamma_dot"}
        p = ds["parameter"].values
        assert p.min() >= 0.025 - 0.01 and p.max() <= 0.035 + 0.01
        np.testing.assert_allclose(ds["multiplier_abs"].values,
                                   np.hypot(ds["multiplier_real"].values, ds["multiplier_imag"].values))
    assert (out / "bifurcations.csv").read_text().splitlines()[0].startswith("type,parameter,multiplier")
    doc = json.loads((out / "basins.json").read_text())
    assert isinstance(doc["non_swinging_basin_small"], bool)
    assert math.isclose(sum(a["fraction"] for a in doc["attractors"]), 1.0)
    orbit = json.loads((out / "orbit.json").read_text())
    assert orbit["converged"] and orbit["residual"] < 1e-8 and len(orbit["multipliers"]) == 6
    for name in ("orbit.png", "bifurcation.png", "response.png", "basins.png"):
        assert (out / name).stat().st_size > 0
    from pistones.analysis.orbits.output import report_text

    text = report_text(out)
    assert "max|mu|" in text and "Basins:" in text


@pytest.fixture
def terminal_sigint():
    """Python's own Ctrl-C, as in a terminal (a test run started as a background job ignores SIGINT)."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_cli_ctrl_c_stops_after_the_current_cycle(tmp_path, monkeypatch, capfd, terminal_sigint):
    """A Ctrl-C during the work stops at the end of the engine cycle being integrated: exit 130, nothing written."""
    import signal

    from pistones.analysis.orbits import piston

    calls = []
    original = piston.PistonFlow._integrate

    def integrate(self, *a, **kw):
        calls.append(1)
        if len(calls) == 3:
            signal.raise_signal(signal.SIGINT)      # the user's Ctrl-C, while a cycle is integrated
        return original(self, *a, **kw)

    monkeypatch.setattr(piston.PistonFlow, "_integrate", integrate)
    out = tmp_path / "o"
    rc = main(["orbits", "--design", "12.5:80:0.03", "--set", "contact.zeta=0.1", "--quiet", "--out", str(out)])
    assert rc == 130 and len(calls) == 3            # the third cycle finished, no fourth began
    assert "stopping after the current engine cycle" in capfd.readouterr().err
    assert not out.exists()


def test_design_basins_flag_the_unstable_design_only():
    """select --basins: below the held-piston c_t,crit (0.00111 eps = 0.0139 at 12.5 %) no start
    settles non-swinging (flagged); far above it, with a damper 7x c_t,crit, every start does (not
    flagged). The dry default contact, at solver.rtol, as select runs it."""
    from pistones.analysis.orbits.study import SWING_THRESHOLD, design_basins

    p = default_params()
    rows = design_basins(p, [(12.5, 80.0, 0.002), (12.5, 80.0, 0.1)], 2, settle=12)
    low, high = rows
    for r in rows:
        assert r["n_starts"] == 4
        fr = sum(a["fraction"] for a in r["attractors"] if a["amplitude"] < SWING_THRESHOLD)
        assert r["non_swinging_fraction"] == pytest.approx(fr)
        assert r["non_swinging_basin_small"] == (r["non_swinging_fraction"] < r["small_basin_threshold"])
    assert low["non_swinging_fraction"] == 0.0 and low["non_swinging_basin_small"]
    assert high["non_swinging_fraction"] == 1.0 and not high["non_swinging_basin_small"]


def test_select_basins_out_of_range_refused(tmp_path, capsys):
    (tmp_path / "sweep.nc").write_bytes(b"")
    assert main(["select", "--results", str(tmp_path), "--basins", "21", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "--basins 21" in err and err.count("\n") == 1
