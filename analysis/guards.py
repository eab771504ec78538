"""Guards against faults and oversized jobs: size caps with estimates, disk space, stale temp files.

Everything here runs *before* the work it protects (docs/robustness.md):

- :func:`check_sweep_size` / :func:`check_search_size` refuse a design grid or a search
  population too large to be meant, with the estimated run time and memory in the message
  (:class:`~pistones.models.params.ParameterError`, exit status 2);
- :func:`ensure_space` refuses to start a write the disk cannot hold (:class:`WriteFault`,
  exit status 1), so that no writer -- h5py in particular, which crashes the process
  on a full disk -- ever meets ENOSPC half-way through a file;
- :func:`remove_stale_temps` deletes the temp files of writes that were killed
  (``.NAME.tmp-PID-XXXX``, named by :mod:`pistones.analysis.io`) whose process is gone.
"""
from __future__ import annotations

import errno
import os
import re
import shutil
from pathlib import Path

from pistones.models.params import ParameterError

#: default cap on the designs of one sweep (the paper's grid has 1,323); ``--max-designs`` overrides it
MAX_DESIGNS = 100_000
#: values one grid axis may have (checked before the axis is generated)
MAX_AXIS_VALUES = 100_000
#: default cap on the NSGA-II population (pymoo's non-dominated sort holds (2 N)^2 floats)
MAX_POP_SIZE = 2_000
#: default cap on the simulations of one search (``--budget``)
MAX_BUDGET = 100_000

#: wall time of one engine cycle of one run (s), measured (docs/benchmarks.md): the compiled
#: ODE about 12 ms per cycle, the Exudyn model about 1 s per cycle
SECONDS_PER_CYCLE = {"ode": 0.012, "exudyn": 1.0}
#: memory the sweep's parent holds per run, bytes: measured 8.2 kB per task (Task, Params and
#: hashed inputs, build_tasks over the paper grid) plus 11 kB per parsed run record held while
#: gathering (2 evaluated cycles; more with more cycles)
BYTES_PER_TASK = 20_000
#: disk a stored run takes (runs/<hash>.json), bytes
DISK_PER_RUN = 6_000
#: a write must leave at least this much free beyond its own size
SPACE_MARGIN = 1 << 20

#: temp files of :mod:`pistones.analysis.io`: ``.NAME.tmp-PID-RANDOM``
TEMP_RE = re.compile(r"^\..+\.tmp-(\d+)-[A-Za-z0-9_]+$")
#: temp files of earlier versions (``tempfile.mkstemp(prefix=".NAME.", suffix=".tmp")``): no PID
LEGACY_TEMP_RE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


class WriteFault(RuntimeError):
    """An output could not be written (disk full, I/O error): one-line message, exit status 1.

    Nothing half-written is left behind; rerunning the same command resumes the job.
    """


def _fmt_time(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    if s < 3 * 365 * 86400:
        return f"{s / 86400:.0f} days"
    return f"{s / (365 * 86400):.3g} years"


def _fmt_bytes(b: float) -> str:
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b:.0f} B"


def sweep_estimate(n_runs: int, cycles: int, backend: str = "ode", workers: int | None = None) -> dict:
    """Rough cost of ``n_runs`` runs of ``cycles`` cycles each.

    Returns
    -------
    dict
        ``cpu_s`` (summed run time, s), ``wall_s`` (over ``workers`` processes, default the
        CPU count), ``memory_bytes`` (the parent's bookkeeping), ``disk_bytes`` (the cache).
    """
    w = max(1, workers or os.cpu_count() or 1)
    cpu = float(n_runs) * cycles * SECONDS_PER_CYCLE.get(backend, SECONDS_PER_CYCLE["ode"])
    return {"cpu_s": cpu, "wall_s": cpu / w, "memory_bytes": float(n_runs) * BYTES_PER_TASK,
            "disk_bytes": float(n_runs) * DISK_PER_RUN}


def check_axis_count(n: int, text: str) -> None:
    """Refuse a grid axis of more than :data:`MAX_AXIS_VALUES` values (before generating it)."""
    if n > MAX_AXIS_VALUES:
        raise ParameterError(f"range {text}: {n:.4g} values on one axis, at most {MAX_AXIS_VALUES:,}")


def check_sweep_size(shape: tuple[int, int, int], cycles: int, *, backend: str = "ode",
                     workers: int | None = None, max_designs: int | None = None) -> dict:
    """Refuse a grid of more than ``max_designs`` designs (default :data:`MAX_DESIGNS`).

    Raises
    ------
    ParameterError
        Naming the grid size and the estimated time, memory and disk.
    """
    cap = MAX_DESIGNS if max_designs is None else int(max_designs)
    n = 1
    for s in shape:
        n *= int(s)
    est = sweep_estimate(n + 1, cycles, backend, workers)
    if n > cap:
        e, k, c = shape
        raise ParameterError(
            f"grid of {n:,} designs ({e} x {k} x {c}) exceeds the cap of {cap:,}: estimated "
            f"{_fmt_time(est['wall_s'])} on {max(1, workers or os.cpu_count() or 1)} workers "
            f"({_fmt_time(est['cpu_s'])} CPU), {_fmt_bytes(est['memory_bytes'])} memory, "
            f"{_fmt_bytes(est['disk_bytes'])} disk; coarsen the grid or raise --max-designs")
    return est


