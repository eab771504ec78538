"""Convergence study of the direct ODE: how trajectories and per-cycle metrics move with the tolerance.

Usage: python scripts/convergence_study.py [--cycles 60] [--out docs/convergence.md]

1. First power stroke (0-180 deg): max |e - e_ref| against a reference at rtol 1e-12.
2. Over the run: the mean and standard deviation of each metric over cycles 11..N and the
   last-cycle value, per tolerance. A tolerance is good enough when tightening it further
   moves the multi-cycle means by much less than their own cycle-to-cycle scatter.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from pistones.analysis.backends.ode import simulate, warm_up
from pistones.models import default_params

TOLS = [(1e-5, 1e-9), (1e-6, 1e-10), (1e-7, 1e-11), (1e-8, 1e-12), (1e-9, 1e-13), (1e-10, 1e-14)]
KEYS = ["noi_top", "noi_bottom", "et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "et_ts", "et_ats"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=60)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    warm_up()
    base = default_params().with_values({"run.cycles": args.cycles})
    lines = [f"Command: `python scripts/convergence_study.py --cycles {args.cycles}` "
             f"({platform.processor() or platform.machine()}, {time.strftime('%Y-%m-%d')})", ""]
    for nes in (False, True):
        name = "3-DOF NES (12.5 %, 80, 0.02)" if nes else "2-DOF"
        one = base.with_values({"run.cycles": 1})
        ref = simulate(one.with_values({"solver.rtol": 1e-12, "solver.atol": 1e-16}), nes=nes, store="all").history
        w = ref["cycle_angle_deg"].values <= 180.0
        lines += [f"### {name}: first power stroke, max |Δe| vs rtol 1e-12", "",
                  "| rtol | atol (m) | max abs(Δe_t) 0-180 deg (m) | max abs(Δe_b) (m) |", "|---|---|---|---|"]
        for rtol, atol in TOLS:
            h = simulate(one.with_values({"solver.rtol": rtol, "solver.atol": atol}), nes=nes, store="all").history
            lines.append(f"| {rtol:g} | {atol:g} | {np.abs(h['e_t'].values[w] - ref['e_t'].values[w]).max():.2e} | "
                         f"{np.abs(h['e_b'].values[w] - ref['e_b'].values[w]).max():.2e} |")
        lines += ["", f"### {name}: per-cycle metrics over cycles 11-{args.cycles} (mean ± std) and wall time", "",
                  "| rtol | " + " | ".join(KEYS) + " | steps | solve (s) |", "|---" * (len(KEYS) + 3) + "|"]
        for rtol, atol in TOLS:
            r = simulate(base.with_values({"solver.rtol": rtol, "solver.atol": atol}), nes=nes, store="none")
            cm = r.cycle_metrics.isel(cycle=slice(10, None))
            cells = []
            for k in KEYS:
                v = cm[k].values
                cells.append(f"{v.mean():.4g} ± {v.std(ddof=1):.2g}")
            lines.append(f"| {rtol:g} | " + " | ".join(cells) + f" | {r.stats['steps']} | {r.solve_s:.2f} |")
        lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        from pathlib import Path
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
