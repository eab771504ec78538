"""Checks of an edited Exudyn model script before any run (docs/exudyn.md, docs/robustness.md).

A script is imported and its systems built (not solved) once, so that a broken script is
refused with a one-line error (exit 2) before a command writes anything, instead of every
run of a sweep being stored as failed.
"""
from __future__ import annotations

from pathlib import Path

from pistones.models.params import ParameterError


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
    from pistones.models.pressure import pressure_table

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
