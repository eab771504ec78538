"""``pistones sensitivity`` on tiny settings: outputs, contract names, the cache, bad input (issue 11, item 5)."""
from __future__ import annotations

import csv
import json

import pytest

from pistones.analysis.cli.main import main


def test_sensitivity_tiny_run(tmp_path, capsys):
    out = tmp_path / "sens"
    argv = ["sensitivity", "--design", "12.5:80:0.02", "--cycles", "4", "--eval-cycles", "2", "--vary", "contact.radius",
            "--workers", "2", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    for f in ("sensitivity.csv", "sensitivity.json", "sensitivity.md", "sensitivity.png"):
        assert (out / f).exists()
    rows = list(csv.DictReader((out / "sensitivity.csv").open()))
    assert [r["label"] for r in rows] == ["nominal", "contact.radius x0.5", "contact.radius x2"]
    assert float(rows[1]["value"]) == pytest.approx(0.024) and float(rows[2]["value"]) == pytest.approx(0.096)
    for col in ("severity_mean", "severity_ci_low", "severity_ci_high", "noi_mean", "et_mean", "power_loss_change",
                "power_loss_change_ci_low", "max_penetration", "gamma_amplitude", "max_multiplier"):
        assert col in rows[0]
    assert float(rows[0]["max_penetration"]) > 0 and float(rows[0]["gamma_amplitude"]) > 0
    doc = json.loads((out / "sensitivity.json").read_text())
    assert set(doc["claims"]) == {"severity", "noi", "et", "power_loss_change"}
    for c in doc["claims"].values():
        assert isinstance(c["survives"], bool) and {"claim", "nominal", "fails_under", "range"} <= set(c)
    assert doc["surviving"] == [k for k in ("severity", "noi", "et", "power_loss_change") if doc["claims"][k]["survives"]]
    assert doc["settings"]["eval_cycles"] == 2 and len(doc["variations"]) == 2 and doc["n_computed"] == 6
    capsys.readouterr()
    # resumable: a rerun computes nothing
    assert main(argv + ["--no-plots"]) == 0
    assert json.loads((out / "sensitivity.json").read_text())["n_computed"] == 0


@pytest.mark.parametrize("extra, fragment", [
    (["--design", "12.5:80"], "--design '12.5:80'"),
    (["--design", "a:b:c"], "--design 'a:b:c'"),
    (["--design", "0:80:0.02"], "mass ratio"),
    (["--design", "12.5:-1:0.02"], "k_t and c_t"),
    (["--vary", "contact.nonsense"], "--vary 'contact.nonsense'"),
    (["--eval-cycles", "9", "--cycles", "4"], "--eval-cycles 9"),
    (["--min-effect", "-1"], "--min-effect -1"),
])
def test_sensitivity_bad_input_exits_2(tmp_path, capsys, extra, fragment):
    assert main(["sensitivity", *extra, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not (tmp_path / "x").exists()
