"""The Exudyn multibody backend: build a model script's system, solve it, read the sensors out.

:mod:`.run` loads a model script (``models/piston_2dof.py``, ``models/piston_nes.py`` or a
user's edited copy: ``build(mbs, params, table) -> Model``), assembles it in a fresh
``SystemContainer`` (:func:`build_system`), solves it and returns the same
:class:`~pistones.analysis.backends.result.SimulationResult` as the direct ODE
(:func:`run_exudyn`). Exudyn itself is imported only inside the functions that need it, and
this package loads :mod:`.run` on first use.
"""
from __future__ import annotations

import importlib

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "run_exudyn", "build_system", "load_script", "simulation_settings", "rod_build_kwargs",
        "step_deg", "DEFAULT_SCRIPTS", "MODELS_DIR", "ROD_LINKAGES"
    ], ".run"),
}

__all__ = [*_LAZY]


def __getattr__(name):
    # Loaded on first use, so that importing the package stays cheap (PEP 562).
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
