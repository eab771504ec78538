"""``pistones lubrication``: a tiny dry/wet comparison end to end, and its bad-input refusals."""
import json

import pytest

from pistones.analysis.cli.main import main


@pytest.mark.slow  # two sweeps with the wet film (about a minute on an idle machine)
def test_tiny_dry_wet_comparison(tmp_path):
    out = tmp_path / "lub"
    argv = ["lubrication", "--mass-ratios", "12.5", "--kt", "40:80:40", "--ct", "0.02:0.02:0.01", "--cycles", "4",
            "--full-designs", "0", "--workers", "1", "--quiet", "--out", str(out)]   # the full model: test_tiny_three_ways
    assert main(argv) == 0
    doc = json.loads((out / "lubrication.json").read_text())
    assert doc["contacts"] == {"dry": "hertz", "wet": "reynolds"} and len(doc["rows"]) == 2
    assert "full" not in doc and not (out / "three_ways.png").exists() and not (out / "full").exists()
    # each contact model has its own baseline: the film's friction differs from the dry post-processed one
    wet_w, dry_w = doc["baselines"]["wet"]["power_loss_mean_W"], doc["baselines"]["dry"]["power_loss_mean_W"]
    assert wet_w > 0 and dry_w > 0 and wet_w != dry_w
    for r in doc["rows"]:
        assert r["dry"]["status"] == r["wet"]["status"] == "ok"
        assert r["wet"]["severity"]["ci_low"] <= r["wet"]["severity"]["mean"] <= r["wet"]["severity"]["ci_high"]
    for name in ("lubrication.csv", "lubrication.md", "lubrication.png", "dry/sweep.nc", "wet/sweep.nc"):
        assert (out / name).is_file()
    # the wet sweep carries the thinnest film per cycle (a film between 1 and 20 um); the dry one has none
    import xarray as xr
    with xr.open_dataset(out / "wet" / "sweep.nc", engine="h5netcdf") as wet_ds, \
            xr.open_dataset(out / "dry" / "sweep.nc", engine="h5netcdf") as dry_ds:
        h = wet_ds["min_film_thickness"].values
        assert wet_ds["min_film_thickness"].attrs["units"] == "m" and 1e-6 < h.min() <= h.max() < 20e-6
        assert "min_film_thickness" not in dry_ds
        for r in doc["rows"]:
            per_design = wet_ds["min_film_thickness"].sel(epsilon=r["epsilon"], k_t=r["k_t"], c_t=r["c_t"])
            assert r["wet"]["min_film_thickness"] == float(per_design.min())
            assert r["dry"]["min_film_thickness"] is None
    # the wet runs are cached apart from the dry ones, and a rerun computes nothing
    assert len(list((out / "wet" / "runs").glob("*.json"))) == 3
    assert main(argv) == 0
    sweep = json.loads((out / "wet" / "sweep.json").read_text())
    assert sweep["n_computed"] == 0 and sweep["n_cached"] == 3
    # select works on the wet sweep: no impacts in either run is no change (0 %), not an undefined NoI
    assert main(["select", "--results", str(out / "wet"), "--holdout", "0", "--no-plots", "--quiet",
                 "--out", str(tmp_path / "sel")]) == 0
    sel = json.loads((tmp_path / "sel" / "selection.json").read_text())
    assert sel["mass_ratios"][0]["n_designs"] == 2
    for r in doc["rows"]:
        assert r["wet"]["noi"]["mean"] == 0.0 and r["wet"]["noi"]["significance"] == 0


@pytest.mark.parametrize("extra, word", [(["--confidence", "1.5"], "--confidence"), (["--workers", "0"], "--workers"),
                                         (["--kt", "80:40:10"], "80.0:40.0:10.0"), (["--set", "lube.arc_deg=-5"], "lube.arc_deg")])
def test_bad_input_exit_2(tmp_path, capsys, extra, word):
    assert main(["lubrication", *extra, "--out", str(tmp_path / "lub")]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "lub").exists()


