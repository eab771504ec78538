"""``pistones select``: cost columns, --stable-only / --max-swing, the hold-out check (issue 11, items 3-4)."""
from __future__ import annotations

import json

import pytest

from pistones.analysis.cli.main import main

import trust_data


def _run(tmp_path, *extra, swing=True):
    d = tmp_path / "sweep"
    trust_data.write(d, swing=swing)
    rc = main(["select", "--results", str(d), "--no-plots", "--quiet", *extra])
    return rc, d


def _optima(doc):
    return {(r["epsilon"], name): (r[name]["k_t"], r[name]["c_t"]) for r in doc["mass_ratios"]
            for name in ("optimum", "optimum_multicycle")}


@pytest.mark.parametrize("extra, want", [([], (40.0, 0.005)), (["--stable-only"], (40.0, 0.02)),
                                         (["--max-swing", "10"], (80.0, 0.02))])
def test_select_restricts_candidates(tmp_path, extra, want):
    rc, d = _run(tmp_path, "--holdout", "0", *extra)
    assert rc == 0
    doc = json.loads((d / "selection.json").read_text())
    assert set(_optima(doc).values()) == {want}
    o = doc["mass_ratios"][0]["optimum"]
    for k in ("gamma_amplitude", "max_multiplier", "stable", "power_loss_change"):
        assert k in o["cost"]
    assert o["holdout"] is None and doc["holdout"] is None
    assert doc["restrictions"]["stable_only"] == ("--stable-only" in extra)
    text = (d / "tables.md").read_text()
    assert "Table 3" in text and "max_multiplier" in text
    assert "max_multiplier" in (d / "table1.csv").read_text().splitlines()[0]
    assert "holdout_severity_confirmed" in (d / "table2.csv").read_text().splitlines()[0]


def test_select_holdout_reruns_fresh_cycles(tmp_path, capsys):
    rc, d = _run(tmp_path, "--holdout", "2", "--workers", "2")
    assert rc == 0
    doc = json.loads((d / "selection.json").read_text())
    assert doc["holdout"]["n"] == 2 and doc["holdout"]["cycles"] == [5, 6]
    assert doc["holdout"]["n_computed"] == 3          # baseline + one optimum per mass ratio
    o = doc["mass_ratios"][1]["optimum"]
    h = o["holdout"]
    assert h["status"] == "ok" and h["cycles"] == [5, 6]
    assert set(h["confirmed"]) == {"severity", "noi", "et"}
    for g in ("severity", "noi", "et"):
        assert {"mean", "ci_low", "ci_high", "confirmed"} <= set(h["improvements"][g])
    assert h["gamma_amplitude"]["n"] == 2 and h["gamma_amplitude"]["max"] > 0
    assert "hold-out: cycles 5-6" in (d / "tables.md").read_text()
    capsys.readouterr()
    # a second select takes the reruns from the cache
    assert main(["select", "--results", str(d), "--no-plots", "--quiet", "--holdout", "2"]) == 0
    assert json.loads((d / "selection.json").read_text())["holdout"]["n_cached"] == 3


@pytest.mark.parametrize("extra, fragment", [(["--holdout", "1"], "--holdout 1"), (["--holdout", "-3"], "--holdout -3"),
                                             (["--max-swing", "0"], "--max-swing 0"),
                                             (["--workers", "0"], "--workers 0")])
def test_select_bad_input_exits_2(tmp_path, capsys, extra, fragment):
    rc, _ = _run(tmp_path, *extra)
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]


def test_max_swing_without_recorded_swing_exits_2(tmp_path, capsys):
    rc, _ = _run(tmp_path, "--holdout", "0", "--max-swing", "10", swing=False)
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gamma_amplitude" in err[0]
