"""The Exudyn multibody backend: build a model script's system, solve it, read the sensors out.

:mod:`.run` loads a model script (``models/piston_2dof.py``, ``models/piston_nes.py`` or a
user's edited copy: ``build(mbs, params, table) -> Model``), assembles it in a fresh
``SystemContainer`` (:func:`build_system`), solves it and returns the same
:class:`~pistones.analysis.backends.result.SimulationResult` as the direct ODE
(:func:`run_exudyn`). Exudyn itself is imported only inside the functions that need it, and
this package loads :mod:`.run` on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "run_exudyn", "build_system", "load_script", "simulation_settings", "rod_build_kwargs",
        "step_deg", "DEFAULT_SCRIPTS", "MODELS_DIR", "ROD_LINKAGES"
    ], ".run"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
