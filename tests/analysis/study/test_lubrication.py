"""The dry/wet comparison of ``pistones lubrication`` on synthetic sweep datasets (no model is run)."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.metrics.improvements import CRITERIA
from pistones.analysis.study.lubrication import compare_contact_models
from pistones.analysis.study.writers import comparison_csv, comparison_doc, comparison_markdown

GRID = {"epsilon": [12.5], "k_t": [40.0, 80.0], "c_t": [0.01]}


def _sweep(scale, *, power_scale=1.0, seed=0, failed=()):
    """A sweep dataset: baseline metrics ~ 1 with scatter; design = baseline x ``scale`` (per k_t)."""
    rng = np.random.default_rng(seed)
    n = 20
    shape = (1, 2, 1, n)
    data = {}
    for m in CRITERIA:
        base = 1.0 + 0.05 * rng.standard_normal(n)
        design = np.empty(shape)
        for j, s in enumerate(scale):
            design[0, j, 0] = s * base * (1.0 + 0.01 * rng.standard_normal(n))
        data[m] = (("epsilon", "k_t", "c_t", "cycle"), design)
        data[f"baseline_{m}"] = (("cycle",), base)
    pb = 120.0 + rng.standard_normal(n)
    data["baseline_power_loss_mean"] = (("cycle",), pb)
    pd = np.empty(shape)
    for j in range(2):
        pd[0, j, 0] = power_scale * pb * (1.0 + 0.005 * rng.standard_normal(n))
    data["power_loss_mean"] = (("epsilon", "k_t", "c_t", "cycle"), pd)
    status = np.ones((1, 2, 1), dtype=np.int8)
    for j in failed:
        status[0, j, 0] = 0
    data["status"] = (("epsilon", "k_t", "c_t"), status)
    return xr.Dataset(data, coords={**GRID, "cycle": np.arange(41, 41 + n)})


def test_same_sweep_dry_and_wet_agrees_everywhere():
    ds = _sweep([0.8, 1.2])
    comp = compare_contact_models(ds, ds)
    for r in comp.rows:
        for g in ("severity", "noi", "et", "power_loss_change"):
            assert r["dry"][g] == r["wet"][g]
    for g in ("severity", "noi", "et", "power_loss_change"):
        a = comp.summary["agreement"][g]
        assert a["same"] == a["n"] == 2 and a["dry_only"] == a["wet_only"] == 0


def test_a_design_that_helps_only_dry_is_counted_and_exact():
    # k_t 40: 20 % lower metrics dry, 10 % higher wet; the improvement is 100 (1 - mean ratio)
    dry, wet = _sweep([0.8, 1.0], seed=1), _sweep([1.1, 1.0], seed=2, power_scale=1.05)
    comp = compare_contact_models(dry, wet)
    r = comp.rows[0]
    assert r["k_t"] == 40.0
    assert r["dry"]["severity"]["mean"] == pytest.approx(20.0, abs=1.0)
    assert r["wet"]["severity"]["mean"] == pytest.approx(-10.0, abs=1.0)
    assert r["dry"]["severity"]["significance"] == 1 and r["wet"]["severity"]["significance"] == -1
    assert r["wet"]["power_loss_change"]["mean"] == pytest.approx(5.0, abs=0.5)
    assert r["wet"]["power_loss_change"]["significance"] == 1
    for g in ("severity", "noi", "et"):
        assert comp.summary["agreement"][g]["dry_only"] == 1
        assert comp.summary["dry"][g]["better"] == 1 and comp.summary["wet"][g]["worse"] == 1
    # a friction rise is worse, not better: both wet designs cost 5 % more, the dry ones nothing
    pl = comp.summary["wet"]["power_loss_change"]
    assert pl["rise"] == 2 and pl["fall"] == 0 and pl["worse"] == 2 and pl["better"] == 0
    assert comp.summary["dry"]["power_loss_change"]["better"] == 0
    assert comp.summary["agreement"]["power_loss_change"]["wet_only"] == 0
    assert "| friction power (better: lower) | 0 / 0 / 2 | 0 / 2 / 0 |" in comparison_markdown(comp)


def test_failed_runs_are_recorded_and_excluded():
    comp = compare_contact_models(_sweep([0.8, 0.9]), _sweep([0.8, 0.9], failed=(1,)))
    assert comp.rows[1]["wet"]["status"] == "failed"
    assert comp.summary["wet"]["failed"] == 1 and comp.summary["agreement"]["severity"]["n"] == 1
    md = comparison_markdown(comp)
    assert "Failed runs: dry 0, wet 1" in md and "| failed |" in md
    csv = comparison_csv(comp).splitlines()
    assert len(csv) == 3 and csv[0].startswith("epsilon,k_t,c_t,dry_status")
    assert comparison_doc(comp)["schema"] == "pistones.lubrication/1"


def test_different_grids_are_refused():
    a = _sweep([0.8, 0.9])
    b = a.assign_coords(k_t=[40.0, 90.0])
    with pytest.raises(ValueError, match="k_t"):
        compare_contact_models(a, b)


def test_zero_in_both_runs_is_no_change():
    """A wet skirt has no impacts: NoI 0 against 0 is 0 %, with no spread; 0 against 1 is infinitely worse."""
    from pistones.analysis.metrics.improvements import group_improvement
    from pistones.analysis.metrics.objectives import improvement

    assert improvement(0.0, 0.0) == 0.0 and improvement(0.0, 1.0) == -np.inf and improvement(2.0, 1.0) == 50.0
    base = np.column_stack([np.zeros(10), 1.0 + 0.1 * np.arange(10)])     # member 1 always zero, member 2 not
    design = base * np.array([0.0, 0.8])
    st = group_improvement(base, design)
    assert st.mean == pytest.approx(10.0)                                  # (0 % + 20 %) / 2
    assert st.low < st.mean < st.high
    st0 = group_improvement(np.zeros(10), np.zeros(10))
    assert st0.mean == 0.0 and st0.low == 0.0 and st0.high == 0.0
    assert np.isnan(group_improvement(np.zeros(10), np.ones(10)).mean)


def test_wet_rows_carry_the_thinnest_film():
    """The wet sweep's ``min_film_thickness`` (m, per cycle) becomes each row's minimum over the cycles."""
    dry = _sweep([0.8, 0.9])
    wet = _sweep([0.8, 0.9], seed=3)
    film = np.full((1, 2, 1, wet.sizes["cycle"]), 6e-6)
    film[0, 0, 0, 7] = 2.5e-6                       # one thin cycle at k_t 40
    film[0, 1, 0, :] = np.nan                       # no film values at k_t 80
    wet["min_film_thickness"] = (("epsilon", "k_t", "c_t", "cycle"), film)
    comp = compare_contact_models(dry, wet, settings={"sigma": 0.5e-6})
    assert comp.rows[0]["wet"]["min_film_thickness"] == 2.5e-6
    assert comp.rows[1]["wet"]["min_film_thickness"] is None
    assert all(r["dry"]["min_film_thickness"] is None for r in comp.rows)
    md = comparison_markdown(comp)
    assert "min film wet (um)" in md and "| 2.50 |" in md and "4 sigma = 2.00 um" in md
    import csv as _csv

    table = list(_csv.DictReader(comparison_csv(comp).splitlines()))
    assert [t["wet_min_film_thickness_m"] for t in table] == ["2.5e-06", ""]
    assert [t["full_status"] for t in table] == ["not run", "not run"]       # no full model asked for


def _row(mu, film, sev, et, fric, noi=0.0, status="ok"):
    st = lambda m: {"mean": m, "ci_low": m, "ci_high": m, "significance": 0}    # noqa: E731
    wet = {"status": status, "min_film_thickness": film, "severity": st(sev), "et": st(et),
           "power_loss_change": st(fric), "noi": None if noi is None else st(noi)}
    dry = {"status": "ok", "severity": st(0.0), "et": st(0.0), "power_loss_change": st(0.0), "noi": st(5.0)}
    return {"epsilon": 12.5, "k_t": 40.0, "c_t": 0.01, "max_multiplier": mu, "dry": dry, "wet": wet}


def test_findings_split_the_designs_by_pendulum_stability():
    """The findings state each group's film and cost ranges exactly, and where asperities touch."""
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 5.97e-6, 1.1, 0.3, -0.3), _row(0.8, 5.98e-6, 4.0, 1.3, 0.2),
                    _row(1.9, 5.88e-6, 9.6, -0.6, 0.1), _row(3.3, 1.6e-6, 54.8, 17.7, 29.9, noi=None),
                    _row(3.3, -1.24e-6, 9.0, -11.1, 782.5), _row(2.0, 1e-6, 1.0, 1.0, 1.0, status="failed")]}
    stable, unstable, noi = findings(doc)
    assert stable.startswith("**Parametrically stable designs, max abs(mu) <= 1 (2 of 5)**")
    assert "film is 5.97 to 5.98 um" in stable and "severity improves by +1.1 to +4.0 %" in stable
    assert "friction power changes by -0.3 to +0.2 %" in stable and "asperity" not in stable
    assert "(3 of 5)" in unstable                                # the failed wet run is left out
    assert "from 5.88 um down to a nominal overlap of 1.24 um" in unstable
    assert "2 reach asperity contact (film below 4 sigma = 2.16 um, 1 with a nominal overlap" in unstable
    assert "changes by +0.1 to +782.5 % (+29.9 to +782.5 % where asperities touch)" in unstable
    assert "Every asperity contact of the wet grid is at an unstable design" in unstable
    assert noi.startswith("**NoI says nothing wet**")


