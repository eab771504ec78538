"""The Exudyn ``SkirtFilm`` component (contact.model = "reynolds"; docs/exudyn.md, "Lubricated skirt").

Checked against the direct ODE's wet run (``compare``, slow tests) and against an
independent integration of the same loads: scipy's Radau on a small
right-hand side written here from the compiled film kernel and the documented equations of
motion (docs/lubrication.md s.4: the lateral row gains ``-F_fric tan(phi)``, the tilt row
the film's moment about the pin; docs/model.md s.3, s.4 for the rest), with the linear skirt
kinematics ``e_t = e_p + a beta`` of the direct ODE (the component's exact ``sin(beta)``
differs by ~1e-10 of e).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pistones.models import default_params
from pistones.models.film.skirt import (N_OUT, OUT_F_FRIC, OUT_F_LAT, OUT_M_PIN, film_work, pack_film_params,
                                        skirt_film_loads)
from pistones.models.kinematics import slider_crank
from pistones.models.params import ParameterError

exu = pytest.importorskip("exudyn")

from pistones.analysis.backends.exudyn.run import build_system, run_exudyn  # noqa: E402
from pistones.models.pressure import pressure_table  # noqa: E402

WET = default_params().with_values({"contact.model": "reynolds"}, source="test")


def radau_reference(params, *, nes: bool, end_deg: float, rtol: float = 1e-8):
    """Independent integration: grid times (s, 0.1 deg), e_t, e_b (m) and gamma (rad) on them."""
    table = pressure_table(params)
    e, pis = params.engine, params.piston
    om, r, l, g = e.omega, e.crank_radius, e.conrod, e.gravity
    m, mab, inertia, ls, a = pis.mass, pis.m_pis * (pis.a - pis.b), pis.i_pis, pis.skirt_length, pis.a
    mt, lt, kt, ct = (params.m_t if nes else 0.0), params.nes.length, params.nes.k_t, params.nes.c_t
    P = pack_film_params(params)
    work, out = film_work(P), np.zeros(N_OUT)

    def rhs(t, y):
        ep, be, gm, vp, vb, vg = y
        _, xd, xdd, tphi = slider_crank(om * t, om, r, l)
        skirt_film_loads(ep + a * be, ep + (a - ls) * be, vp + a * vb, vp + (a - ls) * vb, xd, P, work, out)
        G = g + xdd
        # the rod's axial force R_x = F_G + ... - F_fric (friction along +x loads the piston up)
        FR = (table.at_cycle_angle(math.degrees(om * t)) - params.gas.p_ref) * e.piston_area - out[OUT_F_FRIC]
        if nes:
            T = kt * (gm - be) ** 3 + ct * (vg - vb)
            sg, cg = math.sin(gm), math.cos(gm)
            M = [[m + mt, mab, -mt * lt * (cg + sg * tphi)], [mab, inertia, 0.0], [-mt * lt * cg, 0.0, mt * lt * lt]]
            b = [out[OUT_F_LAT] + (FR + (m + mt) * G + mt * lt * cg * vg * vg) * tphi - mt * lt * sg * vg * vg,
                 out[OUT_M_PIN] + mab * G * be + T, -T - mt * lt * G * sg]
            acc = np.linalg.solve(M, b)
        else:
            acc = [*np.linalg.solve([[m, mab], [mab, inertia]],
                                    [out[OUT_F_LAT] + (FR + m * G) * tphi, out[OUT_M_PIN] + mab * G * be]), 0.0]
        return [vp, vb, vg, *acc]

    dt = math.radians(0.1) / om
    grid = dt * np.arange(int(round(end_deg / 0.1)) + 1)
    sol = solve_ivp(rhs, (0.0, grid[-1]), np.zeros(6), method="Radau", rtol=rtol, atol=rtol * 1e-6, t_eval=grid)
    assert sol.success, sol.message
    return grid, sol.y[0] + a * sol.y[1], sol.y[0] + (a - ls) * sol.y[1], sol.y[2]


def _difference(params, *, nes, end_deg, step):
    grid, e_t, e_b, gamma = radau_reference(params, nes=nes, end_deg=end_deg)
    res = run_exudyn(params, nes=nes, cycles=1, store="all", end_deg=end_deg, step=step)
    assert res.success, res.message
    h = res.history.isel(crank_angle_deg=slice(0, grid.size))
    assert h.sizes["crank_angle_deg"] == grid.size
    np.testing.assert_allclose(h["time"].values, grid, rtol=0, atol=1e-12)
    return (np.abs(h["e_t"].values - e_t).max(), np.abs(h["e_b"].values - e_b).max(),
            np.abs(h["gamma"].values - gamma).max(), np.abs(e_t).max(), res)


def test_film_jacobian_matches_differences_of_the_force():
    """The analytic Jacobian (kernel damping + forward differences) against central differences of the force."""
    sc, mbs, model = build_system(WET, nes=False, table=pressure_table(WET))
    force, jac = model.film.user_functions[:2]
    t = math.radians(60.0) / WET.engine.omega            # sliding at ~8 m/s
    for q, v in (([0, 8e-6, 8e-4], [0, 0.01, 0.5]), ([0, -5e-6, -4e-4], [0, -0.02, 0.3]),
                 ([0, 1e-6, 2e-4], [0, 0.001, -0.1])):
        q, v = np.array(q, float), np.array(v, float)
        K, D = np.array(jac(None, t, 0, q, v, 1.0, 0.0)), np.array(jac(None, t, 0, q, v, 0.0, 1.0))
        Kn, Dn = np.zeros((3, 3)), np.zeros((3, 3))
        for j, hq, hv in ((1, 1e-10, 1e-6), (2, 1e-8, 1e-4)):
            d = np.zeros(3)
            d[j] = hq
            Kn[:, j] = -(np.array(force(None, t, 0, q + d, v)) - np.array(force(None, t, 0, q - d, v))) / (2 * hq)
            d[j] = hv
            Dn[:, j] = -(np.array(force(None, t, 0, q, v + d)) - np.array(force(None, t, 0, q, v - d))) / (2 * hv)
        assert np.abs(Dn).max() > 1e5                     # the squeeze damping is there
        # damping: exact channels (loads linear in the rates for a fixed cavitated set)
        assert np.abs(D - Dn).max() <= 1e-9 * np.abs(Dn).max()
        # stiffness: the component's forward difference, measured 3e-5 of its row's largest entry
        assert np.all(np.abs(K - Kn) <= 1e-4 * np.abs(Kn).max(axis=1, keepdims=True))


@pytest.mark.parametrize("nes", [False, True])
def test_film_agrees_with_independent_integration_early_stroke(nes):
    """0-40 deg at the 0.1-deg GA step (measured max |de_t| 1.15 nm 2-DOF, 1.32 nm 3-DOF, the stroke's largest)."""
    de_t, de_b, dg, scale, res = _difference(WET, nes=nes, end_deg=40.0, step=0.1)
    assert scale > 5e-6                                   # the skirt really moved
    assert max(de_t, de_b) < 2e-9
    if nes:
        assert dg < 1e-4
    assert res.stats["film_jacobian_calls"] >= 1
    h = res.history
    for k in ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric"):
        assert np.isfinite(h[k].values).all()


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True])
def test_film_first_power_stroke_against_independent_integration(nes):
    """0-180 deg: measured max |de| 0.27 / 0.23 nm (2-DOF), 0.28 / 0.24 nm (3-DOF) at 0.05 deg; falls as step^2."""
    de_t, de_b, dg, scale, _ = _difference(WET, nes=nes, end_deg=180.0, step=0.05)
    assert scale > 2e-5
    assert max(de_t, de_b) < 0.5e-9
    if nes:
        assert dg < 2e-5                                  # measured 5.6e-6 rad