def test_tiny_three_ways(tmp_path):
    """The stage with the full slap model on a tiny setting: 2 cycles, a 2 x 4 film grid (refined 4 x 8)."""
    import csv

    out = tmp_path / "lub"
    argv = ["lubrication", "--mass-ratios", "12.5", "--kt", "80:80:40", "--ct", "0.02:0.02:0.01", "--cycles", "2",
            "--eval-cycles", "2", "--full-cycles", "2", "--full-eval-cycles", "2", "--set", "lube.n_circ=2",
            "--set", "lube.n_axial=4", "--set", "lube.richardson=0", "--workers", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads((out / "lubrication.json").read_text())
    full = doc["full"]
    assert full["model"]["overrides"]["lube.cavitation"] == "mass-conserving"
    # the full model's skirt is elastic with its deflection a state (the content film), and says so
    assert full["model"]["overrides"]["lube.elasticity"] == "dynamic" and full["model"]["left_out"] == {}
    assert "elastic skirt, its deflection a state" in full["model"]["note"]
    assert full["settings"]["grids"] == {"default": [2, 4], "refined": [4, 8]}
    (row,) = full["rows"]
    assert (row["epsilon"], row["k_t"], row["c_t"]) == (12.5, 80.0, 0.02)
    for grid in ("default", "refined"):
        assert full["baseline"][grid]["status"] == row[grid]["status"] == "ok"
        assert 0.0 <= row[grid]["min_fill_fraction"] < 1.0 and row[grid]["min_film_thickness"] > 0.0
        assert isinstance(row[grid]["periodic"], bool) and row[grid]["cycles"] == [1, 2]
        # the asperities' share of the normal load, the larger of the evaluated cycles' (a share, so in [0, 1])
        assert 0.0 <= row[grid]["asperity_share_max"] <= 1.0
    for g in ("severity", "noi", "et", "a_liner_rms"):
        a = row["agreement"][g]
        assert row["verdict"][g] == (a["verdict"] if a["agree"] else "not resolved on this grid")
    assert set(doc["three_ways"]) == {"dry", "wet", "full"}
    (line,) = list(csv.DictReader((out / "lubrication.csv").read_text().splitlines()))
    assert line["full_status"] == line["full_refined_status"] == "ok"
    assert float(line["full_severity_mean"]) == row["default"]["improvements"]["severity"]["mean"]
    assert "The NES question three ways" in (out / "lubrication.md").read_text()
    assert (out / "three_ways.png").is_file()
    assert len(list((out / "full" / "runs").glob("*.json"))) == 4       # baseline and design on two grids
    assert main(argv) == 0                                             # a rerun computes nothing new
    assert json.loads((out / "lubrication.json").read_text())["full"]["n_computed"] == 0


@pytest.mark.parametrize("extra, word", [(["--full-designs", "-1"], "--full-designs"),
                                         (["--full-refine", "2"], "--full-refine"),
                                         (["--full-cycles", "1"], "--full-cycles"),
                                         (["--full-cycles", "4", "--full-eval-cycles", "5"], "--full-eval-cycles")])
def test_bad_full_model_options_exit_2(tmp_path, capsys, extra, word):
    assert main(["lubrication", *extra, "--out", str(tmp_path / "lub")]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "lub").exists()


def test_compliance_file_needs_full_refine_0_and_the_verdict_names_it(tmp_path, capsys):
    """A compliance matrix is on one film grid: the grid check's refined grid has none, so --full-refine > 0 with
    lube.compliance_file is refused (one line, exit 2, nothing written); the full model's words name the matrix
    instead of the Winkler wall (docs/lubrication.md s.11.3.6)."""
    import numpy as np

    from pistones.models import default_params
    from pistones.analysis.study.lubrication import full_model

    comp = tmp_path / "c.npz"
    np.savez(comp, C=np.eye(9 * 17) * 1e-11, n_circ=8, n_axial=16)
    out = tmp_path / "lub"
    assert main(["lubrication", "--full-designs", "1", "--full-refine", "1", "--set",
                 f"lube.compliance_file={comp}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--full-refine 1 with lube.compliance_file" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
    note = full_model(default_params().with_values({"lube.compliance_file": str(comp)})).note
    assert "compliance matrix of c.npz" in note and "Winkler" not in note
    assert "Winkler wall" in full_model(default_params()).note


def test_tiny_three_ways_on_a_compliance_matrix(tmp_path):
    """The stage's full model on a coupled wall (a 2 x 4 film grid's spread compliance, --full-refine 0: the matrix
    has no refined grid): it runs, its words name the matrix, the verdicts say the refined grid was not run, and the
    outputs are written."""
    import numpy as np

    from pistones.models import default_params
    from pistones.models.film.profile import spread_compliance

    grid = default_params().with_values({"lube.n_circ": 2, "lube.n_axial": 4, "lube.richardson": 0})
    comp = tmp_path / "spread.npz"
    np.savez(comp, C=spread_compliance(grid, 8.6e-3, 0.7), n_circ=2, n_axial=4)
    out = tmp_path / "lub"
    argv = ["lubrication", "--mass-ratios", "12.5", "--kt", "80:80:40", "--ct", "0.02:0.02:0.01", "--cycles", "2",
            "--eval-cycles", "2", "--full-cycles", "2", "--full-eval-cycles", "2", "--full-refine", "0", "--set",
            "lube.n_circ=2", "--set", "lube.n_axial=4", "--set", "lube.richardson=0", "--set",
            f"lube.compliance_file={comp}", "--workers", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    full = json.loads((out / "lubrication.json").read_text())["full"]
    assert "compliance matrix of spread.npz" in full["model"]["note"]
    (row,) = full["rows"]
    assert full["baseline"]["default"]["status"] == row["default"]["status"] == "ok" and row["refined"] is None
    assert set(row["verdict"].values()) == {"not resolved on this grid (the refined grid was not run)"}
    assert len(list((out / "full" / "runs").glob("*.json"))) == 2
    assert (out / "three_ways.png").is_file() and "compliance matrix of spread.npz" in (out / "lubrication.md").read_text()
