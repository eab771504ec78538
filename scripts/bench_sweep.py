"""Benchmark: the paper's full design sweep (1 baseline + 1,323 designs, 60 cycles, 3000 rpm, ODE).

Usage::

    python scripts/bench_sweep.py --out /tmp/bench_sweep [--workers 2] [--mass-ratios N] [--keep]

Runs into a fresh directory (the cache is emptied first unless ``--keep``), then reruns it
to time the fully cached path, and prints wall time, runs per second and the mean
integration time per run. ``--mass-ratios N`` runs only the first N mass ratios of the
grid (189 designs each; a quicker estimate). Results: ``OUT/sweep.nc``,
``OUT/sweep.json``; a JSON line with the numbers is printed last and written into the
``bench_sweep`` block of docs/benchmarks.md (scripts/docblock.py) unless ``--no-write``.
"""
from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from pistones.analysis.study import Grid, SweepSpec, paper_grid, run_sweep
from pistones.models import default_params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--workers", type=int, default=None, help="default: CPU count")
    ap.add_argument("--mass-ratios", type=int, default=None, metavar="N",
                    help="only the first N mass ratios of the paper grid (quick estimate)")
    ap.add_argument("--keep", action="store_true", help="keep an existing cache (resume instead of a cold run)")
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args(argv)
    grid = paper_grid()
    if args.mass_ratios:
        grid = Grid(grid.epsilon[:args.mass_ratios], grid.k_t, grid.c_t)
    params = default_params()
    spec = SweepSpec(params, grid, keep_history=())
    if args.out.exists() and not args.keep:
        shutil.rmtree(args.out)
    t0 = time.perf_counter()
    cold = run_sweep(spec, args.out, workers=args.workers, progress=True)
    cold_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm = run_sweep(spec, args.out, workers=args.workers, progress=False)
    warm_s = time.perf_counter() - t0
    res = {"runs": cold.n_tasks, "computed": cold.n_computed, "failed": cold.n_failed,
           "cycles": params.run.cycles, "rpm": params.engine.rpm, "rtol": cold.dataset.attrs["rtol"],
           "atol": cold.dataset.attrs["atol"], "workers": args.workers, "wall_s": round(cold_s, 2),
           "runs_per_s": round(cold.n_computed / cold_s, 3) if cold.n_computed else None,
           "mean_solve_s_per_run": round(cold.solve_s / max(cold.n_computed, 1), 4),
           "cached_rerun_s": round(warm_s, 2), "disk_runs_MB": round(sum(
               f.stat().st_size for f in (args.out / "runs").glob("*.json")) / 1e6, 2)}
    print(json.dumps(res))
    if not args.no_write:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from docblock import write_block

        command = " ".join(["python scripts/bench_sweep.py", *(argv if argv is not None else sys.argv[1:])])
        write_block("docs/benchmarks.md", "bench_sweep", "bench_sweep.py", command, ["```", json.dumps(res), "```"],
                    title="The paper's design sweep (issue 4, scripts/bench_sweep.py)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
