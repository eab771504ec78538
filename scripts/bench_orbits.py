"""Benchmark: one continued branch of periodic orbits on the lubricated 3-DOF model.

Usage: python scripts/bench_orbits.py [--points 50] [--design 12.5:80:0.03] [--range 0.01:0.03] [--rpm 3000] [--no-write]

The issue-23 target: a branch of 50 points in <= 10 min on this machine. Measured: the start
orbit (20 cycles from rest, then Newton; not part of the branch) and the branch itself
(pseudo-arclength continuation in ``nes.c_t`` with the chord corrector and one
finite-difference monodromy per point, ``contact.model = "reynolds"``), wall and CPU time,
cycles integrated, and, as the baseline in the same run, the wall time of one wet cycle.
The machine is shared: the CPU time (this process) is the stable number, the wall time
depends on the load. The printed lines go into the ``bench_orbits`` block of
docs/benchmarks.md (scripts/docblock.py) with the command, the commit and the load, unless
``--no-write``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=50)
    ap.add_argument("--design", default="12.5:80:0.03")
    ap.add_argument("--range", default="0.01:0.03")
    ap.add_argument("--rpm", type=float, default=3000.0)
    ap.add_argument("--no-write", action="store_true", help="print only; leave docs/benchmarks.md as it is")
    a = ap.parse_args()
    lines: list[str] = []

    def say(text: str) -> None:
        print(text, flush=True)
        lines.append(text)

    from pistones.models.params import default_params
    from pistones.analysis.backends.ode.wet_run import warm_up
    from pistones.analysis.orbits.piston import PistonFlow
    from pistones.analysis.orbits.study import continue_parameter, find_orbit

    eps, kt, ct = (float(x) for x in a.design.split(":"))
    lo, hi = (float(x) for x in a.range.split(":"))
    p = default_params().with_values({"contact.model": "reynolds", "nes.mass_ratio": eps, "nes.k_t": kt,
                                      "nes.c_t": ct, "engine.rpm": a.rpm})
    warm_up()
    flow = PistonFlow(p, True, "nes.c_t")
    w0, c0 = time.perf_counter(), time.process_time()
    flow(np.zeros(6), ct)
    cycle_wall = time.perf_counter() - w0
    say(f"baseline: one wet 3-DOF cycle from rest {cycle_wall:.2f} s wall, {time.process_time() - c0:.2f} s CPU")
    w0, c0, n0 = time.perf_counter(), time.process_time(), flow.cycles_run
    orbit = find_orbit(flow, ct)
    say(f"start orbit: {time.perf_counter() - w0:.1f} s wall, {time.process_time() - c0:.1f} s CPU, "
        f"{flow.cycles_run - n0} cycles, residual {orbit.residual:.1e}, max|mu| {abs(orbit.multipliers[0]):.4f}")
    w0, c0, n0 = time.perf_counter(), time.process_time(), flow.cycles_run
    t_start = time.perf_counter()
    res = continue_parameter(flow, orbit, (lo, hi), max_points=a.points,
                             on_point=lambda q, n: print(f"  point {n}: c_t = {q:.6f} "
                                                         f"({time.perf_counter() - t_start:.0f} s)", flush=True))
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    b = res.branch
    say(f"branch: {b.parameter.size} points, c_t {b.parameter.min():.5f} .. {b.parameter.max():.5f}, "
          f"{wall:.1f} s wall ({wall / 60:.2f} min), {cpu:.1f} s CPU, {flow.cycles_run - n0} cycles "
          f"({wall / max(flow.cycles_run - n0, 1):.2f} s wall a cycle, {(flow.cycles_run - n0) / b.parameter.size:.1f} "
          f"cycles a point); {b.continuation.message}")
    for bif in res.bifurcations:
        say(f"  {bif.type} at c_t = {bif.parameter:.6f}, mu = {bif.multiplier:.4f}")
    say(f"target 50 points <= 10 min: {'met' if b.parameter.size >= 50 and wall <= 600 else 'NOT met'} "
        f"(wall); CPU {cpu / 60:.2f} min")
    if not a.no_write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from docblock import write_block

        command = " ".join(["python scripts/bench_orbits.py", *sys.argv[1:]])
        write_block("docs/benchmarks.md", "bench_orbits", "bench_orbits.py", command, ["```", *lines, "```"],
                    title="Periodic orbits: a continued branch on the lubricated 3-DOF model, issue 23 "
                          "(scripts/bench_orbits.py)")


if __name__ == "__main__":
    main()
