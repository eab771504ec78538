"""The one rule for runs shorter than run.stat_cycles: evaluate the last half, and say so."""
import json

from pistones.analysis.cli.common import short_run_rule
from pistones.analysis.cli.main import main
from pistones.models import default_params


def test_rule_takes_the_last_half():
    p = default_params().with_values({"run.cycles": 5, "run.stat_cycles": 40})
    assert short_run_rule(p).run.stat_cycles == 3
    assert short_run_rule(p, explicit=True).run.stat_cycles == 40
    q = default_params().with_values({"run.cycles": 60, "run.stat_cycles": 40})
    assert short_run_rule(q) is q


def test_simulate_and_sweep_follow_it_with_a_note(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["simulate", "--backend", "ode", "--nes", "--cycles", "4", "--no-plots", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "the statistics cover the last 2" in err
    doc = json.loads((out / "summary.json").read_text())
    assert doc["params"]["run"]["stat_cycles"] == 2
    sw = tmp_path / "w"
    assert main(["sweep", "--mass-ratios", "10", "--kt", "50", "--ct", "0.01", "--cycles", "4", "--workers", "1",
                 "--quiet", "--out", str(sw)]) == 0
    assert "the statistics cover the last 2" in capsys.readouterr().err
