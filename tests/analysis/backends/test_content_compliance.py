"""The compliance matrix in the direct ODE's wet run (``lube.elasticity = "dynamic"`` with ``lube.compliance_file``;
models/film/content_skirt.py, analysis/backends/ode/content_run.py; docs/lubrication.md s.11.3.6).

- a diagonal compliance file ``I / k`` gives the Winkler run's rates at a real mid-stroke state (the liner film) to
  rounding and its Jacobian (the content columns by differences instead of analytic) to the differences' error;
  its run over 0-20 deg ends where the Winkler run does, to the step control's tolerance;
- a coupled wall (:func:`.profile.spread_compliance`) on the compiled ROS34PW2 stepper converges to scipy's Radau
  under tightening (flooded), ends far from the Winkler wall of the same uniform-load stiffness, and keeps the
  film's oil equal to its inflow to rounding (the liner film).
"""
import numpy as np
import pytest

from pistones.models.equations import N_OUT_FILM, pack_params
from pistones.models.film import content_skirt as cs
from pistones.models.film.profile import spread_compliance
from pistones.models.film.skirt import FP_KMAT, FP_NC, FP_NY, N_OUT, pack_film_params
from pistones.analysis.backends.ode import integrator as ode
from pistones.analysis.backends.ode.content_run import integrate_dynamic, layout
from pistones.analysis.backends.ode.content_rosw import _g_ends
from pistones.analysis.backends.ode.wet import _x_top

from helpers import content_jacobian_at

from .test_content_rosw import _first_half_turn, _params


def _file(tmp_path, p, C, name):
    path = tmp_path / name
    np.savez(path, C=C, n_circ=p.lube.n_circ, n_axial=p.lube.n_axial)
    return str(path)


def _run(p, deg, method="ROS34PW2", rtol=1e-7, atol_scale=None):
    """0..``deg`` from the firing TDC; ``atol_scale`` scales the default absolute tolerances (mechanical and
    contents' 1e-13 m), None leaves the parameter set's."""
    tab, one, _ = _first_half_turn(p)
    m = np.ones(1, np.bool_)
    atol = {} if atol_scale is None else {"atol_mech": atol_scale * ode.atol_vector(p), "atol_content": atol_scale * 1e-13}
    r = integrate_dynamic(p, nes=True, schedule=one, eval_mask=m, keep_mask=m, table=tab, method=method, rtol=rtol,
                          t_stop=np.radians(deg) / p.engine.omega, **atol)
    assert r.status == 0, r.message
    return r


def _args(p, t, y, liner):
    """The arguments of :func:`dynamic_rhs` for ``p`` at time ``t`` (the ahead film of the skirt's position then)."""
    tab, one, _ = _first_half_turn(p)
    FP = pack_film_params(p, richardson=False)
    P = pack_params(p, True)
    g = _g_ends(FP, liner, _x_top(t, P, FP), np.zeros(4))
    work = cs.content_work(FP, stiffness=cs.compliance_stiffness(p) if FP[FP_KMAT] > 0 else None)
    return FP, (P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, float(one.seg_off[0]), FP, 1.0 / p.lube.skirt_stiffness,
                work, np.zeros(N_OUT), np.zeros(N_OUT_FILM), np.zeros(cs.N_EXTRA), g, True)


def test_diagonal_compliance_file_is_the_winkler_run(tmp_path):
    pw = _params("liner-film")
    pd = pw.with_values({"lube.compliance_file": _file(tmp_path, pw, np.eye(9 * 17) / pw.lube.skirt_stiffness,
                                                       "diag.npz")})
    t = np.radians(100.0) / pw.engine.omega
    r = _run(pw, 100.0, rtol=1e-5)
    y = r.y_end.copy()
    FPw, aw = _args(pw, t, y, r.liner)
    FPd, ad = _args(pd, t, y, r.liner)
    assert FPw[FP_KMAT] == 0 and FPd[FP_KMAT] == 85
    fw, Jw = content_jacobian_at(FPw, t, y, aw)
    fd, Jd = content_jacobian_at(FPd, t, y, ad)
    assert aw[-3][cs.CW_NFULL] > 0
    # the rates: the same algebra by another route (measured ~1e-16 of each block's scale)
    lay = layout(FPw, True)
    for sl in (slice(0, 6), lay["content"]):
        assert np.abs(fd[sl] - fw[sl]).max() <= 1e-12 * np.abs(fw[sl]).max()
    # the Jacobian: the matrix run's content columns by one-sided differences (step 1e-13 m) against the analytic
    # Winkler block, within the differences' error of each row block's largest entry
    cols = lay["content"]
    for rows in (slice(3, 6), cols):
        ref = np.abs(Jw[rows, cols]).max()
        assert ref > 0.0
        assert np.abs(Jd[rows, cols] - Jw[rows, cols]).max() <= 1e-5 * ref
    # the run: the same steps to the step control's tolerance (W-methods' answers depend on J at rtol's level)
    a = _run(pw, 20.0).y_end
    b = _run(pd, 20.0).y_end
    d = np.abs(b[:2] - a[:2]).max() / np.abs(a[:2]).max()
    print(f"diagonal file against the Winkler wall, 0-20 deg at rtol 1e-7: {d:.2e} of e")
    assert d <= 1e-6


