"""Sweeps on a dask.distributed cluster (issue 27 items 1, 4, 7).

- a real ``distributed.LocalCluster`` sweep (two worker processes) that keeps histories (the default
  ``--keep-history paper`` with a paper optimum on the grid) gives the same sweep folder as
  the local run: ``sweep.nc``, every run file and every history byte for byte;
- a port where something that is not a Dask scheduler listens (a silent socket, an HTTP
  server; 127.0.0.1 only) is refused within a bounded time, exit 2, nothing written;
- a scheduler lost mid-sweep gives one line and exit 1, and a local resume finishes the
  sweep with the same results as an uninterrupted one;
- a worker that runs other pistones code is refused (exit 2, named) before the sweep and,
  joining later, at its first run (exit 1, nothing of it stored; issue 26 item 6).

LocalCluster with worker processes needs a real ``__main__`` file, so the cluster runs in a
subprocess from a script file.
"""
from __future__ import annotations

import http.server
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from pistones.analysis.cli import main
from pistones.analysis.study import executor

#: one baseline and the paper optimum (12.5, 80, 0.02), both keeping their history by default
SWEEP = ["sweep", "--mass-ratios", "12.5", "--kt", "80", "--ct", "0.02", "--cycles", "2", "--eval-cycles", "2",
         "--quiet"]

CLUSTER_SWEEP = textwrap.dedent("""
    import sys

    from distributed import LocalCluster

    from pistones.analysis.cli import main

    if __name__ == "__main__":
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                          host="127.0.0.1") as cluster:
            rc = main(sys.argv[1:] + ["--scheduler", cluster.scheduler_address])
        sys.exit(rc)
""")

#: a scheduler with one in-process worker; prints its address, then serves until killed
CLUSTER_ONLY = textwrap.dedent("""
    import time

    from distributed import LocalCluster

    if __name__ == "__main__":
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None, protocol="tcp",
                               host="127.0.0.1")
        print(cluster.scheduler_address, flush=True)
        while True:
            time.sleep(1)
""")


def _env():
    env = dict(os.environ)
    env.pop("PISTONES_DEBUG", None)
    return env


def _run_json(folder: Path) -> dict:
    out = {}
    for p in sorted((folder / "runs").glob("*.json")):
        doc = json.loads(p.read_text())
        doc["result"].pop("solve_s")                      # wall times differ
        out[p.name] = doc
    return out


def _same_folder(a: Path, b: Path, n_runs: int, n_hist: int) -> None:
    assert (a / "sweep.nc").read_bytes() == (b / "sweep.nc").read_bytes()
    ra = _run_json(a)
    assert ra == _run_json(b) and len(ra) == n_runs
    ha = sorted(p.name for p in (a / "histories").glob("*.nc"))
    assert ha == sorted(p.name for p in (b / "histories").glob("*.nc")) and len(ha) == n_hist
    for name in ha:
        assert (a / "histories" / name).read_bytes() == (b / "histories" / name).read_bytes()


@pytest.mark.slow
def test_local_cluster_sweep_with_histories_matches_local_run(tmp_path):
    local = tmp_path / "local"
    assert main([*SWEEP, "--workers", "1", "--out", str(local)]) == 0
    script = tmp_path / "cluster_sweep.py"
    script.write_text(CLUSTER_SWEEP)
    dist = tmp_path / "dask"
    r = subprocess.run([sys.executable, str(script), *SWEEP, "--out", str(dist)], capture_output=True, text=True,
                       timeout=300, env=_env())
    assert r.returncode == 0, r.stderr
    _same_folder(dist, local, n_runs=2, n_hist=2)
    assert json.loads((dist / "sweep.json").read_text())["scheduler"].startswith("tcp://127.0.0.1:")


def test_histories_written_under_an_active_client(tmp_path):
    """The cause of item 1: a NetCDF written while a default distributed.Client is active."""
    import numpy as np
    import xarray as xr
    from distributed import Client, LocalCluster

    from pistones.analysis.io import write_netcdf

    ds = xr.Dataset({"e_t": ("crank_angle_deg", np.arange(5.0))})
    with LocalCluster(n_workers=1, processes=False, dashboard_address=None, protocol="tcp", host="127.0.0.1") as cluster, \
            Client(cluster):                     # set as the default scheduler, as a user's session would
        write_netcdf(tmp_path / "h.nc", ds)
    with xr.open_dataset(tmp_path / "h.nc", engine="h5netcdf") as back:
        assert back["e_t"].values.tolist() == [0, 1, 2, 3, 4]


@pytest.fixture
def short_handshake(monkeypatch):
    monkeypatch.setattr(executor, "HANDSHAKE_TIMEOUT_S", 1.0)


def _refused(address: str, tmp_path: Path, capsys) -> tuple[str, float]:
    out = tmp_path / "out"
    t0 = time.monotonic()
    rc = main([*SWEEP, "--scheduler", address, "--out", str(out)])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert address in err
    assert not out.exists()
    return err, elapsed


