"""``pistones alternatives``: the NES beside the classic cures of slap and the rotor absorber (docs/alternatives.md)."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, add_scale_out_args, pressure_from_args

#: the lubricated model's run length: its response is periodic from about the third cycle (the impact
#: metrics repeat to 1e-4, the pendulum's swing to 1e-6 by the sixth: docs/alternatives.md s.2)
WET_CYCLES, WET_EVAL_CYCLES = 12, 6
#: --quick: (dry cycles, dry evaluated, wet cycles, wet evaluated): the wet runs' cycles 3-4 (cycle 2 warms
#: the liner up) already repeat to 1e-4; the wet runs are most of the cost
QUICK = (12, 6, 4, 2)


def register(sub) -> None:
    """Add the ``alternatives`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "alternatives", help="the NES beside the classic cures (pin and crank offset, clearance, skirt profile) "
                             "and the rotor absorber, dry and wet",
        description="Run the 2-DOF baseline and, each changed alone, the NES design, piston.pin_offset -1, -0.5, "
                    "+0.5 and +1 mm, engine.crank_offset (+3 mm), contact.clearance -5 and +5 um, the shipped "
                    "example skirt profile (lube.profile_file; wet only: the dry model has no skirt surface) and "
                    "the rotor absorber (nes.absorber = rotor), on the dry model (contact.model = hertz) and on "
                    "the lubricated one (reynolds), each against the baseline of its contact model. Writes "
                    "DIR/alternatives.csv (one row per alternative and contact model: improvements with "
                    "intervals, friction power, liner band levels, every metric's interval), alternatives.json, "
                    "alternatives.md and the ranking figure alternatives.png. Runs are cached under DIR/runs/ "
                    "(a rerun resumes). The NES design: --selection, else --design, else the set's nes.* values.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False)
    g = p.add_argument_group("study")
    ex = g.add_mutually_exclusive_group()
    ex.add_argument("--design", metavar="EPS:KT:CT",
                    help="the NES design: mass ratio %%, k_t Nm/rad^3, c_t Nms/rad (default: the set's nes.* values, "
                         "the paper's 12.5 %% optimum)")
    ex.add_argument("--selection", metavar="PATH",
                    help="a selection.json of 'pistones select' (or its folder): the NES is its best parametrically "
                         "stable optimum")
    g.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles of the dry runs the statistics use (default: run.stat_cycles)")
    g.add_argument("--wet-cycles", type=int, metavar="N",
                   help=f"cycles of the lubricated runs (default {WET_CYCLES}: the wet response is periodic)")
    g.add_argument("--wet-eval-cycles", type=int, metavar="N",
                   help=f"last cycles of the lubricated runs evaluated (default {WET_EVAL_CYCLES})")
    g.add_argument("--quick", action="store_true",
                   help=f"short runs: dry {QUICK[0]} cycles (last {QUICK[1]}), wet {QUICK[2]} (last {QUICK[3]}); "
                        "explicit --cycles/--eval-cycles/--wet-* win")
    g.add_argument("--only", metavar="NAMES",
                   help="comma list of alternatives to run (baseline always runs): baseline, nes, pin_offset_m1.0mm, "
                        "pin_offset_m0.5mm, pin_offset_p0.5mm, pin_offset_p1.0mm, crank_offset, clearance_m5um, "
                        "clearance_p5um, skirt_profile, rotor")
    g.add_argument("--contact", choices=("both", "dry", "wet"), default="both", help="the contact models run")
    g.add_argument("--crank-offset", type=float, metavar="MM", default=3.0,
                   help="engine.crank_offset of the crank-offset alternative, mm toward the thrust side")
    g.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    g.add_argument("--min-effect", type=float, default=5.0, metavar="PCT",
                   help="smallest mean improvement (%%) that counts besides an interval above zero")
    b = p.add_argument_group("execution")
    add_scale_out_args(b, "the simulations")
    b.add_argument("--no-plots", action="store_true", help="skip the ranking figure")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (also the run cache)")
    p.set_defaults(func=run)


def pick_design(params, *, selection: str | Path | None = None, design: tuple | None = None,
                min_effect: float = 5.0) -> dict:
    """The NES design of the ``nes`` and ``rotor`` rows, and how it was chosen (``source``).

    With ``selection`` (a ``selection.json`` or its folder): the best parametrically stable optimum
    (:func:`pistones.analysis.report.verdicts.best_stable`: all three group improvements count, the
    largest mean severity), else the stable optimum with the largest mean severity improvement;
    a selection without a stable optimum is refused (UsageError). Else ``design``; else the set's
    ``nes.*`` values (the paper's 12.5 % optimum, parametrically stable at 3000 rpm).
    """
    from pistones.analysis.errors import UsageError

    if selection is not None:
        from pistones.analysis.report.document import read_json
        from pistones.analysis.report.verdicts import best_stable, selected_optima

        path = Path(selection)
        path = path / "selection.json" if path.is_dir() else path
        if not path.is_file():
            raise UsageError(f"--selection {str(selection)!r}: no selection.json there (run 'pistones select')")
        doc = read_json(path)
        if not isinstance(doc, dict) or not isinstance(doc.get("mass_ratios"), list):
            raise UsageError(f"--selection {str(selection)!r}: not a selection.json of 'pistones select'")
        optima = selected_optima(doc)
        stable = [o for o in optima if o["stable"] is True]
        if not stable:
            raise UsageError(f"--selection {str(selection)!r}: none of its {len(optima)} optima is parametrically "
                             f"stable (max abs(mu) <= 1); give --design EPS:KT:CT instead")
        best = best_stable(optima, min_effect)
        how = "the best stable optimum of the selection (all three group improvements count)"
        if best is None:
            best = max(stable, key=lambda o: ((o["improvements"].get("severity") or {}).get("mean") or -math.inf))
            how = ("the stable optimum of the selection with the largest mean severity improvement (no stable "
                   "optimum has all three group improvements counting)")
        return {"epsilon": float(best["epsilon"]), "k_t": float(best["k_t"]), "c_t": float(best["c_t"]),
                "source": f"{how}: {path}"}
    if design is not None:
        return {"epsilon": float(design[0]), "k_t": float(design[1]), "c_t": float(design[2]), "source": "--design"}
    n = params.nes
    return {"epsilon": float(n.mass_ratio), "k_t": float(n.k_t), "c_t": float(n.c_t),
            "source": f"the parameter set's nes.* values ({params.name})"}


def _positive(name: str, v: int | None) -> None:
    from pistones.analysis.errors import UsageError

    if v is not None and v < 1:
        raise UsageError(f"{name} {v}: must be >= 1")


def run(args) -> int:
    """Run ``pistones alternatives``. Returns 0, or 1 if a run failed (recorded; the rest is written).

    Bad input raises ParameterError or UsageError (exit 2) before anything is written.
    """
    from pistones.analysis.cli.common import (check_scheduler_reachable, params_from_args, require_eval_cycles)
    from pistones.analysis.cli.sensitivity import parse_design
    from pistones.analysis.errors import UsageError
    from pistones.analysis.guards import check_scheduler
    from pistones.analysis.study import alternatives as alt

    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if not 0.0 <= args.min_effect < 100.0:
        raise UsageError(f"--min-effect {args.min_effect!r}: must lie in [0, 100) %")
    for name, v in (("--workers", args.workers), ("--cycles", args.cycles), ("--eval-cycles", args.eval_cycles),
                    ("--wet-cycles", args.wet_cycles), ("--wet-eval-cycles", args.wet_eval_cycles)):
        _positive(name, v)
    check_scheduler(args.scheduler)
    design = parse_design(args.design) if args.design else None
    if args.quick:
        args.cycles = QUICK[0] if args.cycles is None else args.cycles
        if args.eval_cycles is None:
            args.eval_cycles = min(QUICK[1], args.cycles)
    params = params_from_args(args)
    require_eval_cycles(args, params, "the intervals")
    wet_n = args.wet_cycles or (QUICK[2] if args.quick else WET_CYCLES)
    wet_k = args.wet_eval_cycles or min(QUICK[3] if args.quick else WET_EVAL_CYCLES, wet_n)
    if wet_k > wet_n:
        raise UsageError(f"--wet-eval-cycles {wet_k} exceeds the {wet_n} wet cycles run")
    if wet_k < 2:
        raise UsageError(f"--wet-eval-cycles {wet_k}: the intervals need at least 2 evaluated cycles")
    if not (math.isfinite(args.crank_offset)):
        raise UsageError(f"--crank-offset {args.crank_offset!r}: must be a finite number of mm")
    alts = alt.default_alternatives(params, crank_offset=1e-3 * args.crank_offset)
    if args.only is not None:
        names = [s.strip() for s in args.only.split(",")]
        known = [a.name for a in alts]
        bad = [s for s in names if s not in known]
        if bad or not any(names):
            raise UsageError(f"--only {(bad or [args.only])[0]!r}: alternatives are {', '.join(known)}")
        alts = [a for a in alts if a.name in names or a.name == "baseline"]
    pick = pick_design(params, selection=args.selection, design=design, min_effect=args.min_effect)
    params.with_values({"nes.mass_ratio": pick["epsilon"], "nes.k_t": pick["k_t"], "nes.c_t": pick["c_t"]},
                       source="alternatives design")                # a bad design is refused here
    params.with_values({"engine.crank_offset": 1e-3 * args.crank_offset}, source="--crank-offset")  # even if unused
    for c in (("dry", "wet") if args.contact == "both" else (args.contact,)):
        alt.contact_params(params, c, *((params.run.cycles, params.run.stat_cycles) if c == "dry" else (wet_n, wet_k)))
    pressure = pressure_from_args(args)
    check_scheduler_reachable(args.scheduler)
    contacts = ("dry", "wet") if args.contact == "both" else (args.contact,)
    out = Path(args.out)
    n_runs = sum(1 for c in contacts for a in alts if not (c == "dry" and a.dry_na))
    if not args.quiet:
        print(f"alternatives: {len(alts)} alternatives x {len(contacts)} contact models ({n_runs} runs); dry "
              f"{params.run.cycles} cycles (last {params.run.stat_cycles}), wet {wet_n} (last {wet_k}); NES "
              f"{pick['epsilon']:g} % / {pick['k_t']:g} / {pick['c_t']:g} from {pick['source']}",
              file=sys.stderr, flush=True)
    res = alt.run_alternatives(params, pick, out, wet_cycles=wet_n, wet_eval_cycles=wet_k, alternatives=alts,
                               contacts=contacts, confidence=args.confidence, min_effect=args.min_effect,
                               pressure=pressure, workers=args.workers, scheduler=args.scheduler,
                               progress=not args.quiet)
    write_outputs(res, out, plots=not args.no_plots)
    text = alt.alternatives_markdown(res)
    print(text, end="")
    failed = [r for r in res.rows if r["status"] == "failed"]
    print(f"alternatives: {res.n_computed} runs computed, {res.n_cached} cached"
          + (f", {len(failed)} failed (recorded with their reasons)" if failed else "")
          + f"; wrote {out}/alternatives.csv, alternatives.json, alternatives.md"
          + ("" if args.no_plots else ", alternatives.png"))
    return 1 if failed else 0


def write_outputs(res, out: Path, *, plots: bool = True) -> None:
    """``alternatives.csv``, ``.json``, ``.md`` and (with ``plots``) the ranking figure ``alternatives.png``."""
    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.study import alternatives as alt

    write_text(out / "alternatives.csv", alt.alternatives_csv(res))
    write_json(out / "alternatives.json", alt.alternatives_doc(res))
    write_text(out / "alternatives.md", alt.alternatives_markdown(res))
    if plots:
        import matplotlib

        matplotlib.use("Agg")
        from pistones.analysis.plots.alternatives import ranking_figure

        save_figure(out / "alternatives.png", ranking_figure(res))
