"""The dynamic elastic skirt in Exudyn's ``SkirtFilm`` (``lube.skirt = "elastic"``, ``lube.elasticity = "dynamic"``).

The content film (docs/lubrication.md s.11.3.2-11.3.3, s.11.3.5; docs/exudyn.md, "The dynamic elastic skirt
in SkirtFilm") against an independent implementation of the same equations, the direct ODE's content run
(``analysis.backends.ode.content_run.run_content``: scipy BDF on the compiled right-hand side with a
differenced dense Jacobian; flooded edges, the same stiffness and grid, no Richardson grid), against
Exudyn's own system-wide numerical Jacobian, against the rigid mass-conserving film (the limit
``k -> infinity``) and against the oil balance (the contents times their areas against the integrated
edge inflow); also on a coupled wall (a compliance matrix, s.11.3.6). Trajectories are compared over the first
power stroke only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.film import content_skirt as cs
from pistones.models.film.skirt import N_OUT, OUT_F_FRIC, OUT_F_LAT, OUT_M_PIN, pack_film_params
from pistones.models.kinematics import slider_crank
from pistones.models.params import ParameterError

exu = pytest.importorskip("exudyn")

from pistones.analysis.backends.exudyn.run import build_system, run_exudyn, simulation_settings  # noqa: E402
from pistones.analysis.backends.ode.content_run import run_content  # noqa: E402
from pistones.models.pressure import pressure_table  # noqa: E402

K_EST = 7.6e10                      # lube.skirt_stiffness, the estimate
DYN = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                    "lube.skirt": "elastic", "lube.elasticity": "dynamic", "lube.richardson": 0},
                                   source="test")


def dyn(k=K_EST):
    return DYN.with_values({"lube.skirt_stiffness": k}, source="test")


def _run(params, *, nes=False, end_deg, step, keep=None):
    """``run_exudyn`` over ``0..end_deg``; ``keep`` (a dict) receives the model's film (for its oil record)."""
    import pistones.analysis.backends.exudyn.run as R

    if keep is None:
        return run_exudyn(params, nes=nes, cycles=1, store="all", end_deg=end_deg, step=step)
    orig = R._solve_components

    def spy(mbs, model, p, **kw):
        out = orig(mbs, model, p, **kw)
        keep["film"] = model.film
        return out

    R._solve_components = spy
    try:
        return run_exudyn(params, nes=nes, cycles=1, store="all", end_deg=end_deg, step=step)
    finally:
        R._solve_components = orig


def _against_direct(params, *, nes, end_deg, step, rtol, keep=None, **ode_kwargs):
    """Max |de_t|, |de_b| (m) and |d gamma| of the Exudyn run against ``run_content`` on the output grid."""
    x = _run(params, nes=nes, end_deg=end_deg, step=step, keep=keep)
    assert x.success, x.message
    # a little beyond the window: the sensor times drift by rounding past the last grid point
    o = run_content(params, k=params.lube.skirt_stiffness, nes=nes, deg_end=end_deg + 0.5, rtol=rtol,
                    atol_content=1e-15, dense=True, **ode_kwargs)
    assert o.success, o.message
    n = int(round(end_deg / 0.1)) + 1
    h = x.history.isel(crank_angle_deg=slice(0, n))
    Y = o.at(h["time"].values)
    assert np.isfinite(Y).all()
    d = {"e_t": np.abs(h["e_t"].values - Y[0]).max(), "e_b": np.abs(h["e_b"].values - Y[1]).max(),
         "scale": np.abs(Y[0]).max()}
    if nes:
        d["gamma"] = np.abs(h["gamma"].values - Y[2]).max()
    return d, x, o


# ---- bad input --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("values, needle", [
    ({"lube.elasticity": "quasi-static"}, "lube.elasticity = 'quasi-static' with lube.skirt = 'elastic'"),
])
def test_unsupported_elastic_skirts_refused(values, needle):
    """The quasi-static elastic skirt: one line naming the value."""
    p = DYN.with_values(values, source="test")
    with pytest.raises(ParameterError) as e:
        build_system(p, nes=False, table=pressure_table(p))
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_numerical_film_jacobian_refused_for_the_content_film():
    with pytest.raises(ParameterError, match="analytic Newton Jacobian"):
        build_system(DYN, nes=False, table=pressure_table(DYN), build_kwargs={"film_jacobian": "numerical"})


