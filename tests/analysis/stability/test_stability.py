"""Floquet stability of the linearised pendulum (docs/stability.md) and ``pistones stability``.

References: an independent integration of the fundamental matrix with scipy's RK45 (written
here, with its own pin acceleration), Liouville's determinant, closed-form multipliers of the
constant-coefficient pendulum, and the defining property of the critical damping.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pistones.analysis.stability import stability_study, table_csv
from pistones.models.critical_damping import critical_damping
from pistones.models.floquet import max_multiplier, monodromy
from pistones.models import default_params

P = default_params()


# --------------------------------------------------------------------------- independent reference

def _pin_acc(t, omega, r, l):
    """x_pin'' (m/s^2) of x = r cos(theta) + sqrt(l^2 - r^2 sin^2(theta)), differentiated by hand
    in double-angle form (independent of models/kinematics.py)."""
    th = omega * t
    w = math.sqrt(l * l - r * r * math.sin(th) ** 2)
    d2 = -r * math.cos(th) - r * r * math.cos(2 * th) / w - (0.5 * r * r * math.sin(2 * th)) ** 2 / w ** 3
    return omega * omega * d2


def reference_monodromy(epsilon, c_t, rpm, params, *, g_only=False):
    """Fundamental matrix over T = 60/rpm of m_t L^2 gamma'' + c_t gamma' + m_t L G(t) gamma = 0, RK45."""
    m_t = params.with_values({"nes.mass_ratio": epsilon}).m_t
    L = params.nes.length
    r, l, g = 0.5 * params.engine.stroke, params.engine.conrod, params.engine.gravity
    omega = rpm * 2 * math.pi / 60
    T = 60.0 / rpm

    def rhs(t, y):
        G = g if g_only else g + _pin_acc(t, omega, r, l)
        out = np.empty(4)
        for k in (0, 2):                                    # two columns (gamma, gamma_dot)
            out[k] = y[k + 1]
            out[k + 1] = -(c_t * y[k + 1] + m_t * L * G * y[k]) / (m_t * L * L)
        return out

    sol = solve_ivp(rhs, (0.0, T), [1.0, 0.0, 0.0, 1.0], method="RK45", rtol=1e-12,
                    atol=[1e-14, 1e-14 * omega, 1e-14 / omega, 1e-14])
    assert sol.success
    return np.array([[sol.y[0, -1], sol.y[2, -1]], [sol.y[1, -1], sol.y[3, -1]]]), m_t, T


CASES = [(12.5, 0.02, 3000.0), (12.5, 0.02, 4000.0), (12.5, 0.02, 4500.0), (5.0, 0.0, 1500.0),
         (20.0, 0.005, 6000.0), (7.5, 0.04, 2000.0)]


@pytest.mark.parametrize("epsilon, c_t, rpm", CASES)
def test_multipliers_match_independent_integration(epsilon, c_t, rpm):
    ref, _, _ = reference_monodromy(epsilon, c_t, rpm, P)
    res = monodromy(epsilon, c_t, rpm, P)
    mu_ref = np.max(np.abs(np.linalg.eigvals(ref)))
    assert res.max_multiplier == pytest.approx(mu_ref, rel=1e-6)
    # the whole matrix (time units: gamma in rad, gamma_dot in rad/s), row by row
    for i in range(2):
        assert np.allclose(res.monodromy[i], ref[i], rtol=0, atol=1e-6 * np.abs(ref[i]).max())
    assert max_multiplier(epsilon, c_t, rpm, P) == res.max_multiplier


