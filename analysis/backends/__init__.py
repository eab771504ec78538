"""Simulation backends: one :func:`simulate` entry, one :class:`SimulationResult`.

Both backends integrate the same model (docs/model.md s.3, s.4) from the same parameters and
return the same result: :mod:`.ode` is the compiled direct ODE (what sweeps use),
:mod:`.exudyn` the Exudyn multibody model built from an editable model script. The module
:mod:`.simulate` dispatches between them (``simulate(params, backend="ode" | "exudyn", ...)``),
:mod:`.result` defines the frozen :class:`SimulationResult` with the output names and units of
docs/model.md s.11. Neither backend is imported until :func:`simulate` runs it.
"""
from __future__ import annotations

# Imported eagerly, not through a lazy ``__getattr__``: the function ``simulate`` shares its
# name with the module ``simulate.py``, and a lazy name would be shadowed by the submodule
# as soon as anything imports ``pistones.analysis.backends.simulate``.
from pistones.analysis.backends.result import METRIC_KEYS, METRIC_UNITS, VARIABLE_UNITS, SimulationResult
from pistones.analysis.backends.simulate import BACKENDS, simulate

__all__ = ["simulate", "BACKENDS", "SimulationResult", "METRIC_KEYS", "METRIC_UNITS", "VARIABLE_UNITS"]