# ---- the states, their rates and the Jacobian ------------------------------------------------------------

def test_content_states_start_full_and_rates_are_the_kernels():
    """The content node starts at ``initial_content`` (a just-full film) and a zero inflow integral; the rate
    function and the piston's film force are one ``content_skirt_loads`` call at the current state."""
    sc, mbs, model = build_system(DYN, nes=False, table=pressure_table(DYN))
    ct = model.film.content
    P = pack_film_params(DYN, richardson=False)
    comp = 1.0 / K_EST
    assert ct is not None and ct.n == cs.n_content(P) == 120 and model.film.fill is ct
    mbs.Assemble()
    y0 = np.array(mbs.systemData.GetODE1Coordinates())
    np.testing.assert_array_equal(y0, np.concatenate([cs.initial_content(P, comp), [0.0]]))
    # a loaded state, contents partly drained
    rng = np.random.default_rng(5)
    c = cs.initial_content(P, comp, 1e-5, 4e-6) * (0.6 + 0.5 * rng.random(ct.n))
    mbs.systemData.SetODE1Coordinates(np.concatenate([c, [0.0]]))
    t = math.radians(60.0) / DYN.engine.omega
    q, v = np.array([0.0, 8e-6, 8e-4]), np.array([0.0, 0.01, 0.5])
    mbs.systemData.SetODE2Coordinates(q)
    mbs.systemData.SetODE2Coordinates_t(v)
    rate = np.array(ct.user_functions[0](mbs, t, 0, np.concatenate([c, [0.0]])))
    a, ls = DYN.piston.a, DYN.piston.skirt_length
    e = DYN.engine
    _, xd, _, tphi = slider_crank(t * e.omega, e.omega, e.crank_radius, e.conrod)
    et, eb = q[1] + a * math.sin(q[2]), q[1] + (a - ls) * math.sin(q[2])
    out, dc, extra = np.zeros(N_OUT), np.zeros(ct.n), np.zeros(3)
    cs.content_skirt_loads(et, eb, xd, P, comp, c, dc, cs.content_work(P), out, extra)
    np.testing.assert_array_equal(rate[:-1], dc)
    assert rate[-1] == extra[cs.CW_QIN] and np.abs(dc).max() > 0.0
    calls = ct.kernel_calls
    f = model.film.user_functions[0](mbs, t, 0, q, v)
    assert ct.kernel_calls == calls                       # the same call served the force
    assert f[1] == pytest.approx(out[OUT_F_LAT] - out[OUT_F_FRIC] * tphi, rel=1e-14)
    assert f[2] == pytest.approx(out[OUT_M_PIN] * math.cos(q[2]), rel=1e-14) and f[0] == out[OUT_F_FRIC]
    # the inflow is the areas times the content rates (the kernel's conservation)
    assert extra[cs.CW_QIN] == pytest.approx(ct.areas @ dc, rel=1e-10, abs=1e-12 * np.abs(ct.areas * dc).sum())


def _hook_and_system_wide(p, build_kwargs=None, spectral_radius=1.0):
    """The Newton-Jacobian hook's matrix and Exudyn's system-wide numerical one at a state 15 deg into the
    stroke (300 GA steps of 0.05 deg), with the piston's and the content node's index slices."""
    sc, mbs, model = build_system(p, nes=False, table=pressure_table(p), build_kwargs=build_kwargs)
    mbs.Assemble()
    h = math.radians(0.05) / p.engine.omega
    ss = simulation_settings(p, 300 * h, 300, h, spectral_radius=spectral_radius, newton_rtol=1e-8)
    solver = exu.MainSolverImplicitSecondOrder()
    solver.SetUserFunctionComputeNewtonJacobian(mbs, model.film.newton_jacobian)
    assert solver.SolveSystem(mbs, ss)
    model.film.newton_jacobian(solver, mbs, ss)
    J1 = np.array(solver.GetSystemJacobian())
    nd = ss.timeIntegration.newton.numericalDifferentiation
    nd.doSystemWideDifferentiation, nd.minimumCoordinateSize, nd.relativeEpsilon = True, 1e-9, 1e-6
    nw = solver.newton
    nw.numericalDifferentiation = nd
    solver.newton = nw
    solver.SetUserFunctionComputeNewtonJacobian(mbs, None)
    solver.ComputeNewtonJacobian(mbs, ss)
    J2 = np.array(solver.GetSystemJacobian())
    n2, n1 = mbs.systemData.ODE2Size(), mbs.systemData.ODE1Size()
    i2 = mbs.GetNodeODE2Index(model.piston.node)
    return J1, J2, slice(i2, i2 + 3), slice(n2, n2 + n1), model