def test_findings_claim_nothing_the_rows_do_not_show():
    from pistones.analysis.study.writers import findings

    # a stable design touching the asperities: no claim that only unstable ones do;
    # a wet NoI change: the baseline has impacts, so no "NoI says nothing"
    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 1.0e-6, 1.0, 1.0, 50.0, noi=12.0), _row(3.0, 0.5e-6, 2.0, 2.0, 90.0)]}
    out = findings(doc)
    assert len(out) == 2 and "Every asperity contact" not in out[1]
    assert "1 reach asperity contact" in out[0]
    assert findings({"rows": []}) == []


def test_findings_print_a_range_once_when_its_ends_print_alike():
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 5.97e-6, 2.3, 1.0001, -0.001), _row(0.6, 5.97e-6, 2.4, 0.9999, -0.004)]}
    (stable, _noi) = findings(doc)
    assert "film is 5.97 um;" in stable and "ET by +1.0 %;" in stable
    assert "friction power changes by +0.0 %." in stable           # no "-0.0 to -0.0 %"


def test_findings_count_a_film_of_exactly_zero_as_asperity_contact():
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6}, "rows": [_row(3.0, 0.0, 2.0, 2.0, 90.0), _row(3.0, 5e-6, 1.0, 1.0, 1.0)]}
    (unstable, _noi) = findings(doc)
    assert "1 reach asperity contact" in unstable and "nominal overlap" not in unstable.split("asperity contact")[1]