def test_multipliers_match_on_a_stable_undamped_configuration():
    """A longer pendulum (q = 2 r / L_t = 0.31) is stable undamped: complex multipliers, |mu| = 1."""
    p = P.with_values({"nes.length": 0.2}, bounds=False)   # beyond the bore on purpose: complex multipliers
    ref, _, _ = reference_monodromy(10.0, 0.0, 3000.0, p)
    res = monodromy(10.0, 0.0, 3000.0, p)
    mu_ref = np.linalg.eigvals(ref)
    assert abs(mu_ref[0].imag) > 0.1                    # genuinely complex (not on the real axis)
    assert np.sort_complex(res.multipliers) == pytest.approx(np.sort_complex(mu_ref), abs=1e-6)
    assert res.max_multiplier == pytest.approx(1.0, abs=1e-10)
    assert critical_damping(10.0, 3000.0, p) == 0.0     # already stable: no damping needed


@pytest.mark.parametrize("epsilon, c_t, rpm", CASES)
def test_liouville_determinant(epsilon, c_t, rpm):
    """det M = exp(-c_t T / (m_t L_t^2)) exactly (trace of the system matrix is -c_t/(m_t L_t^2))."""
    m_t, T = P.with_values({"nes.mass_ratio": epsilon}).m_t, 60.0 / rpm
    res = monodromy(epsilon, c_t, rpm, P)
    exact = math.exp(-c_t * T / (m_t * P.nes.length ** 2))
    assert res.det_exact == pytest.approx(exact, rel=1e-13)
    assert np.linalg.det(res.monodromy) == pytest.approx(exact, rel=1e-8, abs=1e-12)
    assert res.det_error < 1e-9


def test_constant_field_undamped_is_a_plain_pendulum():
    """G = g only (crank radius 1e-12 m: x_pin'' ~ 1e-7 m/s^2): multipliers exp(+-i w T), w = sqrt(g/L_t)."""
    p = P.with_values({"engine.stroke": 2e-12}, bounds=False)   # crank stopped in effect: G = g exactly
    rpm = 3000.0
    T = 60.0 / rpm
    w = math.sqrt(p.engine.gravity / p.nes.length)
    res = monodromy(12.5, 0.0, rpm, p)
    mu = res.multipliers
    assert np.abs(mu) == pytest.approx([1.0, 1.0], abs=1e-12)
    assert sorted(np.angle(mu)) == pytest.approx([-w * T, w * T], rel=1e-7)
    # and the independent integration agrees on the same system
    ref, _, _ = reference_monodromy(12.5, 0.0, rpm, p, g_only=True)
    assert res.monodromy == pytest.approx(ref, rel=1e-7, abs=1e-9)


def test_constant_field_damped_closed_form():
    """G = g, c_t > 0: mu = exp(lambda T), lambda = -d/2 +- i sqrt(g/L_t - d^2/4), d = c_t/(m_t L_t^2)."""
    p = P.with_values({"engine.stroke": 2e-12}, bounds=False)   # crank stopped in effect: G = g exactly
    eps, c_t, rpm = 10.0, 0.002, 3000.0
    m_t = p.with_values({"nes.mass_ratio": eps}).m_t
    d = c_t / (m_t * p.nes.length ** 2)
    lam = complex(-d / 2, math.sqrt(p.engine.gravity / p.nes.length - d * d / 4))
    T = 60.0 / rpm
    exact = np.exp(np.array([lam, lam.conjugate()]) * T)
    res = monodromy(eps, c_t, rpm, p)
    assert np.sort_complex(res.multipliers) == pytest.approx(np.sort_complex(exact), rel=1e-7)
    assert res.max_multiplier == pytest.approx(math.exp(-d * T / 2), rel=1e-9)


def test_converged_under_refinement():
    """A tighter tolerance (more RK4 steps) moves max|mu| by far less than 1e-6 relative."""
    a = monodromy(12.5, 0.02, 4500.0, P)
    b = monodromy(12.5, 0.02, 4500.0, P, rtol=1e-14, steps=16384)
    assert b.steps > a.steps
    assert a.max_multiplier == pytest.approx(b.max_multiplier, rel=1e-9)
    assert a.error_estimate < 1e-9


# --------------------------------------------------------------------------- critical damping