def test_film_history_is_the_kernel_along_the_motion():
    """Read-out: the film variables are the kernel at the recorded states; F_side gains -F_fric tan(phi)."""
    res = run_exudyn(WET, nes=False, cycles=1, store="all", end_deg=20.0)
    h = res.history.isel(crank_angle_deg=slice(50, None, 50))
    e = WET.engine
    P = pack_film_params(WET)
    work, out = film_work(P), np.zeros(N_OUT)
    for i in range(h.sizes["crank_angle_deg"]):
        s = h.isel(crank_angle_deg=i)
        t = float(s["time"])
        _, xd, xdd, tphi = slider_crank(e.omega * t, e.omega, e.crank_radius, e.conrod)
        skirt_film_loads(float(s["e_t"]), float(s["e_b"]), float(s["e_t_dot"]), float(s["e_b_dot"]), xd, P, work, out)
        assert float(s["F_fric"]) == pytest.approx(out[OUT_F_FRIC], rel=1e-9, abs=1e-9)
        side = (float(s["F_G"]) + WET.piston.mass * (e.gravity + xdd) - out[OUT_F_FRIC]) * tphi
        assert float(s["F_side"]) == pytest.approx(side, rel=1e-9)
    full = res.history
    # equivalent corner loads: each side's load split between its corners
    np.testing.assert_allclose(full["f_A"] + full["f_C"], full["W_TS"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(full["f_B"] + full["f_D"], full["W_ATS"], rtol=1e-12, atol=1e-9)
    m = res.cycle_metrics
    assert float(m["power_loss_mean"][0]) == pytest.approx(float((-full["F_fric"] * full["x_pin_dot"]).mean()),
                                                           rel=1e-12)
    assert float(m["min_film_thickness"][0]) == pytest.approx(
        float(np.minimum(res.history["h_min_TS"], res.history["h_min_ATS"]).min()), rel=1e-12)
    assert float(m["max_penetration"][0]) == -float(m["min_film_thickness"][0])     # nominal overlap, -min h


def test_minimal_formulation_refuses_the_film():
    with pytest.raises(ParameterError, match="minimal-coordinate Exudyn model has no oil film"):
        run_exudyn(WET, nes=False, cycles=1, end_deg=1.0, formulation="minimal")


def test_a_script_without_film_is_refused(tmp_path):
    """A dry script asked for the film must not run dry."""
    script = tmp_path / "dry.py"
    script.write_text("from pistones.models.components import CrankDrive, GasLoad, Model, Pin, Piston, SkirtContact\n"
                      "def build(mbs, params, table):\n"
                      "    piston = Piston(mbs, params); pin = Pin(mbs, piston, params)\n"
                      "    gas = GasLoad(mbs, piston.pin_marker, params, table)\n"
                      "    contacts = {c: SkirtContact(mbs, piston, params, c) for c in 'ABCD'}\n"
                      "    crank = CrankDrive(mbs, piston, params, gas, carried=[piston, pin])\n"
                      "    return Model(piston=piston, contacts=contacts, gas=gas, crank=crank, parts=[pin])\n")
    with pytest.raises(ParameterError, match="builds no SkirtFilm"):
        run_exudyn(WET, nes=False, cycles=1, end_deg=1.0, model_script=script)


@pytest.mark.slow
def test_cli_simulate_exudyn_wet(tmp_path):
    """``pistones simulate --backend exudyn --set contact.model=reynolds``: film history and metrics written."""
    import json

    import xarray as xr

    from pistones.analysis.cli.main import main

    out = tmp_path / "wet"
    assert main(["simulate", "--backend", "exudyn", "--set", "contact.model=reynolds", "--set", "run.stat_cycles=1",
                 "--cycles", "1", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["success"] and doc["solver"]["film_force_calls"] > doc["solver"]["steps"]
    assert doc["metrics"]["power_loss_mean"] > 0.0
    assert doc["film"]["min_film_thickness"] > 0.0 and doc["film"]["power_loss_mean"] > 0.0   # as the direct ODE
    with xr.open_dataset(out / "timeseries.nc") as h:
        for k in ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric"):
            assert k in h and np.isfinite(h[k].values).all()
        assert float(np.minimum(h["h_min_TS"], h["h_min_ATS"]).min()) > 0.0      # the film carried the skirt
    # the minimal-coordinate model has no film: a one-line error, exit 2, nothing written
    bad = tmp_path / "bad"
    assert main(["simulate", "--backend", "exudyn", "--formulation", "minimal", "--set", "contact.model=reynolds",
                 "--cycles", "1", "--out", str(bad)]) == 2
    assert not bad.exists()


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True])
def test_film_first_power_stroke_matches_direct_ode(nes):
    """The two backends over 0-180 deg (``compare``), direct ODE at rtol 1e-10 / atol 1e-14 m, GA at 0.05 deg.

    Measured max |de_t|, |de_b|: see docs/exudyn.md ("Lubricated skirt", agreement table).
    """
    from pistones.analysis.validation.backends import compare, tight

    c = compare(tight(WET), nes=nes, exudyn_step=0.05, formulation="components")
    assert c.max_abs_diff["e_t"] < 0.5e-9 and c.max_abs_diff["e_b"] < 0.5e-9
    assert c.passed
    if nes:
        assert c.max_abs_diff["gamma"] < 2e-5
    # the friction term -F_fric tan(phi) is in both side forces
    assert c.max_abs_diff["F_side"] < 1e-3
    for r in (c.ode, c.exudyn):
        assert float(r.cycle_metrics["min_film_thickness"][0]) > 0.0


def test_cli_validate_wet(tmp_path):
    """``pistones validate --set contact.model=reynolds`` runs the component model; measured 1.1 nm (2-DOF)."""
    import json

    from pistones.analysis.cli.main import main

    out = tmp_path / "v"
    assert main(["validate", "--set", "contact.model=reynolds", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert doc["exudyn_solver"]["formulation"] == "components"
    assert doc["passed"] and max(doc["max_abs_diff"]["e_t"], doc["max_abs_diff"]["e_b"]) < 1e-8
    bad = tmp_path / "bad"
    assert main(["validate", "--set", "contact.model=reynolds", "--formulation", "minimal", "--out", str(bad)]) == 2
    assert not bad.exists()


@pytest.mark.slow
def test_film_two_cycles_match_direct_ode():
    """Beyond the first stroke: the wet model settles into a periodic motion both backends reproduce.

    Default tolerances (ODE rtol 1e-8, GA 0.1 deg), 2-DOF, two cycles; measured max |de_t|
    5.9 nm, cycle-2 power loss to 1e-7 relative, minimum film to 2e-11 m.
    """
    from pistones.analysis.backends.ode.run import simulate

    p = WET.with_values({"run.cycles": 2, "run.stat_cycles": 2})
    o, x = simulate(p, nes=False, store="all"), run_exudyn(p, nes=False, store="all")
    assert o.success and x.success
    for k in ("e_t", "e_b"):
        assert np.abs(o.history[k].values - x.history[k].values).max() < 20e-9
    for k, rel, atol in (("power_loss_mean", 1e-5, 0.0), ("min_film_thickness", 0.0, 1e-9),
                         ("max_penetration", 0.0, 1e-9), ("et_ts", 1e-3, 0.0), ("noi_top", 0.0, 0.0)):
        np.testing.assert_allclose(x.cycle_metrics[k].values, o.cycle_metrics[k].values, rtol=rel, atol=atol)


# ---- the mass-conserving film (lube.cavitation = "mass-conserving"): fill fractions as ODE1 coordinates ----

MC = WET.with_values({"lube.cavitation": "mass-conserving"}, source="test")


def test_mass_conserving_fill_states_are_the_kernels():
    """The fill node holds the kernel's fill states (all full at the start); the rate is the kernel's."""
    from pistones.models.film.skirt import n_theta, theta_offset

    sc, mbs, model = build_system(MC, nes=False, table=pressure_table(MC))
    fill = model.film.fill
    P = pack_film_params(MC)
    assert fill is not None and fill.n == n_theta(P) > 0 and model.film.n_fill == fill.n
    mbs.Assemble()
    np.testing.assert_array_equal(mbs.systemData.GetODE1Coordinates(), np.ones(fill.n))
    # a partly filled field: the rate the ODE1 object returns before the first step is the kernel's
    rng = np.random.default_rng(3)
    theta = np.clip(1.0 - 0.6 * rng.random(fill.n), 0.3, 1.0)
    mbs.systemData.SetODE1Coordinates(theta)
    t = math.radians(60.0) / MC.engine.omega
    q, v = np.array([0.0, 8e-6, 8e-4]), np.array([0.0, 0.01, 0.5])
    mbs.systemData.SetODE2Coordinates(np.concatenate([q, np.zeros(mbs.systemData.ODE2Size() - 3)]))
    mbs.systemData.SetODE2Coordinates_t(np.concatenate([v, np.zeros(mbs.systemData.ODE2Size() - 3)]))
    rate = np.array(fill.user_functions[0](mbs, t, 0, theta))
    work, out = film_work(P), np.zeros(N_OUT)
    t0 = theta_offset(P)
    work[t0:t0 + fill.n] = theta
    a, ls = MC.piston.a, MC.piston.skirt_length
    _, xd, _, _ = slider_crank(t * MC.engine.omega, MC.engine.omega, MC.engine.crank_radius, MC.engine.conrod)
    skirt_film_loads(q[1] + a * math.sin(q[2]), q[1] + (a - ls) * math.sin(q[2]), v[1] + a * math.cos(q[2]) * v[2],
                     v[1] + (a - ls) * math.cos(q[2]) * v[2], xd, P, work, out)
    np.testing.assert_array_equal(rate, work[t0 + fill.n:t0 + 2 * fill.n])
    assert np.abs(rate).max() > 0.0
    # and the piston's film force is the same kernel call's loads
    f = model.film.user_functions[0](mbs, t, 0, q, v)
    assert f[0] == out[OUT_F_FRIC] and f[2] == pytest.approx(out[OUT_M_PIN] * math.cos(q[2]), rel=1e-15)


def _mc_window(params, nes, end_deg, step):
    from pistones.analysis.backends.ode.run import simulate

    o = simulate(params.with_values({"run.cycles": 1}, source="test"), nes=nes, store="all")
    x = run_exudyn(params, nes=nes, cycles=1, store="all", end_deg=end_deg + 1.0, step=step)
    assert o.success and x.success, (o.message, x.message)
    n = int(round(end_deg / 0.1)) + 1
    d = {k: np.abs(o.history[k].values[:n] - x.history[k].values[:n]).max()
         for k in ("e_t", "e_b", "h_min_TS", "h_min_ATS", "gamma")}
    return d, o, x


def test_mass_conserving_film_early_stroke_matches_direct_ode():
    """0-40 deg, 2-DOF, both at default tolerances (ODE rtol 1e-8, GA 0.1 deg); the fill falls below 1.

    Measured max |de_t|, |de_b| 1.1 / 1.6 nm, the minimum films 0.4 nm against the tight ODE
    (docs/exudyn.md); the default ODE adds its own error.
    """
    d, o, x = _mc_window(MC, False, 40.0, 0.1)
    assert max(d["e_t"], d["e_b"]) < 10e-9 and max(d["h_min_TS"], d["h_min_ATS"]) < 10e-9
    assert np.abs(x.history["e_t"].values).max() > 2e-5             # the skirt really moved
    assert float(x.cycle_metrics["min_fill_fraction"][0]) < 0.99   # and the film really cavitated
    assert x.stats["film_force_calls"] > x.stats["steps"]


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True])
def test_mass_conserving_film_first_power_stroke_matches_direct_ode(nes):
    """0-180 deg, direct ODE at the tight rtol 1e-10 / atol 1e-14 m, GA at 0.05 deg (``compare``).

    Acceptance 0.1 um (issue 21 item 6); measured (docs/exudyn.md, "Mass-conserving film and liner-film
    supply"):
    max |de_t|, |de_b| 0.60 / 0.88 nm (2-DOF), the minimum films 0.33 nm.
    """
    from pistones.analysis.validation.backends import compare, tight

    c = compare(tight(MC), nes=nes, exudyn_step=0.05, formulation="components")
    assert c.passed
    assert c.max_abs_diff["e_t"] < 5e-9 and c.max_abs_diff["e_b"] < 5e-9
    n = int(round(180.0 / 0.1)) + 1
    for k in ("h_min_TS", "h_min_ATS"):
        assert np.abs(c.ode.history[k].values[:n] - c.exudyn.history[k].values[:n]).max() < 5e-9
    if nes:
        assert c.max_abs_diff["gamma"] < 1e-4
    assert float(c.exudyn.cycle_metrics["min_fill_fraction"][0]) < 0.5        # measured 0.353


LINER = MC.with_values({"lube.supply": "liner-film"}, source="test")


def test_liner_film_thick_enough_is_the_flooded_run_bit_for_bit():
    """With 2 g above every gap both ends stay full: the liner-film run is the flooded mass-conserving run
    bit for bit (the direct ODE's limit test, tests/models/test_film_supply.py), and the liner is exchanged."""
    thick = LINER.with_values({"lube.liner_film": 1e-4}, source="test")
    a = run_exudyn(MC, nes=False, cycles=1, store="all", end_deg=20.0)
    sc, mbs, model = build_system(thick, nes=False, table=pressure_table(thick))
    assert model.film.fill.liner is not None
    del sc, mbs, model
    b = run_exudyn(thick, nes=False, cycles=1, store="all", end_deg=20.0)
    assert a.success and b.success
    for k in ("e_t", "e_b", "h_min_TS", "W_TS", "F_fric"):
        np.testing.assert_array_equal(a.history[k].values, b.history[k].values)


def test_liner_film_early_stroke_differs_from_flooded():
    """The 2-um liner film starves the film: 0-30 deg the skirt moves otherwise than flooded (measured 0.34 um;
    the direct ODE's comparison is the slow test below)."""
    a = run_exudyn(MC, nes=False, cycles=1, store="all", end_deg=30.0)
    b = run_exudyn(LINER, nes=False, cycles=1, store="all", end_deg=30.0)
    assert a.success and b.success
    assert np.abs(a.history["e_b"].values - b.history["e_b"].values).max() > 1e-7      # 30x the backends
    assert float(b.cycle_metrics["min_fill_fraction"][0]) < float(a.cycle_metrics["min_fill_fraction"][0])


@pytest.mark.slow
def test_liner_film_first_power_stroke_matches_direct_ode():
    """``lube.supply = "liner-film"``: 0-180 deg, direct ODE at the tight tolerances, GA at 0.05 deg.

    Acceptance 0.1 um; measured max |de_t|, |de_b| 1.5 / 3.1 nm, the minimum films 1.4 nm
    (docs/exudyn.md, "Mass-conserving film and liner-film supply").
    """
    from pistones.analysis.validation.backends import compare, tight

    c = compare(tight(LINER), nes=False, exudyn_step=0.05, formulation="components")
    assert c.passed
    assert c.max_abs_diff["e_t"] < 10e-9 and c.max_abs_diff["e_b"] < 10e-9
    n = int(round(180.0 / 0.1)) + 1
    for k in ("h_min_TS", "h_min_ATS"):
        assert np.abs(c.ode.history[k].values[:n] - c.exudyn.history[k].values[:n]).max() < 10e-9


# ---- the mass-conserving film's oil balance (FillStates' bookkeeping; docs/exudyn.md, "Oil balance") ----------

def _mc(supply):
    return default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                         "lube.supply": supply}, source="test")


