"""Design studies over many runs: the grid sweep with its run cache, the selection, the NSGA-II search.

:mod:`.sweep` builds the tasks of a sweep (one 2-DOF baseline and a :class:`~.grid.Grid` of
3-DOF designs, docs/model.md s.5; ranges and lists parsed by :mod:`.grid`), runs them on local
processes or a dask.distributed cluster (:mod:`.executor`, :func:`run_tasks`), caches each run
under a hash of its inputs and of the source of the modules that compute it (:mod:`.cache`,
:func:`code_version`), and gathers an xarray Dataset (:func:`run_sweep`, :func:`load_dataset`); :mod:`.selection` picks the optimum design per mass
ratio and writes Tables 1-2 (docs/model.md s.5, s.10); :mod:`.optimise` searches the NES
design space (:mod:`.design_space`) for the Pareto front of impact reduction against power-loss increase
(NSGA-II in :mod:`.pareto`, each design evaluated through the run cache by :mod:`.evaluation`);
:mod:`.designs` reads NES designs as users name them (``mass_ratio:k_t:c_t`` lists, a study's
``selection.json``), :mod:`.speeds` checks a design's improvements over engine speed,
:mod:`.writers` formats the files the search and the dry/wet comparison write, and
:mod:`.paper` holds the seed paper's tables (Table 1 optima, Table 2 improvements), once.
Loaded on first use.
"""
from __future__ import annotations

from pistones.analysis._lazy import lazy_exports

#: public name -> module that defines it (relative to this package)
_LAZY = {
    **dict.fromkeys(["Grid", "paper_grid", "inclusive_range", "parse_range", "parse_list"], ".grid"),
    **dict.fromkeys(["Task", "needs_run", "METRICS"], ".cache"),
    **dict.fromkeys(["run_task", "run_tasks"], ".executor"),
    **dict.fromkeys(["SweepSpec", "SweepResult", "build_tasks", "run_sweep", "gather", "load_dataset", "history_path",
                     "run_keys"], ".sweep"),
    **dict.fromkeys(["code_version", "module_sources", "CODE_MODULES"], "pistones.analysis.provenance"),
    **dict.fromkeys([
        "Optimum", "Selection", "StudyReport", "group_means", "feasible_mask", "select_optima",
        "ranked_population", "neighbour_comparison", "study_report", "table_rows", "format_tables",
        "tables_csv", "GROUP_NAMES"
    ], ".selection"),
    **dict.fromkeys(["Variable", "SearchSpace", "design_space", "pendulum_room"], ".design_space"),
    **dict.fromkeys(["dominates", "pareto_mask", "Generation", "SearchResult", "nsga2_search"], ".pareto"),
    **dict.fromkeys(["OBJECTIVES", "to_minimise", "Evaluation", "DesignEvaluator", "objectives"], ".evaluation"),
    **dict.fromkeys(["Reference", "reference_designs", "OptimiseResult", "run_optimise"], ".optimise"),
    **dict.fromkeys(["pareto_csv", "evaluations_csv", "summary_doc", "report_markdown", "comparison_csv",
                     "comparison_doc", "comparison_markdown"], ".writers"),
    **dict.fromkeys(["Design", "parse_designs", "read_selection"], ".designs"),
    **dict.fromkeys(["run_speed", "verdict"], ".speeds"),
    **dict.fromkeys(["ContactComparison", "run_contact_comparison", "compare_contact_models"], ".lubrication"),
}

__all__ = [*_LAZY]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
