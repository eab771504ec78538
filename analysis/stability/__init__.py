"""Parametric stability of the pendulum NES: Floquet multipliers and critical damping (docs/stability.md).

With the piston held, the pendulum linearised about ``gamma = 0`` obeys a damped Hill
equation whose coefficient, ``g + x_pin''``, swings with the crank (docs/model.md s.12).
:mod:`pistones.models.floquet` integrates it over one crank revolution for the monodromy
matrix and its Floquet multipliers (numba-compiled; ``max |mu| > 1`` is parametrically
unstable), :mod:`pistones.models.critical_damping` finds the critical damping ``c_t,crit``
(N m s/rad) that keeps ``max |mu| <= 1`` (the model's properties, used by the studies too);
:mod:`.study` evaluates an epsilon x c_t x rpm grid into plain tables and the
``stability.json`` summary of ``pistones stability``. Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "CRITICAL_COLUMNS", "STABILITY_COLUMNS", "StabilityStudy", "stability_study", "default_grid",
        "default_rpms", "grid_at", "critical_curve", "critical_slope", "design_point", "summary", "table_csv",
        "read_table_csv",
    ], ".study"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