def _blocks(J1, J2, pis, con, label, tols):
    """Each block's largest |difference| relative to its largest entry (printed with -s), against ``tols``."""
    for name, r, c in (("piston", pis, pis), ("piston-content", pis, con), ("content-piston", con, pis),
                       ("content", con, con)):
        a, b = J1[r][:, c], J2[r][:, c]
        rel = np.abs(a - b).max() / np.abs(b).max()
        print(f"{label}: {name} block, largest entry {np.abs(b).max():.3e}, relative difference {rel:.2e}")
        assert rel <= tols[name], (name, rel)


@pytest.mark.parametrize("k", [K_EST, 1e13])
def test_newton_jacobian_is_exudyns_system_wide_differences(k):
    """The Newton-Jacobian hook (Exudyn's own plus the analytic content block and the couplings) against the
    Jacobian Exudyn computes by numerical differentiation of the whole system residual
    (``doSystemWideDifferentiation``), at a state 15 deg into the stroke, each block relative to its largest entry:
    piston rows and columns within 1e-9, content by content (the analytic block) within 1e-5, the couplings
    (forward differences on both sides, different steps) within 1e-4. Measured (piston, content, piston-content,
    content-piston; printed with -s): k = 7.6e10 8e-13, 2.6e-8, 2.2e-6, 3.3e-6; k = 1e13 1.7e-11, 1.3e-6,
    4.8e-7, 3.5e-6 (Exudyn's differences, step 1e-6 of the coordinate, limit the agreement)."""
    J1, J2, pis, con, _ = _hook_and_system_wide(dyn(k))
    _blocks(J1, J2, pis, con, f"k = {k:.3g}",
            {"piston": 1e-9, "piston-content": 1e-4, "content-piston": 1e-4, "content": 1e-5})
    assert np.abs(J1 - J2).max() <= 1e-5 * np.abs(J2).max()


@pytest.mark.parametrize("linkage", ["distance", "rigid_rod"])
def test_newton_jacobian_rod_linkages_include_the_axial_speed(linkage):
    """With a rod linkage the piston's axial speed ``u = x'`` is a state, not the prescribed slider-crank
    speed: the content rates and the piston's loads depend on it through the friction and the Couette flow.
    The hook's ``d(rates)/dx`` column (``d/du`` times ``gamma / (beta h)``) and the piston Jacobian's ``dQ/dx'``
    column against Exudyn's system-wide numerical Jacobian, as above (GA spectral radius 0.98, the rod
    linkages'). Without them the content rows' ``x`` column, 42 % of the largest entry of their piston
    columns, was missing (review2). Measured: the ``x`` column within 4e-9 of the block's largest entry,
    the blocks as at the reduced linkage (1e-11, 2e-6, 3.4e-6, 2.5e-8)."""
    from pistones.analysis.backends.exudyn.run import SPECTRAL_RADIUS_ROD

    J1, J2, pis, con, model = _hook_and_system_wide(DYN, {"linkage": linkage}, SPECTRAL_RADIUS_ROD)
    assert not model.film.content.prescribed
    _blocks(J1, J2, pis, con, linkage,
            {"piston": 1e-9, "piston-content": 1e-4, "content-piston": 1e-4, "content": 1e-5})
    x = pis.start                                 # the piston's axial coordinate
    col, big = J2[con, x], np.abs(J2[con][:, pis]).max()
    assert np.abs(col).max() > 0.1 * big          # the column matters
    assert np.abs(J1[con, x] - col).max() <= 1e-6 * big
    assert np.abs(J1[pis, x] - J2[pis, x]).max() <= 1e-9 * np.abs(J2[pis][:, pis]).max()
    assert np.abs(J1 - J2).max() <= 1e-5 * np.abs(J2).max()


