"""Where numba keeps pistones' compiled kernels: one folder per version of the compiled sources.

numba's own cache (``cache=True``) checks only the stamp of the file that defines a function,
not of the files whose functions it inlines or calls. An edit of ``models/film/skirt.py`` left
the cached ``equations.evaluate_film`` running the old film kernel, silently (seen while the
mass-conserving film was written). So the cache folder is named after a hash of every source
file of the packages that hold compiled code (``models/``, ``analysis/backends/ode/``,
``nnm/``): any edit there compiles afresh, and a checkout never loads a kernel built from other
sources (docs/architecture.md, "The compiled kernels' cache").

The folder is ``BASE/<hash>``, with ``BASE`` the user's ``NUMBA_CACHE_DIR`` if set (kept in
``PISTONES_NUMBA_CACHE_BASE`` for child processes), else ``$XDG_CACHE_HOME/pistones/numba``
(``~/.cache/pistones/numba``). :func:`configure` sets it in ``numba.config`` when numba is
loaded, and in the environment for numba's later import and for worker processes; it imports
no numba itself (reading parameters stays light).
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

#: the folders (relative to the folder that holds ``models/``) whose sources the kernels are built from
COMPILED_SOURCES = ("models", os.path.join("analysis", "backends", "ode"), "nnm")
#: environment variable that keeps the user's own NUMBA_CACHE_DIR (the base of ours) for child processes
BASE_ENV = "PISTONES_NUMBA_CACHE_BASE"


def source_hash(root: str | Path) -> str:
    """16 hex digits of SHA-256 over the relative path and bytes of every ``*.py`` below the
    :data:`COMPILED_SOURCES` folders of ``root`` (sorted, so the same tree gives the same hash)."""
    root = Path(root)
    h = hashlib.sha256()
    for sub in COMPILED_SOURCES:
        for path in sorted((root / sub).rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
    return h.hexdigest()[:16]


def default_base() -> Path:
    """``$XDG_CACHE_HOME/pistones/numba``, or ``~/.cache/pistones/numba``."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "pistones" / "numba"


def _base() -> str:
    # the user's own NUMBA_CACHE_DIR is the base; a child process finds it in BASE_ENV (its
    # NUMBA_CACHE_DIR is already ours)
    return os.environ.get(BASE_ENV) or os.environ.get("NUMBA_CACHE_DIR") or str(default_base())


def _installed_root() -> Path:
    return Path(__file__).resolve().parent.parent


def cache_dir(root: str | Path | None = None) -> Path:
    """The cache folder of the sources below ``root`` (default: this installation)."""
    return Path(_base()) / source_hash(_installed_root() if root is None else root)


_CONFIGURED: str | None = None


def configure() -> str:
    """Point numba's cache at :func:`cache_dir` (once per process); returns the folder."""
    global _CONFIGURED
    if _CONFIGURED is None:
        base = _base()
        folder = str(cache_dir())
        os.environ[BASE_ENV] = base
        os.environ["NUMBA_CACHE_DIR"] = folder
        _CONFIGURED = folder
    numba = sys.modules.get("numba")
    if numba is not None and getattr(numba, "config", None) is not None:
        numba.config.CACHE_DIR = _CONFIGURED
    return _CONFIGURED
