"""pistones.analysis: everything that runs, studies, post-processes and shows the models.

Sub-packages by concept: :mod:`.backends` (one :func:`simulate` entry over the direct ODE,
:mod:`.backends.ode`, and the Exudyn model, :mod:`.backends.exudyn`, and one
:class:`SimulationResult`), :mod:`.metrics` (objectives and improvements, docs/model.md s.5),
:mod:`.study` (sweep with run cache and executor, selection, optimisation), :mod:`.friction`
(power loss, docs/model.md s.6), :mod:`.spectral` (wavelets and the energy-wavelet cloud,
s.7), :mod:`.stability` (the pendulum's parametric stability, s.12), :mod:`.plots` (figures
only), :mod:`.validation` (backend cross-checks), :mod:`.report` (the reproduction report)
and :mod:`.cli` (the ``pistones`` command); :mod:`.io` writes files atomically. The most used entry points are re-exported here and load on first use, so that
``import pistones.analysis`` (and the CLI's ``--help``) imports no numba, Exudyn or matplotlib.
"""
from __future__ import annotations

from pistones.models.jitcache import configure as _configure_jit_cache

_configure_jit_cache()   # numba's cache folder follows the compiled sources (models/jitcache.py)
from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["simulate", "SimulationResult"], ".backends"),
    **dict.fromkeys([
        "Grid", "paper_grid", "SweepSpec", "SweepResult", "run_sweep", "load_dataset", "gather",
        "select_optima", "study_report", "format_tables", "design_space", "run_optimise"
    ], ".study"),
    **dict.fromkeys(["cycle_metrics_from_history", "improvements_dataset", "group_improvement", "run_improvements"],
                    ".metrics"),
    **dict.fromkeys(["energy_wavelet_cloud", "morlet_cwt"], ".spectral"),
    **dict.fromkeys(["stability_study"], ".stability"),
    **dict.fromkeys(["write_json", "write_text", "write_netcdf", "save_figure"], ".io"),
}

__all__ = [*_LAZY]


#: the sub-packages of the public API (the module docstring); ``dir(pistones.analysis)`` lists these and ``__all__``
_MODULES = ("backends", "metrics", "study", "friction", "spectral", "stability", "plots", "validation", "report",
            "cli", "io")

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, _MODULES)
