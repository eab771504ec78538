"""``pistones alternatives`` on the command line: bad input exits 2 writing nothing, a rerun resumes, --help."""
from __future__ import annotations

import json

import pytest

from pistones.analysis.cli.main import main


@pytest.mark.parametrize("extra, fragment", [
    (["--design", "bad"], "--design 'bad'"),
    (["--design", "12.5:80"], "--design '12.5:80'"),
    (["--design=-1:80:0.02"], "mass ratio"),
    (["--only", "pin_offset_2mm"], "--only 'pin_offset_2mm'"),
    (["--only", ""], "--only"),
    (["--wet-cycles", "3", "--wet-eval-cycles", "5"], "--wet-eval-cycles 5"),
    (["--wet-eval-cycles", "1"], "--wet-eval-cycles 1"),
    (["--crank-offset", "40"], "crank_offset"),
    (["--confidence", "1.5"], "--confidence"),
    (["--min-effect", "-1"], "--min-effect"),
    (["--selection", "/nonexistent/sel"], "--selection"),
    (["--set", "contact.clearance=-1"], "contact.clearance"),
    (["--contact", "moist"], "invalid choice"),
    (["--cycles", "0"], "--cycles 0"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, extra, fragment):
    out = tmp_path / "out"
    try:
        code = main(["alternatives", *extra, "--quiet", "--out", str(out)])
    except SystemExit as exc:               # argparse's own refusals (an unknown choice)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_rerun_resumes_from_the_cache(tmp_path, capsys):
    out = tmp_path / "a"
    argv = ["alternatives", "--only", "clearance_m5um", "--contact", "dry", "--cycles", "3", "--workers", "1",
            "--quiet", "--no-plots", "--out", str(out)]
    assert main(argv) == 0
    assert json.loads((out / "alternatives.json").read_text())["n_computed"] == 2
    assert main(argv) == 0
    doc = json.loads((out / "alternatives.json").read_text())
    assert doc["n_computed"] == 0 and doc["n_cached"] == 2
    assert not (out / "alternatives.png").exists()


def test_help_names_the_outputs(capsys):
    with pytest.raises(SystemExit):
        main(["alternatives", "--help"])
    text = capsys.readouterr().out
    for word in ("alternatives.csv", "--design", "--selection", "--quick", "--wet-cycles", "rotor", "pin_offset"):
        assert word in text