def test_mass_conserving_oil_balance_is_recorded_per_cycle():
    """One flooded cycle at the default 0.1-deg step: the film's oil against its inflow (the kernel's flux added up by
    the fill's own rule) closes to the discretisation's 2.5e-4 (measured; the direct ODE 2e-6), within the issue's
    1 %; it is not an identity (the fill's update is explicit), so it is above rounding. A run stopped inside the
    cycle leaves it NaN (its end was not reached)."""
    x = run_exudyn(_mc("flooded"), nes=False, cycles=1, store="all")
    assert x.success, x.message
    r = float(x.cycle_metrics["oil_balance_rel_residual"][0])
    print(f"oil balance, 1 flooded cycle at 0.1 deg: {r:.3e}")
    assert 1e-12 < r < 1e-2
    part = run_exudyn(_mc("flooded"), nes=False, cycles=1, store="all", end_deg=30.0)
    assert np.isnan(float(part.cycle_metrics["oil_balance_rel_residual"][0]))
    # the asperity share is over the whole cycle too: NaN for the part; for the whole 0, as on the direct ODE (its
    # thinnest film, 5.5 um, is above 4 sigma = 2.2 um at the default roughness: no asperity load)
    assert np.isnan(float(part.cycle_metrics["asperity_share"][0]))
    assert float(x.cycle_metrics["asperity_share"][0]) == 0.0


