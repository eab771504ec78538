"""Parametric stability of the pendulum NES: Floquet multipliers and critical damping (docs/stability.md)."""
from .critical import STABLE_TOL, critical_damping, is_stable
from .floquet import FloquetResult, max_multiplier, monodromy, multipliers
from .study import (CRITICAL_COLUMNS, STABILITY_COLUMNS, StabilityStudy, critical_curve, critical_slope,
                    default_grid, default_rpms, stability_study, summary, table_csv)

__all__ = [
    "STABLE_TOL", "critical_damping", "is_stable",
    "FloquetResult", "max_multiplier", "monodromy", "multipliers",
    "CRITICAL_COLUMNS", "STABILITY_COLUMNS", "StabilityStudy", "critical_curve", "critical_slope",
    "default_grid", "default_rpms", "stability_study", "summary", "table_csv",
]
