"""Cost of the Exudyn SkirtFilm (contact.model = "reynolds"): per GA step, per film call, per Jacobian choice.

    python scripts/bench_exudyn_film.py [--cycles 1] [--nes] [--step 0.1]
    python scripts/bench_exudyn_film.py --cycles 0.5 --set lube.cavitation=mass-conserving [--set lube.supply=liner-film]

Runs the component model with the film at the given GA step, once with the analytic
Jacobian (kernel squeeze damping + forward differences) and once with Exudyn's numerical
differentiation of the item, and the bare kernel on the recorded states; prints solve time,
steps, Newton iterations and film calls per step, and microseconds per film call inside
Exudyn and alone. With ``--set`` (e.g. the mass-conserving film, whose fill fractions are
Exudyn ODE1 coordinates): that model and, in the same process as the baseline, the flooded
Swift-Stieber film, each with the analytic Jacobian, and the ratio of their solve times.
Results: docs/exudyn.md ("SkirtFilm", "Mass-conserving film").
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=float, default=1.0, help="engine cycles (may be fractional)")
    ap.add_argument("--nes", action="store_true", help="3-DOF model")
    ap.add_argument("--step", type=float, default=0.1, help="GA step (deg)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a parameter of the film run to time beside the flooded Swift-Stieber baseline (repeatable)")
    args = ap.parse_args(argv)
    if args.set:
        return _against_baseline(args)

    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.models import default_params
    from pistones.models.film.skirt import N_OUT, film_work, pack_film_params, skirt_film_loads

    p = default_params().with_values({"contact.model": "reynolds"}, source="bench")
    end = 720.0 * args.cycles
    # warm-up: numba's cached kernel loads, Exudyn imports
    run_exudyn(p, nes=args.nes, cycles=1, end_deg=30.0)   # (the first solve of a process is slower)
    hist = None
    for jac in ("analytic", "numerical"):
        r = run_exudyn(p, nes=args.nes, cycles=max(1, int(np.ceil(args.cycles))), end_deg=end, step=args.step,
                       store="all", build_kwargs={"film_jacobian": jac})
        s = r.stats
        calls = s["film_force_calls"]
        print(f"{jac:9s} jacobian: success {r.success}, solve {r.solve_s:.2f} s, {s['steps']} steps "
              f"({1e6 * r.solve_s / s['steps']:.0f} us/step), Newton {s['newton_iterations'] / s['steps']:.2f}/step, "
              f"Jacobian updates {s['jacobians']}, film force calls {calls / s['steps']:.2f}/step "
              f"({1e6 * r.solve_s / calls:.0f} us of solve per call)")
        hist = r.history if hist is None else hist
    P = pack_film_params(p, derivatives=False)
    work, out = film_work(P), np.zeros(N_OUT)
    v = [hist[k].values for k in ("e_t", "e_b", "e_t_dot", "e_b_dot", "x_pin_dot")]
    t0 = time.perf_counter()
    for i in range(v[0].size):
        skirt_film_loads(v[0][i], v[1][i], v[2][i], v[3][i], v[4][i], P, work, out)
    dt = time.perf_counter() - t0
    print(f"bare kernel on the {v[0].size} recorded states: {1e6 * dt / v[0].size:.0f} us/call")
    return 0


def _against_baseline(args) -> int:
    """The ``--set`` film model beside the flooded Swift-Stieber film, same process, analytic Jacobian."""
    from pistones.analysis.backends.exudyn.run import run_exudyn
    from pistones.models import default_params
    base = default_params().with_values({"contact.model": "reynolds"}, source="bench")
    try:
        sets = dict(item.split("=", 1) for item in args.set)
        film = base.with_values(sets, source="bench --set")
    except Exception as exc:  # a bad --set: one line, exit 2
        print(f"bench_exudyn_film.py: {exc}")
        return 2
    end = 720.0 * args.cycles
    n = max(1, int(np.ceil(args.cycles)))
    run_exudyn(film, nes=args.nes, cycles=1, end_deg=30.0)    # warm-up: numba's cached kernels, Exudyn imports
    times = {}
    for label, p in (("swift-stieber, flooded", base), (", ".join(args.set), film)):
        r = run_exudyn(p, nes=args.nes, cycles=n, end_deg=end, step=args.step, store="all")
        s = r.stats
        times[label] = r.solve_s
        fill = r.cycle_metrics["min_fill_fraction"].values[0] if "min_fill_fraction" in r.cycle_metrics else None
        print(f"{label}: success {r.success}, solve {r.solve_s:.2f} s ({r.solve_s / args.cycles:.2f} s per cycle), "
              f"{s['steps']} steps, Newton {s['newton_iterations'] / s['steps']:.2f}/step, Jacobian updates "
              f"{s['jacobians']}, film force calls {s['film_force_calls'] / s['steps']:.2f}/step"
              + ("" if fill is None else f", min fill fraction {fill:.3f}"))
    a, b = times.values()
    print(f"ratio {b / a:.2f} (same process, {args.cycles} cycle(s) at {args.step} deg, "
          f"{'3-DOF' if args.nes else '2-DOF'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