# --------------------------------------------------------------------------- the three ways (issue 21 item 8)

def _imp(mean, lo, hi, periodic=False):
    return {"mean": mean, "ci_low": lo, "ci_high": hi, "significance": int(lo > 0) - int(hi < 0), "periodic": periodic}


@pytest.mark.parametrize("default, refined, agree, verdict", [
    (_imp(12.0, 6.0, 18.0), _imp(14.0, 8.0, 20.0), True, "better"),              # same class, 2 pp apart
    (_imp(12.0, 6.0, 18.0), _imp(20.0, 14.0, 26.0), False, None),                # same class, 8 pp apart
    (_imp(12.0, 6.0, 18.0), _imp(8.0, -2.0, 18.0), False, None),                 # better / no effect shown
    (_imp(-27.9, -123.6, 67.8), _imp(-7.1, -114.9, 100.6), False, None),        # the first look's severity
    (_imp(4.9, -2.6, 12.4), _imp(0.7, -6.7, 8.0), True, "no effect shown"),      # its ET: 4.2 pp apart
    (_imp(-10.0, -15.0, -5.0), _imp(-12.0, -18.0, -6.0), True, "worse"),
    (_imp(6.0, -1.0, 13.0, periodic=True), _imp(7.0, 7.0, 7.0), True, "better"),  # periodic: judged on its mean
    (_imp(6.0, -1.0, 13.0), _imp(7.0, 7.0, 7.0), False, None),                   # the same, not periodic
    (None, _imp(7.0, 7.0, 7.0), False, None),                                   # a grid without the value
])
def test_grid_agreement_rule(default, refined, agree, verdict):
    from pistones.analysis.study.lubrication import grid_agreement

    a = grid_agreement(default, refined, min_effect=5.0)
    assert a["agree"] is agree and a["tol"] == 5.0
    assert a["verdict"] == (verdict if agree else "not resolved on this grid")
    if default and refined:
        assert a["difference"] == pytest.approx(refined["mean"] - default["mean"])
    # the tolerance is the stated one: 8 pp apart passes at 10 pp
    assert grid_agreement(_imp(12.0, 6.0, 18.0), _imp(20.0, 14.0, 26.0), tol=10.0)["agree"] is True


