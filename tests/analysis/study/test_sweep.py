"""The design sweep: grid parsing, hashing, the run cache, resumption after SIGKILL, Dask."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.study.cache import Task, read_run, task_inputs, task_key
from pistones.analysis.study.grid import Grid, inclusive_range, paper_grid, parse_list, parse_range
from pistones.analysis.study.sweep import SweepSpec, build_tasks, gather, run_sweep
from pistones.models import ParameterError, default_params
from pistones.models.pressure import PressureTable


def fake_runner(task: Task) -> dict:
    """Cheap deterministic stand-in for a simulation: metrics are functions of the design."""
    n, cyc = task.params.run.stat_cycles, task.params.run.cycles
    cycles = list(range(cyc - n + 1, cyc + 1))
    if task.design is None:
        e = k = c = 0.0
    else:
        e, k, c = task.design
    if task.design is not None and k == 20.0 and c == 0.01:
        return {"status": "failed", "message": "step size underflow", "cycles": [], "metrics": {},
                "solve_s": 0.0, "stats": {}}
    metrics = {}
    for j, m in enumerate(("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom",
                           "et_ts", "et_ats")):
        metrics[m] = [float(100 + j + e - k / 10 + 100 * c + 0.1 * i) for i in range(n)]
    return {"status": "ok", "message": "success", "cycles": cycles, "metrics": metrics, "solve_s": 0.001,
            "stats": {}}


def small_spec(**kw):
    p = default_params().with_values({"run.cycles": kw.pop("cycles", 3), "run.stat_cycles": kw.pop("stat", 2)})
    return SweepSpec(p, kw.pop("grid", Grid((5.0, 10.0), (10.0, 20.0, 30.0), (0.0, 0.01))), **kw)


# --------------------------------------------------------------------------- grid

def test_ranges_inclusive():
    kt = parse_range("10:110:5", "kt")
    assert len(kt) == 21 and kt[0] == 10.0 and kt[-1] == 110.0
    ct = parse_range("0:0.04:0.005", "ct")
    assert len(ct) == 9 and ct[-1] == 0.04 and ct[3] == 0.015     # clean decimals, not 0.015000000000000001
    assert parse_list("5,7.5", "m") == (5.0, 7.5) and parse_list("5:20:2.5", "m")[-1] == 20.0
    assert inclusive_range(1, 1, 0) == (1.0,)
    assert paper_grid().size == 1323 and paper_grid().shape == (7, 21, 9)
    for bad in ("1:2", "a:b:c", "2:1:0.5", "1:2:-1"):
        with pytest.raises(ParameterError):
            parse_range(bad, "kt")


# --------------------------------------------------------------------------- hashing

def test_hash_covers_inputs():
    p = default_params()
    args = dict(nes=True, backend="ode", code="c0", pressure="wiebe", model_sha=None)
    k0 = task_key(task_inputs(p, **args))
    assert k0 == task_key(task_inputs(default_params(), **args))
    for changed in (dict(args, backend="exudyn"), dict(args, code="c1"), dict(args, pressure="table:ab"),
                    dict(args, nes=False)):
        assert task_key(task_inputs(p, **changed)) != k0
    for key, val in (("engine.rpm", 3500.0), ("solver.rtol", 3.3e-7), ("run.cycles", 59), ("run.stat_cycles", 5),
                     ("nes.k_t", 81.0)):
        assert task_key(task_inputs(p.with_values({key: val}), **args)) != k0
    # the 2-DOF baseline ignores the nes.* values
    base = dict(args, nes=False)
    assert task_key(task_inputs(p.with_values({"nes.k_t": 5.0}), **base)) == task_key(task_inputs(p, **base))


def test_hash_covers_the_content_of_the_files_a_run_reads(tmp_path):
    """A profile or compliance file is named by its bytes: rewriting it under the same path is another run; a run
    without one keeps its key (no ``files`` entry)."""
    args = dict(nes=True, backend="ode", code="c0", pressure="wiebe", model_sha=None)
    p = default_params()
    assert "files" not in task_inputs(p, **args)
    path = tmp_path / "c.npz"
    np.savez(path, C=np.eye(9 * 17) * 1e-11, n_circ=8, n_axial=16)
    q = p.with_values({"lube.compliance_file": str(path)})
    k1 = task_key(task_inputs(q, **args))
    assert k1 == task_key(task_inputs(q, **args))
    np.savez(path, C=np.eye(9 * 17) * 2e-11, n_circ=8, n_axial=16)
    assert task_key(task_inputs(q, **args)) != k1
    assert set(task_inputs(q, **args)["files"]) == {"lube.compliance_file"}


def test_pressure_trace_changes_keys():
    spec = small_spec()
    b0, t0, _ = build_tasks(spec)
    tab = PressureTable(0.0, 1.0, np.linspace(1e5, 2e5, 721), np.zeros(721), "x.csv")
    b1, t1, _ = build_tasks(small_spec(pressure=tab))
    assert b0.key != b1.key and {t.key for t in t0}.isdisjoint({t.key for t in t1})
    assert len({t.key for t in t0}) == len(t0) == 12


# --------------------------------------------------------------------------- cache

def test_cache_failures_and_recompute(tmp_path):
    spec = small_spec()
    r1 = run_sweep(spec, tmp_path, workers=1, progress=False, runner=fake_runner)
    assert (r1.n_tasks, r1.n_computed, r1.n_cached, r1.n_failed) == (13, 13, 0, 2)
    ds = r1.dataset
    assert ds["status"].sel(k_t=20.0, c_t=0.01).values.tolist() == [0, 0]
    assert (ds["message"].sel(k_t=20.0, c_t=0.01).values == "step size underflow").all()
    assert np.isnan(ds["noi_top"].sel(k_t=20.0, c_t=0.01)).all()
    assert ds["noi_top"].sel(epsilon=10.0, k_t=30.0, c_t=0.0).values.tolist() == pytest.approx([111.0, 111.1])
    assert ds["cycle"].values.tolist() == [2, 3]
    # rerun: nothing computed, identical dataset (also on disk)
    r2 = run_sweep(spec, tmp_path, workers=1, progress=False, runner=fake_runner)
    assert r2.n_computed == 0 and r2.n_cached == 13
    xr.testing.assert_identical(r1.dataset, r2.dataset)
    with xr.open_dataset(tmp_path / "sweep.nc", engine="h5netcdf") as disk:
        xr.testing.assert_identical(disk.load(), r1.dataset)
    # retry the failed ones only
    r3 = run_sweep(spec, tmp_path, workers=1, progress=False, runner=fake_runner, retry_failed=True)
    assert r3.n_computed == 2
    # a changed input (engine speed) recomputes everything
    spec4 = SweepSpec(spec.params.with_values({"engine.rpm": 3500.0}), spec.grid)
    assert run_sweep(spec4, tmp_path, workers=1, progress=False, runner=fake_runner).n_computed == 13
    # a truncated cache file is treated as missing
    base, _, _ = build_tasks(spec)
    (tmp_path / "runs" / f"{base.key}.json").write_text('{"key": "x"')
    assert read_run(tmp_path, base.key) is None
    assert run_sweep(spec, tmp_path, workers=1, progress=False, runner=fake_runner).n_computed == 1
    assert not list((tmp_path / "runs").glob(".*.tmp"))


def test_process_pool_matches_serial(tmp_path):
    spec = small_spec()
    a = run_sweep(spec, tmp_path / "a", workers=1, progress=False, runner=fake_runner).dataset
    b = run_sweep(spec, tmp_path / "b", workers=2, progress=False, runner=fake_runner).dataset
    xr.testing.assert_identical(a, b)


def test_gather_marks_missing_runs(tmp_path):
    spec = small_spec()
    ds = gather(spec, tmp_path)
    assert (ds["status"].values == -1).all() and ds.attrs["baseline_status"] == "not run"


# --------------------------------------------------------------------------- real runs: SIGKILL and Dask

SWEEP_ARGS = ["sweep", "--cycles", "3", "--eval-cycles", "2", "--mass-ratios", "5,12.5", "--kt", "10:110:50",
              "--ct", "0:0.02:0.01", "--keep-history", "12.5:60:0.01", "--workers", "1", "--quiet"]


def _cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pistones.analysis.cli.main", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


@pytest.mark.slow
def test_sigkill_resume_identical(tmp_path):
    """Kill a real sweep mid-way with SIGKILL; the rerun computes only the missing runs."""
    killed = tmp_path / "killed"
    proc = _cli(SWEEP_ARGS + ["--out", str(killed)])
    runs = killed / "runs"
    deadline = time.time() + 120
    while time.time() < deadline:
        if runs.exists() and len(list(runs.glob("*.json"))) >= 4:
            break
        if proc.poll() is not None:
            pytest.fail(f"sweep finished before it could be killed: {proc.communicate()}")
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(runs.glob("*.json")))
    total = 1 + 2 * 3 * 3
    assert 4 <= done_before < total
    assert not (killed / "sweep.nc").exists()
    rerun = _cli(SWEEP_ARGS + ["--out", str(killed)])
    out, err = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, err
    summary = json.loads((killed / "sweep.json").read_text())
    assert summary["n_computed"] == total - done_before and summary["n_cached"] == done_before
    fresh = tmp_path / "fresh"
    p2 = _cli(SWEEP_ARGS + ["--out", str(fresh)])
    assert p2.wait(timeout=300) == 0
    with xr.open_dataset(killed / "sweep.nc", engine="h5netcdf") as a, \
            xr.open_dataset(fresh / "sweep.nc", engine="h5netcdf") as b:
        xr.testing.assert_identical(a.load(), b.load())
        assert (a["status"].values == 1).all() and np.isfinite(a["noi_top"].values).all()
    assert len(list((killed / "histories").glob("*.nc"))) == 2      # baseline + the kept design


@pytest.mark.slow
def test_dask_local_cluster_matches_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = small_spec(cycles=2, stat=1, grid=Grid((12.5,), (40.0, 80.0), (0.02,)))
    local = run_sweep(spec, tmp_path / "local", workers=1, progress=False).dataset
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        res = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert res.n_computed == 3 and res.n_failed == 0
    xr.testing.assert_identical(local, res.dataset)


def test_cli_bad_input_exit_2_nothing_written(tmp_path, capsys):
    from pistones.analysis.cli.main import main

    out = tmp_path / "o"
    for args in (["--kt", "1:2"], ["--ct", "0:-1:0.1"], ["--eval-cycles", "9", "--cycles", "5"],
                 ["--model", str(tmp_path / "missing.py")], ["--set", "nes.bogus=1"], ["--workers", "0"],
                 ["--keep-history", "1:2"]):
        assert main(["sweep", *args, "--out", str(out)]) == 2
        assert not out.exists()
    assert main(["select", "--results", str(tmp_path / "nothing")]) == 2
    assert main(["select", "--results", str(tmp_path), "--threshold", "2"]) == 2
    err = capsys.readouterr().err
    assert all(line.startswith("pistones: error:") for line in err.strip().splitlines())


def test_select_cli_on_a_sweep(tmp_path, capsys):
    from pistones.analysis.cli.main import main

    spec = small_spec(grid=Grid((0.5, 12.5), (10.0, 20.0, 30.0), (0.0, 0.01)))
    run_sweep(spec, tmp_path, workers=1, progress=False, runner=fake_runner)
    assert main(["select", "--results", str(tmp_path), "--no-plots", "--holdout", "0"]) == 0
    doc = json.loads((tmp_path / "selection.json").read_text())
    rec = {r["epsilon"]: r for r in doc["mass_ratios"]}
    # fake metrics are the baseline's + epsilon + 100 c_t - k_t/10: at 0.5 % the three c_t = 0 designs
    # and (30, 0.01) improve, (10, 0.01) is worse, (20, 0.01) failed; (30, 0) improves most
    assert rec[0.5]["n_feasible"]["last"] == 4 and rec[0.5]["n_failed"] == 1
    assert (rec[0.5]["optimum"]["k_t"], rec[0.5]["optimum"]["c_t"]) == (30.0, 0.0)
    assert rec[12.5]["optimum"]["na"] and rec[12.5]["paper"]["k_t"] == 80.0
    assert "Table 1" in capsys.readouterr().out
    assert (tmp_path / "table1.csv").read_text().count("\n") == 3
