"""``pistones select``: the optimum design per mass ratio from a sweep, Tables 1-2, Figs 5-14."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pistones.analysis.cli.common import add_scale_out_args


def register(sub) -> None:
    """Add the ``select`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "select", help="select the optimum NES per mass ratio from a sweep; Tables 1-2 and Figs 5-14",
        description="Apply the selection procedure of docs/model.md s.5 to DIR/sweep.nc on the last cycle (the paper) and "
                    "on the multi-cycle means, with confidence intervals, and report what each optimum costs (swing "
                    "amplitude, largest Floquet multiplier at the sweep's speed, friction-power change) and whether "
                    "its improvements are confirmed on fresh hold-out cycles. Writes selection.json, table1.csv, "
                    "table2.csv, tables.md and figures/ into the results directory (or --out); the hold-out reruns "
                    "are cached in the results directory's runs/.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--results", required=True, metavar="DIR", help="a 'pistones sweep' output directory")
    p.add_argument("--threshold", type=float, default=0.5,
                   help="candidates need a mean severity improvement >= THRESHOLD x the best feasible one")
    p.add_argument("--confidence", type=float, default=0.95, help="level of the intervals")
    p.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles used for the statistics (default: all the sweep evaluated)")
    p.add_argument("--tie-tol", type=float, default=1e-9, help="percentage points within which values tie")
    p.add_argument("--objective", choices=["noi", "a_liner_rms", "a_liner_peak", "slap_energy"], default="noi",
                   help="step 3's ranking criterion: the paper's mean NoI improvement (default), or the improvement "
                        "of the noise at the liner (docs/nvh.md)")
    p.add_argument("--plot-basis", choices=["last", "mean"], default="last",
                   help="improvements shown in the contour maps")
    c = p.add_argument_group("cost and trust (docs/design_study.md s.4)")
    c.add_argument("--holdout", type=int, default=40, metavar="N",
                   help="rerun each optimum and the baseline over N fresh cycles after the evaluated ones and say "
                        "whether each improvement is confirmed there (interval above zero); 0 switches it off")
    c.add_argument("--stable-only", action="store_true",
                   help="candidates only where the linearised pendulum is parametrically stable at the sweep's speed "
                        "(largest Floquet multiplier <= 1, docs/model.md s.12)")
    c.add_argument("--max-swing", type=float, metavar="DEG",
                   help="candidates only whose swing amplitude (max |gamma| over every evaluated cycle) is at most "
                        "DEG degrees (needs a sweep that records gamma_amplitude)")
    c.add_argument("--pressure-trace", metavar="CSV",
                   help="the measured pressure trace the sweep used (needed by the hold-out reruns of such a sweep)")
    add_scale_out_args(c, "the hold-out reruns")
    c.add_argument("--no-spring-check", action="store_true",
                   help="skip the reruns of each optimum with k_t = 0 (and c_t = 0 where stable) that ask whether the "
                        "cubic spring does the work (docs/design_study.md)")
    c.add_argument("--basins", type=int, default=0, metavar="N",
                   help="for each optimum, the attractors of N x N starts (initial swing amplitude x phase, "
                        "40 cycles each) and a flag where fewer than half settle non-swinging (docs/orbits.md; "
                        "about N^2 x 40 cycles per optimum; default 0: off)")
    c.add_argument("--min-effect", type=float, default=5.0, metavar="PCT",
                   help="smallest change of a mean improvement (percentage points) that counts in the spring check")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--out", metavar="DIR", help="output directory (default: the results directory)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``pistones select``: the optimum NES per mass ratio from a sweep, Tables 1-2 and Figs 5-14 (docs/model.md s.5).

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.io import save_figure, write_json, write_text
    from pistones.analysis.study.selection import format_tables, study_report, tables_csv
    from pistones.analysis.study.sweep import load_dataset

    if args.eval_cycles is not None and args.eval_cycles < 2:
        raise UsageError(f"--eval-cycles {args.eval_cycles}: need at least 2")
    if not 0.0 <= args.threshold <= 1.0:
        raise UsageError(f"--threshold {args.threshold!r}: must lie in [0, 1]")
    if not 0 <= args.basins <= 20:
        raise UsageError(f"--basins {args.basins!r}: must lie in 0..20 (0: off; N x N starts per optimum)")
    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence {args.confidence!r}: must lie in (0, 1)")
    if not args.tie_tol >= 0 or args.tie_tol == float("inf"):     # refuses nan and inf too
        raise UsageError(f"--tie-tol {args.tie_tol!r}: must be finite and >= 0")
    from pistones.analysis.cli.common import pressure_from_args

    pressure = pressure_from_args(args)       # a missing or bad trace is refused up front, hold-out or not
    ds = load_dataset(args.results)
    n_have = ds.sizes["cycle"]
    if args.eval_cycles is not None and not 2 <= args.eval_cycles <= n_have:
        raise UsageError(f"--eval-cycles {args.eval_cycles}: the sweep evaluated {n_have} cycles (need 2..{n_have})")
    if ds.attrs.get("baseline_status") != "ok":
        raise UsageError(f"the sweep's baseline run is {ds.attrs.get('baseline_status')!r} "
                         f"({ds.attrs.get('baseline_message')}); rerun 'pistones sweep'")
    if args.holdout < 0 or args.holdout == 1:
        raise UsageError(f"--holdout {args.holdout}: must be 0 (off) or >= 2 cycles (an interval needs two)")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if not 0.0 <= args.min_effect < 100.0:
        raise UsageError(f"--min-effect {args.min_effect!r}: must lie in [0, 100)")
    if args.max_swing is not None and not 0.0 < args.max_swing <= 180.0:
        raise UsageError(f"--max-swing {args.max_swing!r}: must lie in (0, 180] deg")
    if args.holdout:
        from pistones.analysis.cli.common import check_scheduler_reachable

        check_scheduler_reachable(args.scheduler)      # the hold-out reruns use it
    from pistones.analysis.study.cost import candidate_mask, sweep_params
    from pistones.analysis.study.selection import add_costs, optimum_designs

    params = sweep_params(ds)
    allowed, restrictions = candidate_mask(ds, params, stable_only=args.stable_only, max_swing_deg=args.max_swing,
                                           eval_cycles=args.eval_cycles)
    report = study_report(ds, threshold=args.threshold, confidence=args.confidence, eval_cycles=args.eval_cycles,
                          tie_tol=args.tie_tol, allowed=allowed, rank_by=args.objective)
    holdout = None
    designs = optimum_designs(report)
    if args.holdout and designs:          # nothing selected: nothing to check
        holdout = _holdout(args, ds, params, designs, pressure)
    add_costs(report, ds, params, confidence=args.confidence, eval_cycles=args.eval_cycles, holdout=holdout,
              restrictions=restrictions)
    if designs and not args.no_spring_check:
        report.details["spring_check"] = _spring_check(args, ds, params, designs, pressure)
    if designs and args.basins:
        report.details["basins"] = _basins(args, params, designs)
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


def _basins(args, params, designs) -> list[dict]:
    """The attractors of each optimum from ``--basins`` N x N starts; prints the small-basin flags."""
    from tqdm import tqdm

    from pistones.analysis.orbits.study import design_basins

    n = args.basins
    with tqdm(total=n * n * len(designs), desc="basins", unit="start", file=sys.stderr,
              disable=True if args.quiet else None) as bar:
        rows = design_basins(params, designs, n, on_start=lambda k: bar.update(1))
    for r in rows:
        if r["non_swinging_basin_small"]:
            print(f"select: flag: {r['epsilon']:g} % / {r['k_t']:g} / {r['c_t']:g}: only "
                  f"{100 * r['non_swinging_fraction']:.0f} % of {r['n_starts']} starts settle non-swinging "
                  f"(an engine may well find the swinging state)", file=sys.stderr)
    return rows


def _spring_check(args, ds, params, designs, pressure):
    """Rerun each optimum with k_t = 0 and c_t = 0 (where stable) into the sweep's run cache."""
    from pistones.analysis.study.spring_check import run_spring_check
    from pistones.analysis.study.cache import pressure_id

    if pressure_id(pressure) != str(ds.attrs.get("pressure", "wiebe")):
        return None                       # the reruns need the sweep's pressure (the hold-out says so)
    model = str(ds.attrs.get("model_script") or "") or None
    model_sha = None
    if model is not None:
        import hashlib

        try:
            model_sha = hashlib.sha256(Path(model).read_bytes()).hexdigest()[:16]
        except OSError:
            return None
    n = args.eval_cycles or int(ds.sizes["cycle"])
    p = params.with_values({"run.stat_cycles": n}, source="spring check")
    if not args.quiet:
        print(f"select: spring check, {len(designs)} optima rerun with k_t = 0 (and c_t = 0 where stable)",
              file=sys.stderr, flush=True)
    return run_spring_check(p, designs, args.results, confidence=args.confidence, min_effect=args.min_effect,
                            backend=str(ds.attrs.get("backend", "ode")), pressure=pressure, model=model,
                            model_sha=model_sha, workers=args.workers, scheduler=args.scheduler,
                            progress=not args.quiet)


def _holdout(args, ds, params, designs, pressure):
    """Run the hold-out reruns of ``designs`` (with the ``--pressure-trace`` table ``pressure``) into the sweep's run cache."""
    from pistones.analysis.errors import UsageError
    from pistones.analysis.study.holdout import run_holdout
    from pistones.analysis.study.cache import pressure_id

    want = str(ds.attrs.get("pressure", "wiebe"))
    if pressure_id(pressure) != want:
        raise UsageError(f"--holdout: the sweep used pressure {want!r}, not {pressure_id(pressure)!r}; pass the sweep's "
                         "--pressure-trace CSV (or --holdout 0)")
    model = str(ds.attrs.get("model_script") or "") or None
    model_sha = None
    if model is not None:
        import hashlib

        try:
            model_sha = hashlib.sha256(Path(model).read_bytes()).hexdigest()[:16]
        except OSError as exc:
            raise UsageError(f"--holdout: cannot read the sweep's model script {model!r} ({exc.strerror})") from None
    c = params.run.cycles
    if not args.quiet:
        print(f"select: hold-out check, {len(designs)} optima + baseline rerun for cycles {c + 1}-{c + args.holdout}",
              file=sys.stderr, flush=True)
    from pistones.analysis.lock import ensure_held

    # the hold-out runs go into the sweep's run cache, --results/runs, whatever --out says:
    # select is a writer of --results then and holds its lock (docs/robustness.md)
    ensure_held(args.results, "pistones select")
    res = run_holdout(params, designs, args.results, args.holdout, confidence=args.confidence,
                      backend=str(ds.attrs.get("backend", "ode")), pressure=pressure, model=model, model_sha=model_sha,
                      workers=args.workers, scheduler=args.scheduler, progress=not args.quiet)
    if not args.quiet:
        print(f"select: hold-out reruns: {res.n_computed} computed, {res.n_cached} cached", file=sys.stderr, flush=True)
    return res