def test_full_model_is_defined_in_one_place(monkeypatch):
    """FULL_MODEL is what runs; a pending key joins exactly when the parameter set accepts it."""
    from pistones.analysis.study import lubrication as lub
    from pistones.models import default_params
    from pistones.models.params import ParameterError

    p = default_params()
    fm = lub.full_model(p)
    assert {k: fm.overrides[k] for k in lub.FULL_MODEL} == lub.FULL_MODEL
    for k, v in lub.FULL_MODEL_PENDING.items():
        try:
            p.with_values({**lub.FULL_MODEL, k: v})
            accepted = True
        except ParameterError:
            accepted = False
        assert (fm.overrides.get(k) == v) is accepted and (k in fm.left_out) is (not accepted)
    assert (lub.RIGID_SKIRT_NOTE in fm.note) is (fm.overrides.get("lube.skirt", p.lube.skirt) != "elastic")
    # one line adds a part: accepted -> in the model, refused -> left out with the refusal
    monkeypatch.setattr(lub, "FULL_MODEL_PENDING", {"lube.liner_film": 3e-6, "lube.skirt_stiffness": -1.0})
    fm = lub.full_model(p)
    assert fm.overrides["lube.liner_film"] == 3e-6 and "lube.skirt_stiffness" not in fm.overrides
    assert "lube.skirt_stiffness" in fm.left_out["lube.skirt_stiffness"]
    # the refined grid doubles the film grid, nothing else
    a = lub.full_params(p, fm, cycles=4, eval_cycles=2, refined=False)
    b = lub.full_params(p, fm, cycles=4, eval_cycles=2, refined=True)
    assert (b.lube.n_circ, b.lube.n_axial) == (2 * a.lube.n_circ, 2 * a.lube.n_axial) == (2 * p.lube.n_circ,
                                                                                           2 * p.lube.n_axial)
    assert a.lube.cavitation == "mass-conserving" and a.lube.supply == "liner-film" and a.run.stat_cycles == 2
    diff = {k for k, v in a.flat().items() if b.flat()[k] != v}
    assert diff == {"lube.n_circ", "lube.n_axial"}