# ---- against the direct ODE's content run ----------------------------------------------------------------

@pytest.mark.parametrize("k, step, tol", [(K_EST, 0.05, 30e-9), (1e13, 0.025, 40e-9)])
def test_early_stroke_matches_direct_content_ode(k, step, tol):
    """0-60 deg, 2-DOF (the stroke's largest differences sit there), the direct ODE at rtol 1e-9; oil conserved.

    Measured max |de_t|, |de_b|: 11.7 / 16.9 nm at k = 7.6e10 and 0.05 deg, 19.6 / 17.7 nm at 1e13 and
    0.025 deg; oil balance ~1e-15 of the film's oil (docs/exudyn.md).
    """
    keep = {}
    d, x, o = _against_direct(dyn(k), nes=False, end_deg=60.0, step=step, rtol=1e-9, keep=keep)
    assert d["scale"] > 2e-5                         # the skirt really moved
    assert max(d["e_t"], d["e_b"]) < tol
    V, Q = keep["film"].oil
    assert (V.max() - V.min()) > 0.1 * V[0]          # oil moved in and out of the film
    # the trapezoidal rule keeps the linear invariant V - Q (to rounding and the Newton tolerance)
    assert np.abs((V - V[0]) - (Q - Q[0])).max() < 1e-12 * V[0]
    assert float(x.cycle_metrics["min_fill_fraction"][0]) < 0.9     # the film cavitated
    assert x.stats["film_jacobian"] == "analytic" and x.stats["jacobians"] >= 1


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True])
@pytest.mark.parametrize("k, tol", [(K_EST, 10e-9), (1e13, 40e-9)])
def test_first_power_stroke_matches_direct_content_ode(k, tol, nes):
    """Issue 21 item 6: 0-180 deg within 0.1 um at the tight setting: GA step 0.025 deg (Newton tolerance
    1.6e-7, ``newton_tolerance``), the direct ODE at rtol 1e-10, contents' atol 1e-15 m.

    Measured (docs/exudyn.md) max |de_t|, |de_b|: k = 7.6e10 3.1 / 4.4 nm (2-DOF), 3.4 / 4.7 nm (3-DOF);
    k = 1e13 19.6 / 17.7 nm (2-DOF), 19.7 / 17.8 nm (3-DOF).
    """
    d, x, o = _against_direct(dyn(k), nes=nes, end_deg=180.0, step=0.025, rtol=1e-10)
    assert d["scale"] > 2e-5
    assert max(d["e_t"], d["e_b"]) < tol
    if nes:
        assert d["gamma"] < 1e-4


@pytest.mark.slow
def test_rigid_limit_is_the_rigid_mass_conserving_film():
    """k -> infinity: the content film tends to Exudyn's rigid mass-conserving film (same fine grid, no
    Richardson), first order in 1/k (the wall's own give), 0-60 deg, GA 0.025 deg, at k = 1e13 and 3e13
    (between 3e13 and 1e14 the trapezoidal rule of Exudyn's ODE1 coordinates, undamped for h lambda >> 1, fails: at 1e14
    the run stops at 2.5 deg; docs/exudyn.md).

    Measured max |de| over e_t, e_b: docs/exudyn.md ("The dynamic elastic skirt in SkirtFilm").
    """
    rigid = DYN.with_values({"lube.skirt": "rigid", "lube.elasticity": "quasi-static"}, source="test")
    r = _run(rigid, end_deg=60.0, step=0.025)
    assert r.success
    d = {}
    for k in (1e13, 3e13):
        x = _run(dyn(k), end_deg=60.0, step=0.025)
        assert x.success, x.message
        d[k] = max(np.abs(x.history[c].values - r.history[c].values).max() for c in ("e_t", "e_b"))
    print(f"rigid limit: max |de| {d[1e13]:.4e} m at 1e13, {d[3e13]:.4e} m at 3e13, ratio {d[1e13] / d[3e13]:.3f}")
    assert d[3e13] < 1e-6
    assert 2.0 < d[1e13] / d[3e13] < 4.5