def _coupled(tmp_path, supply):
    pw = _params(supply)
    path = _file(tmp_path, pw, spread_compliance(pw, 8.6e-3, 0.7), "spread.npz")
    return pw, pw.with_values({"lube.compliance_file": path})


def test_coupled_wall_converges_to_radau_and_is_not_the_winkler_wall(tmp_path):
    """Flooded (the liner film's exchange after each step makes a trajectory depend on its step sequence: there two
    integrators meet only under a step cap, test_content_rosw), 0..30 deg, 3-DOF: ROS34PW2 at rtol 1e-7 and 1e-9
    against scipy's Radau at 1e-10 (its Jacobian the same, the content columns differenced), the absolute tolerances
    scaled with rtol, as test_flooded_first_stroke_converges_to_radau does for the Winkler wall."""
    pw, pc = _coupled(tmp_path, "flooded")
    ref = _run(pc, 30.0, method="Radau", rtol=1e-10, atol_scale=1e-2).y_end
    d = [float(np.abs(_run(pc, 30.0, rtol=rt, atol_scale=rt / 1e-8).y_end[:2] - ref[:2]).max() / np.abs(ref[:2]).max())
         for rt in (1e-7, 1e-9)]
    dw = float(np.abs(_run(pw, 30.0, rtol=1e-9, atol_scale=0.1).y_end[:2] - ref[:2]).max() / np.abs(ref[:2]).max())
    print(f"coupled wall, flooded, 0-30 deg: ROS34PW2 at rtol 1e-7, 1e-9 off Radau by {d}; the Winkler wall by {dw:.3g}")
    assert d[1] < d[0] / 30.0, d
    assert d[1] < 1e-6, d
    assert dw > 1e3 * d[1]


def test_coupled_wall_keeps_the_oil_with_the_liner_film(tmp_path):
    """The liner film, 0..20 deg: the film's oil (both whole sides' node areas times the contents, an independent set
    of weights) minus the integrated edge inflow is its start's, to rounding (ROS34PW2 sets the inflow's increment to
    the contents' area-weighted one, so this checks the bookkeeping of the matrix run's state, not the film)."""
    _, pc = _coupled(tmp_path, "liner-film")
    ya = _run(pc, 20.0).y_end
    FP = pack_film_params(pc, richardson=False)
    lay = layout(FP, True)
    m_, ny = int(FP[FP_NC]) // 2, int(FP[FP_NY])
    from pistones.models.film import content as C
    from pistones.models.film.skirt import FP_HALF_ARC, FP_LS, FP_R
    dx = FP[FP_R] * 2.0 * FP[FP_HALF_ARC] / (2 * m_)
    area = 2.0 * np.tile(C.node_areas((m_ + 1, ny + 1), dx, FP[FP_LS] / ny, True), 2)
    y0 = np.zeros_like(ya)
    y0[lay["content"]] = cs.initial_content(FP, 1.0 / pc.lube.skirt_stiffness, work=cs.content_work(
        FP, stiffness=cs.compliance_stiffness(pc)))
    oil0, oil1 = area @ y0[lay["content"]], area @ ya[lay["content"]]
    assert abs((oil1 - oil0) - ya[lay["inflow"]]) <= 1e-12 * oil0


@pytest.mark.slow
def test_cli_simulate_with_a_compliance_file(tmp_path):
    """`pistones simulate --backend ode --nes` on the full slap model with a spread compliance file (one cycle, the
    film grid 8 x 8, rtol 1e-6 to stay small): exit 0, the file named in summary.json's parameters, the balances
    closed to rounding, the film figures written."""
    import json

    from pistones.analysis.cli.main import main

    grid = _params("liner-film").with_values({"lube.n_circ": 8, "lube.n_axial": 8})
    path = _file(tmp_path, grid, spread_compliance(grid, 8.6e-3, 0.7), "spread.npz")
    out = tmp_path / "o"
    sets = ["contact.model=reynolds", "lube.cavitation=mass-conserving", "lube.skirt=elastic",
            "lube.elasticity=dynamic", "lube.supply=liner-film", "solver.rtol=1e-6", "lube.n_circ=8", "lube.n_axial=8",
            f"lube.compliance_file={path}"]
    args = ["simulate", "--backend", "ode", "--nes", "--cycles", "1", "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["success"] and doc["params"]["lube"]["compliance_file"] == path
    m = doc["metrics"]
    assert m["mass_balance_rel_residual"] < 1e-12 and m["oil_balance_rel_residual"] < 1e-12
    assert 0.0 < m["min_film_thickness"] < doc["params"]["contact"]["clearance"]
    for f in ("timeseries.nc", "film_fill.png", "film_maps.png", "liner_film.png"):
        assert (out / f).stat().st_size > 0, f
