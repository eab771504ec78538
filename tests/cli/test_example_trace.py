"""The shipped example pressure trace (README) is a valid measured trace and runs."""
import json
from pathlib import Path

from pistones.analysis.cli.main import main
from pistones.models import read_pressure_csv

TRACE = Path(__file__).resolve().parents[2] / "examples" / "pressure_trace.csv"


def test_example_trace_reads_and_simulates(tmp_path):
    table = read_pressure_csv(TRACE)
    p_max, theta = table.peak()
    assert 30e5 < p_max < 60e5 and 0 < theta < 30          # part-load firing peak just after TDC
    out = tmp_path / "run"
    assert main(["simulate", "--backend", "ode", "--pressure-trace", str(TRACE), "--cycles", "2", "--no-plots",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["pressure_source"].endswith("pressure_trace.csv")
