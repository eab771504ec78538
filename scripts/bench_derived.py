"""Cost of the derived metrics (noise at the liner, hardware cost; analysis/backends/derived.py) in a sweep-like run.

    python scripts/bench_derived.py [--repeat 3]

Runs the default NES design as a sweep task does (60 cycles, the last 40 evaluated, no history
kept, the sweep's tolerance) with and without the derived metrics, alternating in one process,
and prints the best wall time of each and their ratio (docs/benchmarks.md).
"""
from __future__ import annotations

import argparse
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    import pistones.analysis.backends.ode.run as run
    from pistones.analysis.backends.derived import add_derived
    from pistones.analysis.backends.simulate import simulate
    from pistones.models import default_params

    run.warm_up()
    p = default_params()
    p = p.with_values({"solver.rtol": p.solver.sweep_rtol, "solver.atol": p.solver.sweep_atol})
    off = lambda cm, h, params, nes: (cm, h, {})  # noqa: E731
    times = {"with": [], "without": []}
    simulate(p, nes=True, store="none", evaluate="stats")          # compiled code loaded, caches warm
    try:
        for _ in range(a.repeat):
            for name, f in (("with", add_derived), ("without", off)):
                run.add_derived = f
                t0 = time.perf_counter()
                simulate(p, nes=True, store="none", evaluate="stats")
                times[name].append(time.perf_counter() - t0)
    finally:
        run.add_derived = add_derived
    w, wo = min(times["with"]), min(times["without"])
    print(f"sweep-like run (60 cycles, 40 evaluated, NES, sweep tolerance): {wo:.2f} s without the derived "
          f"metrics, {w:.2f} s with, ratio {w / wo:.2f} (best of {a.repeat} each, alternating in one process)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
