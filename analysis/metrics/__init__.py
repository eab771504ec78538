"""Objectives of a run and improvements of a design over the 2-DOF baseline (docs/model.md s.5).

:mod:`.objectives` computes the per-cycle criteria from time histories (impact severities,
number of impacts, energy transfer; paper eqs. 8-9) and their multi-cycle statistics;
:mod:`.improvements` turns a design's and the baseline's metrics into improvements (%,
positive = better) with Welch/delta-method intervals, per criterion and per group
(``CRITERIA``, ``GROUPS``: severity, NoI, ET). Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys([
        "onset_count", "contact_work", "severities", "cycle_metrics_from_samples",
        "cycle_metrics_from_history", "improvement", "cycle_statistics"
    ], ".objectives"),
    **dict.fromkeys([
        "CRITERIA", "GROUPS", "LABELS", "SEVERITY", "NOI", "ET", "EXTRA", "ALL", "ImprovementStats",
        "group_improvement", "cycle_scores", "compare_designs", "members", "improvements_dataset",
        "run_improvements", "format_improvements"
    ], ".improvements"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
