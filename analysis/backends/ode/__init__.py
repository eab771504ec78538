"""The direct ODE backend: the compiled integrator of the docs/model.md s.3/s.4 equations and its run.

:mod:`.integrator` holds the numba-compiled stepper (Dormand-Prince 5(4) with PI step control,
event location at contact onsets and at the pressure table's discontinuity, per-cycle
metrics accumulated on the fly) over the one equations-of-motion kernel
:func:`pistones.models.equations.evaluate`; :mod:`.run` packages a run as a
:class:`~pistones.analysis.backends.result.SimulationResult` (:func:`simulate`), compiles the
integrator ahead of timed regions (:func:`warm_up`) and offers the engine-stopped free response
and an interpreted right-hand side for cross-checks. This ``simulate`` takes no ``backend``
argument; :func:`pistones.analysis.backends.simulate` dispatches between both backends.
Everything loads on first use: importing this package compiles nothing.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "simulate", "warm_up", "free_response", "python_rhs", "pressure_table", "MAX_STEPS_PER_CYCLE"
    ], ".run"),
    **dict.fromkeys([
        "integrate", "Schedule", "Options", "Pressure", "pressure_arrays", "STATS", "cycle_schedule",
        "atol_vector", "CHANNELS", "CYCLE_FIELDS", "N_MECH", "N_STATE", "MAX_STEP_DEG"
    ], ".integrator"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