def test_silent_socket_refused_within_bounded_time(tmp_path, capsys, short_handshake):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)                                     # the kernel accepts; nobody ever answers
    try:
        err, elapsed = _refused(f"tcp://127.0.0.1:{srv.getsockname()[1]}", tmp_path, capsys)
    finally:
        srv.close()
    assert "no Dask scheduler answered within 1 s" in err
    assert elapsed < 8.0


def test_http_server_refused_as_not_a_scheduler(tmp_path, capsys, short_handshake):
    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *a):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    th = threading.Thread(target=httpd.serve_forever, daemon=True)
    th.start()
    try:
        err, elapsed = _refused(f"tcp://127.0.0.1:{httpd.server_address[1]}", tmp_path, capsys)
    finally:
        httpd.shutdown()
        httpd.server_close()
    assert "Dask scheduler" in err
    assert elapsed < 8.0


#: enough runs of enough cycles that the scheduler can be killed after the first is stored
LOST = ["sweep", "--mass-ratios", "10", "--kt", "10:110:10", "--ct", "0.01", "--cycles", "12", "--eval-cycles", "2",
        "--keep-history", "none", "--quiet"]


@pytest.mark.slow
def test_lost_scheduler_one_line_exit_1_then_local_resume(tmp_path):
    script = tmp_path / "cluster_only.py"
    script.write_text(CLUSTER_ONLY)
    cluster = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                               text=True, env=_env())
    out = tmp_path / "sweep"
    try:
        address = cluster.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), address
        job = subprocess.Popen([sys.executable, "-m", "pistones.analysis.cli", *LOST, "--scheduler", address,
                                "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=_env())
        deadline = time.time() + 120
        while not list(out.glob("runs/*.json")):
            assert time.time() < deadline and job.poll() is None, job.communicate()
            time.sleep(0.05)
    finally:
        cluster.send_signal(signal.SIGKILL)            # the scheduler and its worker vanish
        cluster.wait()
    _, err = job.communicate(timeout=120)
    err = err.strip()
    assert job.returncode == 1, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "scheduler" in err and "resume" in err
    assert not (out / "sweep.nc").exists()
    n_stored = len(list((out / "runs").glob("*.json")))
    assert 1 <= n_stored < 12
    # the local resume finishes the job and matches an uninterrupted local sweep
    assert main([*LOST, "--workers", "1", "--out", str(out)]) == 0
    ref = tmp_path / "ref"
    assert main([*LOST, "--workers", "1", "--out", str(ref)]) == 0
    _same_folder(out, ref, n_runs=12, n_hist=0)


class _FakeClient:
    """Stands in for ``distributed.Client.run``: each worker's reply to ``worker_code_versions``."""

    def __init__(self, replies):
        self.replies = replies

    def run(self, fn, *args):
        assert fn is executor.worker_code_versions
        return self.replies


def test_worker_with_other_code_is_refused_naming_it():
    """A worker that runs another commit would fill the cache with runs of the wrong code: exit 2, named."""
    from pistones.models.params import ParameterError

    ours = executor.worker_code_versions(["ode"])
    same = _FakeClient({"tcp://10.0.0.8:4001": dict(ours)})
    executor.check_worker_versions(same, ours, "tcp://h:8786")              # the same code: accepted
    other = _FakeClient({"tcp://10.0.0.8:4001": dict(ours), "tcp://10.0.0.9:4002": {"ode": "0123456789abcdef"}})
    with pytest.raises(ParameterError) as err:
        executor.check_worker_versions(other, ours, "tcp://h:8786")
    msg = str(err.value)
    assert "tcp://10.0.0.9:4002" in msg and "0123456789abcdef" in msg and ours["ode"] in msg
    assert "\n" not in msg


def test_checked_run_refuses_a_worker_with_other_code_before_running():
    """A worker that joins later is checked at its first run: CodeMismatch, the run never computed;
    the sweep turns it into one line, exit 1 (a fault), the stored runs kept."""
    from pistones.analysis.study.cache import Task

    calls = []
    task = Task(key="k", params=None, nes=False, design=None)
    with pytest.raises(executor.CodeMismatch, match="install the same commit"):
        executor.checked_run(calls.append, {"ode": "0123456789abcdef"}, task)
    assert calls == []
    ours = executor.worker_code_versions(["ode"])
    assert executor.checked_run(lambda t: {"status": "ok", "key": t.key}, ours, task) == {"status": "ok", "key": "k"}

    class Fut:                                   # a finished future whose task raised CodeMismatch
        status = "error"

        def exception(self):
            return executor.CodeMismatch("a worker runs pistones code x (ode), this sweep y: install the same commit")
    with pytest.raises(executor.SchedulerLost) as lost:
        executor._dask_result(Fut(), "tcp://h:8786", 3, 10)
    assert "install the same commit" in str(lost.value) and "3 of 10 runs" in str(lost.value)