def _fake_record(scale, n=6, seed=0):
    """A run record: metrics ~ 1 with 20 % scatter, times ``scale``; the film's metrics beside."""
    from pistones.analysis.study.lubrication import FULL_EXTRA_METRICS, THREE_WAY_GROUPS

    rng = np.random.default_rng(seed)
    names = [m for mem in THREE_WAY_GROUPS.values() for m in mem] + ["power_loss_mean", "min_film_thickness"]
    metrics = {m: list(scale * (1.0 + 0.2 * rng.standard_normal(n))) for m in names}
    metrics["min_film_thickness"] = [2e-6 + 1e-7 * i for i in range(n)]
    for m in FULL_EXTRA_METRICS:
        metrics[m] = [0.1 * (i + 1) for i in range(n)]
    return {"status": "ok", "message": "", "cycles": list(range(7, 7 + n)), "metrics": metrics, "solve_s": 0.0,
            "stats": {}}


def test_run_full_model_plans_the_grids_and_applies_the_rule(tmp_path):
    """Stand-in runs (no model): every task is the full model, the refined grid runs the baseline and the
    first design, the others get 'not resolved'; a failed run is recorded, not raised."""
    from pistones.analysis.study import lubrication as lub
    from pistones.models import default_params

    seen = []

    def runner(task):
        seen.append(task)
        if task.design == (20.0, 60.0, 0.025) and task.params.lube.n_circ == 8:
            return {"status": "failed", "message": "ValueError: stand-in", "cycles": [], "metrics": {},
                    "solve_s": None, "stats": {}}
        return _fake_record(0.7 if task.nes else 1.0, seed=len(seen))

    p = default_params()
    designs = [(12.5, 80.0, 0.02), (5.0, 20.0, 0.015), (20.0, 60.0, 0.025)]
    full = lub.run_full_model(p, designs, tmp_path, cycles=8, eval_cycles=6, refine=1, workers=1, progress=False,
                              runner=runner)
    assert len(seen) == 2 + 4 and full["n_computed"] == 6
    for t in seen:
        for k, v in lub.full_model(p).overrides.items():
            assert t.params.get(k) == v
        assert t.params.run.cycles == 8 and t.params.run.stat_cycles == 6
        assert t.params.solver.rtol == p.solver.sweep_rtol           # the sweep's tolerance, like the flooded runs
    assert sorted((t.params.lube.n_circ, t.nes) for t in seen) == [(8, False), (8, True), (8, True), (8, True),
                                                                    (16, False), (16, True)]
    r0, r1, r2 = full["rows"]
    assert r0["refined"]["status"] == "ok" and set(r0["agreement"]) == set(lub.THREE_WAY_GROUPS)
    assert r0["default"]["improvements"]["severity"]["mean"] > 0
    assert r1["refined"] is None and r1["verdict"]["severity"].startswith("not resolved on this grid")
    assert r2["default"]["status"] == "failed" and "stand-in" in r2["default"]["reason"]
    assert r0["default"]["min_film_thickness"] == 2e-6 and r0["default"]["min_fill_fraction"] == pytest.approx(0.1)
    assert r0["default"]["periodic"] is False and lub.full_failed(full) == 1
    assert full["model"]["note"].endswith(lub.RIGID_SKIRT_NOTE) or "elastic" in full["model"]["overrides"].values()
    # a rerun computes nothing
    again = lub.run_full_model(p, designs, tmp_path, cycles=8, eval_cycles=6, refine=1, workers=1, progress=False,
                               runner=runner)
    assert again["n_computed"] == 0 and again["rows"][0]["default"] == r0["default"]


def test_pick_full_designs_prefers_stable_dry_severity():
    from pistones.analysis.study.lubrication import pick_full_designs

    def row(k, mu, sev, status="ok"):
        return {"epsilon": 12.5, "k_t": k, "c_t": 0.02, "max_multiplier": mu,
                "dry": {"status": status, "severity": {"mean": sev}}}
    rows = [row(20.0, 0.5, 3.0), row(60.0, 2.0, 30.0), row(100.0, 0.6, 9.0), row(140.0, 0.7, 50.0, "failed")]
    assert [r["k_t"] for r in pick_full_designs(rows, 2)] == [100.0, 20.0]
    assert [r["k_t"] for r in pick_full_designs([rows[1]], 1)] == [60.0]      # none stable: all ok designs
    assert pick_full_designs(rows, 0) == []