# ---- the liner-film supply on the content film --------------------------------------------------------------

# ---- a compliance matrix (docs/lubrication.md s.11.3.6) ---------------------------------------------------

def _spread(tmp_path):
    from pistones.models.film.profile import spread_compliance

    path = tmp_path / "spread.npz"
    np.savez(path, C=spread_compliance(DYN, 8.6e-3, 0.7), n_circ=DYN.lube.n_circ, n_axial=DYN.lube.n_axial)
    return DYN.with_values({"lube.compliance_file": str(path)}, source="test")


def test_newton_jacobian_with_a_compliance_matrix(tmp_path):
    """With a coupled wall the hook's content block is the kernel's forward differences (the same calls as its load
    columns) instead of the Winkler wall's analytic one: against Exudyn's system-wide differences as above. Measured
    (piston, content, piston-content, content-piston): 5.7e-12, 1.6e-7, 7.0e-6, 2.0e-6."""
    J1, J2, pis, con, model = _hook_and_system_wide(_spread(tmp_path))
    assert model.film.content.matrix
    _blocks(J1, J2, pis, con, "spread wall",
            {"piston": 1e-9, "piston-content": 1e-4, "content-piston": 1e-4, "content": 1e-5})


def test_compliance_matrix_early_stroke_matches_direct_content_ode(tmp_path):
    """0-60 deg, 2-DOF, GA step 0.05 deg, the spread wall (models/film/profile.py spread_compliance, 8.6 mm, 0.7)
    against the direct ODE's content run at rtol 1e-9: measured max |de_t|, |de_b| 6.0 / 8.3 nm (the Winkler wall's
    11.7 / 16.9 nm), the oil balance 1.1e-15 of the film's oil; the wall's coupling moves the skirt by 11 um
    against the Winkler wall of the same uniform-load stiffness."""
    keep = {}
    d, x, o = _against_direct(_spread(tmp_path), nes=False, end_deg=60.0, step=0.05, rtol=1e-9, keep=keep)
    assert d["scale"] > 2e-5
    assert max(d["e_t"], d["e_b"]) < 30e-9
    V, Q = keep["film"].oil
    assert np.abs((V - V[0]) - (Q - Q[0])).max() < 1e-12 * V[0]
    w = _run(DYN, nes=False, end_deg=60.0, step=0.05)
    assert np.abs(x.history["e_t"].values - w.history["e_t"].values).max() > 1e-6


def liner(k=K_EST, film=None):
    v = {"lube.supply": "liner-film"}
    if film is not None:
        v["lube.liner_film"] = film
    return dyn(k).with_values(v, source="test")


def _liner_balance(film):
    """``max |V + L - S - D - (V + L)(0)| / (V + L)(0)`` over the step starts: the film's oil ``V``, the liner's ``L``,
    the side flux ``S = Q - E`` (inflow minus the ends' integrals) and the deficit ``D`` (m^3)."""
    from pistones.models.components.skirt_film import STEP_COLUMNS

    st = film.content.steps
    c = {k: st[:, i] for i, k in enumerate(STEP_COLUMNS)}
    tot = c["film_oil"] + c["liner_oil"] - (c["inflow"] - c["ends"]) - c["deficit"]
    return float(np.abs(tot - tot[0]).max() / tot[0]), c


