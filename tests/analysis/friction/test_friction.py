"""Tests of the skirt friction and power-loss model (models/friction.py, docs/model.md s.6).

Reference numbers marked "hand" were worked out from the docs/model.md formulas with the default
parameter set, independently of the module (by logarithms for the film thickness).
"""
import math
import time

import numpy as np
import pytest
from scipy.integrate import quad

from pistones.models import default_params
from pistones.models.friction import (HYDRODYNAMIC, MIXED, film_thickness, friction_losses,
                                        gt_f2, gt_f52, gt_integral, hertz_area)

P = default_params()
FR = P.friction


def one_side(w, u, params=P, **kw):
    """Load only the thrust side (corner A) with W and slide at u; returns the result."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    u = np.broadcast_to(np.asarray(u, dtype=float), w.shape)
    z = np.zeros_like(w)
    return friction_losses(w, z, z, z, u, params, **kw)


def speed_for_lambda(lam, w, params=P):
    """Invert eq. 12 for the sliding speed at which a side under load W has Lambda = lam."""
    fr = params.friction
    const = (1.654 * fr.radius**0.43 * fr.alpha**0.54 * fr.width**0.13
             / (math.pi * params.contact.e_mod) ** 0.03 / w**0.13)
    return (lam * fr.sigma / const) ** (1 / 0.7) / fr.eta0


# ----------------------------------------------------------------- hand-computed points

def test_film_lambda_viscous_hand_point():
    # hand: W = 1000 N, u = 10 m/s -> ln h from eq. 12 term by term: h = 2.65108e-6 m,
    # Lambda = h/0.54e-6 = 4.90941; P = 8e5 Pa, eta = 0.0056 e^0.008, tau = 21293.1 Pa,
    # F_v = 26.6164 N; hydrodynamic so F_b = 0 and P_L = 266.164 W.
    r = one_side(1000.0, 10.0)
    assert r.h[0, 0] == pytest.approx(2.65108034e-6, rel=1e-8)
    assert r.lam[0, 0] == pytest.approx(4.90940804, rel=1e-8)
    assert r.regime[0, 0] == HYDRODYNAMIC
    assert r.f_viscous[0, 0] == pytest.approx(26.6164118, rel=1e-8)
    assert r.f_boundary[0, 0] == 0.0
    # unloaded ATS: film fills the gap 2c = 40 um, F_v = eta0 u A / 2c = 1.75 N
    assert r.h[1, 0] == pytest.approx(40e-6, rel=1e-14)
    assert r.f_viscous[1, 0] == pytest.approx(0.0056 * 10 * 1.25e-3 / 40e-6, rel=1e-14)
    assert r.power[0] == pytest.approx(10 * (26.6164118 + 1.75), rel=1e-8)


def test_gt_fits_hand_values():
    # hand: eq. 18 and 19 at Lambda = 0 are their constants; at Lambda = 1 the sums of the
    # coefficients: 0.0745 and 0.0813.
    assert gt_f2(0.0) == pytest.approx(0.5003, abs=1e-15)
    assert gt_f52(0.0) == pytest.approx(0.6167, abs=1e-15)
    assert gt_f2(1.0) == pytest.approx(0.0745, abs=1e-12)
    assert gt_f52(1.0) == pytest.approx(0.0813, abs=1e-12)
    # zero from Lambda = 4 on and never negative (the raw fits dip below zero near 2 and 3.6)
    lam = np.linspace(0, 6, 601)
    assert np.all(gt_f2(lam) >= 0) and np.all(gt_f52(lam) >= 0)
    assert np.all(gt_f2(lam[lam >= 4]) == 0) and np.all(gt_f52(lam[lam >= 4]) == 0)


@pytest.mark.parametrize("n", [2.0, 2.5])
def test_gt_exact_matches_quadrature_and_fits(n):
    def by_quad(lam):
        return quad(lambda s: (s - lam) ** n * math.exp(-s * s / 2), lam, np.inf,
                    epsabs=0, epsrel=1e-12)[0] / math.sqrt(2 * math.pi)

    lam = np.array([0.0, 0.3, 1.0, 2.0, 3.0, 4.0])
    exact = gt_integral(n, lam)
    np.testing.assert_allclose(exact, [by_quad(x) for x in lam], rtol=1e-9)
    # the paper's fits follow the integral to 3e-3 absolute on the range where they are used
    # most (Lambda <= 1.5; beyond that they are poor, see docs/friction.md)
    fit = gt_f2 if n == 2.0 else gt_f52
    x = np.linspace(0, 1.5, 31)
    np.testing.assert_allclose(fit(x), gt_integral(n, x), atol=3e-3)


def test_boundary_friction_hand_point_at_rest():
    # hand: u = 0 -> h = 0, Lambda = 0, mixed. A_a = pi^2 0.055^2 A F_2(0) = 1.8668e-5 m^2,
    # W_a = min(W, 19833.4 N x 0.6167) = W = 1000 N,
    # F_b = 2e6 A_a + 0.17 W = 207.342 N; no sliding so F_v = 0 and no loss.
    r = one_side(1000.0, 0.0)
    assert r.regime[0, 0] == MIXED and r.lam[0, 0] == 0.0
    assert r.asperity_load[0, 0] == 1000.0
    assert r.f_boundary[0, 0] == pytest.approx(207.341833, rel=1e-8)
    assert r.f_viscous[0, 0] == 0.0
    assert r.power[0] == 0.0 and r.mean_power == 0.0
    # asperities cannot carry more than the Greenwood-Tripp load at Lambda = 0
    big = one_side(2e4, 0.0)
    assert big.asperity_load[0, 0] == pytest.approx(19833.3936 * 0.6167, rel=1e-8)


def test_hertz_area_hand():
    # sphere on flat: f = k_H d^1.5 has contact area pi R d
    d = 3e-6
    f = P.k_hertz * d**1.5
    assert hertz_area(f, 0.0, P.k_hertz, P.contact.radius) == pytest.approx(math.pi * 0.048 * d, rel=1e-12)
    r = friction_losses([f], [0.0], [f], [0.0], [1.0], P)
    assert r.hertz_area[0, 0] == pytest.approx(2 * math.pi * 0.048 * d, rel=1e-12)
    assert r.hertz_area[1, 0] == 0.0


# ----------------------------------------------------------------- regime and limits

@pytest.mark.parametrize("asperity", ["paper", "exact"])
def test_regime_switch_at_lambda_3(asperity):
    w = 800.0
    u3 = speed_for_lambda(3.0, w)
    r = one_side([w, w], [u3 * (1 - 1e-6), u3 * (1 + 1e-6)], asperity=asperity)
    assert r.lam[0, 0] < 3.0 < r.lam[0, 1]
    assert r.lam[0] == pytest.approx([3.0, 3.0], rel=1e-5)
    assert list(r.regime[0]) == [MIXED, HYDRODYNAMIC]
    assert r.f_boundary[0, 0] > 0.0 and r.f_boundary[0, 1] == 0.0
    assert r.asperity_load[0, 1] == 0.0 and r.asperity_area[0, 1] == 0.0


def test_zero_loss_when_not_sliding():
    rng = np.random.default_rng(1)
    f = rng.uniform(0, 3000, size=(4, 500))
    r = friction_losses(*f, np.zeros(500), P)
    assert np.all(r.power == 0.0) and r.mean_power == 0.0
    assert np.all(r.f_viscous == 0.0)
    assert np.all(r.force_axial == 0.0)


def test_film_capped_at_gap():
    # h ~ W^-0.13 grows without bound as W -> 0; the gap 2c bounds it, so a vanishing load
    # joins the unloaded value 2c continuously (at 10 m/s the cap acts below ~1e-6 N).
    r = one_side([0.0, 1e-9, 1e-3], 10.0)
    assert np.all(r.h[0, :2] == 2 * P.contact.clearance)
    assert np.all(r.lam[0, :2] == pytest.approx(2 * P.contact.clearance / FR.sigma))
    assert 0.25 < r.h[0, 2] / (2 * P.contact.clearance) < 1.0


def test_shear_cap_engages_only_above_tau_e():
    w, u = 1000.0, 10.0
    tau_n = one_side(w, u).tau[0, 0]               # 21293 Pa, far below the default 2 MPa
    # gamma_s = 0: the limit is tau_e itself, so tau = min(eta u/h, tau_e)
    below = one_side(w, u, P.with_values({"friction.tau_e": tau_n * 1.001, "friction.gamma_s": 0.0}))
    assert not below.shear_capped[0, 0] and below.tau[0, 0] == pytest.approx(tau_n, rel=1e-14)
    above = one_side(w, u, P.with_values({"friction.tau_e": tau_n * 0.999, "friction.gamma_s": 0.0}))
    assert above.shear_capped[0, 0] and above.tau[0, 0] == pytest.approx(tau_n * 0.999, rel=1e-14)
    # with gamma_s > 0 the limit is tau_e + gamma_s (W - W_a)/A (here hydrodynamic, W_a = 0)
    tau_e, gamma_s = 1.0e4, 0.01
    capped = one_side(w, u, P.with_values({"friction.tau_e": tau_e, "friction.gamma_s": gamma_s}))
    limit = tau_e + gamma_s * w / FR.area
    assert limit < tau_n
    assert capped.shear_capped[0, 0] and capped.tau[0, 0] == pytest.approx(limit, rel=1e-14)
    # ... and the cap never raises the shear: just above tau_e the Newtonian value stays
    mild = one_side(w, u, P.with_values({"friction.tau_e": tau_n * 0.999}))
    assert not mild.shear_capped[0, 0] and mild.tau[0, 0] == pytest.approx(tau_n, rel=1e-14)


# ----------------------------------------------------------------- scaling

def test_doubling_area_doubles_viscous_force():
    w = np.array([0.0, 500.0, 2000.0])
    r1 = one_side(w, 7.0)
    r2 = one_side(w, 7.0, P.with_values({"friction.area": 2 * FR.area}))
    # the film does not depend on A; only the pressure in the Barus viscosity does
    np.testing.assert_array_equal(r1.h, r2.h)
    expected = 2 * np.exp(FR.alpha * w / (2 * FR.area)) / np.exp(FR.alpha * w / FR.area)
    np.testing.assert_allclose(r2.f_viscous[0] / r1.f_viscous[0], expected, rtol=1e-13)
    assert r2.f_viscous[0, 0] == pytest.approx(2 * r1.f_viscous[0, 0], rel=1e-14)
    np.testing.assert_allclose(r2.f_viscous[1], 2 * r1.f_viscous[1], rtol=1e-14)


@pytest.mark.parametrize("which, exponent", [
    ("u", 0.7), ("w", -0.13), ("friction.eta0", 0.7), ("friction.radius", 0.43),
    ("friction.alpha", 0.54), ("friction.width", 0.13), ("contact.e_mod", -0.03),
])
def test_film_obeys_its_exponents(which, exponent):
    w, u = 1500.0, 3.0
    base = film_thickness(w, u, FR, P.contact.e_mod, P.contact.clearance)
    assert base < 2 * P.contact.clearance / 4          # well clear of the cap
    if which == "u":
        h2 = film_thickness(w, 2 * u, FR, P.contact.e_mod, P.contact.clearance)
    elif which == "w":
        h2 = film_thickness(2 * w, u, FR, P.contact.e_mod, P.contact.clearance)
    else:
        p2 = P.with_values({which: 2 * P.get(which)})
        h2 = film_thickness(w, u, p2.friction, p2.contact.e_mod, p2.contact.clearance)
    assert math.log2(h2 / base) == pytest.approx(exponent, abs=1e-12)


# ----------------------------------------------------------------- cycle mean and bookkeeping

def test_cycle_mean_of_unloaded_skirt_is_exact():
    # Both sides unloaded: h = 2c, F_v = eta0 u A / 2c per side, P_L = eta0 A u^2 / c.
    # With u = V|sin theta| sampled uniformly over whole periods, mean(sin^2) = 1/2 exactly.
    n, v = 7200, 9.75
    theta = np.arange(n) * 2 * np.pi / n * 2          # 720 deg
    z = np.zeros(n)
    r = friction_losses(z, z, z, z, v * np.sin(theta), P, crank_angle_deg=np.degrees(theta))
    expected = FR.eta0 * FR.area * v**2 / (2 * P.contact.clearance)
    assert r.mean_power == pytest.approx(expected, rel=1e-12)
    assert r.mean_power_boundary == 0.0
    assert r.crank_angle_deg.shape == (n,)


def test_power_is_force_times_speed_and_opposes_sliding():
    rng = np.random.default_rng(7)
    n = 2000
    f = rng.uniform(0, 2500, size=(4, n)) * (rng.uniform(size=(4, n)) > 0.4)
    xd = rng.uniform(-12, 12, size=n)
    r = friction_losses(*f, xd, P)
    np.testing.assert_allclose(r.power, r.f_friction.sum(axis=0) * np.abs(xd), rtol=1e-13)
    np.testing.assert_allclose(r.power, -r.force_axial * xd, rtol=1e-13)
    np.testing.assert_allclose(r.power, r.power_viscous + r.power_boundary, rtol=1e-13)
    assert r.mean_power == pytest.approx(r.power.mean(), rel=1e-14)
    np.testing.assert_allclose(r.load, [f[0] + f[2], f[1] + f[3]], rtol=1e-15)
    assert np.all(r.f_friction >= 0)
    with pytest.raises(ValueError):
        r.power[0] = 1.0                           # results are read-only


def test_negative_round_off_forces_are_clipped_and_shapes_checked():
    r = friction_losses([-1e-12], [0.0], [0.0], [0.0], [5.0], P)
    assert r.load[0, 0] == 0.0
    with pytest.raises(ValueError):
        friction_losses(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(4), np.zeros(3), P)
    with pytest.raises(ValueError):
        friction_losses([1.0], [0.0], [0.0], [0.0], [1.0], P, asperity="nonsense")


# ----------------------------------------------------------------- commands: parsing and comparison
from pistones.analysis.errors import UsageError  # noqa: E402
from pistones.analysis.cli import main  # noqa: E402
from pistones.models import ParameterError  # noqa: E402
from pistones.analysis.cli import friction as fcmd  # noqa: E402
from pistones.analysis.cli import speeds as scmd  # noqa: E402


def test_parse_designs_and_rpm():
    d = fcmd.parse_designs("12.5:80:0.02, 20:60:0.035")
    assert [x.key for x in d] == [(12.5, 80.0, 0.02), (20.0, 60.0, 0.035)]
    assert len(fcmd.parse_designs(fcmd.TABLE1_DESIGNS)) == 6          # Table 1 without the NA at 15 %
    for bad in ("12.5:80", "a:b:c", "1:2:nan"):
        with pytest.raises(ParameterError):          # the library's bad-input error (exit 2 in the CLI)
            fcmd.parse_designs(bad)
    assert scmd.parse_rpm("1500:6000:500") == [1500.0 + 500 * i for i in range(10)]
    assert scmd.parse_rpm("2000,3500") == [2000.0, 3500.0]
    for bad in ("6000:1500:500", "1:2", "x", "0,1000", "1000:2000:0"):
        with pytest.raises(UsageError):
            scmd.parse_rpm(bad)


@pytest.mark.parametrize("doc", [
    [{"mass_ratio": 5, "k_t": 20, "c_t": 0.005}, {"mass_ratio": 15, "k_t": None, "c_t": None},
     {"mass_ratio": 12.5, "k_t": 80, "c_t": 0.02}],
    {"optima": [{"epsilon": 5, "k_t": 20, "c_t": 0.005}, {"epsilon": 12.5, "k_t": 80, "c_t": 0.02}]},
    {"5": {"k_t": 20, "c_t": 0.005}, "15": None, "12.5": {"k_t": 80, "c_t": 0.02}},
])
def test_read_selection_formats(tmp_path, doc):
    import json

    (tmp_path / "selection.json").write_text(json.dumps(doc))
    assert [d.key for d in fcmd.read_selection(tmp_path)] == [(5.0, 20.0, 0.005), (12.5, 80.0, 0.02)]


def test_read_selection_design_study_schema(tmp_path):
    import json

    doc = {"schema": "pistones.selection/1", "mass_ratios": [
        {"epsilon": 5.0, "optimum": {"na": False, "k_t": 20.0, "c_t": 0.005},
         "optimum_multicycle": {"na": False, "k_t": 25.0, "c_t": 0.01}},
        {"epsilon": 15.0, "optimum": {"na": True, "k_t": None, "c_t": None},
         "optimum_multicycle": {"na": False, "k_t": 30.0, "c_t": 0.02}},
        {"epsilon": 12.5, "optimum": {"na": False, "k_t": 80.0, "c_t": 0.02},
         "optimum_multicycle": {"na": True, "k_t": None, "c_t": None}}]}
    (tmp_path / "selection.json").write_text(json.dumps(doc))
    assert [d.key for d in fcmd.read_selection(tmp_path)] == [(5.0, 20.0, 0.005), (12.5, 80.0, 0.02)]
    assert [d.key for d in fcmd.read_selection(tmp_path, "mean")] == [(5.0, 25.0, 0.01), (15.0, 30.0, 0.02)]


def test_read_selection_refuses_missing_or_empty(tmp_path):
    with pytest.raises(ParameterError):
        fcmd.read_selection(tmp_path)
    (tmp_path / "selection.json").write_text("[]")
    with pytest.raises(ParameterError):
        fcmd.read_selection(tmp_path)


def test_compare_exact_ratios():
    # constant cycles: every improvement is the exact ratio, with zero standard error
    n = 10
    base = {k: np.full(n, 10.0) for k in scmd.KEYS}
    nes = {k: np.full(n, 8.0) for k in scmd.KEYS}
    base["power_loss_mean"], nes["power_loss_mean"] = np.full(n, 100.0), np.full(n, 110.0)
    nes["et_acc_min"] = np.full(n, -12.0)        # |V| counts: 20 % worse for this member
    base["et_acc_min"] = np.full(n, -10.0)
    row = scmd.compare(base, nes)
    assert row["imp_et_acc_max"] == pytest.approx(20.0, abs=1e-12)
    assert row["imp_et_acc_min"] == pytest.approx(-20.0, abs=1e-12)
    assert row["severity"] == pytest.approx((20 - 20 + 20 + 20) / 4, abs=1e-12)
    assert row["noi"] == pytest.approx(20.0, abs=1e-12) and row["et"] == pytest.approx(20.0, abs=1e-12)
    assert row["power"] == pytest.approx(10.0, abs=1e-12) and row["power_last"] == pytest.approx(10.0, abs=1e-12)
    assert row["power_std"] == pytest.approx(0.0, abs=1e-12)
    assert row["feasible"] is False                  # one member is worse
    v = scmd.verdict([{**row, "rpm": 3000.0, "success": True}])
    assert v["robust"] is True and v["feasible_at_rpm"] == []


def test_increase_matches_ratio_of_means():
    rng = np.random.default_rng(0)
    b, n = rng.normal(120, 4, 10), rng.normal(130, 3, 10)
    mk = lambda p: fcmd.RunLoss(None, p, None, None, True, "success")  # noqa: E731
    out = fcmd.increase(mk(b), mk(n))
    assert out["increase_pct"] == pytest.approx(100 * (n.mean() / b.mean() - 1), rel=1e-12)
    assert out["increase_pct_last"] == pytest.approx(100 * (n[-1] / b[-1] - 1), rel=1e-12)
    assert out["increase_pct_low"] < out["increase_pct"] < out["increase_pct_high"]
    # delta method for a ratio of independent means
    se = 100 / b.mean() * math.sqrt(n.var(ddof=1) / 10 + (n.mean() / b.mean()) ** 2 * b.var(ddof=1) / 10)
    assert out["increase_pct_se"] == pytest.approx(se, rel=1e-10)


# ----------------------------------------------------------------- commands end to end

def test_cli_refuses_bad_input_before_writing(tmp_path, capsys):
    out = tmp_path / "never"
    for argv in (["friction", "--designs", "1:2", "--out", str(out)],
                 ["friction", "--kt", "-1", "--out", str(out)],
                 ["friction", "--cycles", "0", "--out", str(out)],
                 ["speeds", "--rpm", "6000:1500:500", "--out", str(out)],
                 ["speeds", "--set", "friction.area=-1", "--out", str(out)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("pistones: error: ") and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.slow
def test_friction_command_end_to_end(tmp_path):
    import json

    import xarray as xr

    from pistones.models.friction import friction_from_history
    from pistones.analysis.backends.ode.run import simulate

    out = tmp_path / "fr"
    rc = main(["friction", "--cycles", "4", "--plot-designs", "none", "--designs", "12.5:80:0.02",
               "--out", str(out)])
    assert rc == 0
    names = {p.name for p in out.iterdir()}
    assert {"friction.json", "friction.nc", "regime.png", "fig19_power_increase.png",
            "fig17_power_loss_eps12.5_kt80_ct0.02.png"} <= names
    assert not any(n.startswith(".") and n != ".pistones.lock" and not n.startswith(".pistones-outputs-")
                   for n in names)  # no temp files left (the folder lock stays)
    doc = json.loads((out / "friction.json").read_text())
    # the command's last-cycle loss is the friction model applied to the run's last cycle
    p = default_params().with_values({"run.cycles": 4, "run.stat_cycles": 4})
    res = simulate(p, nes=False, store="last")
    last = res.history.where(res.history["cycle"] == 4, drop=True)
    assert doc["baseline"]["power_loss_mean"] == pytest.approx(friction_from_history(last, p).mean_power, rel=1e-9)
    assert doc["baseline"]["power_loss_stats"]["n"] == 2      # a 4-cycle run evaluates its last half
    inc = doc["fig19"][0]
    assert inc["increase_pct"] == pytest.approx(
        100 * (inc["power_loss_stats"]["mean"] / doc["baseline"]["power_loss_stats"]["mean"] - 1), rel=1e-9)
    ds = xr.open_dataset(out / "friction.nc", engine="h5netcdf")
    assert list(ds["run"].values) == ["2dof", "eps12.5_kt80_ct0.02"]
    assert ds["power"].sizes["crank_angle_deg"] == 3 * 7200
    ds.close()


@pytest.mark.slow
def test_speeds_command_end_to_end(tmp_path):
    import json

    out = tmp_path / "sp"
    assert main(["speeds", "--rpm", "2000,4000", "--cycles", "3", "--out", str(out)]) == 0
    doc = json.loads((out / "speeds.json").read_text())
    assert [r["rpm"] for r in doc["rows"]] == [2000.0, 4000.0]
    assert all(r["success"] for r in doc["rows"])
    # friction loss grows with speed (u^1.3 in the viscous term at least)
    p = [r["power_2dof"] for r in doc["rows"]]
    assert p[1] > 1.5 * p[0]
    assert (out / "speeds.png").stat().st_size > 0 and (out / "speeds.nc").exists()


def test_gt_fits_cover_the_same_range():
    # issue 22: no asperity load where the asperity area is zero, and vice versa; both
    # positive below Lambda = 4, zero from there, continuous, decreasing on [0, 4)
    lam = np.linspace(0.0, 4.5, 4501)
    f2, f52 = gt_f2(lam), gt_f52(lam)
    below = lam < 4.0
    assert np.all(f2[below] > 0) and np.all(f52[below] > 0)
    assert np.all(f2[~below] == 0) and np.all(f52[~below] == 0)
    assert np.all(np.diff(f2[below]) < 0) and np.all(np.diff(f52[below]) < 0)
    # continuous: no jump larger than the local slope allows (step 1e-3)
    assert np.max(np.abs(np.diff(f2))) < 2e-3 and np.max(np.abs(np.diff(f52))) < 2e-3
    # beyond the join they follow the exact integral's shape: within 12 % of it up to 3 (the
    # shift that makes them vanish at 4 matters only beyond)
    x = np.linspace(1.5, 3.0, 31)
    for n, fit in ((2.0, gt_f2), (2.5, gt_f52)):
        np.testing.assert_allclose(fit(x), gt_integral(n, x), rtol=0.12)