def _three_way_doc():
    """A lubrication.json with a full block: one design, the full model unresolved on severity."""
    st = lambda m, lo, hi: {"mean": m, "ci_low": lo, "ci_high": hi, "significance": int(lo > 0) - int(hi < 0)}  # noqa
    dry = {"status": "ok", "severity": st(12.0, 6.0, 18.0), "noi": st(20.0, 10.0, 30.0), "et": st(2.0, -1.0, 5.0),
           "a_liner_rms": st(-8.0, -12.0, -6.0), "power_loss_change": st(1.0, 0.0, 2.0), "min_film_thickness": None}
    wet = {"status": "ok", "severity": st(2.3, 2.3, 2.3), "noi": st(0.0, 0.0, 0.0), "et": st(1.0, 1.0, 1.0),
           "a_liner_rms": None, "power_loss_change": st(0.0, 0.0, 0.0), "min_film_thickness": 5.97e-6}
    row = {"epsilon": 12.5, "k_t": 80.0, "c_t": 0.02, "max_multiplier": 0.5, "dry": dry, "wet": wet}
    imp_d = {"severity": _imp(-27.9, -123.6, 67.8), "noi": _imp(0.0, 0.0, 0.0), "et": _imp(4.9, -2.6, 12.4),
             "a_liner_rms": _imp(1.0, -3.0, 5.0)}
    imp_r = {"severity": _imp(-7.1, -114.9, 100.6), "noi": _imp(0.0, 0.0, 0.0), "et": _imp(0.7, -6.7, 8.0),
             "a_liner_rms": _imp(9.0, -3.0, 21.0)}
    from pistones.analysis.study.lubrication import grid_agreement

    agree = {g: grid_agreement(imp_d[g], imp_r[g]) for g in imp_d}
    run = lambda imp, h: {"status": "ok", "periodic": False, "min_film_thickness": h, "min_fill_fraction": 0.05,  # noqa
                          "liner_film_mean_end": 5.5e-6, "mass_balance_rel_residual": 1e-6, "improvements": imp}
    full = {"model": {"overrides": {}, "left_out": {}, "note": "mass-conserving; rigid skirt; the elastic skirt is "
                                                                 "not coupled in this build"},
            "settings": {"cycles": 12, "eval_cycles": 6, "refine": 1, "grids": {"default": [8, 16], "refined": [16, 32]},
                         "rule": "the rule", "min_effect": 5.0, "confidence": 0.95, "picked_by": "best dry"},
            "baseline": {"default": run({}, 1.8e-6), "refined": run({}, 1.7e-6)},
            "rows": [{"epsilon": 12.5, "k_t": 80.0, "c_t": 0.02, "default": run(imp_d, 1.85e-6),
                      "refined": run(imp_r, 1.70e-6), "agreement": agree,
                      "verdict": {g: a["verdict"] for g, a in agree.items()}}]}
    return {"settings": {"sigma": 0.5e-6}, "rows": [row], "full": full}