@pytest.mark.parametrize("step, tol", [(0.05, 60e-9)])
def test_liner_film_early_stroke_matches_direct_content_ode(step, tol):
    """0-60 deg, 2-DOF, the default 2-um liner film: Exudyn against the direct ODE's content run (Radau, rtol 1e-9)
    with its steps capped at Exudyn's. Both exchange the liner between steps (the ends' film held over a step,
    first order in the step), so they are compared at the same step. The liner's exchange conserves oil: film,
    liner, side leakage and deficit sum to their start to rounding.

    Measured: docs/exudyn.md ("Liner-film supply on the content film").
    """
    keep = {}
    d, x, o = _against_direct(liner(), nes=False, end_deg=60.0, step=step, rtol=1e-9, keep=keep, method="Radau",
                              max_step_deg=step)
    print(f"liner film 0-60 deg, {step} deg: max |de_t| {d['e_t'] * 1e9:.1f} nm, |de_b| {d['e_b'] * 1e9:.1f} nm")
    assert d["scale"] > 2e-5
    assert max(d["e_t"], d["e_b"]) < tol
    bal, c = _liner_balance(keep["film"])
    assert bal < 1e-12
    assert abs(c["liner_oil"][-1] - c["liner_oil"][0]) > 0.05 * c["liner_oil"][0]     # the liner's oil really changed
    assert np.all(np.diff(c["t_end"]) > 0) and np.array_equal(c["t_start"][1:], c["t_end"][:-1])
    assert float(x.cycle_metrics["min_fill_fraction"][0]) < 0.5          # starved
    # the read-out's kernel took each step's ends' film: its fill minimum is the run's (no flooded edges)
    V, Q = keep["film"].oil
    assert np.abs((V - V[0]) - (Q - Q[0])).max() < 1e-12 * V[0]


def test_thick_liner_film_is_the_flooded_run():
    """A liner film far thicker than any gap (1 mm: every end's fill min(1, 2 g / H) = 1) gives the flooded run (to
    rounding: the supply kernel's edge fill is exactly 1; measured 2.6e-17 m), 0-30 deg at 0.1 deg; the 2-um film
    does not."""
    a = _run(dyn(), end_deg=30.0, step=0.1)
    b = _run(liner(film=1e-3), end_deg=30.0, step=0.1)
    assert a.success and b.success
    d = max(np.abs(a.history[c].values - b.history[c].values).max() for c in ("e_t", "e_b"))
    print(f"thick liner film against flooded: {d:.3e} m")
    assert d < 1e-15
    s = _run(liner(), end_deg=30.0, step=0.1)
    assert max(np.abs(a.history[c].values - s.history[c].values).max() for c in ("e_t", "e_b")) > 1e-7


@pytest.mark.slow
@pytest.mark.parametrize("step, tol", [(0.025, 60e-9), (0.0125, 60e-9)])
def test_liner_film_first_power_stroke_matches_direct_content_ode(step, tol):
    """0-180 deg, 2-DOF, the liner film, Exudyn against the direct ODE (Radau rtol 1e-10, steps capped at
    Exudyn's), within the issue's 0.1 um. Measured (docs/exudyn.md): 29 / 27 nm at 0.025 deg, 25 / 36 nm at
    0.0125 deg, the size of each backend's own change when the step is halved (first order at best, slower below
    0.0125 deg), so the tolerance is not tightened with the step."""
    d, x, o = _against_direct(liner(), nes=False, end_deg=180.0, step=step, rtol=1e-10, method="Radau",
                              max_step_deg=step)
    print(f"liner film 0-180 deg, {step} deg: max |de_t| {d['e_t'] * 1e9:.1f} nm, |de_b| {d['e_b'] * 1e9:.1f} nm")
    assert max(d["e_t"], d["e_b"]) < tol


@pytest.mark.parametrize("supply", ["flooded", "liner-film"])
def test_film_maps_come_from_the_recorded_contents(supply):
    """film_maps.png / film_fill.png of an Exudyn dynamic run: the content film at the recorded contents of the last
    cycle (``film_state["content_record"]``), not a quasi-static re-solve at the motion. At the nearest stored point
    the map's loads are the history's (the read-out's kernel call at the same contents and ends' film, to rounding)."""
    from pistones.analysis.backends.film_snapshots import fill_snapshots, film_snapshots

    p = dyn() if supply == "flooded" else liner()
    x = _run(p, end_deg=60.0, step=0.1)
    assert x.success, x.message
    rec = x.film_state["content_record"]
    assert rec["y"].shape[0] == rec["cycle_angle_deg"].size >= 601          # 0-60 deg at 0.1 deg
    (label, res), = film_snapshots(x, [34.0])
    assert "Exudyn record" in label and "34.0 deg" in label
    h = x.history.sel(crank_angle_deg=34.0, method="nearest")
    for side in ("TS", "ATS"):
        assert res.loads[f"W_{side}"] == pytest.approx(float(h[f"W_{side}"]), rel=1e-12, abs=1e-9)
    assert float(res.h.min()) == pytest.approx(min(float(h["h_min_TS"]), float(h["h_min_ATS"])), rel=1e-12)
    (flab, fields), = fill_snapshots(x, [34.0])
    assert flab == label and np.nanmin(fields["fill"]) < (1.0 if supply == "flooded" else 0.5)


