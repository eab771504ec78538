"""``pistones simulate``: outputs of the contract (docs/model.md s.11) and refusal of bad input."""
from __future__ import annotations

import json

import pytest
import xarray as xr

from pistones.analysis.cli.main import main


def test_simulate_writes_contract_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["simulate", "--backend", "ode", "--nes", "--cycles", "4", "--compare", "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "summary.json").read_text())
    for k in ("params", "backend", "rpm", "cycles", "metrics", "metrics_stats", "timing"):
        assert k in doc
    assert doc["backend"] == "ode" and doc["cycles"] == 4 and doc["rpm"] == 3000
    for k in ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom", "et_ts", "et_ats",
              "max_penetration", "power_loss_mean"):
        assert k in doc["metrics"]
    assert doc["timing"]["solve_s"] > 0
    ds = xr.open_dataset(out / "timeseries.nc", engine="h5netcdf")
    for v in ("e_t", "e_b", "e_t_dot", "e_b_dot", "e_t_ddot", "e_b_ddot", "gamma", "f_A", "f_B", "f_C", "f_D",
              "F_G", "F_side"):
        assert v in ds
    assert sorted(set(ds["cycle"].values.tolist())) == [1, 2, 3, 4]   # first and last three
    assert (out / "summary_2dof.json").exists() and (out / "eccentricities.png").exists()
    assert "peak pressure" in capsys.readouterr().out


def test_one_cycle_is_valid(tmp_path):
    assert main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", "--out", str(tmp_path / "one")]) == 0
    doc = json.loads((tmp_path / "one" / "summary.json").read_text())
    assert doc["metrics_stats"]["noi_top"]["n"] == 1
    assert doc["metrics_stats"]["cycles"] == [1]
    assert set(doc["metrics_stats"]["noi_top"]) == {"mean", "std", "n", "ci_low", "ci_high"}


def test_default_backend_is_exudyn_with_the_same_outputs(tmp_path):
    """Issue 3: simulate runs the Exudyn multibody model by default, writing the same files."""
    out = tmp_path / "exu"
    assert main(["simulate", "--cycles", "1", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["backend"] == "exudyn"
    ds = xr.open_dataset(out / "timeseries.nc", engine="h5netcdf")
    for v in ("e_t", "e_b", "e_t_ddot", "f_A", "F_G", "F_side"):
        assert v in ds


@pytest.mark.parametrize("argv, fragment", [
    (["--set", "piston.m_pis=-1"], "piston.m_pis = -1.0"),
    (["--set", "nes.kt=3"], "nes.kt"),
    (["--rpm", "0"], "engine.rpm = 0.0"),
    (["--set", "contact.clearance=nan"], "nan"),
    (["--cycles", "0"], "run.cycles"),
    (["--backend", "ode", "--rod", "rigid"], "--rod needs the Exudyn backend"),
])
def test_bad_input_exit_2_nothing_written(tmp_path, capsys, argv, fragment):
    out = tmp_path / "never"
    rc = main(["simulate", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and fragment in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_bad_files_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[engine\n")
    assert main(["simulate", "--params", str(bad), "--out", str(tmp_path / "x")]) == 2
    csv = tmp_path / "p.csv"
    csv.write_text("0,1e5\n10,oops\n")
    assert main(["simulate", "--pressure-trace", str(csv), "--out", str(tmp_path / "x")]) == 2
    assert main(["simulate", "--params", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_argparse_errors_exit_2(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--cycles", "many", "--out", str(tmp_path)])
    assert exc.value.code == 2


def test_set_nes_key_implies_the_nes_model(tmp_path):
    """``--set nes.k_t=60`` without ``--nes`` runs the 3-DOF model, as ``--kt 60`` does, with the same result."""
    runs = {}
    for name, extra in (("set", ["--set", "nes.k_t=60"]), ("kt", ["--kt", "60"]), ("none", [])):
        out = tmp_path / name
        assert main(["simulate", "--backend", "ode", "--cycles", "1", "--no-plots", *extra, "--out", str(out)]) == 0
        runs[name] = json.loads((out / "summary.json").read_text())
    assert runs["set"]["model"] == runs["kt"]["model"] == "3dof-nes" != runs["none"]["model"]
    assert runs["set"]["metrics"] == runs["kt"]["metrics"] != runs["none"]["metrics"]


def test_nes_asked_names_the_options():
    import argparse

    from pistones.analysis.cli.common import nes_asked

    args = argparse.Namespace(nes=False, mass_ratio=None, kt=None, ct=0.02, set=["contact.zeta=0.03", "nes.length=0.01"])
    assert nes_asked(args) == ["--ct 0.02", "--set nes.length=0.01"]
    assert nes_asked(argparse.Namespace(nes=False, mass_ratio=None, kt=None, ct=None, set=["engine.rpm=2000"])) == []


@pytest.mark.parametrize("wet", [False, True], ids=["dry", "wet-mass-conserving"])
def test_a_failed_run_still_plots_what_it_has_and_names_its_reason(tmp_path, capsys, monkeypatch, wet):
    """A run the integrator stops in its first cycle (a step budget of 300 against ~4,500 a cycle): exit 1,
    the reason on stderr in one line, no traceback, and the plots drawn from the part it ran; the
    mass-conserving film's fill maps (an extra cycle from the run's end) are left out with a note."""
    from pistones.analysis.backends.ode import run as dry_run
    from pistones.analysis.backends.ode import wet_run

    monkeypatch.setattr(dry_run, "MAX_STEPS_PER_CYCLE", 300)
    monkeypatch.setattr(wet_run, "MAX_STEPS_PER_CYCLE", 300)
    extra = ["--set", "contact.model=reynolds", "--set", "lube.cavitation=mass-conserving",
             "--set", "lube.supply=liner-film"] if wet else []
    out = tmp_path / "out"
    rc = main(["simulate", "--backend", "ode", "--cycles", "1", *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "Traceback" not in err and "All-NaN" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("pistones: simulate: ")]
    assert len(lines) == 1 and "run failed: too many steps" in lines[0], err
    assert (out / "summary.json").is_file() and (out / "eccentricities.png").is_file()
    if wet:
        assert (out / "liner_film.png").is_file() and "film_maps.png not drawn" in err
        assert not (out / "film_fill.png").exists() and "film_fill.png not drawn: the run failed" in err
