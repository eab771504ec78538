"""``pistones optimise``: NSGA-II search for the Pareto front of impact reduction against power-loss increase."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, add_scale_out_args, params_with_eval_cycles, pressure_from_args


def register(sub) -> None:
    """Add the ``optimise`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "optimise", help="multi-objective NES design search (NSGA-II): Pareto front of impact improvement "
                         "against power-loss increase into DIR",
        description="Search epsilon, k_t, c_t (and optionally the pendulum length L_t) continuously with "
                    "pymoo's NSGA-II for the designs that trade the mean severity, NoI and ET improvements "
                    "(last-cycles means) against the increase of the mean friction power loss. Every "
                    "evaluation is a cached run under DIR/runs/<hash>.json (the sweep's cache: pointing --out at "
                    "a sweep directory reuses its runs); rerunning with the same settings resumes an interrupted "
                    "search by deterministic replay. A range LO:HI with LO = HI fixes the variable. Writes "
                    "DIR/pareto.csv, evaluations.csv, optimise.json, report.md and figures/.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False)
    g = p.add_argument_group("search")
    g.add_argument("--budget", type=int, default=200, metavar="N", help="design evaluations (simulations) in all")
    g.add_argument("--pop-size", type=int, default=20, metavar="N", help="NSGA-II population size")
    g.add_argument("--seed", type=int, default=1, help="seed of NSGA-II (same seed, same front)")
    g.add_argument("--mass-ratio-range", default="5:20", metavar="LO:HI", help="epsilon range in %%")
    g.add_argument("--kt-range", default="10:110", metavar="LO:HI", help="k_t range in Nm/rad^3")
    g.add_argument("--ct-range", default="0:0.04", metavar="LO:HI", help="c_t range in Nms/rad")
    g.add_argument("--lt-range", metavar="LO:HI",
                   help="also search the pendulum length L_t in m (default: fixed at nes.length); the upper end "
                        "must fit the bore, see --max-swing")
    g.add_argument("--max-swing", type=float, default=90.0, metavar="DEG",
                   help="pendulum swing |gamma| the bore must have room for: L_t <= (bore/2 - clearance)/sin(swing)")
    g.add_argument("--max-gamma-amplitude", type=float, metavar="DEG",
                   help="swing constraint: designs whose swing amplitude (max |gamma| over any evaluated cycle) "
                        "exceeds DEG are infeasible (unlike --max-swing, which only bounds L_t by the bore)")
    g.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles the objectives average (default: run.stat_cycles)")
    g.add_argument("--confidence", type=float, default=0.95, help="level of the objective intervals")
    g.add_argument("--objective", action="append", choices=["nvh", "slap"], default=[], dest="extra_objectives",
                   help="add an objective on the noise at the liner (repeatable): nvh = improvement of a_liner's RMS, "
                        "slap = of the slap kinetic energy (docs/nvh.md); evaluations.csv records both and the "
                        "hardware cost either way")
    r = p.add_argument_group("reference designs")
    r.add_argument("--selection", metavar="FILE",
                   help="a 'pistones select' selection.json: its grid optima are evaluated, marked and compared "
                        "with the front")
    r.add_argument("--selection-basis", choices=["last", "mean", "both"], default="both",
                   help="which grid optima of the selection: the last-cycle ones (the paper's procedure), the "
                        "multi-cycle ones, or both")
    r.add_argument("--no-paper", action="store_true", help="do not evaluate and mark the paper's Table 1 designs")
    b = p.add_argument_group("execution")
    add_scale_out_args(b, "the simulations")
    b.add_argument("--no-plots", action="store_true", help="skip the figures")
    b.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (also the run cache)")
    p.set_defaults(func=run)


def _bounds(text: str, name: str) -> tuple[float, float]:
    from pistones.analysis.errors import UsageError

    parts = text.split(":")
    try:
        nums = [float(x) for x in parts]
    except ValueError:
        raise UsageError(f"--{name} {text!r}: expected LO:HI numbers") from None
    if len(nums) == 1:
        nums = nums * 2
    if len(nums) != 2:
        raise UsageError(f"--{name} {text!r}: expected LO:HI")
    if nums[1] < nums[0]:
        raise UsageError(f"--{name} {text!r}: HI must not be below LO")
    return nums[0], nums[1]


def run(args) -> int:
    """Run ``pistones optimise``: the NSGA-II NES design search: the Pareto front of impact improvement against power-loss increase.

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.study.design_space import design_space
    from pistones.analysis.study.optimise import reference_designs

    # the options' own syntax first, so that one bad value is not hidden behind the cycle count
    bounds = dict(mass_ratio=_bounds(args.mass_ratio_range, "mass-ratio-range"), k_t=_bounds(args.kt_range, "kt-range"),
                  c_t=_bounds(args.ct_range, "ct-range"),
                  length=None if args.lt_range is None else _bounds(args.lt_range, "lt-range"))
    if args.pop_size < 4:
        raise UsageError(f"--pop-size {args.pop_size}: must be >= 4")
    if args.budget < args.pop_size:
        raise UsageError(f"--budget {args.budget}: must be at least --pop-size {args.pop_size}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    from pistones.analysis.guards import check_scheduler

    check_scheduler(args.scheduler)
    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if not 0.0 < args.max_swing <= 90.0:
        raise UsageError(f"--max-swing {args.max_swing!r}: must lie in (0, 90] deg")
    if args.max_gamma_amplitude is not None and not 0.0 < args.max_gamma_amplitude <= 180.0:
        raise UsageError(f"--max-gamma-amplitude {args.max_gamma_amplitude!r}: must lie in (0, 180] deg")
    from pistones.analysis.cli.common import require_eval_cycles
    from pistones.analysis.guards import check_search_size

    params = params_with_eval_cycles(args)
    require_eval_cycles(args, params, "the objectives")

    check_search_size(args.pop_size, args.budget, params.run.cycles, workers=args.workers)
    space = design_space(params, **bounds, max_swing_deg=args.max_swing)
    for corner in (space.lower, space.upper):            # the box's extreme designs must be valid
        params.with_values(space.values(corner), source="optimise range")
    selection = None
    if args.selection:
        from pistones.models.params import MAX_JSON_BYTES, check_input_file

        if Path(args.selection).exists():
            check_input_file(args.selection, "--selection", MAX_JSON_BYTES)   # a regular file, size-capped
        try:
            selection = json.loads(Path(args.selection).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UsageError(f"--selection {args.selection!r}: cannot read ({exc})") from None
        if not isinstance(selection, dict) or selection.get("schema") != "pistones.selection/1":
            raise UsageError(f"--selection {args.selection!r}: not a pistones selection.json")
    bases = ("last", "mean") if args.selection_basis == "both" else (args.selection_basis,)
    refs = reference_designs(params, selection, paper=not args.no_paper, bases=bases)
    pressure = pressure_from_args(args)

    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.study.evaluation import OBJECTIVES
    from pistones.analysis.study.optimise import run_optimise
    from pistones.analysis.study.writers import evaluations_csv, pareto_csv, report_markdown, summary_doc

    def progress(g):
        if not args.quiet:
            print(f"optimise: generation {g.index}: {g.evaluations}/{args.budget} evaluations "
                  f"({g.computed} computed, {g.cached} cached), front {g.front_size} designs", file=sys.stderr,
                  flush=True)

    out = Path(args.out)
    from pistones.analysis.lock import hold

    from pistones.analysis.cli.common import check_scheduler_reachable

    check_scheduler_reachable(args.scheduler)      # a dead scheduler: exit 2 before the lock exists
    hold(out, "pistones optimise")         # released by the CLI when the command ends
    res = run_optimise(params, space, out, budget=args.budget, pop_size=args.pop_size, seed=args.seed,
                       pressure=pressure, workers=args.workers, scheduler=args.scheduler, references=refs,
                       confidence=args.confidence, max_gamma_amplitude_deg=args.max_gamma_amplitude,
                       on_generation=progress,
                       objectives=OBJECTIVES + tuple(dict.fromkeys(args.extra_objectives)))
    doc = summary_doc(res)
    doc["settings"]["selection"] = None if not args.selection else str(Path(args.selection).resolve())
    doc["settings"]["selection_basis"] = args.selection_basis if args.selection else None
    write_text(out / "pareto.csv", pareto_csv(res))
    write_text(out / "evaluations.csv", evaluations_csv(res))
    write_json(out / "optimise.json", doc)
    text = report_markdown(res)
    write_text(out / "report.md", text)
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.optimise import optimise_figures

        for name, fig in optimise_figures(res).items():
            save_figure(out / "figures" / f"{name}.png", fig)
    print(text, end="")
    print(f"wrote {out}/pareto.csv, evaluations.csv, optimise.json, report.md" + ("" if args.no_plots else ", figures/"))
    return 0
