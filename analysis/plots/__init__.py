"""Figures, one module per topic; they take result objects and return matplotlib figures.

No function here solves anything or calls ``plt.show()``: :mod:`.history` (a run's time
history: eccentricities, accelerations, spectra, excitation, per-cycle metrics), :mod:`.study`
(the design study, paper Figs 5-14), :mod:`.friction` (power loss and regime, Figs 17-19, and
the speed sweep), :mod:`.fep` (frequency-energy plots and the energy-wavelet cloud, Fig. 20),
:mod:`.optimise` (Pareto fronts and search progress), :mod:`.stability` (the pendulum's
Floquet multipliers over mass ratio and damping, the stability boundary) and
:mod:`.validation` (the backend comparison). matplotlib is imported only when a plotting function is first used.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "last_cycles", "plot_eccentricities", "plot_accelerations", "spectra", "plot_spectra",
        "plot_excitation", "plot_cycle_metrics"
    ], ".history"),
    **dict.fromkeys([
        "plot_improvement_contours", "plot_ranked_population", "plot_optimum_comparison",
        "study_figures"
    ], ".study"),
    **dict.fromkeys(["plot_power_loss", "plot_regime", "plot_power_increase", "plot_speed_sweep"], ".friction"),
    **dict.fromkeys(["plot_branches", "plot_cloud", "plot_fep_with_cloud"], ".fep"),
    **dict.fromkeys(["front_figure", "progress_figure", "optimise_figures"], ".optimise"),
    **dict.fromkeys(["overlay_figure", "cycle_statistics_figure"], ".validation"),
    **dict.fromkeys(["plot_film_maps", "plot_film_convergence", "plot_film_history", "plot_fill_maps",
                     "plot_liner_film"], ".film"),
    **dict.fromkeys(["dry_wet_figure"], ".lubrication"),
    **dict.fromkeys(["stability_figure", "draw_stability_boundary", "critical_at", "unstable_predicate"], ".stability"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
