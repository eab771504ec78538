"""``pistones sensitivity``: how a design's claims move with the estimated data (docs/sensitivity.md)."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, add_scale_out_args, params_with_eval_cycles, pressure_from_args


def register(sub) -> None:
    """Add the ``sensitivity`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "sensitivity", help="vary one estimated parameter at a time and check which claims of a design survive",
        description="Rerun the 2-DOF baseline and one NES design with each estimated parameter varied in turn "
                    "(contact.e_mod x0.5 and x2, contact.radius x0.5 and x2, contact.clearance -/+25 %, contact.zeta "
                    "x0.3 and x3, piston.i_pis -/+30 %, piston.a and piston.b -/+20 %, engine.rpm -/+500). Writes "
                    "DIR/sensitivity.csv (one row per variation: improvements with intervals, power-loss change, "
                    "max penetration, swing amplitude), sensitivity.json (which claims survive every variation), "
                    "sensitivity.md and the tornado plot sensitivity.png. Every run is cached under DIR/runs/.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False)
    g = p.add_argument_group("study")
    g.add_argument("--design", metavar="EPS:KT:CT",
                   help="the NES design: mass ratio %%, k_t Nm/rad^3, c_t Nms/rad (default: the set's nes.* values)")
    g.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles the statistics use (default: run.stat_cycles, capped at --cycles)")
    g.add_argument("--vary", action="append", default=[], metavar="KEY",
                   help="vary only this parameter (repeatable; default: all of them)")
    g.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    g.add_argument("--min-effect", type=float, default=5.0, metavar="PCT",
                   help="smallest mean improvement (%%) a claim needs besides an interval above zero")
    b = p.add_argument_group("execution")
    add_scale_out_args(b, "the simulations")
    b.add_argument("--no-plots", action="store_true", help="skip the tornado plot")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (also the run cache)")
    p.set_defaults(func=run)


def parse_design(text: str) -> tuple[float, float, float]:
    """``EPS:KT:CT`` -> (epsilon %, k_t, c_t); UsageError on anything else."""
    from pistones.analysis.errors import UsageError

    parts = text.split(":")
    try:
        vals = [float(x) for x in parts]
    except ValueError:
        raise UsageError(f"--design {text!r}: expected EPS:KT:CT numbers (e.g. 12.5:80:0.02)") from None
    if len(vals) != 3:
        raise UsageError(f"--design {text!r}: expected three values EPS:KT:CT (e.g. 12.5:80:0.02)")
    eps, kt, ct = vals
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"--design {text!r}: values must be finite")
    if eps <= 0:
        raise UsageError(f"--design {text!r}: the mass ratio must be > 0 %")
    if kt < 0 or ct < 0:
        raise UsageError(f"--design {text!r}: k_t and c_t must be >= 0")
    return eps, kt, ct


def run(args) -> int:
    """Run ``pistones sensitivity``: each estimated parameter varied alone for the baseline and the design.

    Returns the exit status: 0, or 1 if a run failed. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.study.sensitivity import run_sensitivity, variations_for

    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if not (0.0 <= args.min_effect < 100.0):
        raise UsageError(f"--min-effect {args.min_effect!r}: must lie in [0, 100) %")
    from pistones.analysis.guards import check_scheduler

    check_scheduler(args.scheduler)
    # the options' own syntax first, so that one bad value is not hidden behind the cycle count
    design = parse_design(args.design) if args.design else None
    variations = variations_for(args.vary)
    from pistones.analysis.cli.common import require_eval_cycles

    params = params_with_eval_cycles(args)
    require_eval_cycles(args, params, "the intervals")
    design = design or (params.nes.mass_ratio, params.nes.k_t, params.nes.c_t)
    params.with_values({"nes.mass_ratio": design[0], "nes.k_t": design[1], "nes.c_t": design[2]})  # refuse bad values
    for v in variations:
        v.apply(params)          # a variation giving an invalid set is refused before anything runs
    pressure = pressure_from_args(args)
    from pistones.analysis.cli.common import check_scheduler_reachable

    check_scheduler_reachable(args.scheduler)      # malformed or dead: exit 2 before runs/ exists
    out = Path(args.out)
    if not args.quiet:
        print(f"sensitivity: {len(variations)} variations + nominal, 2 runs each, {params.run.cycles} cycles "
              f"(last {params.run.stat_cycles} evaluated), design {design[0]:g} % / {design[1]:g} / {design[2]:g}",
              file=sys.stderr, flush=True)
    res = run_sensitivity(params, design, out, variations=variations, confidence=args.confidence, pressure=pressure,
                          workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
                          min_effect=args.min_effect)

    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.study.sensitivity import sensitivity_csv, sensitivity_doc, sensitivity_markdown

    write_text(out / "sensitivity.csv", sensitivity_csv(res))
    write_json(out / "sensitivity.json", sensitivity_doc(res))
    text = sensitivity_markdown(res)
    write_text(out / "sensitivity.md", text)
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.sensitivity import tornado_figure

        save_figure(out / "sensitivity.png", tornado_figure(res))
    print(text, end="")
    print(f"sensitivity: {res.n_computed} runs computed, {res.n_cached} cached; wrote {out}/sensitivity.csv, "
          "sensitivity.json, sensitivity.md" + ("" if args.no_plots else ", sensitivity.png"))
    return 0
