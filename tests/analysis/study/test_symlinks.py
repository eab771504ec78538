"""No path outside ``--out`` is ever written, truncated or deleted (issue 27 items 2-3).

For each command below, a first run lists every file and folder it touches in a fresh
output folder. Then, for each of those paths in turn, a fresh folder gets a symbolic link
planted at that path, leading outside (to a file or a folder of "someone else's" data), and
the command is run again. Whatever the command does with the link (replaces it, refuses
it with exit status 2 and one line), the data outside must be byte-for-byte unchanged.
The stale-output pruning gets the same treatment through symlinked sub-folders and
planted manifest entries.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from pistones.analysis.cli import main
from pistones.analysis.lock import LOCK_NAME, FolderLock

SIMULATE = ["simulate", "--backend", "ode", "--cycles", "2", "--no-plots"]
SWEEP = ["sweep", "--mass-ratios", "10", "--kt", "50", "--ct", "0.01", "--cycles", "2", "--eval-cycles", "2",
         "--keep-history", "10:50:0.01", "--quiet", "--workers", "1"]
SELECT = ["select", "--no-plots", "--holdout", "0"]
OPTIMISE = ["optimise", "--budget", "4", "--pop-size", "4", "--cycles", "2", "--eval-cycles", "2", "--no-plots",
            "--quiet", "--workers", "1"]


def _snapshot(root: Path) -> dict:
    """Every path under ``root`` with its bytes (files) or None (folders), links not followed."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            out[str(p.relative_to(root))] = None if p.is_dir() else p.read_bytes()
    return out


def _victims(tmp: Path) -> tuple[Path, Path]:
    vf = tmp / "outside" / "victim.txt"
    vd = tmp / "outside" / "shared"
    vd.mkdir(parents=True)
    vf.write_text("someone else's file\n" * 10)
    (vd / "notes.txt").write_text("keep me\n")
    (vd / "sub").mkdir()
    (vd / "sub" / "x.png").write_bytes(b"\x89PNG not really")
    return vf, vd


def _touched(folder: Path) -> list[str]:
    """Relative paths a run left in ``folder`` (files and folders), deepest first."""
    paths = [str(p.relative_to(folder)) for p in folder.rglob("*")]
    return sorted(paths, key=lambda r: (-r.count("/"), r))


def _run(argv, capsys) -> tuple[int, str]:
    rc = main(argv)
    return rc, capsys.readouterr().err


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "sweep"
    assert main([*SWEEP, "--out", str(out)]) == 0
    return out


def _cases(name, tmp_path_factory, sweep_dir):
    """(argv maker, pre-state copier) of each command."""
    if name == "select":
        return (lambda d: [*SELECT, "--results", str(d)]), (lambda d: shutil.copytree(sweep_dir, d, symlinks=True))
    argv = {"simulate": SIMULATE, "sweep": SWEEP, "optimise": OPTIMISE}[name]
    return (lambda d: [*argv, "--out", str(d)]), (lambda d: d.mkdir(parents=True))


@pytest.mark.parametrize("command", ["simulate", "sweep", "select", "optimise"])
def test_symlink_at_every_touched_path_never_reaches_outside(command, tmp_path, sweep_dir, capsys):
    argv_of, prepare = _cases(command, None, sweep_dir)
    ref = tmp_path / "ref"
    prepare(ref)
    before = set(_snapshot(ref))
    rc, err = _run(argv_of(ref), capsys)
    assert rc == 0, err
    touched = [r for r in _touched(ref) if r not in before or r == LOCK_NAME]
    assert LOCK_NAME in touched and len(touched) >= 3
    results = {}
    for i, rel in enumerate(touched):
        d = tmp_path / f"case{i}"
        prepare(d)
        vf, vd = _victims(tmp_path / f"v{i}")
        target = d / rel
        is_dir = (ref / rel).is_dir()
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        elif target.exists() or target.is_symlink():
            target.unlink()
        target.parent.mkdir(parents=True, exist_ok=True)
        target.symlink_to(vd if is_dir else vf, target_is_directory=is_dir)
        outside = _snapshot(vf.parent)
        rc, err = _run(argv_of(d), capsys)
        lines = [ln for ln in err.strip().splitlines() if "warning" not in ln and "note" not in ln]
        results[rel] = rc
        assert rc in (0, 2), (rel, rc, err)
        if rc == 2:
            assert len(lines) == 1 and "Traceback" not in err, (rel, err)
            assert rel.split("/")[0] in err or str(d) in err, (rel, err)
        assert _snapshot(vf.parent) == outside, f"{command}: a link at {rel} let the command change outside data"
    # the lock link and a symlinked cache folder are refused; a file link is replaced by the real output
    assert results[LOCK_NAME] == 2
    if command == "sweep":
        assert results["runs"] == 2 and results["histories"] == 2
        assert results["sweep.nc"] == 0


def test_lock_file_link_refused_not_truncated(tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).symlink_to(victim)
    rc, err = _run([*SWEEP, "--out", str(out)], capsys)
    assert rc == 2 and "is a symbolic link" in err and LOCK_NAME in err and len(err.strip().splitlines()) == 1
    assert victim.read_text() == "precious\n"
    assert not (out / "runs").exists()                  # refused before anything was written
    with pytest.raises(Exception, match="symbolic link"):
        FolderLock(out).acquire()


def test_fifo_lock_file_refused_without_blocking(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / LOCK_NAME)
    rc, err = _run([*SWEEP, "--out", str(out)], capsys)
    assert rc == 2 and "not a regular file" in err, err


