"""Cross-checks between the two backends on identical inputs (docs/model.md s.3, s.11).

:mod:`.backends` runs the Exudyn model and the direct ODE with the same parameters and
tolerances and compares their trajectories and per-cycle statistics (:func:`compare`), and
gives the rigid connecting rod's pin force and side-force change in closed form (what
``pistones validate`` and ``scripts/rigid_rod_study.py`` check the rigid-rod linkage
against). Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "Comparison", "compare", "tight", "trajectory_differences", "cycle_statistics_comparison",
        "rod_pin_force", "rod_inertia_side_force", "TRAJECTORY_TOL", "TRAJECTORY_VARIABLES",
        "STAT_METRICS", "statistics_agree", "holm_rejections", "welch_p_value", "FAMILY_ALPHA",
        "ode_params_for_script", "ACCEPT_STEP_DEG"
    ], ".backends"),
    **dict.fromkeys(["film_validation", "film_validation_document", "FILM_TOLERANCE", "reduced_model_error",
                     "convergence_study"], ".film"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