@pytest.mark.parametrize("epsilon, rpm", [(5.0, 3000.0), (12.5, 3000.0), (20.0, 4500.0), (7.5, 1500.0)])
def test_critical_damping_is_the_boundary(epsilon, rpm):
    c = critical_damping(epsilon, rpm, P)
    assert c > 0
    assert max_multiplier(epsilon, c, rpm, P) == pytest.approx(1.0, abs=1e-8)
    # unstable just below, stable just above, and monotone on either side
    below = [max_multiplier(epsilon, c * f, rpm, P) for f in (0.5, 0.9, 0.99, 0.999)]
    above = [max_multiplier(epsilon, c * f, rpm, P) for f in (1.001, 1.01, 1.1)]
    assert all(m > 1 for m in below) and all(m < 1 for m in above)
    assert np.all(np.diff(below + above) < 0)
    # every smaller damping on a fine scan is unstable (c is the smallest stable one)
    assert all(max_multiplier(epsilon, x, rpm, P) > 1 for x in np.linspace(0, c, 41)[:-1])


def test_critical_damping_scales_with_mass_ratio():
    """The multipliers depend on c_t/m_t only, so c_t,crit / epsilon is one number per speed."""
    slopes = [critical_damping(e, 3000.0, P) / e for e in (5.0, 10.0, 20.0)]
    assert slopes == pytest.approx([slopes[0]] * 3, rel=1e-9)


def test_reported_speeds_bracket_the_instability():
    """Stored reference (docs/model.md, measured in the full model): 12.5 %, c_t 0.02 is stable at
    4000 rpm (max|mu| 0.83) and unstable at 4500 rpm (1.06); two-digit agreement."""
    assert max_multiplier(12.5, 0.02, 4000.0, P) == pytest.approx(0.83, abs=0.01)
    assert max_multiplier(12.5, 0.02, 4500.0, P) == pytest.approx(1.06, abs=0.01)


def test_bad_values_are_refused():
    for args in ((0.0, 0.01, 3000.0), (10.0, -0.01, 3000.0), (10.0, 0.01, 0.0), (10.0, math.nan, 3000.0)):
        with pytest.raises(ValueError):
            max_multiplier(*args, P)


# --------------------------------------------------------------------------- study tables

def test_study_tables():
    st = stability_study((10.0, 5.0), (0.0, 0.02), (4500.0, 3000.0), P)
    assert st.epsilon == (5.0, 10.0) and st.rpm == (3000.0, 4500.0)
    assert len(st.stability["epsilon"]) == 8 and len(st.critical["epsilon"]) == 4
    for e, c, n, mu, s in zip(*(st.stability[k] for k in ("epsilon", "c_t", "rpm", "max_multiplier", "stable"))):
        assert mu == pytest.approx(max_multiplier(e, c, n, P), rel=1e-12)
        assert s == int(mu <= 1 + 1e-9)
    text = table_csv(st.stability, ("epsilon", "c_t", "rpm", "max_multiplier", "stable"))
    assert text.splitlines()[0] == "epsilon,c_t,rpm,max_multiplier,stable" and len(text.splitlines()) == 9


# --------------------------------------------------------------------------- CLI

def _cli(argv):
    from pistones.analysis.cli.main import main

    return main(["stability", *argv])


def test_cli_tiny_grid_writes_contract_files(tmp_path, capsys):
    out = tmp_path / "stab"
    rc = _cli(["--mass-ratios", "10,12.5", "--ct", "0:0.02:0.01", "--rpm", "3000,4500", "--out", str(out)])
    assert rc == 0
    lines = (out / "stability.csv").read_text().splitlines()
    assert lines[0] == "epsilon,c_t,rpm,max_multiplier,stable" and len(lines) == 1 + 2 * 3 * 2
    rows = [dict(zip(lines[0].split(","), ln.split(","))) for ln in lines[1:]]
    r = next(x for x in rows if (x["epsilon"], x["c_t"], x["rpm"]) == ("12.5", "0.02", "4500"))
    assert float(r["max_multiplier"]) == pytest.approx(max_multiplier(12.5, 0.02, 4500.0, P), rel=1e-9)
    assert r["stable"] == "0"
    crit = (out / "critical_damping.csv").read_text().splitlines()
    assert crit[0] == "epsilon,rpm,c_t_critical" and len(crit) == 1 + 2 * 2
    doc = json.loads((out / "stability.json").read_text())
    assert doc["design"]["epsilon"] == 12.5 and doc["design"]["rpm"] == 3000.0
    assert doc["critical_damping"]["slope"] == pytest.approx(critical_damping(10.0, 3000.0, P) / 10.0, rel=1e-9)
    assert (out / "stability.png").stat().st_size > 0
    assert "c_t,crit =" in capsys.readouterr().out