def test_pruning_through_a_symlinked_subfolder_deletes_nothing_outside(tmp_path, sweep_dir, capsys):
    """The issue's case: D/figures moved to a shared folder and linked back; select --no-plots must not empty it."""
    d = tmp_path / "D"
    shutil.copytree(sweep_dir, d)
    shared = tmp_path / "shared_figures"
    shared.mkdir()
    names = [f"fig{i}.png" for i in range(7)]
    for n in names:
        (shared / n).write_bytes(b"figure " + n.encode())
    (d / "figures").symlink_to(shared, target_is_directory=True)
    # select's manifest from an earlier run with plots lists those figures
    (d / ".pistones-outputs-select.json").write_text(json.dumps(
        {"command": "select", "files": ["selection.json"] + [f"figures/{n}" for n in names]}))
    rc, err = _run([*SELECT, "--results", str(d)], capsys)
    assert rc == 0, err
    assert sorted(p.name for p in shared.iterdir()) == names


def test_planted_manifest_entry_through_a_linked_folder_is_not_deleted(tmp_path, capsys):
    d = tmp_path / "D"
    d.mkdir()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "x").write_text("not yours\n")
    (d / "sub").symlink_to(outside, target_is_directory=True)
    (d / "link_file").symlink_to(outside / "x")
    (d / ".pistones-outputs-simulate.json").write_text(json.dumps(
        {"command": "simulate", "files": ["sub/x", "link_file", "../elsewhere/x", str(outside / "x")]}))
    rc, err = _run([*SIMULATE, "--out", str(d)], capsys)
    assert rc == 0, err
    assert (outside / "x").read_text() == "not yours\n"
    assert (d / "link_file").is_symlink()               # a link is never pruned either


def test_write_through_a_symlinked_subfolder_is_refused(tmp_path, capsys):
    d = tmp_path / "D"
    d.mkdir()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (d / "runs").symlink_to(outside, target_is_directory=True)
    rc, err = _run([*SWEEP, "--out", str(d)], capsys)
    assert rc == 2 and "leads outside the output folder" in err and len(err.strip().splitlines()) == 1, err
    assert list(outside.iterdir()) == []


def test_out_itself_a_symlink_is_the_users_choice(tmp_path, capsys):
    """``--out`` given as a link to a real folder writes into that folder (the real output folder)."""
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    rc, err = _run([*SIMULATE, "--out", str(link)], capsys)
    assert rc == 0, err
    assert (real / "summary.json").is_file()


# --------------------------------------------------------------------------- every writer takes the lock (item 9)

@pytest.fixture
def held_elsewhere(tmp_path):
    """A folder whose lock another process holds (a sweep running into it)."""
    import subprocess
    import sys

    d = tmp_path / "held"
    d.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", (
        "import time; from pistones.analysis.lock import FolderLock\n"
        f"FolderLock({str(d)!r}, 'pistones sweep (holder)').acquire()\n"
        "print('locked', flush=True); time.sleep(120)")], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    yield d, holder.pid
    holder.kill()
    holder.wait()


WRITERS = {
    "simulate": SIMULATE,
    "speeds": ["speeds", "--rpm", "3000", "--cycles", "2"],
    "sensitivity": ["sensitivity", "--cycles", "4", "--vary", "engine.rpm", "--workers", "1", "--quiet", "--no-plots"],
    "reproduce": ["reproduce", "--only", "histories", "--cycles", "2"],
    "stability": ["stability", "--mass-ratios", "12.5", "--ct", "0.02:0.02:0.01", "--rpm", "3000", "--no-plots"],
}


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_every_writer_refuses_a_folder_another_process_writes(command, held_elsewhere, capsys):
    d, pid = held_elsewhere
    before = _snapshot(d)
    rc, err = _run([*WRITERS[command], "--out", str(d)], capsys)
    assert rc == 2, err
    # refused before it computes anything (the command line checks the lock first), one line
    assert len(err.strip().splitlines()) == 1 and f"PID {pid}" in err and "holder" in err, err
    assert _snapshot(d) == before                       # nothing written


def test_select_holdout_writes_into_results_under_its_lock(held_elsewhere, tmp_path, capsys):
    """select writes its hold-out runs into --results/runs, so it holds the lock of --results (even with --out)."""
    import trust_data                                     # tests/trust_data.py: a small sweep with optima

    d, pid = held_elsewhere
    trust_data.write(d)
    before = _snapshot(d)
    rc, err = _run(["select", "--no-plots", "--holdout", "2", "--workers", "1", "--quiet", "--results", str(d),
                    "--out", str(tmp_path / "sel")], capsys)
    assert rc == 2 and f"PID {pid}" in err, err
    assert _snapshot(d) == before


def test_stage_folder_linked_outside_gets_nothing_written_or_pruned(tmp_path, capsys):
    """reproduce's stage folder R/histories linked outside, with a planted manifest there: nothing outside changes."""
    r = tmp_path / "R"
    r.mkdir()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "summary.json").write_text("not yours\n")
    (outside / ".pistones-outputs-simulate.json").write_text(json.dumps({"command": "simulate",
                                                                          "files": ["summary.json"]}))
    (r / "histories").symlink_to(outside, target_is_directory=True)
    before = _snapshot(outside)
    rc, err = _run(["reproduce", "--only", "histories", "--cycles", "2", "--out", str(r)], capsys)
    assert rc != 0, err
    assert "leads outside the output folder" in err
    assert _snapshot(outside) == before