def check_search_size(pop_size: int, budget: int, cycles: int, *, workers: int | None = None,
                      max_pop: int = MAX_POP_SIZE, max_budget: int = MAX_BUDGET) -> dict:
    """Refuse an NSGA-II population or budget beyond the caps, with the estimated cost."""
    est = sweep_estimate(budget + 1, cycles, "ode", workers)
    # pymoo's non-dominated sorting compares parents and offspring pairwise: (2 N)^2 float64
    sort_bytes = float(2 * pop_size) ** 2 * 8
    if pop_size > max_pop:
        raise ParameterError(
            f"--pop-size {pop_size:,} exceeds the cap of {max_pop:,}: NSGA-II's sorting would need about "
            f"{_fmt_bytes(sort_bytes)} memory and one generation {_fmt_time(est['cpu_s'] * pop_size / max(budget, 1))} "
            f"CPU time")
    if budget > max_budget:
        raise ParameterError(
            f"--budget {budget:,} exceeds the cap of {max_budget:,} simulations: estimated "
            f"{_fmt_time(est['wall_s'])} ({_fmt_time(est['cpu_s'])} CPU), {_fmt_bytes(est['memory_bytes'])} memory, "
            f"{_fmt_bytes(est['disk_bytes'])} disk")
    return est


# --------------------------------------------------------------------------- disk

def free_bytes(path: str | Path) -> int:
    """Free bytes on the file system holding ``path`` (its nearest existing ancestor)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return shutil.disk_usage(p).free


def ensure_space(path: str | Path, size: int, margin: int = SPACE_MARGIN) -> None:
    """Raise :class:`WriteFault` unless ``size + margin`` bytes are free where ``path`` goes."""
    free = free_bytes(Path(path).parent)
    need = int(size) + int(margin)
    if free < need:
        raise WriteFault(f"not enough disk space to write {str(path)!r}: needs {_fmt_bytes(need)}, "
                         f"{_fmt_bytes(free)} free; free some space and rerun the same command to resume")


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` is an OSError of a full disk or quota (ENOSPC, EDQUOT, EFBIG)."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def write_fault(path: str | Path, exc: OSError) -> WriteFault:
    """The one-line :class:`WriteFault` for an OSError met while writing ``path``."""
    what = "disk full" if is_disk_full(exc) else (exc.strerror or type(exc).__name__)
    return WriteFault(f"cannot write {str(path)!r}: {what}; nothing was left half-written, "
                      f"rerun the same command to resume")


# --------------------------------------------------------------------------- stale temp files

def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temps(folder: str | Path, depth: int = 2, legacy: bool = False) -> list[Path]:
    """Delete ``.NAME.tmp-PID-*`` files of dead processes under ``folder`` (``depth`` levels).

    Only names that :mod:`pistones.analysis.io` makes are touched; a temp file of a live
    process (another writer) is left alone. ``legacy=True`` (for a caller holding the
    folder's lock) also removes the PID-less ``.NAME.XXXXXXXX.tmp`` files of earlier versions.
    Returns the removed paths.
    """
    root = Path(folder)
    removed: list[Path] = []
    if not root.is_dir():
        return removed
    base_depth = len(root.parts)
    for dirpath, dirnames, filenames in os.walk(root):
        if len(Path(dirpath).parts) - base_depth >= depth:
            dirnames[:] = []
        for name in filenames:
            m = TEMP_RE.match(name)
            if (m and not _alive(int(m.group(1)))) or (legacy and LEGACY_TEMP_RE.match(name)):
                p = Path(dirpath) / name
                try:
                    p.unlink()
                    removed.append(p)
                except OSError:
                    pass
    return removed


# --------------------------------------------------------------------------- model scripts

def check_model_script(path: str | Path, params, pressure=None, nes_models=(False, True)) -> dict:
    """Import an Exudyn model script and build (not solve) its systems once, before any run.

    A script with a syntax error, one that raises (or calls ``sys.exit``) on import or in
    ``build``, or whose ``build`` returns no Model, is refused with a :class:`ParameterError`
    (exit status 2), as ``simulate`` does, instead of every run of a sweep being stored as
    failed. What the script builds that the run would silently ignore (a rigid body not
    listed as a pendulum) is warned about on stderr. Returns the last build's
    ``describe_model`` record (kind, dof, built values).
    """
    import sys

    from pistones.analysis.backends.exudyn.run import build_system, describe_model, load_script
    from pistones.analysis.backends.ode.run import pressure_table

    load_script(path)                               # ParameterError on import errors
    table = pressure_table(params, pressure)
    name = Path(path).name
    info: dict = {}
    for nes in nes_models:
        try:
            sc, mbs, model = build_system(params, nes=nes, table=table, model_script=path)
            info = describe_model(model, mbs)
            del model, mbs, sc
        except ParameterError:
            raise
        except Exception as exc:
            raise ParameterError(f"model script {name}: build() raised {type(exc).__name__}: {exc}") from None
    for w in info.get("warnings", []):
        print(f"pistones: warning: model script {name}: {w}", file=sys.stderr)
    return info


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not ``PROTOCOL://HOST:PORT`` (before anything is written)."""
    if address is None:
        return
    m = re.fullmatch(r"(tcp|tls|ucx|inproc|ws|wss)://([^\s:/]+|\[[0-9a-fA-F:]+\]):(\d{1,5})/?", address.strip())
    if not m or not 0 < int(m.group(3)) < 65536:
        raise ParameterError(f"--scheduler {address!r}: expected tcp://HOST:PORT")
