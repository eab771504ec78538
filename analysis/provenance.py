"""Where a result comes from: the code version that computed it.

The code version is a hash of the package version and the syntax tree of every module that
computes a run (per backend), found through the import system. It labels cached runs
(:mod:`pistones.analysis.study.sweep`), summaries and time histories, so a physics change
can never reuse or masquerade as an old result. What cannot change a result does not enter
it: comments are not in the syntax tree, docstrings are removed from it, and line numbers
are not dumped (:func:`source_fingerprint`), so a cosmetic edit keeps every cached run.
"""
from __future__ import annotations

import ast
import functools
import hashlib
from importlib import metadata
from pathlib import Path
from typing import Iterable

#: the modules whose source computes a run, per backend, by import name; a package stands
#: for every module in it. They are found through the import system, not by path, so a
#: moved module is hashed where it now lives and a name that no longer resolves fails
#: loudly instead of silently dropping out of the hash (which would reuse stale runs).
CODE_MODULES = {
    # the whole ode package (the dry loop, the wet run, the content film's steppers), so that a new module of it
    # cannot drop out of the hash
    "ode": ("pistones.models", "pistones.analysis.backends.ode",
            "pistones.analysis.backends.result", "pistones.analysis.backends.derived",
            "pistones.analysis.backends.simulate", "pistones.analysis.metrics.objectives"),
    # the whole exudyn package (run, read-out, minimal model, the wet read-out in .film)
    "exudyn": ("pistones.models", "pistones.analysis.backends.exudyn", "pistones.analysis.backends.result",
               "pistones.analysis.backends.derived", "pistones.analysis.backends.simulate",
               "pistones.analysis.metrics.objectives"),
}

def module_sources(names: Iterable[str]) -> dict[str, bytes]:
    """Source bytes of the named modules (packages expanded to all their modules), by name.

    Raises
    ------
    RuntimeError
        If a name does not resolve to a module with a source file.
    """
    import importlib.util
    import pkgutil

    out: dict[str, bytes] = {}

    def add(name: str) -> None:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
            raise RuntimeError(f"code version: module {name!r} not found (was it moved or renamed? "
                               "update CODE_MODULES)")
        out[name] = Path(spec.origin).read_bytes()
        if spec.submodule_search_locations:
            for info in pkgutil.iter_modules(spec.submodule_search_locations, prefix=name + "."):
                add(info.name)

    for name in names:
        add(name)
    return out


def source_fingerprint(source: bytes | str) -> bytes:
    """What of a module's source can change a result: its syntax tree without docstrings.

    The tree is dumped without positions (``ast.dump`` leaves out line and column numbers),
    after the docstring of the module and of every class and function is dropped; comments
    and layout are not in the tree at all. Any change of code or of a constant changes it.
    """
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:]
    return ast.dump(tree).encode()


@functools.lru_cache(maxsize=None)
def code_version(backend: str = "ode") -> str:
    """Hash of the sources that compute a run of ``backend`` and the package version (hex, 16 chars).

    Each module enters as its :func:`source_fingerprint` (docstrings, comments and layout
    do not count).

    Computed once per process (the ODE's at import of this module), so that a source file
    edited while a long job runs cannot label results of the code already imported.
    """
    h = hashlib.sha256()
    try:
        h.update(metadata.version("pistones").encode())
    except metadata.PackageNotFoundError:  # pragma: no cover - always installed here
        h.update(b"unknown")
    for name, src in sorted(module_sources(CODE_MODULES[backend]).items()):
        h.update(name.encode())
        h.update(source_fingerprint(src))
    if backend == "exudyn":
        try:
            h.update(metadata.version("exudyn").encode())
        except metadata.PackageNotFoundError:
            pass
    return h.hexdigest()[:16]


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes, e.g. an edited model script."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def history_attributes(params, backend: str, model: dict | None = None) -> dict:
    """Global attributes of a time history: backend, model, parameter set and code version."""
    attrs = {"backend": backend, "parameter_set": params.name, "code_version": code_version(backend),
             "rpm": float(params.engine.rpm), "cycles": int(params.run.cycles)}
    for k, v in (model or {}).items():
        if isinstance(v, (str, int, float)):
            attrs[f"model_{k}"] = v
    return attrs