@pytest.mark.slow
def test_starved_oil_balance_and_liner_converge_to_the_direct_odes():
    """One starved cycle (2-um liner film) at 0.05 deg: the film's and the whole balance within 1 %, the liner's oil
    at the cycle's end and the side leakage within 0.5 % of the direct ODE's production run. Measured (docs/exudyn.md,
    scripts/exudyn_fill_balance.py): 1.1e-4, liner oil 4.0344e-8 against 4.0341e-8 m^3; at the default 0.1 deg the
    first cycle's film balance is 18 % off (the fill's overshoot below zero)."""
    from pistones.analysis.backends.simulate import simulate

    p = _mc("liner-film")
    x = run_exudyn(p, nes=False, cycles=1, store="all", step=0.05)
    o = simulate(p.with_values({"run.cycles": 1}, source="test"), backend="ode", nes=False)
    assert x.success and o.success
    m = x.cycle_metrics
    assert float(m["oil_balance_rel_residual"][0]) < 1e-2 and float(m["mass_balance_rel_residual"][0]) < 1e-2
    for k in ("liner_oil_volume", "oil_side_leakage"):
        a, b = float(m[k][0]), float(o.cycle_metrics[k][0])
        print(f"{k}: Exudyn {a:.5g}, ODE {b:.5g}")
        assert a == pytest.approx(b, rel=5e-3)
    assert x.film_state["liner"].shape == o.film_state["liner"].shape


