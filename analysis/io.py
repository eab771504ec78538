"""Atomic output: a file appears complete or not at all (write to a temp file, then rename)."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` then move ``tmp_path`` onto ``path`` in one rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def json_safe(d):
    """JSON has no NaN: report missing values as None (recursively through dicts)."""
    if isinstance(d, dict):
        return {k: json_safe(v) for k, v in d.items()}
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


def write_json(path: str | Path, doc: Any) -> Path:
    """JSON with sorted keys (same inputs give the same bytes)."""
    text = json.dumps(doc, indent=2, sort_keys=True, allow_nan=False) + "\n"
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_netcdf(path: str | Path, ds) -> Path:
    """An xarray Dataset as NetCDF4 through h5netcdf (no libnetcdf needed)."""
    return atomic_write(path, lambda p: ds.to_netcdf(p, engine="h5netcdf"))


def save_figure(path: str | Path, fig, dpi: int = 120) -> Path:
    """Save a matplotlib figure atomically and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    # fixed metadata so identical figures give identical files
    meta = {"Software": None} if fmt == "png" else None
    try:
        return atomic_write(path, lambda p: fig.savefig(p, format=fmt, dpi=dpi, metadata=meta))
    finally:
        plt.close(fig)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
