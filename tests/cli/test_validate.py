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
    # default (loose) tolerances: the backends still agree to a few um over the first stroke
    assert doc["max_abs_diff"]["e_t"] < 20e-6
    assert (out / "validation.md").is_file()


@pytest.mark.parametrize("argv", [["--step", "-1"], ["--cycles", "0"], ["--model", "nope.py"], ["--set", "piston.a=1"]])
def test_validate_bad_input_exit_2(tmp_path, argv):
    out = tmp_path / "bad"
    assert main(["validate", *argv, "--out", str(out)]) == 2
    assert not out.exists()
