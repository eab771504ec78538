"""``pistones lubrication``: the NES on a reduced grid, dry (Hertz corners) and wet (oil film), compared."""
from __future__ import annotations

import argparse
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, params_with_eval_cycles, pressure_from_args
from pistones.analysis.metrics.improvements import MIN_EFFECT

#: the reduced grid of the dry/wet comparison: three mass ratios x 3 k_t x 3 c_t, the c_t values
#: on both sides of each mass ratio's critical damping (docs/stability.md), 28 wet runs (~10 min on 2 cores)
DEFAULT_GRID = {"mass_ratios": "5,12.5,20", "kt": "20:100:40", "ct": "0.005:0.025:0.01"}


def register(sub) -> None:
    """Add the ``lubrication`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "lubrication", help="does the NES still pay on a lubricated skirt? the same designs dry and wet, compared",
        description="Run the design sweep twice over one reduced grid, with contact.model = hertz (dry corners) and "
                    "contact.model = reynolds (the skirt's oil film, docs/lubrication.md), each against its own "
                    "2-DOF baseline, and compare per design the severity, NoI and ET improvements and the friction "
                    "power change with their intervals. The best designs also run on the full slap model "
                    "(mass-conserving cavitation, liner-film supply, the elastic skirt with its deflection a state) on two film grids: the NES question three "
                    "ways. Writes DIR/lubrication.json, lubrication.csv, lubrication.md, lubrication.png and "
                    "three_ways.png; the sweeps and their run caches are DIR/dry, DIR/wet and DIR/full. "
                    "Ranges START:STOP:STEP are inclusive.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False)
    g = p.add_argument_group("grid")
    g.add_argument("--mass-ratios", default=DEFAULT_GRID["mass_ratios"], metavar="LIST",
                   help="mass ratios epsilon in %% (comma list or START:STOP:STEP)")
    g.add_argument("--kt", dest="kt_range", default=DEFAULT_GRID["kt"], metavar="START:STOP:STEP",
                   help="k_t range in Nm/rad^3")
    g.add_argument("--ct", dest="ct_range", default=DEFAULT_GRID["ct"], metavar="START:STOP:STEP",
                   help="c_t range in Nms/rad")
    g.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles evaluated for the statistics (default: run.stat_cycles)")
    g.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    f = p.add_argument_group("the full slap model (the third way: mass-conserving film fed by the liner film on the "
                             "elastic skirt, docs/lubrication.md s.11.2.3)")
    f.add_argument("--full-designs", type=int, default=1, metavar="N",
                   help="designs also run on the full slap model: the parametrically stable ones with the largest "
                        "dry severity improvement (0: no full model)")
    f.add_argument("--full-refine", type=int, default=1, metavar="N",
                   help="of those, how many (with their baseline) also run on the refined film grid "
                        "(lube.n_circ, lube.n_axial doubled): the grid check a full-model verdict needs")
    f.add_argument("--full-cycles", type=int, metavar="N",
                   help="cycles of a full-model run (default: FULL_CYCLES of analysis/study/lubrication.py)")
    f.add_argument("--full-eval-cycles", type=int, metavar="N",
                   help="last cycles of a full-model run evaluated (default: FULL_EVAL_CYCLES there)")
    f.add_argument("--min-effect", type=float, default=MIN_EFFECT, metavar="PCT",
                   help="the verdict rule's minimum mean improvement (%%), also the grid check's tolerance "
                        "(percentage points)")
    b = p.add_argument_group("execution")
    b.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: CPU count)")
    b.add_argument("--no-plots", action="store_true", help="skip the figure")
    b.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (also the run caches)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``pistones lubrication``: the dry and the wet sweep of one grid and their comparison.

    Returns the exit status: 0, or 1 if a run failed (it is recorded and the comparison still
    written). Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.guards import check_sweep_size
    from pistones.analysis.study.grid import Grid, parse_list, parse_range

    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if args.full_designs < 0:
        raise UsageError(f"--full-designs {args.full_designs}: must be >= 0")
    if args.full_refine < 0 or (args.full_designs and args.full_refine > args.full_designs):
        raise UsageError(f"--full-refine {args.full_refine}: must lie in 0..--full-designs ({args.full_designs})")
    # the stage's run lengths live with the study, which loads numba: read them only when the command runs
    from pistones.analysis.study.lubrication import FULL_CYCLES, FULL_EVAL_CYCLES

    args.full_cycles = FULL_CYCLES if args.full_cycles is None else args.full_cycles
    args.full_eval_cycles = FULL_EVAL_CYCLES if args.full_eval_cycles is None else args.full_eval_cycles
    if args.full_designs and args.full_cycles < 2:
        raise UsageError(f"--full-cycles {args.full_cycles}: must be >= 2 (two evaluated cycles give an interval)")
    if args.full_designs and not 2 <= args.full_eval_cycles <= args.full_cycles:
        raise UsageError(f"--full-eval-cycles {args.full_eval_cycles}: must lie in 2..--full-cycles ({args.full_cycles})")
    if not args.min_effect >= 0.0:
        raise UsageError(f"--min-effect {args.min_effect!r}: must be >= 0")
    from pistones.analysis.cli.common import given_values

    sets, _, named = given_values(args)
    if "contact.model" in sets:
        raise UsageError(f"{named['contact.model']}: lubrication sets contact.model itself (hertz for the dry sweep, "
                         "reynolds for the wet one); drop the --set")
    # the options' own syntax first, so that one bad value is not hidden behind the cycle count
    grid = Grid(parse_list(args.mass_ratios, "mass-ratios"), parse_range(args.kt_range, "kt"),
                parse_range(args.ct_range, "ct"))
    from pistones.analysis.cli.common import require_eval_cycles

    params = params_with_eval_cycles(args)
    if params.contact.model != "hertz":
        # only a parameter file can get here (--set was refused above): it asks for one contact,
        # the command runs both
        raise UsageError(f"--params {args.params}: sets contact.model = {params.contact.model!r}, but lubrication "
                         "sets contact.model itself (hertz for the dry sweep, reynolds for the wet one); "
                         "remove the key from the file")
    require_eval_cycles(args, params, "the intervals")
    check_sweep_size(grid.shape, params.run.cycles, backend="ode", workers=args.workers)
    grid.check(params)
    params.with_values({"contact.model": "reynolds"})            # the wet set must be valid too
    if args.full_designs:
        from pistones.analysis.study.lubrication import full_model, full_params

        fm = full_model(params)                                   # and the full model's, on both grids
        if params.lube.compliance_file and args.full_refine:
            # a compliance matrix lives on one film grid (docs/lubrication.md s.11.3.6): no refined counterpart
            raise UsageError(f"--full-refine {args.full_refine} with lube.compliance_file = "
                             f"{params.lube.compliance_file!r}: the matrix is on one film grid and the grid check "
                             f"needs the refined one; use --full-refine 0")
        for refined in ((False, True) if args.full_refine else (False,)):
            full_params(params, fm, cycles=args.full_cycles, eval_cycles=args.full_eval_cycles, refined=refined)
    pressure = pressure_from_args(args)

    from pistones.analysis.lock import folder_lock
    from pistones.analysis.study.lubrication import run_contact_comparison
    from pistones.analysis.study.writers import comparison_csv, comparison_doc, comparison_markdown

    out = Path(args.out)
    with folder_lock(out, "pistones lubrication"):
        comp = run_contact_comparison(params, grid, out, workers=args.workers, progress=not args.quiet,
                                      confidence=args.confidence, pressure=pressure, full_designs=args.full_designs,
                                      full_refine=args.full_refine, full_cycles=args.full_cycles,
                                      full_eval_cycles=args.full_eval_cycles, min_effect=args.min_effect)
    from pistones.analysis.io import save_figure, write_json, write_text

    write_json(out / "lubrication.json", comparison_doc(comp))
    write_text(out / "lubrication.csv", comparison_csv(comp))
    text = comparison_markdown(comp)
    write_text(out / "lubrication.md", text)
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.lubrication import dry_wet_figure

        save_figure(out / "lubrication.png", dry_wet_figure(comp))
        if comp.full and comp.full["rows"]:
            from pistones.analysis.plots.lubrication import three_ways_figure

            save_figure(out / "three_ways.png", three_ways_figure(comparison_doc(comp)))
    from pistones.analysis.study.lubrication import full_failed

    failed = comp.summary["dry"]["failed"] + comp.summary["wet"]["failed"] + full_failed(comp.full)
    e, k, c = grid.shape
    full = comp.full["rows"] if comp.full else []
    print(f"lubrication: {e} x {k} x {c} designs dry and wet, {params.run.cycles} cycles (last "
          f"{params.run.stat_cycles} evaluated)"
          + (f"; {len(full)} on the full slap model, {args.full_cycles} cycles (last {args.full_eval_cycles})"
             if full else "")
          + f"; failed runs: {failed}; wrote {out}/lubrication.json, .csv, .md"
          + ("" if args.no_plots else ", .png"))
    return 1 if failed else 0