# ---- the asperity share of the side load (issue 21 item 7; docs/exudyn.md, "Asperity share") ----------------

#: a rougher pair (friction.sigma 3 um, 4 sigma = 12 um) than the default 0.54 um, so that both sides of the
#: default flooded film (its minima 5.6 um on TS, 9.4 um on ATS) carry asperity load
ROUGH = 3.0e-6


def test_asperity_share_matches_the_direct_odes():
    """One flooded rigid cycle with asperity contact: Exudyn's ``asperity_share`` (the read-out's rectangle rule on the
    0.1-deg grid of the kernel's loads along the motion) against the direct ODE's (trapezoid on its adaptive step
    ends), an independent integration of the same film. Measured: 1.65026e-3 against 1.65006e-3 (1.2e-4 relative;
    docs/exudyn.md, scripts/exudyn_fill_balance.py --asperity). Counting one side only fails it."""
    from helpers import asperity_share_pair

    a, b = asperity_share_pair(_mc("flooded").with_values({"friction.sigma": ROUGH, "run.cycles": 1}, source="test"),
                               f"1 flooded cycle, sigma {ROUGH:g} m")
    assert b > 1e-5
    assert a == pytest.approx(b, rel=1e-3)


def test_asperity_share_read_out_on_a_synthetic_record():
    """The read-out's arithmetic on made-up loads (no run): both sides' asperity and whole loads add up per sample (signs
    dropped), each complete cycle's share is the ratio of their sums over its samples, a cycle short of samples and a
    non-finite load give NaN, a cycle without side load 0."""
    import types

    import xarray as xr

    from pistones.analysis.backends.exudyn.film import film_cycle_metrics, film_history_values

    n = 4
    wa_ts = np.array([0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, np.nan, 1.0])
    wa_ats = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    w_ts = np.array([10.0, 10.0, 20.0, 10.0, 0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0])
    w_ats = np.array([0.0, -10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    m = wa_ts.size
    loads = {"Wa_TS": wa_ts, "Wa_ATS": wa_ats, "W_TS": w_ts, "W_ATS": w_ats, "h_min_TS": np.full(m, 5e-6),
             "h_min_ATS": np.full(m, 9e-6), "F_fric": np.zeros(m), "M_TS": np.zeros(m), "M_ATS": np.zeros(m),
             "side": np.zeros(m)}
    film = types.SimpleNamespace(loads_from_motion=lambda *a: loads, skirt_length=0.03, a=0.01)
    z = np.zeros(m)
    film_history_values(film, z, z, z, z, z, z)
    np.testing.assert_array_equal(film.side_loads[0], np.abs(wa_ts) + np.abs(wa_ats))
    np.testing.assert_array_equal(film.side_loads[1], np.abs(w_ts) + np.abs(w_ats))
    # cycles 1 and 2 complete (4 samples each), cycle 3 one sample short; a NaN load in cycle 3
    cyc = np.r_[np.full(n, 1), np.full(n, 2), np.full(3, 3)]
    hist = xr.Dataset({k: ("s", v) for k, v in (("cycle", cyc), ("h_min_TS", loads["h_min_TS"]),
                                               ("h_min_ATS", loads["h_min_ATS"]), ("e_t", z), ("e_b", z),
                                               ("F_fric", z), ("x_pin_dot", z))})
    cm = xr.Dataset(coords={"cycle": [1, 2, 3]})
    out = film_cycle_metrics(cm, hist, 1e-6, None, film.side_loads, n)["asperity_share"].values
    assert out[0] == pytest.approx((1 + 1 + 2) / (10 + 20 + 20 + 10), rel=1e-15)
    assert out[1] == 0.0
    assert np.isnan(out[2])
    cm2 = xr.Dataset(coords={"cycle": [1, 3]})
    sl = (film.side_loads[0].copy(), film.side_loads[1])
    sl[0][9] = 0.0
    out2 = film_cycle_metrics(cm2, hist, 1e-6, None, sl, 3)["asperity_share"].values
    assert np.isnan(out2[0]) and out2[1] == pytest.approx(4.0 / 15.0, rel=1e-15)    # cycle 1 has 4, not 3
    sl[0][9] = np.nan
    assert np.isnan(film_cycle_metrics(cm2, hist, 1e-6, None, sl, 3)["asperity_share"].values[1])
