"""Atomic output: a file appears complete or not at all (write to a temp file, then rename)."""
from __future__ import annotations

import io
import json
import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` then move ``tmp_path`` onto ``path`` in one rename.

    The temp file ``.NAME.tmp-PID-XXXX`` sits in the same folder (the rename is atomic) and
    is named so that :func:`pistones.analysis.guards.remove_stale_temps` can clear it if
    the process is killed. An OSError (disk full, I/O error) becomes a one-line
    :class:`~pistones.analysis.guards.WriteFault` with no temp file left.
    """
    from .guards import write_fault
    from .outputs import guard_write

    path = Path(path)
    guard_write(path)            # inside the real output folder, and its lock held (issue 27)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-{os.getpid()}-", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise write_fault(path, exc) from None
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise write_fault(path, exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _record(path)
    return path


def make_dirs(folder: str | Path, *names: str) -> None:
    """Create ``folder/name`` for each name (the run cache: ``runs``, ``histories``) as a writer.

    The same rules as a file write: the folder must lie inside the real output folder and
    the command takes the folder's lock first (:func:`pistones.analysis.outputs.guard_write`),
    so a command refused by another process's lock leaves not even an empty folder.
    """
    from .outputs import guard_write

    folder = Path(folder)
    for name in names:
        guard_write(folder / name / ".pistones-probe")
        (folder / name).mkdir(parents=True, exist_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` atomically after checking the disk has room for it (plus a margin)."""
    from .guards import ensure_space

    data = bytes(data)
    ensure_space(path, len(data))

    def write(p: Path) -> None:
        # no fsync: the rename makes the file appear whole to any later process (kill -9 safe);
        # an fsync per run file would cost ~10 ms each (docs/robustness.md)
        with open(p, "wb") as fh:
            fh.write(data)

    return atomic_write(path, write)


def _record(path: Path) -> None:
    """Tell the output manifest of the running command (if any) that ``path`` was written."""
    from . import outputs

    outputs.record(path)


def json_safe(d):
    """JSON has no NaN or infinity: report them as None (recursively through dicts, lists and tuples)."""
    if isinstance(d, dict):
        return {k: json_safe(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [json_safe(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


def write_json(path: str | Path, doc: Any) -> Path:
    """JSON with sorted keys (same inputs give the same bytes); NaN and infinity are written as null."""
    text = json.dumps(json_safe(doc), indent=2, sort_keys=True, allow_nan=False) + "\n"
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_netcdf(path: str | Path, ds, **kw) -> Path:
    """An xarray Dataset as NetCDF4 through h5netcdf (no libnetcdf needed).

    The file is built in memory first and written only if the disk has room for it: h5py
    crashes the process when the disk fills under it (docs/robustness.md).

    Always serialised with dask's synchronous scheduler: under an active
    ``distributed.Client`` xarray would otherwise guard the in-memory file with a
    ``distributed.Lock`` named after the buffer, which the scheduler does not know
    ("Semaphore or Lock ... not known", issue 27): the file is written here, in this process.
    """
    try:
        import dask
    except ImportError:  # pragma: no cover - dask is a dependency
        data = ds.to_netcdf(None, engine="h5netcdf", **kw)
    else:
        with dask.config.set(scheduler="synchronous"):
            data = ds.to_netcdf(None, engine="h5netcdf", **kw)
    return atomic_write_bytes(path, data)


def save_figure(path: str | Path, fig, dpi: int = 120) -> Path:
    """Save a matplotlib figure atomically and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    # fixed metadata so identical figures give identical files
    meta = {"Software": None} if fmt == "png" else None
    try:
        buf = io.BytesIO()
        with warnings.catch_warnings():
            # placing a legend "best" over a dense wavelet cloud is slow but right; not the user's concern
            warnings.filterwarnings("ignore", message='Creating legend with loc="best" can be slow')
            fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
        return atomic_write_bytes(path, buf.getvalue())
    finally:
        plt.close(fig)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
