"""Benchmark: an N-cycle 3-DOF run on the Exudyn backend (symbolic user functions and
Python callbacks) beside the direct ODE backend. Wall time of the integration alone.

    python scripts/bench_exudyn.py --cycles 60 [--skip-python]
"""
from __future__ import annotations

import argparse
import json
import time

from pistones.analysis.backends.exudyn import run_exudyn
from pistones.analysis.backends.ode import simulate
from pistones.models import default_params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=60)
    ap.add_argument("--step", type=float, default=None, help="Exudyn GA step (deg); default from solver.rtol")
    ap.add_argument("--skip-python", action="store_true", help="skip the (slow) Python-callback run")
    args = ap.parse_args(argv)
    p = default_params().with_values({"run.cycles": args.cycles})
    rows = {}
    ode = simulate(p, nes=True, store="none", evaluate="stats")
    rows["ode"] = ode.solve_s
    for label, py in (("exudyn_symbolic", False), ("exudyn_python", True)):
        if py and args.skip_python:
            continue
        t0 = time.perf_counter()
        r = run_exudyn(p, nes=True, store="none", evaluate="stats", python_callbacks=py, step=args.step)
        rows[label] = r.solve_s
        rows[label + "_total_s"] = time.perf_counter() - t0
        rows[label + "_stats"] = r.stats
        if not r.success:
            rows[label + "_message"] = r.message
    print(json.dumps({"cycles": args.cycles, "solve_s": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
