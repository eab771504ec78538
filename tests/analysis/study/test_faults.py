"""Faults (issue 15): disk full, kill -9 and resume, corrupt files of every kind, two writers.

A fault gives a one-line error and exit status 1, leaves nothing corrupt, and the same
command run again resumes the job; a corrupt cache file is named, ignored and recomputed.
"""
from __future__ import annotations

import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pistones.analysis import io as pio
from pistones.analysis.cli import main
from pistones.analysis.guards import TEMP_RE, WriteFault, remove_stale_temps
from pistones.analysis.lock import LOCK_NAME, FolderLock
from pistones.analysis.study.cache import Task, read_run
from pistones.analysis.study.executor import run_task
from pistones.analysis.study.grid import Grid
from pistones.analysis.study.sweep import SweepSpec, build_tasks, run_sweep
from pistones.models import default_params

#: a small real sweep: 1 baseline + 2 x 2 x 2 designs of 3 cycles (about 2 s of computing)
SWEEP = ["sweep", "--cycles", "3", "--eval-cycles", "2", "--mass-ratios", "5,12.5", "--kt", "10:60:50",
         "--ct", "0:0.01:0.01", "--keep-history", "12.5:60:0.01", "--workers", "1", "--quiet"]
N_TASKS = 1 + 2 * 2 * 2


