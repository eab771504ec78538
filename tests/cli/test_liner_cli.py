"""Bad liner input on the command line: one line naming the value, exit 2, nothing written (docs/nvh.md)."""
from __future__ import annotations

import pytest

from pistones.analysis.cli import main


@pytest.mark.parametrize("setting, fragment", [
    ("liner.modal_mass=8,6,0,4", "liner.modal_mass = [8.0, 6.0, 0.0, 4.0]: entry 3 is 0.0, must be > 0"),
    ("liner.damping=0.03,0.03,-0.1,0.02", "entry 3 is -0.1, must be >= 0"),
    ("liner.shape_response=1,1", "liner.shape_response has 2 entries, liner.freq_hz has 4"),
])
def test_bad_liner_value_exits_2_and_writes_nothing(tmp_path, capsys, setting, fragment):
    out = tmp_path / "out"
    assert main(["simulate", "--backend", "ode", "--cycles", "2", "--set", setting, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
