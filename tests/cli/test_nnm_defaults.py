"""``pistones nnm``: every built-in system works with its default energy range; files are 0644."""
import csv
import stat

from pistones.analysis.cli.main import main


def test_pendulum_default_range_stops_short_of_the_separatrix(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["nnm", "--system", "pendulum", "--max-steps", "60", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "branch.csv").open()))
    energies = [float(r["energy"]) for r in rows]
    assert len(rows) > 5 and max(energies) < 2.0          # separatrix of the unit pendulum: 2 omega0^2 = 2 J
    for f in out.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o644, f


def test_range_past_the_separatrix_is_refused(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["nnm", "--system", "pendulum", "--energy-range", "1e-3:5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "separatrix" in err and len(err.strip().splitlines()) == 1 and not out.exists()