@pytest.mark.slow
def test_liner_figures_converge_to_the_direct_odes():
    """One starved cycle: the liner's oil at the cycle's end, its mean film and the side leakage of Exudyn's content
    film (from its cycle boundaries' record) against the direct ODE's production run (ROS34PW2, the project
    tolerances), an independent integration of the same equations. Measured: 3.911 / 3.978 / 3.988e-8 m^3 at GA
    0.1 / 0.05 / 0.025 deg against 3.991e-8; leakage 1.4598e-9 at 0.025 deg against 1.4600e-9 (docs/exudyn.md)."""
    from pistones.analysis.backends.simulate import simulate

    p = liner()
    x = run_exudyn(p, nes=False, cycles=1, store="all", step=0.025)
    o = simulate(p.with_values({"run.cycles": 1}, source="test"), backend="ode", nes=False)
    assert x.success and o.success
    for k in ("liner_oil_volume", "liner_film_mean", "oil_side_leakage"):
        a, b = float(x.cycle_metrics[k][0]), float(o.cycle_metrics[k][0])
        print(f"{k}: Exudyn {a:.5g}, ODE {b:.5g}")
        assert a == pytest.approx(b, rel=3e-3)


def test_asperity_share_matches_the_direct_content_odes():
    """One flooded cycle of the dynamic elastic skirt at the default roughness, whose deformed film comes within
    0.38 um of the liner: Exudyn's ``asperity_share`` (the content kernel's loads along the recorded motion and
    contents, the rectangle rule on the 0.1-deg grid) against the direct ODE's (its default flooded stepper, BDF;
    trapezoid on its step ends). Measured: 0.0239777 against 0.0239875 (4e-4 relative), 0.0239872 at 0.05 deg (docs/exudyn.md)."""
    from helpers import asperity_share_pair

    a, b = asperity_share_pair(dyn().with_values({"run.cycles": 1}, source="test"), "1 flooded cycle of the content film")
    assert b > 1e-2
    assert a == pytest.approx(b, rel=2e-3)


# ---- the command line ------------------------------------------------------------------------------------

