"""``pistones select``: the optimum design per mass ratio from a sweep, Tables 1-2, Figs 5-14."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    """Add the ``select`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "select", help="select the optimum NES per mass ratio from a sweep; Tables 1-2 and Figs 5-14",
        description="Apply the selection procedure of docs/model.md s.5 to DIR/sweep.nc on the last cycle (the paper) and "
                    "on the multi-cycle means, with confidence intervals. Writes selection.json, table1.csv, "
                    "table2.csv, tables.md and figures/ into the results directory (or --out).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--results", required=True, metavar="DIR", help="a 'pistones sweep' output directory")
    p.add_argument("--threshold", type=float, default=0.5,
                   help="candidates need a mean severity improvement >= THRESHOLD x the best feasible one")
    p.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    p.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles used for the statistics (default: all the sweep evaluated)")
    p.add_argument("--tie-tol", type=float, default=1e-9, help="percentage points within which values tie")
    p.add_argument("--plot-basis", choices=["last", "mean"], default="last",
                   help="improvements shown in the contour maps")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--out", metavar="DIR", help="output directory (default: the results directory)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``pistones select``: the optimum NES per mass ratio from a sweep, Tables 1-2 and Figs 5-14 (docs/model.md s.5).

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.cli.main import UsageError
    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.study.selection import format_tables, study_report, tables_csv
    from pistones.analysis.study.sweep import load_dataset

    if args.eval_cycles is not None and args.eval_cycles < 2:
        raise UsageError(f"--eval-cycles {args.eval_cycles}: need at least 2")
    if not 0.0 <= args.threshold <= 1.0:
        raise UsageError(f"--threshold {args.threshold!r}: must lie in [0, 1]")
    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if not args.tie_tol >= 0 or args.tie_tol == float("inf"):     # refuses nan and inf too
        raise UsageError(f"--tie-tol {args.tie_tol!r}: must be finite and >= 0")
    ds = load_dataset(args.results)
    n_have = ds.sizes["cycle"]
    if args.eval_cycles is not None and not 2 <= args.eval_cycles <= n_have:
        raise UsageError(f"--eval-cycles {args.eval_cycles}: the sweep evaluated {n_have} cycles (need 2..{n_have})")
    if ds.attrs.get("baseline_status") != "ok":
        raise UsageError(f"the sweep's baseline run is {ds.attrs.get('baseline_status')!r} "
                         f"({ds.attrs.get('baseline_message')}); rerun 'pistones sweep'")
    report = study_report(ds, threshold=args.threshold, confidence=args.confidence, eval_cycles=args.eval_cycles,
                          tie_tol=args.tie_tol)
    out = Path(args.out or args.results)
    out.mkdir(parents=True, exist_ok=True)
    text = format_tables(report)
    t1, t2 = tables_csv(report)
    doc = dict(report.details, results=str(Path(args.results).resolve() / "sweep.nc"))
    write_json(out / "selection.json", doc)
    write_text(out / "table1.csv", t1)
    write_text(out / "table2.csv", t2)
    write_text(out / "tables.md", text)
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.study import study_figures

        for name, fig in study_figures(report, basis=args.plot_basis).items():
            save_figure(out / "figures" / f"{name}.png", fig)
    print(text, end="")
    print(f"wrote {out}/selection.json, table1.csv, table2.csv, tables.md" + ("" if args.no_plots else ", figures/"))
    return 0
