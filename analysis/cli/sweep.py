"""``pistones sweep``: the NES design grid against one 2-DOF baseline (cached, resumable, parallel)."""
from __future__ import annotations

import argparse
from pathlib import Path

from pistones.analysis.cli.common import add_param_args, add_scale_out_args, params_with_eval_cycles, pressure_from_args


def register(sub) -> None:
    """Add the ``sweep`` sub-command and its options to ``subparsers`` (sets ``func`` to :func:`run`)."""
    p = sub.add_parser(
        "sweep", help="run the NES design sweep (1 baseline + the epsilon x k_t x c_t grid) into DIR/sweep.nc",
        description="Run the design sweep of docs/model.md s.5. Each run is cached under DIR/runs/<hash>.json (hash of "
                    "all its inputs and the code version), so a rerun or a resumed sweep computes only what "
                    "is missing. Ranges START:STOP:STEP are inclusive. Results: DIR/sweep.nc (dims epsilon, "
                    "k_t, c_t, cycle), DIR/sweep.json (counts and timing).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_param_args(p, nes=False)
    g = p.add_argument_group("grid")
    from pistones.analysis.cli.common import add_absorber_arg
    add_absorber_arg(g)
    g.add_argument("--mass-ratios", default="5:20:2.5", metavar="LIST",
                   help="mass ratios epsilon in %% (comma list or START:STOP:STEP)")
    g.add_argument("--kt", dest="kt_range", default="10:110:5", metavar="START:STOP:STEP", help="k_t range in Nm/rad^3")
    g.add_argument("--ct", dest="ct_range", default="0:0.04:0.005", metavar="START:STOP:STEP", help="c_t range in Nms/rad")
    g.add_argument("--eval-cycles", type=int, metavar="N",
                   help="last cycles evaluated for the statistics (default: run.stat_cycles)")
    g.add_argument("--keep-history", default="paper", metavar="LIST",
                   help="designs whose last three cycles are stored in DIR/histories: 'paper' (the paper's "
                        "Table 1 optima), 'none', or EPS:KT:CT,EPS:KT:CT,...")
    b = p.add_argument_group("execution")
    b.add_argument("--backend", choices=["ode", "exudyn"], help="model backend (default: ode; exudyn with --model)")
    b.add_argument("--model", metavar="SCRIPT", help="an edited Exudyn model script (implies --backend exudyn)")
    add_scale_out_args(b, "the tasks")
    b.add_argument("--retry-failed", action="store_true", help="run tasks stored as failed again")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--max-designs", type=int, metavar="N", default=None,
                   help="refuse grids of more than N designs (default 100,000; docs/robustness.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (also the run cache)")
    p.set_defaults(func=run)


def _keep_history(text: str):
    from pistones.analysis.errors import UsageError
    from pistones.analysis.study.paper import OPTIMA as PAPER_OPTIMA

    if text == "paper":
        return PAPER_OPTIMA
    if text == "none":
        return ()
    out = []
    for item in text.split(","):
        try:
            e, k, c = (float(x) for x in item.split(":"))
        except ValueError:
            raise UsageError(f"--keep-history {item!r}: expected EPS:KT:CT") from None
        out.append((e, k, c))
    return tuple(out)


def run(args) -> int:
    """Run ``pistones sweep``: the NES design sweep (one 2-DOF baseline and the epsilon x k_t x c_t grid) into ``DIR/sweep.nc``.

    Returns the exit status: 0. Bad input raises ParameterError or UsageError (exit 2).
    """
    from pistones.analysis.errors import UsageError
    from pistones.analysis.study.grid import Grid, parse_list, parse_range
    from pistones.analysis.study.sweep import SweepSpec, run_sweep

    params = params_with_eval_cycles(args)
    if args.model is not None:
        from pistones.analysis.cli.common import check_script_arg

        check_script_arg(args.model, "--model")        # missing, not a regular file, above 1 MiB: exit 2
    if args.model is not None and args.backend == "ode":
        raise UsageError("--model runs on the exudyn backend; drop --backend ode")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    from pistones.analysis.guards import check_scheduler

    check_scheduler(args.scheduler)
    backend = "exudyn" if args.model else (args.backend or "ode")
    from pistones.analysis.backends.exudyn.scripts import check_model_script
    from pistones.analysis.guards import check_sweep_size
    from pistones.analysis.lock import folder_lock

    if args.max_designs is not None and args.max_designs < 1:
        raise UsageError(f"--max-designs {args.max_designs}: must be >= 1")
    grid = Grid(parse_list(args.mass_ratios, "mass-ratios"), parse_range(args.kt_range, "kt"), parse_range(args.ct_range, "ct"))
    check_sweep_size(grid.shape, params.run.cycles, backend=backend, workers=args.workers,
                     max_designs=args.max_designs)
    grid.check(params)
    pressure = pressure_from_args(args)
    spec = SweepSpec(params=params, grid=grid, backend=backend, model=args.model,
                     pressure=pressure, keep_history=_keep_history(args.keep_history))
    if args.model is not None:
        check_model_script(args.model, params, pressure)      # exit 2 before any run, as simulate
    from pistones.analysis.cli.common import check_scheduler_reachable

    check_scheduler_reachable(args.scheduler)      # a dead scheduler: exit 2 before the lock and runs/ exist
    with folder_lock(args.out, "pistones sweep"):
        res = run_sweep(spec, Path(args.out), workers=args.workers, scheduler=args.scheduler,
                        progress=not args.quiet, retry_failed=args.retry_failed)
    e, k, c = grid.shape
    print(f"sweep [{backend}] {params.engine.rpm:g} rpm, {params.run.cycles} cycles (last {params.run.stat_cycles} "
          f"evaluated): {res.n_tasks} runs = 1 baseline + {e} x {k} x {c} designs; computed {res.n_computed}, "
          f"cached {res.n_cached}, failed {res.n_failed}; wall {res.wall_s:.1f} s")
    print(f"wrote {res.path}")
    return 0

