"""The small things of issue 25, each checked where a user meets it."""
import json
import re

import pytest

from pistones.analysis.cli.main import main


def test_no_plots_message_and_singular_cycle(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", "--out", str(out)]) == 0
    text = capsys.readouterr()
    assert "and plots" not in text.out and "timeseries.nc" in text.out
    assert "1 cycle:" in text.out and "1 cycles" not in text.out + text.err
    assert "1 cycle is fewer than run.stat_cycles" in text.err


def test_compare_prints_the_improvement_with_its_interval(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["simulate", "--backend", "ode", "--compare", "--cycles", "6", "--no-plots", "--out", str(out)]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("improvement of the 3-DOF NES"))
    doc = json.loads((out / "summary.json").read_text())["improvement_vs_2dof_stats"]
    assert doc["cycles"] == [4, 5, 6]                         # the last half of a short run
    for group, name in (("severity", "severity"), ("noi", "NoI"), ("et", "ET")):
        s = doc[group]
        assert s["ci_low"] <= s["mean"] <= s["ci_high"]
        m = re.search(rf"{name} ([+-][\d.]+) % \[([+-][\d.]+), ([+-][\d.]+)\]", line)
        assert m and [float(v) for v in m.groups()] == pytest.approx([s["mean"], s["ci_low"], s["ci_high"]], abs=0.051)
    assert "95 % intervals over cycles 4-6, n = 3" in line


def test_run_improvements_is_the_group_improvement_of_the_evaluated_cycles():
    import numpy as np

    from pistones.analysis import run_improvements, simulate
    from pistones.analysis.metrics.improvements import GROUPS, group_improvement
    from pistones.models import default_params

    p = default_params().with_values({"run.cycles": 8, "run.stat_cycles": 5})
    base, res = simulate(p, nes=False, store="none"), simulate(p, nes=True, store="none")
    imp = run_improvements(base, res)
    assert imp["cycles"] == [4, 5, 6, 7, 8]
    for g, mem in GROUPS.items():
        tail = lambda r: np.column_stack([r.cycle_metrics[m].sel(cycle=slice(4, None)).values for m in mem])  # noqa: E731
        ref = group_improvement(tail(base), tail(res))
        assert imp[g]["mean"] == pytest.approx(float(ref.mean)) and imp[g]["ci_low"] == pytest.approx(float(ref.low))
    one = default_params().with_values({"run.cycles": 1, "run.stat_cycles": 1})
    assert run_improvements(simulate(one, nes=False, store="none"), simulate(one, nes=True, store="none")) == {}


def test_dir_of_the_analysis_package_is_its_public_api():
    import pistones.analysis as analysis

    names = dir(analysis)
    assert set(analysis.__all__) <= set(names) and {"backends", "study", "metrics", "io"} <= set(names)
    assert not [n for n in names if n.startswith("_")]
    for internal in ("annotations", "lazy_exports", "guards", "interrupt", "provenance"):
        assert internal not in names
    import pistones.analysis.study as study

    assert "annotations" not in dir(study) and "run_sweep" in dir(study) and "sweep" in dir(study)


def test_energy_axis_and_fep_labels():
    import matplotlib

    matplotlib.use("Agg")
    from pistones.analysis.cli.fep import GROUNDED_ENERGY
    from pistones.analysis.plots.fep import plot_branches

    fig = plot_branches([])
    label = fig.axes[0].get_xlabel()
    assert label.count("(J)") == 1 and "energy E (J)" in label
    assert "cos γ" in GROUNDED_ENERGY and "γ^4" in GROUNDED_ENERGY and "cos g" not in GROUNDED_ENERGY


def test_nnm_title_names_the_system_parameters(tmp_path):
    from pistones.analysis.cli.nnm import nnm_title
    from pistones.nnm.systems import make_system

    title = nnm_title("duffing", 1, make_system("duffing", {"k3": "0.5"}, None))
    assert title.startswith("duffing: NNM branch of mode 1") and "k3 = 0.5" in title and "k = 1" in title
