"""``pistones alternatives`` (issue 22 item 2): rows, the baseline against a plain simulate, failures, verdict rules."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from pistones.analysis.cli.main import main
from pistones.models import default_params
from pistones.analysis.study import alternatives as alt
from pistones.analysis.cli.alternatives import pick_design


def _csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_one_row_per_alternative_and_contact_and_the_baseline_is_a_plain_simulate(tmp_path):
    out = tmp_path / "alt"
    rc = main(["alternatives", "--only", "pin_offset_p0.5mm,skirt_profile", "--cycles", "3", "--wet-cycles", "3",
               "--wet-eval-cycles", "2", "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 0
    rows = _csv(out / "alternatives.csv")
    assert [(r["alternative"], r["contact"]) for r in rows] == [
        (a, c) for c in ("dry", "wet") for a in ("baseline", "pin_offset_p0.5mm", "skirt_profile")]
    by = {(r["alternative"], r["contact"]): r for r in rows}
    # the dry model has no skirt surface: the profile row is n/a with its reason, not run
    assert by["skirt_profile", "dry"]["status"] == "n/a" and "no skirt surface" in by["skirt_profile", "dry"]["reason"]
    assert by["skirt_profile", "wet"]["status"] == "ok" and by["pin_offset_p0.5mm", "wet"]["status"] == "ok"
    assert by["pin_offset_p0.5mm", "dry"]["changed"] == "piston.pin_offset = 0.0005"
    # band levels and intervals are there; the wet response is periodic: its improvements are deterministic
    assert float(by["baseline", "wet"]["band_1000hz_db"]) > 0 and by["baseline", "wet"]["severity_improvement"] == ""
    assert by["pin_offset_p0.5mm", "wet"]["severity_deterministic"] == "true"
    assert by["pin_offset_p0.5mm", "dry"]["severity_ci_low"] != ""
    assert (out / "alternatives.png").stat().st_size > 10_000
    doc = json.loads((out / "alternatives.json").read_text())
    assert doc["design"]["source"].startswith("the parameter set's nes.* values") and doc["design"]["stable"]

    # the independent check: `pistones simulate` of each baseline, the same cycles evaluated
    for contact, extra in (("dry", []), ("wet", ["--set", "contact.model=reynolds"])):
        sim = tmp_path / f"sim_{contact}"
        assert main(["simulate", "--backend", "ode", "--cycles", "3", *extra, "--set", "run.stat_cycles=2", "--out", str(sim)]) == 0
        st = json.loads((sim / "summary.json").read_text())["metrics_stats"]
        r = by["baseline", contact]
        for m in ("et_acc_max", "eb_acc_min", "noi_top", "et_ts", "power_loss_mean", "max_penetration"):
            if m not in st:
                continue
            for k in ("mean", "ci_low", "ci_high"):
                want = st[m][k]
                got = r[f"{m}_{k}"]
                if want is None:
                    assert got == ""
                else:
                    # the same trajectory: the integration is the same, bit for bit
                    assert float(got) == pytest.approx(want, rel=1e-12, abs=1e-300), (contact, m, k)
        # the liner: simulate integrates its modes from cycle 1, the alternatives from the cycle before the
        # first evaluated one (store="warm"); the ringing left out decays as exp(-zeta w T) ~ 1e-10 over a cycle
        assert float(r["a_liner_rms_mean"]) == pytest.approx(st["a_liner_rms"]["mean"], rel=1e-4)


def test_failed_and_refused_alternatives_are_recorded_and_the_rest_runs(tmp_path):
    """A pin offset with pivot friction is refused by the model (skipped, with the refusal); a run that fails is
    recorded as failed with its reason; the baseline still runs and the study goes on."""
    p = default_params().with_values({"run.cycles": 3, "run.stat_cycles": 2, "nes.pivot_friction": 0.05})
    alts = [a for a in alt.default_alternatives(p) if a.name in ("baseline", "pin_offset_p0.5mm", "clearance_p5um")]

    def runner(task):
        if task.params.contact.clearance > 20e-6:
            return {"status": "failed", "message": "RuntimeError: injected failure", "cycles": [], "metrics": {},
                    "solve_s": None, "stats": {}}
        return alt.record_runner(task)

    res = alt.run_alternatives(p, pick_design(p), tmp_path / "a", wet_cycles=3, wet_eval_cycles=2,
                               alternatives=alts, contacts=("dry",), workers=1, progress=False, runner=runner)
    by = {r["alternative"]: r for r in res.rows}
    assert by["baseline"]["status"] == "ok"
    assert by["pin_offset_p0.5mm"]["status"] == "skipped"
    assert "piston.pin_offset" in by["pin_offset_p0.5mm"]["reason"] and "pivot_friction" in by["pin_offset_p0.5mm"]["reason"]
    assert by["clearance_p5um"]["status"] == "failed" and "injected failure" in by["clearance_p5um"]["reason"]
    text = alt.alternatives_csv(res)
    assert text.count("\n") == 4 and "injected failure" in text
    assert any("injected failure" in s for s in res.verdicts["dry"]["not_run"])


def _st(m, lo, hi, periodic=False):
    return {"mean": m, "ci_low": lo, "ci_high": hi, "significance": 1 if lo > 0 else (-1 if hi < 0 else 0),
            "periodic": periodic}


def _row(name, sev, *, nes=False, stable=None, periodic=False, status="ok"):
    z = _st(0.0, -1.0, 1.0)
    return {"alternative": name, "label": name, "contact": "dry", "nes": nes, "stable": stable, "status": status,
            "reason": None, "improvements": {"severity": _st(*sev, periodic=periodic), "noi": z, "et": z,
                                             "a_liner_rms": z}}


def test_verdicts_follow_the_rules():
    rows = [_row("baseline", (0, 0, 0)), _row("small", (3.0, 1.0, 5.0)), _row("big", (12.0, 4.0, 20.0)),
            _row("wide", (20.0, -1.0, 41.0)), _row("unstable nes", (30.0, 25.0, 35.0), nes=True, stable=False),
            # a periodic response: its interval is the integrator's noise, it counts on its mean (deterministic)
            _row("periodic", (8.0, 7.999, 8.001), periodic=True), _row("periodic small", (4.0, 3.9, 4.1), periodic=True)]
    v = alt.verdicts(rows, min_effect=5.0)
    assert v["helps"]["severity"] == ["big", "periodic (deterministic)"]
    assert v["best"] == "big" and v["unstable"] == ["unstable nes"]
    assert "unstable nes" in v["text"] and "Not counted" in v["text"]
    assert alt.verdicts(rows[:2], min_effect=5.0)["best"] is None


def test_periodic_is_cycle_to_cycle_repetition():
    assert alt.periodic(np.array([[1.0, 0.0], [1.0000001, 0.0], [0.9999999, 0.0]]))
    assert not alt.periodic(np.array([[1.0], [1.1], [0.9]]))
    assert not alt.periodic(np.array([[1.0]]))          # one cycle: nothing to tell


def test_design_from_a_selection_is_its_best_stable_optimum(tmp_path):
    p = default_params()

    def opt(eps, kt, ct, stable, sev):
        imp = {g: {"mean": sev, "ci_low": sev - 2, "ci_high": sev + 2} for g in ("severity", "noi", "et")}
        return {"epsilon": eps, "optimum": {"na": True}, "optimum_multicycle": {
            "na": False, "k_t": kt, "c_t": ct, "improvements": imp,
            "cost": {"stable": stable, "max_multiplier": 0.5 if stable else 1.5}}}

    (tmp_path / "selection.json").write_text(json.dumps({"mass_ratios": [
        opt(10.0, 40.0, 0.005, False, 30.0), opt(12.5, 60.0, 0.02, True, 8.0), opt(20.0, 20.0, 0.03, True, 6.0)]}))
    d = pick_design(p, selection=tmp_path)
    assert (d["epsilon"], d["k_t"], d["c_t"]) == (12.5, 60.0, 0.02) and "best stable optimum" in d["source"]
    assert pick_design(p, design=(5.0, 20.0, 0.01))["source"] == "--design"
    from pistones.analysis.errors import UsageError

    (tmp_path / "u").mkdir()
    (tmp_path / "u" / "selection.json").write_text(json.dumps({"mass_ratios": [opt(10.0, 40.0, 0.005, False, 30.0)]}))
    with pytest.raises(UsageError, match="parametrically stable"):
        pick_design(p, selection=tmp_path / "u")


def test_store_warm_keeps_the_cycle_before_the_evaluated_ones():
    from pistones.analysis.backends.result import cycle_masks

    store, ev = cycle_masks(6, "warm", "stats", 2)
    assert store.tolist() == [False, False, False, True, True, True] and ev.tolist() == [False] * 4 + [True] * 2
    store, _ = cycle_masks(3, "warm", "all", 2)
    assert store.all()