def test_three_way_verdicts_name_physics_and_designs():
    from pistones.analysis.study.writers import three_way_markdown, three_way_verdicts

    v = three_way_verdicts(_three_way_doc())
    assert v["dry"].startswith("**Dry Hertz corners** (1 parametrically stable design of the grid")
    assert "severity improves at 1 and worsens at 0 of 1" in v["dry"] and "liner RMS improves at 0 and worsens at 1" \
        in v["dry"] and "at 12.5 % / 80 / 0.02: severity better, NoI better, ET no effect shown, liner RMS worse" in v["dry"]
    assert v["wet"].startswith("**Flooded rigid film (Swift-Stieber)**") and "severity no effect shown" in v["wet"]
    assert v["full"].startswith("**Full slap model** (mass-conserving; rigid skirt; the elastic skirt is not coupled")
    assert "film grids 8 x 16 and 16 x 32" in v["full"] and "12 cycles, last 6 evaluated" in v["full"]
    assert ("12.5 % / 80 / 0.02: severity not resolved on this grid, NoI no effect shown, ET no effect shown, "
            "liner RMS not resolved on this grid") in v["full"]
    # 1.85 um is below 4 sigma = 2 um (sigma 0.5 um): the sentence says the answer rests on the asperity contact too
    assert ("thinnest film 1.85 um, below 4 sigma = 2.00 um: in asperity contact, fill down to 0.05, evaluated cycles "
            "not periodic") in v["full"]
    assert v["full"].endswith("this answer rests on the Greenwood-Tripp asperity contact (`friction.sigma`, an "
                              "estimate, and the paper's roughness group and slope ratio) as much as on the film.")
    md = three_way_markdown(_three_way_doc())
    assert "| 12.5 % / 80 / 0.02 | severity | **+12.0 [+6.0, +18.0]** | **+2.3 [+2.3, +2.3]** | -27.9 [-123.6, +67.8] | " \
           "-7.1 [-114.9, +100.6] | not resolved on this grid (difference +20.8 pp) |" in md
    assert "| baseline (2-DOF) | 16 x 32 | ok | no | 1.70 um | 0.050 | - | 5.50 um | 1.0e-06 |" in md
    doc = _three_way_doc()
    doc["full"]["rows"][0]["default"]["asperity_share_max"] = 0.123
    doc["full"]["baseline"]["refined"]["asperity_share_max"] = 3.2e-7
    assert "in asperity contact, the asperities carrying up to 12.3 % of the normal load over a cycle, fill down" \
        in three_way_verdicts(doc)["full"]
    assert "| baseline (2-DOF) | 16 x 32 | ok | no | 1.70 um | 0.050 | 3.2e-05 % | 5.50 um | 1.0e-06 |" \
        in three_way_markdown(doc)
    doc["settings"]["sigma"] = 0.4e-6          # 4 sigma = 1.6 um, below the thinnest film: no asperity contact
    assert "asperity" not in three_way_verdicts(doc)["full"]
    assert three_way_markdown({"rows": []}) == ""
    # a wet sweep that a --set moved off the flooded Swift-Stieber film is named for what it ran
    doc = _three_way_doc()
    doc["settings"]["wet_film"] = {"cavitation": "mass-conserving", "supply": "flooded"}
    assert three_way_verdicts(doc)["wet"].startswith("**Rigid film (lube.cavitation = mass-conserving, "
                                                     "lube.supply = flooded)**")
    doc["settings"]["wet_film"] = {"cavitation": "swift-stieber", "supply": "flooded"}
    assert three_way_verdicts(doc)["wet"].startswith("**Flooded rigid film (Swift-Stieber)**")


def test_report_lubrication_section_shows_the_three_ways():
    from pistones.analysis.report.document import render_markdown
    from pistones.analysis.report.reproduce import _lubrication_text

    text = _lubrication_text(_three_way_doc())
    assert "**The NES question three ways: dry Hertz, flooded rigid film, full slap model.**" in text
    for lead in ("**Dry Hertz corners**", "**Flooded rigid film (Swift-Stieber)**", "**Full slap model**"):
        assert text.count(lead) == 1
    html = render_markdown(text)
    assert html.count("<table") == 2 and "not resolved on this grid" in html
    doc = _three_way_doc()
    del doc["full"]
    assert "three ways" not in _lubrication_text(doc)                 # a file without the full model


def test_three_ways_figure_draws_every_way():
    import matplotlib

    matplotlib.use("Agg")
    from pistones.analysis.plots.lubrication import three_ways_figure

    fig = three_ways_figure(_three_way_doc())
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["dry Hertz", "flooded film", "full 8 x 16", "full 16 x 32"]
    assert len(ax.containers) == 4                                   # one errorbar per way for the one design
