"""Periodic orbits of the engine-driven piston: shooting, continuation, bifurcations, basins (docs/orbits.md).

:mod:`.piston` is the one-cycle (720 deg) stroboscopic map of the 2-DOF / 3-DOF model from the
compiled direct ODE (dry or lubricated); :mod:`.study` finds its periodic orbits and Floquet
multipliers, continues them in ``nes.c_t`` or ``engine.rpm`` with bifurcation detection
(through the mechanics-free :mod:`pistones.nnm.forced`), samples brute-force Poincare
diagrams and the basins of the coexisting attractors; :mod:`.output` writes the files of
``pistones orbits``. Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["PARAMETERS", "PistonFlow", "parameter_key"], ".piston"),
    **dict.fromkeys(["BranchResult", "Basins", "basins", "brute_force", "continue_parameter", "find_orbit",
                     "small_basin", "switch_at_period_doubling", "SMALL_BASIN", "SWING_THRESHOLD"], ".study"),
    **dict.fromkeys(["BIFURCATION_COLUMNS", "write_all", "report_text"], ".output"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
