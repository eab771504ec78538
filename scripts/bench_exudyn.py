"""Benchmark: an N-cycle 3-DOF run on the Exudyn backend, both formulations, against a one-body
baseline measured in the same run (issue 13, item 3). Solve (integration) time only.

    python scripts/bench_exudyn.py --cycles 60 [--python] [--no-write]

Rows: the minimal-coordinate model (adaptive DOPRI5 at ``solver.rtol``/``atol``), the
component model (generalized-alpha at the 0.1-deg default step, symbolic user functions;
``--python``: also with Python callbacks), the direct ODE. Baselines, same solver settings
on a system with one 2-D mass point and no user functions, so that ``us/step`` is printed
as a multiple of what the solver itself costs per step on this machine at this moment:
GA with the same step count and Newton tolerance, DOPRI5 with the same number of steps.
The table goes into the ``bench_exudyn`` block of docs/benchmarks.md (scripts/docblock.py), with
the command, the commit and the machine's load, unless ``--no-write``.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path


def one_body_baseline(solver: str, n_steps: int, repeat: int = 3) -> float:
    """Seconds per step of Exudyn's ``solver`` on a one-mass-point system (best of ``repeat``)."""
    import exudyn as exu
    import exudyn.itemInterface as ii

    best = math.inf
    for _ in range(repeat):
        sc = exu.SystemContainer()
        mbs = sc.AddSystem()
        node = mbs.AddNode(ii.NodePoint2D(referenceCoordinates=[0.0, 0.0], initialVelocities=[0.0, 0.1]))
        mbs.AddObject(ii.ObjectMassPoint2D(nodeNumber=node, mass=0.4))
        marker = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=1))
        mbs.AddLoad(ii.LoadCoordinate(markerNumber=marker, load=1.0))
        mbs.Assemble()
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.numberOfSteps = n_steps
        ti.endTime = 1e-5 * n_steps
        ti.verboseMode = 0
        ss.solution.file.write = False
        ss.show.statistics = False
        ss.show.computationTime = False
        if solver == "GA":
            ti.generalizedAlpha.spectralRadius = 1.0
            ti.newton.useModifiedNewton = True
            sol = exu.MainSolverImplicitSecondOrder()
        else:
            ti.solverType = exu.DynamicSolverType.DOPRI5
            ti.automaticStepSize = False
            ti.explicit.computeEndOfStepAccelerations = False
            sol = exu.MainSolverExplicit()
        t0 = time.perf_counter()
        sol.SolveSystem(mbs, ss)
        best = min(best, time.perf_counter() - t0)
    return best / n_steps


def measure(cycles: int = 60, python: bool = False) -> dict:
    """Solve times of the N-cycle 3-DOF run: direct ODE, both Exudyn formulations, one-body baselines.

    Returns
    -------
    dict
        ``solve_s``: the component model's solve time (s; the backend's default
        formulation and accuracy, issue 13's item 3); ``rows``: one dict per run with
        ``run``, ``solve_s``, ``steps`` and, for the Exudyn runs, ``us_per_step``, the
        one-body baseline's ``baseline_us_per_step`` and ``ratio_to_baseline``.
        Used by scripts/bench_speed.py ``--exudyn``.
    """
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.analysis.backends.ode.run import simulate, warm_up
    from pistones.models import default_params

    p = default_params().with_values({"run.cycles": cycles})
    rows = []
    warm_up()
    ode = simulate(p, nes=True, store="none", evaluate="stats")
    rows.append({"run": "direct ODE (DOPRI5, compiled)", "solve_s": ode.solve_s, "steps": ode.stats.get("steps")})
    runs = [("Exudyn minimal coordinates, DOPRI5", dict(formulation="minimal"), "DOPRI5"),
            ("Exudyn components, GA 0.1 deg, symbolic", dict(formulation="components"), "GA")]
    if python:
        runs.append(("Exudyn components, GA 0.1 deg, Python callbacks",
                     dict(formulation="components", python_callbacks=True), "GA"))
    components_s = None
    for label, kw, base in runs:
        t0 = time.perf_counter()
        r = run_exudyn(p, nes=True, store="none", evaluate="stats", **kw)
        total = time.perf_counter() - t0
        steps = r.stats["steps"] + r.stats.get("rejected_steps", 0)
        per_step = r.solve_s / steps
        baseline = one_body_baseline(base, min(steps, 200_000))
        rows.append({"run": label, "solve_s": r.solve_s, "total_s": total, "steps": steps, "us_per_step": per_step * 1e6,
                     "baseline": f"one body, {base}", "baseline_us_per_step": baseline * 1e6,
                     "ratio_to_baseline": per_step / baseline, "success": r.success,
                     "stats": {k: v for k, v in r.stats.items() if k not in ("linkage",)}})
        if kw == dict(formulation="components"):
            components_s = r.solve_s
    return {"cycles": cycles, "solve_s": components_s, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=60)
    ap.add_argument("--python", action="store_true", help="also the (slow) Python-callback component run")
    ap.add_argument("--no-write", action="store_true",
                    help="do not write the bench_exudyn block of docs/benchmarks.md")
    args = ap.parse_args(argv)
    rows = measure(args.cycles, python=args.python)["rows"]
    print(json.dumps({"cycles": args.cycles, "rows": rows}, indent=1, default=str))
    if not args.no_write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from docblock import write_block

        lines = ["| run | solve (s) | steps (incl. rejected) | us/step | one-body baseline us/step | ratio |",
                 "|---|---|---|---|---|---|"]
        for row in rows:
            if "us_per_step" in row:
                lines.append(f"| {row['run']} | {row['solve_s']:.2f} | {row['steps']} | {row['us_per_step']:.1f} | "
                             f"{row['baseline_us_per_step']:.2f} ({row['baseline']}) | {row['ratio_to_baseline']:.0f}x |")
            else:
                lines.append(f"| {row['run']} | {row['solve_s']:.2f} | {row['steps']} | | | |")
        command = " ".join(["python scripts/bench_exudyn.py", *(argv if argv is not None else sys.argv[1:])])
        write_block("docs/benchmarks.md", "bench_exudyn", "bench_exudyn.py", command, lines,
                    title="Exudyn backend, 3-DOF, default parameters (issues 3, 13; scripts/bench_exudyn.py)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