@pytest.mark.parametrize("supply", ["flooded", "liner-film"])
def test_cli_simulate_exudyn_dynamic_elastic_skirt(tmp_path, supply):
    """``pistones simulate --backend exudyn ... lube.elasticity=dynamic`` runs one cycle and writes the standard
    outputs; the film minima are the kernel's deformed-gap ``h_min`` (flooded: measured 0.381 / 1.277 um, the
    direct ODE's content run 0.381 / 1.266 um, docs/exudyn.md; with the 2-um liner film 0.383 / 0.604 um and the
    fill down to 0)."""
    import json

    import xarray as xr

    from pistones.analysis.cli.main import main

    out = tmp_path / "o"
    assert main(["simulate", "--backend", "exudyn", "--cycles", "1", "--no-plots", "--set", "contact.model=reynolds",
                 "--set", "lube.cavitation=mass-conserving", "--set", "lube.skirt=elastic",
                 "--set", "lube.elasticity=dynamic", "--set", f"lube.supply={supply}", "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["success"] and doc["backend"] == "exudyn"
    # lube.richardson is recorded as set (1, the default) but the content film runs the fine grids: said so
    assert doc["solver"]["film_richardson"] is False
    m = doc["metrics"]
    with xr.open_dataset(out / "timeseries.nc") as ts:
        h_ts, h_ats = float(ts["h_min_TS"].min()), float(ts["h_min_ATS"].min())
    assert m["min_film_ts"] == pytest.approx(h_ts, rel=1e-12) and m["min_film_ats"] == pytest.approx(h_ats, rel=1e-12)
    # the soft wall: far below the rigid film's 5.4 um, above zero (the deformed gap, not the rigid overlap)
    assert 0.2e-6 < m["min_film_ts"] < 1e-6 and 0.3e-6 < m["min_film_ats"] < 3e-6
    if supply == "flooded":
        assert 0.0 < m["min_fill_fraction"] < 1.0
    else:
        assert m["min_fill_fraction"] < 0.05        # starved: the liner's 2 um cannot fill the ends
        # the oil balances from the cycle boundaries' record (by construction: the bookkeeping), the liner figures
        assert m["oil_balance_rel_residual"] < 1e-12 and m["mass_balance_rel_residual"] < 1e-12
        assert 0.0 <= m["liner_film_min"] < m["liner_film_mean"] and m["liner_oil_volume"] > 0.0
        assert m["oil_side_leakage"] > 0.0
        end = doc["film"]["liner_film_end"]
        assert len(end["x"]) == len(end["TS"]) == len(end["ATS"]) > 100


def test_failed_run_reported_failed_without_numpy_warnings(tmp_path, capsys):
    """At 1e14 Pa/m the trapezoidal rule no longer holds the contents' fastest modes (docs/exudyn.md): Newton
    diverges within a few degrees. The run is reported failed (exit 1, summary success false) and the diverging
    state's inf/NaN arithmetic in the Jacobian hook prints no numpy RuntimeWarning (review2: it printed four lines).
    The message names the crank angle the solver reached (measured 2.60 deg at the default 0.1-deg step)."""
    import re

    import json
    import warnings

    from pistones.analysis.cli.main import main

    out = tmp_path / "o"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        rc = main(["simulate", "--backend", "exudyn", "--cycles", "1", "--no-plots", "--set", "contact.model=reynolds",
                   "--set", "lube.cavitation=mass-conserving", "--set", "lube.skirt=elastic",
                   "--set", "lube.elasticity=dynamic", "--set", "lube.skirt_stiffness=1e14", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "run failed" in err
    m = re.search(r"did not converge at ([0-9.]+) deg crank angle \(t = ([0-9.e+-]+) s\)", err)
    assert m, err
    deg, t = float(m.group(1)), float(m.group(2))
    assert 0.5 < deg < 10.0 and deg == pytest.approx(math.degrees(DYN.engine.omega * t), abs=0.01)
    assert not json.loads((out / "summary.json").read_text())["success"]
    assert not [x for x in w if issubclass(x.category, RuntimeWarning)], [str(x.message) for x in w]


def test_failed_run_draws_its_figures(tmp_path, capsys):
    """The same failed run with the figures on: exit 1 with its reason, and every figure drawn from what it stored (a
    record of 2.6 deg has no spectral bin below 2 kHz: spectra.png says so instead of raising IndexError, which
    used to end the command with 'simulate failed: IndexError' and no film figures), and no RuntimeWarning."""
    import warnings

    from pistones.analysis.cli.main import main

    out = tmp_path / "o"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        rc = main(["simulate", "--backend", "exudyn", "--cycles", "1", "--set", "contact.model=reynolds",
                   "--set", "lube.cavitation=mass-conserving", "--set", "lube.skirt=elastic",
                   "--set", "lube.elasticity=dynamic", "--set", "lube.skirt_stiffness=1e14", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "run failed" in err and "IndexError" not in err
    # nvh.png's band bars of a run with no levels (NaN) used to warn from matplotlib's transforms
    assert not [x for x in w if issubclass(x.category, RuntimeWarning)], [str(x.message) for x in w]
    for name in ("spectra.png", "eccentricities.png", "film_history.png", "film_maps.png", "film_fill.png"):
        assert (out / name).is_file(), name


def test_check_script_bad_input_one_line_exit_2(capsys):
    """scripts/exudyn_content_check.py (the docs' numbers): bad input is one line, exit 2, nothing run or written."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "scripts" / "exudyn_content_check.py"
    spec = importlib.util.spec_from_file_location("exudyn_content_check", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for argv, needle in ((["--bogus"], "--bogus"), (["--repeat", "0"], "--repeat"), (["--repeat", "x"], "'x'"),
                         (["--quick", "--write"], "--write")):
        assert mod.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and "\n" not in err, err

