"""Lazy public names for the analysis packages (PEP 562): a package lists ``name -> module``
and its names load on first use, so importing a package (and ``pistones --help``) stays cheap."""
from __future__ import annotations

import importlib
import sys
from typing import Callable


def lazy_exports(package: str, table: dict[str, str],
                 modules: tuple[str, ...] | None = None) -> tuple[Callable[[str], object], Callable[[], list]]:
    """``(__getattr__, __dir__)`` for ``package`` whose public names are the keys of ``table``.

    ``table`` maps each name to the module (relative to ``package``) that defines it; a name is
    imported on first access and then cached in the package's namespace. ``dir(package)``
    lists the public API only: the names of ``table`` and the public sub-modules, ``modules``
    if given, else every sub-module or sub-package whose name does not start with ``_``
    (never the helpers the package's own code imported, nor ``annotations``).
    """
    if modules is None:
        import pkgutil

        path = getattr(sys.modules[package], "__path__", [])
        modules = tuple(m.name for m in pkgutil.iter_modules(path) if not m.name.startswith("_"))
    public = sorted(set(table) | set(modules))
    def __getattr__(name: str):
        if name in table:
            value = getattr(importlib.import_module(table[name], package), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list:
        return list(public)

    return __getattr__, __dir__