@pytest.mark.parametrize("argv, fragment", [
    (["--ct", "0.04:0:0.005"], "STOP must not be below START"),
    (["--rpm", "abc"], "--rpm 'abc'"),
    (["--rpm", "-100"], "--rpm -100"),
    (["--mass-ratios", "0,5"], "--mass-ratios 0"),
    (["--set", "nes.length=-1"], "nes.length"),
    (["--results", "/nonexistent/sweep"], "selection.json"),
])
def test_cli_bad_input_exit_2_nothing_written(tmp_path, capsys, argv, fragment):
    out = tmp_path / "never"
    assert _cli([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("pistones: error:") and fragment in err
    assert not out.exists()


def _fake_runner(task):
    """Cheap stand-in for a simulation (metrics as functions of the design; like tests/analysis/study/test_sweep.py,
    but with designs that improve so that the selection finds optima)."""
    n, cyc = task.params.run.stat_cycles, task.params.run.cycles
    e, k, c = task.design if task.design is not None else (0.0, 0.0, 0.0)
    metrics = {m: [float(100 + j - e / 10 - k / 10 + 100 * c + 0.1 * i) for i in range(n)]
               for j, m in enumerate(("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top",
                                      "noi_bottom", "et_ts", "et_ats"))}
    return {"status": "ok", "message": "success", "cycles": list(range(cyc - n + 1, cyc + 1)), "metrics": metrics,
            "solve_s": 0.001, "stats": {}}


def test_cli_with_results_marks_ours_and_draws_the_boundary(tmp_path, capsys, monkeypatch):
    import pistones.analysis.plots.study as study_plots
    from pistones.analysis.cli.main import main
    from pistones.analysis.metrics.improvements import SEVERITY
    from pistones.analysis.study.grid import Grid
    from pistones.analysis.study.sweep import SweepSpec, run_sweep

    p = P.with_values({"run.cycles": 3, "run.stat_cycles": 2})
    sweep = tmp_path / "sweep"
    run_sweep(SweepSpec(p, Grid((7.5, 12.5), (10.0, 20.0), (0.0, 0.01, 0.02))), sweep, workers=1, progress=False,
              runner=_fake_runner)
    assert main(["select", "--results", str(sweep), "--no-plots"]) == 0
    sel = json.loads((sweep / "selection.json").read_text())
    # one contour map is enough here (rendering is the slow part)
    monkeypatch.setattr(study_plots, "CONTOUR_FIGURES", (("fig06_severity_eps12.5", SEVERITY, 12.5),))
    out = tmp_path / "stab"
    assert _cli(["--mass-ratios", "7.5,12.5", "--ct", "0:0.02:0.01", "--rpm", "4000", "--results", str(sweep),
                 "--out", str(out)]) == 0
    doc = json.loads((out / "stability.json").read_text())
    ours = [o for o in doc["optima"] if o["label"].startswith("ours")]
    want = {(r["epsilon"], r["optimum"]["c_t"]) for r in sel["mass_ratios"] if not r["optimum"]["na"]}
    assert want and want <= {(o["epsilon"], o["c_t"]) for o in ours}
    for o in ours:
        assert o["rpm"] == 3000.0
        assert o["max_multiplier"] == pytest.approx(max_multiplier(o["epsilon"], o["c_t"], 3000.0, P), rel=1e-12)
    assert 3000.0 in doc["grid"]["rpm"]                  # the sweep's speed is added for the boundary
    assert (out / "figures" / "fig06_severity_eps12.5_stability.png").stat().st_size > 0


def test_boundary_on_a_contour_map_and_on_an_epsilon_ct_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pistones.analysis.plots.stability import draw_stability_boundary, unstable_predicate

    st = stability_study((5.0, 10.0, 20.0), (0.0,), (3000.0,), P)
    fig, ax = plt.subplots()
    ax.set_xlim(0, 0.04)
    cc = draw_stability_boundary(ax, st.critical, 3000.0, epsilon=12.5, c_t_axis="x")
    # c_t,crit is proportional to epsilon, so the interpolated value at 12.5 % is the root there
    assert cc == pytest.approx(critical_damping(12.5, 3000.0, P), rel=1e-9)
    assert list(ax.lines[-1].get_xdata()) == [cc, cc]
    curve = draw_stability_boundary(ax, st.critical, 3000.0)
    assert curve == pytest.approx(st.critical["c_t_critical"])
    assert np.isnan(draw_stability_boundary(ax, st.critical, 3000.0, epsilon=30.0))   # outside the table
    plt.close(fig)
    unstable = unstable_predicate(st.critical, 3000.0)
    assert unstable(12.5, 0.5 * cc) and not unstable(12.5, 1.5 * cc) and not unstable(40.0, 0.0)


def test_pareto_plot_crosses_out_unstable_designs():
    """optimise_plots.front_figure(unstable=...) marks exactly the designs below c_t,crit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from types import SimpleNamespace

    from pistones.analysis.study.evaluation import IMPACT
    from pistones.analysis.plots.optimise import front_figure
    from pistones.analysis.plots.stability import unstable_predicate

    st = stability_study((5.0, 20.0), (0.0,), (3000.0,), P)
    designs = [(12.5, 0.005), (12.5, 0.02), (7.5, 0.001), (20.0, 0.03)]   # c_t,crit 0.0138, 0.0083, 0.0221
    evals = [SimpleNamespace(ok=True, values={"epsilon": e, "k_t": 50.0, "c_t": c, "length": 0.05},
                             objectives={"power_loss": (float(i), 0, 0), **{o: (10.0 - i, 0, 0) for o in IMPACT}})
             for i, (e, c) in enumerate(designs)]
    result = SimpleNamespace(evaluations=evals, front_evaluations=lambda: [], references=(),
                             settings={"rpm": 3000.0, "eval_cycles": 2})
    fig = front_figure(result, IMPACT[0], unstable=unstable_predicate(st.critical, 3000.0))
    ax = fig.axes[0]
    label = next(c for c in ax.collections if c.get_label().startswith("parametrically unstable"))
    assert label.get_label() == "parametrically unstable (2)"
    assert sorted(label.get_offsets()[:, 0].tolist()) == [0.0, 2.0]      # designs 0 and 2
    plt.close(fig)


def test_table_script_rewrites_the_doc_section(tmp_path):
    """scripts/stability_table.py fills the marked section of a doc from a run's files."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "scripts" / "stability_table.py"
    spec = importlib.util.spec_from_file_location("stability_table", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    run = tmp_path / "run"
    assert _cli(["--mass-ratios", "5,10", "--ct", "0:0.02:0.01", "--rpm", "3000,4500", "--no-plots", "--out",
                 str(run)]) == 0
    doc = tmp_path / "doc.md"
    doc.write_text(f"# head\n\n{mod.START}\nold\n{mod.END}\n\ntail\n")
    assert mod.main([str(run), "--doc", str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith("# head") and text.endswith("tail\n") and "old" not in text
    c5 = critical_damping(5.0, 4500.0, P)
    assert "| 5 | " in text and f"{c5:.5f}" in text and "--rpm 3000,4500" in text
    assert mod.main([str(run), "--doc", str(doc), "--check"]) == 0
