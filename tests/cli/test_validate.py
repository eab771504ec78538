"""``pistones validate``: writes its table and refuses bad input with exit status 2."""
import json

import pytest

pytest.importorskip("exudyn")

from pistones.analysis.cli.main import main


def test_validate_writes_table(tmp_path):
    out = tmp_path / "v"
    assert main(["validate", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "validation.json").read_text())
    assert doc["window_deg"] == [0.0, 180.0]
    assert set(doc["max_abs_diff"]) >= {"e_t", "e_b"}
    # the default settings meet the acceptance (0.1 um over the first power stroke): exit 0
    assert doc["passed"] and max(doc["max_abs_diff"]["e_t"], doc["max_abs_diff"]["e_b"]) <= 1e-7
    assert (out / "validation.md").is_file()


def test_failed_acceptance_exits_1_and_still_writes(tmp_path, capsys):
    # the component model at a coarse fixed step misses the 0.1 um acceptance by far (~10 um)
    out = tmp_path / "v"
    assert main(["validate", "--formulation", "components", "--step", "0.1", "--no-plots", "--out", str(out)]) == 1
    assert "acceptance FAILED" in capsys.readouterr().err
    assert not json.loads((out / "validation.json").read_text())["passed"]


@pytest.mark.parametrize("argv", [["--step", "-1"], ["--cycles", "0"], ["--model", "nope.py"], ["--set", "piston.a=1"]])
def test_validate_bad_input_exit_2(tmp_path, argv):
    out = tmp_path / "bad"
    assert main(["validate", *argv, "--out", str(out)]) == 2
    assert not out.exists()