def _sweep(out: Path, capsys=None) -> tuple[int, str]:
    rc = main(SWEEP + ["--out", str(out)])
    err = capsys.readouterr().err if capsys is not None else ""
    return rc, err


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted sweep: its files are what every resumed sweep must reproduce."""
    out = tmp_path_factory.mktemp("reference") / "sweep"
    assert main(SWEEP + ["--out", str(out)]) == 0
    return out


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if TEMP_RE.match(p.name)]


def _same_results(a: Path, b: Path) -> None:
    assert (a / "sweep.nc").read_bytes() == (b / "sweep.nc").read_bytes()
    ra = sorted(p.name for p in (a / "runs").glob("*.json"))
    assert ra == sorted(p.name for p in (b / "runs").glob("*.json")) and len(ra) == N_TASKS
    for name in ra:
        ja = json.loads((a / "runs" / name).read_text())
        jb = json.loads((b / "runs" / name).read_text())
        ja["result"].pop("solve_s"), jb["result"].pop("solve_s")       # wall times differ
        assert ja == jb


# --------------------------------------------------------------------------- disk full

def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                           capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


@pytest.fixture
def small_disk(tmp_path):
    """A 32 MiB tmpfs (root only); skipped where mounting is not allowed."""
    mnt = tmp_path / "disk"
    if not _tmpfs(mnt, "32m"):
        pytest.skip("cannot mount a tmpfs here (the ENOSPC-injection tests cover this)")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _fill(disk: Path, leave: int) -> Path:
    """Fill ``disk`` leaving about ``leave`` bytes free."""
    filler = disk / "filler"
    free = shutil.disk_usage(disk).free
    with open(filler, "wb") as fh:
        fh.write(b"\0" * max(0, free - leave))
    return filler


@pytest.mark.slow
def test_disk_full_on_tmpfs_at_several_points_then_resumes(small_disk, reference, capsys):
    """Fill a real (tmpfs) disk to several levels: each sweep stops with one line and exit 1
    (never a crash), leaves only complete files, and the last one, with room, resumes."""
    out = small_disk / "sweep"
    sizes = sum(p.stat().st_size for p in reference.rglob("*") if p.is_file())
    stops = 0
    for leave in (30_000, 1_100_000, 1_500_000, 3_700_000, sizes + (1 << 20) + 400_000):
        filler = _fill(small_disk, leave)
        rc, err = _sweep(out, capsys)
        filler.unlink()
        assert rc in (0, 1), err
        assert "Traceback" not in err
        if rc == 1:
            stops += 1
            line = err.strip().splitlines()
            assert len(line) == 1 and "disk" in line[0], err
        assert not _temps(small_disk)
        for p in (out / "runs").glob("*.json") if (out / "runs").exists() else []:
            assert read_run(out, p.stem) is not None, p              # every stored run is complete
    assert stops >= 2
    rc, err = _sweep(out, capsys)
    assert rc == 0, err
    _same_results(out, reference)


def test_disk_full_at_sweep_nc_exit_1_names_it_then_resumes(tmp_path, reference, capsys, monkeypatch):
    from pistones.analysis import guards

    real = guards.free_bytes
    monkeypatch.setattr(guards, "free_bytes", lambda path: 1000 if getattr(guards, "_nc", False) else real(path))
    real_ensure = guards.ensure_space

    def ensure(path, size, margin=guards.SPACE_MARGIN):
        guards._nc = Path(path).name == "sweep.nc"
        try:
            return real_ensure(path, size, margin)
        finally:
            guards._nc = False

    monkeypatch.setattr(guards, "ensure_space", ensure)
    out = tmp_path / "sweep"
    rc, err = _sweep(out, capsys)
    monkeypatch.undo()
    line = err.strip().splitlines()
    assert rc == 1 and len(line) == 1 and "sweep.nc" in line[0] and "disk space" in line[0]
    assert not (out / "sweep.nc").exists() and not _temps(out)
    rc, err = _sweep(out, capsys)
    assert rc == 0 and json.loads((out / "sweep.json").read_text())["n_computed"] == 0
    _same_results(out, reference)


def test_enospc_injected_during_write_is_a_write_fault(tmp_path, monkeypatch):
    target = tmp_path / "doc.json"
    pio.write_json(target, {"a": 1})
    real_open = open

    class Full:
        def __init__(self, f):
            self.f = f

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, k):
            return getattr(self.f, k)

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

    monkeypatch.setattr("builtins.open", lambda p, mode="r", *a, **k: Full(real_open(p, mode, *a, **k))
                        if "w" in mode else real_open(p, mode, *a, **k))
    with pytest.raises(WriteFault, match="disk full"):
        pio.write_json(target, {"a": 2})
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"a": 1}          # the old file is intact
    assert not _temps(tmp_path)


def test_enospc_injected_in_a_sweep_exit_1_one_line(tmp_path, capsys, monkeypatch, reference):
    out = tmp_path / "sweep"
    calls = {"n": 0}
    real = pio.atomic_write

    def failing(path, write):
        calls["n"] += 1
        if calls["n"] == 5:                       # the fifth file of the sweep
            def full(p):
                raise OSError(errno.ENOSPC, "No space left on device")
            return real(path, full)
        return real(path, write)

    monkeypatch.setattr(pio, "atomic_write", failing)
    rc, err = _sweep(out, capsys)
    monkeypatch.undo()
    assert rc == 1 and len(err.strip().splitlines()) == 1 and "disk full" in err and "Traceback" not in err
    assert not _temps(out)
    rc, err = _sweep(out, capsys)
    assert rc == 0
    _same_results(out, reference)


def test_no_space_check_refuses_before_h5py_writes(tmp_path, monkeypatch):
    """The NetCDF is built in memory: with too little space nothing reaches the disk."""
    from pistones.analysis import guards

    monkeypatch.setattr(guards, "free_bytes", lambda path: 1000)
    ds = xr.Dataset({"a": ("x", np.arange(1000.0))})
    with pytest.raises(WriteFault, match="not enough disk space"):
        pio.write_netcdf(tmp_path / "x.nc", ds)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- kill -9

def _restore_sigint() -> None:
    # a command started from a terminal, even when the tests run as a background job (whose
    # shell starts them with SIGINT ignored, which the child would inherit)
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli(args):
    return subprocess.Popen([sys.executable, "-m", "pistones.analysis.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_restore_sigint)


@pytest.mark.slow
def test_kill_9_at_random_points_then_resume_byte_identical(tmp_path, reference):
    out = tmp_path / "killed"
    rng = random.Random(15)
    kills = 0
    for _ in range(5):
        proc = _cli(SWEEP + ["--out", str(out)])
        time.sleep(rng.uniform(0.5, 6.0))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            kills += 1
        proc.communicate()
        for p in (out / "runs").glob("*.json") if (out / "runs").exists() else []:
            assert read_run(out, p.stem) is not None, p      # never a half-written run
    assert kills >= 1
    proc = _cli(SWEEP + ["--out", str(out)])
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    _same_results(out, reference)
    assert not _temps(out)


def test_stale_temp_files_removed_at_next_start(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / "runs").mkdir()
        stale = [tmp_path / f".sweep.nc.tmp-{dead.pid}-abc123", tmp_path / "runs" / f".k.json.tmp-{dead.pid}-x_y"]
        keep = [tmp_path / f".sweep.nc.tmp-{live.pid}-abc123", tmp_path / "notes.tmp-1-2", tmp_path / "user.txt"]
        for p in stale + keep:
            p.write_text("x")
        removed = remove_stale_temps(tmp_path)
        assert sorted(removed) == sorted(stale)
        assert all(p.exists() for p in keep) and not any(p.exists() for p in stale)
    finally:
        live.kill()
        live.wait()


# --------------------------------------------------------------------------- corrupt files

CORRUPT_RUNS = {
    "truncated": lambda text: text[: len(text) // 2],
    "empty": lambda text: "",
    "garbage": lambda text: "\x00\x01garbage\xff",
    "binary": None,
    "list": lambda text: "[]",
    "null": lambda text: "null",
    "number": lambda text: "42",
    "empty_object": lambda text: "{}",
    "wrong_key": lambda text: text.replace('"key": "', '"key": "x'),
    "bad_status": lambda text: text.replace('"status": "ok"', '"status": "maybe"'),
    "result_list": lambda text: json.dumps({**json.loads(text), "result": []}),
    "metrics_short": lambda text: json.dumps({**json.loads(text), "result": {
        **json.loads(text)["result"], "metrics": {"noi_top": [1.0]}}}),
    "metric_strings": lambda text: json.dumps({**json.loads(text), "result": {
        **json.loads(text)["result"], "metrics": {"noi_top": ["a", "b"]}}}),
}


@pytest.mark.parametrize("kind", sorted(CORRUPT_RUNS))
def test_corrupt_run_file_is_named_and_recomputed(kind, tmp_path, reference, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    victim = sorted((out / "runs").glob("*.json"))[3]
    f = CORRUPT_RUNS[kind]
    if f is None:
        victim.write_bytes(bytes(range(256)))
    else:
        victim.write_text(f(victim.read_text()))
    from pistones.analysis.study import cache as sw

    sw._WARNED.clear()
    rc, err = _sweep(out, capsys)
    assert rc == 0, err
    assert victim.name in err and "corrupt" in err and "Traceback" not in err
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["n_computed"] == 1 and summary["n_cached"] == N_TASKS - 1
    _same_results(out, reference)


@pytest.mark.parametrize("kind", ["truncated", "empty", "garbage"])
def test_corrupt_history_is_noticed_and_recomputed(kind, tmp_path, reference, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    hist = sorted((out / "histories").glob("*.nc"))
    assert len(hist) == 2
    good = hist[0].read_bytes()
    hist[0].write_bytes({"truncated": good[: len(good) // 3], "empty": b"", "garbage": b"garbage" * 100}[kind])
    from pistones.analysis.study import cache as sw

    sw._WARNED.clear()
    rc, err = _sweep(out, capsys)
    assert rc == 0 and hist[0].name in err
    assert json.loads((out / "sweep.json").read_text())["n_computed"] == 1
    with xr.open_dataset(hist[0], engine="h5netcdf") as ds:
        assert np.isfinite(ds["e_t"].values).all()


@pytest.mark.parametrize("kind", ["truncated", "empty", "garbage"])
def test_corrupt_sweep_nc_refused_by_select_and_rewritten_by_sweep(kind, tmp_path, reference, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    nc = out / "sweep.nc"
    good = nc.read_bytes()
    nc.write_bytes({"truncated": good[: len(good) // 2], "empty": b"", "garbage": b"x" * 5000}[kind])
    rc = main(["select", "--results", str(out), "--no-plots", "--out", str(tmp_path / "sel")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "sweep.nc" in err and not (tmp_path / "sel").exists()
    rc, err = _sweep(out, capsys)
    assert rc == 0 and nc.read_bytes() == good


def test_corrupt_lock_and_manifest_files_are_harmless(tmp_path, reference, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    (out / LOCK_NAME).write_bytes(b"\xff garbage")
    (out / ".pistones-outputs-sweep.json").write_text("[1, 2")
    rc, err = _sweep(out, capsys)
    assert rc == 0, err
    _same_results(out, reference)


# --------------------------------------------------------------------------- two writers

def test_second_writer_exits_2_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "sweep"
    with FolderLock(out, "pistones sweep --out elsewhere"):
        n_before = sorted(p.name for p in out.iterdir())
        rc, err = _sweep(out, capsys)
        assert rc == 2 and len(err.strip().splitlines()) == 1
        assert f"PID {os.getpid()}" in err and "pistones sweep --out elsewhere" in err
        assert sorted(p.name for p in out.iterdir()) == n_before          # nothing written
        rc = main(["optimise", "--budget", "4", "--pop-size", "4", "--cycles", "2", "--eval-cycles", "2",
                   "--quiet", "--no-plots", "--workers", "1", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and f"PID {os.getpid()}" in err
    rc, err = _sweep(out, capsys)                  # released: the folder is free again
    assert rc == 0, err


@pytest.mark.slow
def test_lock_of_another_process_and_stale_lock_takeover(tmp_path, capsys):
    out = tmp_path / "sweep"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pistones.analysis.lock import FolderLock\n"
        f"l = FolderLock({str(out)!r}, 'pistones sweep (holder)').acquire()\n"
        "print('locked', flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        rc, err = _sweep(out, capsys)
        assert rc == 2 and f"PID {holder.pid}" in err and "holder" in err
    finally:
        holder.send_signal(signal.SIGKILL)                  # dies holding the lock
        holder.wait()
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == holder.pid     # stale record left behind
    rc, err = _sweep(out, capsys)                           # taken over
    assert rc == 0, err
    assert (out / LOCK_NAME).read_text() == ""             # released after the sweep


@pytest.mark.slow
def test_two_concurrent_sweeps_one_refused(tmp_path):
    out = tmp_path / "sweep"
    # long enough (44 runs of 30 cycles) for the second sweep to start while the first runs
    a = _cli(SWEEP + ["--cycles", "30", "--kt", "10:110:10", "--out", str(out)])
    deadline = time.time() + 60
    while not (out / LOCK_NAME).exists() or not (out / LOCK_NAME).read_text():
        assert time.time() < deadline and a.poll() is None
        time.sleep(0.02)
    b = _cli(SWEEP + ["--mass-ratios", "7.5", "--out", str(out)])
    _, err_b = b.communicate(timeout=120)
    _, err_a = a.communicate(timeout=300)
    assert a.returncode == 0, err_a
    assert b.returncode == 2 and f"PID {a.pid}" in err_b and len(err_b.strip().splitlines()) == 1, err_b
    with xr.open_dataset(out / "sweep.nc", engine="h5netcdf") as ds:
        assert ds["epsilon"].values.tolist() == [5.0, 12.5]       # the first writer's grid, intact


# --------------------------------------------------------------------------- failed runs, stale outputs

def test_failed_run_reports_null_not_zero(monkeypatch):
    """A run stopped in cycle 2 of 3: cycle 1 keeps its values, cycles 2-3 are null (never 0)."""
    from pistones.analysis.backends.ode import run as sim

    p = default_params().with_values({"run.cycles": 3, "run.stat_cycles": 3})
    # ~4,500 step attempts per cycle at the default tolerance (docs/benchmarks.md): a budget of 3 x 2,000 ends in cycle 2
    monkeypatch.setattr(sim, "MAX_STEPS_PER_CYCLE", 2000)
    task = Task(key="x", params=p, nes=True, design=(12.5, 80.0, 0.02))
    rec = run_task(task)
    assert rec["status"] == "failed" and "too many steps" in rec["message"]
    assert rec["cycles"] == [1, 2, 3]
    for m in ("noi_top", "noi_bottom", "power_loss_mean", "et_ts", "et_acc_max"):
        vals = rec["metrics"][m]
        assert vals[1] is None and vals[2] is None, (m, vals)
        assert vals[0] is not None, (m, vals)
    monkeypatch.setattr(sim, "MAX_STEPS_PER_CYCLE", 10)        # fails in cycle 1: everything null
    rec = run_task(task)
    assert all(v is None for m in ("noi_top", "noi_bottom", "power_loss_mean") for v in rec["metrics"][m])


@pytest.mark.slow
def test_reused_out_keeps_no_stale_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["simulate", "--backend", "ode", "--cycles", "2", "--out", str(out)]
    assert main(base + ["--compare"]) == 0
    assert (out / "summary_2dof.json").exists() and (out / "eccentricities.png").exists()
    (out / "my_notes.txt").write_text("mine")                    # a user's file: never touched
    assert main(base + ["--no-plots"]) == 0
    names = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert names == {"summary.json", "timeseries.nc", "my_notes.txt"}
    assert main(base + ["--no-plots", "--format", "csv"]) == 0
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == {"summary.json", "timeseries.csv",
                                                                           "my_notes.txt"}


def test_sweep_cache_survives_a_different_grid(tmp_path, reference, capsys):
    """The run cache is not an output to prune: a later sweep with another grid keeps it."""
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    n = len(list((out / "runs").glob("*.json")))
    rc = main(SWEEP + ["--mass-ratios", "5", "--kt", "10", "--ct", "0", "--keep-history", "none", "--out", str(out)])
    assert rc == 0
    assert len(list((out / "runs").glob("*.json"))) == n
    assert (out / "sweep.nc").exists() and (out / "sweep.json").exists()


def test_size_caps_report_time_and_memory(tmp_path, capsys):
    rc = main(["sweep", "--mass-ratios", "1:100:0.01", "--kt", "0:1000:0.1", "--ct", "0:1:0.1",
               "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "designs" in err and "memory" in err and "estimated" in err and "--max-designs" in err
    rc = main(["optimise", "--pop-size", "1000000", "--budget", "1000000", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "TiB" in err and "memory" in err
    assert not (tmp_path / "x").exists()


def test_model_script_raising_refused_before_any_run(tmp_path, capsys):
    script = tmp_path / "broken.py"
    script.write_text("def build(mbs, params, table, **kw):\n    raise SystemExit(3)\n")
    rc = main(SWEEP + ["--model", str(script), "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert rc == 2 and "broken.py" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s").exists()


def test_legacy_temp_files_removed_by_the_sweep(tmp_path, reference, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    old = out / "runs" / ".abc.json.k3j_x9a2.tmp"          # mkstemp name of earlier versions
    old.write_text("{")
    assert _sweep(out, capsys)[0] == 0 and not old.exists()


def test_valid_model_scripts_pass_the_up_front_check():
    from pistones.analysis.backends.exudyn.run import DEFAULT_SCRIPTS
    from pistones.analysis.backends.exudyn.scripts import check_model_script

    for nes, script in DEFAULT_SCRIPTS.items():
        check_model_script(script, default_params(), nes_models=(nes,))


# --------------------------------------------------------------------------- Ctrl-C

def test_interrupt_inside_compiled_code_is_not_a_failed_design(monkeypatch):
    """Ctrl-C in numba code arrives as SystemError caused by KeyboardInterrupt: stop, record nothing."""
    from pistones.analysis.study import executor as sw

    task = build_tasks(SweepSpec(params=default_params(), grid=Grid((5.0,), (10.0,), (0.0,))))[0]

    def interrupted(_task, *_store):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("CPUDispatcher(<function integrate>) returned a result with an exception set") from ki
    monkeypatch.setattr(sw, "_simulate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_task(task)

    def broken(_task, *_store):
        raise SystemError("a genuine failure")
    monkeypatch.setattr(sw, "_simulate", broken)
    rec = run_task(task)
    assert rec["status"] == "failed" and "genuine failure" in rec["message"]


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_stops_the_sweep_exit_130_then_resumes(tmp_path, reference, workers):
    out = tmp_path / "interrupted"
    args = [a if a != "1" or i == 0 or SWEEP[i - 1] != "--workers" else workers for i, a in enumerate(SWEEP)]
    proc = _cli(args + ["--out", str(out)])
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs").is_dir() and len(list((out / "runs").glob("*.json"))) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep finished before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "pistones: interrupted" and "Traceback" not in err
    runs = list((out / "runs").glob("*.json"))
    assert 2 <= len(runs) < N_TASKS
    for p in runs:                                    # what was stored is finished and not "failed"
        assert read_run(out, p.stem)["result"]["status"] == "ok", p
    assert not (out / "sweep.nc").exists()
    proc = _cli(SWEEP + ["--out", str(out)])
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    _same_results(out, reference)


# --------------------------------------------------------------------------- Ctrl-C in Exudyn (issue 27 item 5)

#: a shipped model script plus a load user function that sends this process SIGINT during
#: the solve: a real Ctrl-C arriving inside an Exudyn user function. ``PISTONES_TEST_SIGINT``
#: is ``SOLVE:T1,T2,...`` -- in the SOLVE-th solve of the process (1-based), at those times (s)
SIGINT_SCRIPT = '''
import os
import signal

from exudyn.itemInterface import LoadCoordinate, MarkerNodeCoordinate

from pistones.models.{base} import build as _build


def build(mbs, params, table, **kw):
    model = _build(mbs, params, table, **kw)
    node = next(i for i in range(mbs.systemData.NumberOfNodes()) if mbs.GetNode(i).get("nodeType") != "PointGround")
    marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
    spec = os.environ.get("PISTONES_TEST_SIGINT", "")
    state = {{"solve": None, "sent": 0}}

    def poke(mbs_, t, load):
        if state["solve"] is None:                     # the first call: this system's solve starts
            n = int(os.environ.get("PISTONES_TEST_SOLVES", "0")) + 1
            os.environ["PISTONES_TEST_SOLVES"] = str(n)
            state["solve"] = n
        if spec:
            which, times = spec.split(":")
            times = [float(x) for x in times.split(",")]
            if state["solve"] == int(which) and state["sent"] < len(times) and t >= times[state["sent"]]:
                state["sent"] += 1
                os.kill(os.getpid(), signal.SIGINT)
        return 0.0

    model.sigint_poke = poke                           # referenced while the system lives
    mbs.AddLoad(LoadCoordinate(markerNumber=marker, load=0.0, loadUserFunction=poke))
    return model
'''


def _sigint_script(tmp_path: Path, base: str) -> Path:
    p = tmp_path / f"sigint_{base}.py"
    p.write_text(SIGINT_SCRIPT.format(base=base))
    return p


def test_ctrl_c_in_exudyn_simulate_exit_130_writes_nothing(tmp_path, monkeypatch, capsys):
    _restore_sigint()
    monkeypatch.setenv("PISTONES_TEST_SIGINT", "1:0.005")
    monkeypatch.setenv("PISTONES_TEST_SOLVES", "0")
    out = tmp_path / "out"
    rc = main(["simulate", "--model", str(_sigint_script(tmp_path, "piston_2dof")), "--cycles", "2", "--no-plots",
               "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 130, cap.err
    assert cap.err.strip().splitlines()[-1] == "pistones: interrupted"
    assert "USER FUNCTION" not in cap.out + cap.err and "Traceback" not in cap.err
    assert not out.exists()                           # no summary.json, no timeseries.nc
    assert os.environ["PISTONES_TEST_SOLVES"] == "1"   # the signal came during the solve


@pytest.mark.slow
def test_ctrl_c_twice_in_exudyn_sweep_stores_no_failed_run_then_identical_resume(tmp_path, monkeypatch, capsys):
    _restore_sigint()
    script = _sigint_script(tmp_path, "piston_nes")
    args = ["sweep", "--model", str(script), "--mass-ratios", "12.5", "--kt", "80", "--ct", "0.02", "--cycles", "2",
            "--eval-cycles", "2", "--keep-history", "none", "--workers", "1", "--quiet"]
    out = tmp_path / "interrupted"
    # the second solve (the design after the baseline) gets two Ctrl-Cs: the first only asks
    # the sweep to stop, the second abandons the run in progress
    monkeypatch.setenv("PISTONES_TEST_SIGINT", "2:0.005,0.01")
    monkeypatch.setenv("PISTONES_TEST_SOLVES", "0")
    rc = main([*args, "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 130, cap.err
    assert "USER FUNCTION" not in cap.out + cap.err
    runs = list((out / "runs").glob("*.json"))
    assert len(runs) == 1                              # the baseline, finished before the Ctrl-Cs
    assert all(read_run(out, p.stem)["result"]["status"] == "ok" for p in runs)
    assert not (out / "sweep.nc").exists()
    monkeypatch.delenv("PISTONES_TEST_SIGINT")
    assert main([*args, "--out", str(out)]) == 0
    assert "failed 0" in capsys.readouterr().out
    ref = tmp_path / "ref"
    assert main([*args, "--out", str(ref)]) == 0
    assert (out / "sweep.nc").read_bytes() == (ref / "sweep.nc").read_bytes()


# --------------------------------------------------------------------------- issue 27 item 10

@pytest.mark.parametrize("content", [False, True])
def test_run_file_replaced_by_a_folder_does_not_block_the_resume(tmp_path, reference, capsys, content):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    victim = sorted((out / "runs").glob("*.json"))[0]
    victim.unlink()
    victim.mkdir()
    if content:
        (victim / "notes.txt").write_text("someone's notes\n")
    (out / "sweep.nc").unlink()
    rc, err = _sweep(out, capsys)
    assert rc == 0, err
    assert "was a folder" in err and victim.name in err
    _same_results(out, reference)
    if content:                                     # moved aside, not deleted
        aside = list((out / "runs").glob(f"{victim.name}.moved-aside-*"))
        assert len(aside) == 1 and (aside[0] / "notes.txt").read_text() == "someone's notes\n"


def test_failed_simulation_says_so_on_stderr(tmp_path, capsys):
    """A run the integrator cannot finish: exit 1 and one line on stderr naming the reason (not stdout only)."""
    rc = main(["simulate", "--backend", "ode", "--cycles", "2", "--no-plots", "--set", "piston.i_pis=1e-15",
               "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 1
    lines = [ln for ln in err.splitlines() if "run failed" in ln]
    assert len(lines) == 1 and lines[0].startswith("pistones: simulate: the 2-DOF run failed: "), err
    assert "summary.json" in lines[0]


def test_history_memory_estimate_refuses_runs_that_cannot_fit():
    """Item 8: the estimate (kept cycles x samples x channels x 8 B x copies) against the machine's memory."""
    from pistones.analysis import guards
    from pistones.models.params import ParameterError

    p = default_params()
    gib = 1 << 30
    need = guards.history_bytes(p)                    # 60 cycles at 0.1 deg, all evaluated
    assert need == 60 * 7200 * guards.HISTORY_CHANNELS * 8 * guards.HISTORY_COPIES
    guards.check_run_memory(p, memory=16 * gib)       # the default run fits a small machine
    big = p.with_values({"run.cycles": 2000, "run.output_step_deg": 0.01}, source="test")
    with pytest.raises(ParameterError, match=r"run.cycles = 2000 at run.output_step_deg = 0.01 needs an estimated "
                                             r"83.7 GiB of memory for its history, more than 80% of this machine's 16 GiB"):
        guards.check_run_memory(big, memory=16 * gib)
    # a sweep's run keeps only its evaluated cycles: 100,000 cycles with 2 evaluated is small
    long = p.with_values({"run.cycles": 100_000, "run.stat_cycles": 2}, source="test")
    assert guards.history_bytes(long, store="none", evaluate="stats") < 0.1 * gib
    with pytest.raises(ParameterError, match="run.cycles = 100000"):
        guards.check_run_memory(long, memory=16 * gib)   # simulate keeps every cycle it evaluates
