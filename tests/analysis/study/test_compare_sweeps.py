"""scripts/compare_sweeps.py: two sweeps compared value for value on their common grid."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

_PATH = Path(__file__).resolve().parents[3] / "scripts" / "compare_sweeps.py"
_spec = importlib.util.spec_from_file_location("compare_sweeps", _PATH)
cs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cs)

ATTRS = {"backend": "ode", "model_script": "", "rpm": 3000.0, "cycles": 12, "eval_cycles": 6, "rtol": 1e-8,
         "atol": 1e-12, "pressure": "wiebe", "params": "{}", "baseline_status": "ok", "baseline_message": "success"}


def _sweep(folder: Path, eps, seed=0, **attrs) -> Path:
    rng = np.random.default_rng(seed)
    kt, ct, cyc = [10.0, 15.0], [0.0, 0.005, 0.01], [7, 8]
    v = rng.normal(size=(len(eps), len(kt), len(ct), len(cyc)))
    v[0, 0, 0, 0] = np.nan                                    # a failed run's null: NaN equals NaN
    ds = xr.Dataset({"severity": (("epsilon", "k_t", "c_t", "cycle"), v),
                     "baseline_severity": (("cycle",), np.array([1.0, 2.0]))},
                    coords={"epsilon": eps, "k_t": kt, "c_t": ct, "cycle": cyc}, attrs={**ATTRS, **attrs})
    folder.mkdir(parents=True)
    ds.to_netcdf(folder / "sweep.nc", engine="h5netcdf")
    return folder


def test_the_common_mass_ratio_is_compared_bit_for_bit(tmp_path, capsys):
    full = _sweep(tmp_path / "full", [5.0, 12.5])
    with xr.open_dataset(full / "sweep.nc", engine="h5netcdf") as ds:
        one = ds.sel(epsilon=[12.5]).load()
    (tmp_path / "one").mkdir()
    one.to_netcdf(tmp_path / "one" / "sweep.nc", engine="h5netcdf")
    assert cs.main([str(full), str(tmp_path / "one")]) == 0
    out = capsys.readouterr().out
    assert "common grid: 6 designs (epsilon [12.5]" in out and "14 values compared: 0 differ" in out

    one["severity"][0, 1, 2, 1] = np.nextafter(float(one["severity"][0, 1, 2, 1]), np.inf)   # one ulp
    (tmp_path / "one" / "sweep.nc").unlink()
    one.to_netcdf(tmp_path / "one" / "sweep.nc", engine="h5netcdf")
    assert cs.main([str(full), str(tmp_path / "one")]) == 1
    out = capsys.readouterr().out
    assert "1 differ (in severity" in out and "NOT identical" in out


@pytest.mark.parametrize("change, fragment", [({"rtol": 1e-7}, "differ in rtol"), ({}, "share no epsilon")])
def test_runs_that_are_not_the_same_are_refused(tmp_path, capsys, change, fragment):
    a = _sweep(tmp_path / "a", [5.0])
    b = _sweep(tmp_path / "b", [5.0] if change else [7.5], **change)
    assert cs.main([str(a), str(b)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.splitlines()) == 1


def test_a_folder_without_a_sweep_is_refused(tmp_path, capsys):
    assert cs.main([str(tmp_path), str(tmp_path)]) == 2
    assert "no sweep.nc" in capsys.readouterr().err
