"""Benchmark: cost of the skirt film kernel per call and the projected 60-cycle wet run.

Usage: python scripts/bench_film.py [--evaluations 4e5] [--passes 3] [--no-kernel] [--no-wet] [--write]
       [--cycles N] [--wet-set KEY=VALUE ...]

``--wet-set`` sets a parameter of the wet run only (e.g. ``lube.cavitation=mass-conserving``,
issue 21); ``--cycles`` shortens both runs, and the wet time is then projected to 60 cycles
(the per-cycle cost being steady) for the target's verdict.

- Baseline, measured in the same process: the dry 60-cycle 3-DOF direct-ODE run
  (``simulate(params, nes=True)``), its wall time and its right-hand-side evaluations.
- Film: :func:`pistones.models.film.skirt_film_loads` (both sides) called from a compiled
  loop along the first cycle of that run (eccentricities clipped to ``c + sigma``, since
  the dry skirt sinks tens of um into the liner, which an oil film does not allow),
  consecutive states as an integrator would pass them (warm start); for the default
  reduced model and two finer grids.
- Projection: a wet 60-cycle run costs ``N_eval x (film call + dry evaluation)``; printed
  for ``--evaluations`` (default 4e5, the issue's estimate) and for the dry run's own
  count, as seconds on this machine, as a ratio to the dry baseline, and normalised to the
  idle machine by the bare-loop baseline (below).
- Stiffness: the squeeze-film damping ``c = -dF_lat/d(e')`` (both ends moving together,
  central difference) along the cycle and the explicit Dormand-Prince step bound
  ``3.3 m / c`` it implies (the coupled integrator must respect or avoid it).
- Wet run: the coupled 60-cycle 3-DOF run with ``contact.model = "reynolds"`` (the same
  ``simulate`` options as the baseline: default store, the last ``run.stat_cycles`` evaluated),
  its wall and CPU time, steps and film solves, and its ratio to the dry baseline (the issue's
  target is 60 s on one core of the idle machine). Normalised to the idle machine the way
  scripts/bench_speed.py does it: the bare Dormand-Prince loop on the dry right-hand side is
  timed (CPU) right before and right after the wet run, and the wet CPU time is scaled by
  0.52 us (that loop's cost per attempt on the idle machine, issue 13) over the mean of the
  two measured costs per attempt; their spread is printed as the normalisation's uncertainty.
Timings vary with the machine's load; the ratio to the baseline is the stable number.
"""
from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from pistones.analysis.backends.ode.run import simulate, warm_up
from pistones.models import default_params
from pistones.models.film import skirt as sk

#: issue 16: a 60-cycle 3-DOF wet run on one core of the idle machine
TARGET_WET_S = 60.0


@numba.njit(cache=True)
def _loop(states, P, work, out, passes):
    acc = 0.0
    for _ in range(passes):
        for k in range(states.shape[0]):
            sk.skirt_film_loads(states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4], P, work, out)
            acc += out[0]
    return acc


def time_kernel(params, states, passes, **grid):
    P = sk.pack_film_params(params, **grid)
    work = sk.film_work(P)
    out = np.zeros(sk.N_OUT)
    _loop(states[:2], P, work, out, 1)
    t0 = time.perf_counter()
    _loop(states, P, work, out, passes)
    return (time.perf_counter() - t0) / (passes * states.shape[0])


def squeeze_damping(params, states, n=60):
    P = sk.pack_film_params(params)
    work = sk.film_work(P)
    out = np.zeros(sk.N_OUT)
    c = []
    for s in states[:: max(1, len(states) // n)]:
        dv = 1e-4 + 1e-3 * (abs(s[2]) + abs(s[3]))
        fp = sk.skirt_film_loads(s[0], s[1], s[2] + dv, s[3] + dv, s[4], P, work, out)[sk.OUT_F_LAT]
        fm = sk.skirt_film_loads(s[0], s[1], s[2] - dv, s[3] - dv, s[4], P, work, out)[sk.OUT_F_LAT]
        c.append(-(fp - fm) / (2 * dv))
    return np.array(c)


_LINES: list[str] = []


def say(s=""):
    """Print a result line and keep it for the docs/benchmarks.md block."""
    print(s, flush=True)
    _LINES.append(s)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evaluations", type=float, default=4e5, help="RHS evaluations of a wet 60-cycle run (assumed)")
    ap.add_argument("--passes", type=int, default=3, help="passes over the cycle's states")
    ap.add_argument("--no-kernel", action="store_true", help="skip the per-call kernel timings and projections")
    ap.add_argument("--no-wet", action="store_true", help="skip the coupled 60-cycle wet run")
    ap.add_argument("--cycles", type=int, default=60, help="cycles of the dry and wet runs (60: the target's)")
    ap.add_argument("--wet-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a parameter of the wet run only, e.g. lube.cavitation=mass-conserving (repeatable)")
    ap.add_argument("--write", action="store_true",
                    help="replace the bench_film block of docs/benchmarks.md with this run's lines")
    args = ap.parse_args(argv)
    import sys
    command = "python scripts/bench_film.py " + " ".join(argv if argv is not None else sys.argv[1:])

    params = default_params()
    if args.cycles != 60:
        params = params.with_values({"run.cycles": args.cycles, "run.stat_cycles": max(1, min(40, args.cycles - 1))})
    wet_extra = dict(item.split("=", 1) for item in args.wet_set)
    warm_up()
    dry = simulate(params, nes=True, store="default", evaluate="stats")
    t_dry, fev = dry.solve_s, dry.stats["fev"]
    t_eval = t_dry / fev
    say(f"baseline: dry 3-DOF {params.run.cycles} cycles {t_dry:.3f} s, {fev} RHS evaluations, {1e6 * t_eval:.3f} us/evaluation")

    h = dry.history
    first = h.isel(crank_angle_deg=h["cycle"].values == 1)
    lim = params.contact.clearance + params.friction.sigma
    states = np.ascontiguousarray(np.column_stack([
        np.clip(first["e_t"].values, -lim, lim), np.clip(first["e_b"].values, -lim, lim),
        first["e_t_dot"].values, first["e_b_dot"].values, first["x_pin_dot"].values]))
    say(f"film states: {states.shape[0]} (first cycle, every 0.1 deg)")

    # (label, grid, state stride: the fine grids are timed on every 10th state only)
    rows = [("reduced (default 8x16 + Richardson 4x8)", {}, 1),
            ("reduced, without damping derivatives", {"derivatives": False}, 1),
            ("8x16, no Richardson", {"richardson": False}, 1),
            ("16x32 + Richardson 8x16", {"n_circ": 16, "n_axial": 32}, 10),
            ("32x64, no Richardson", {"n_circ": 32, "n_axial": 64, "richardson": False}, 10)]
    scale = None
    if not args.no_kernel:
        bare, idle_us = bare_us_per_attempt(params)
        scale = idle_us / bare
        say(f"bare DOPRI baseline: {bare:.2f} us CPU/attempt -> idle-machine scale {scale:.3f}")
    for label, grid, stride in ([] if args.no_kernel else rows):
        t = time_kernel(params, np.ascontiguousarray(states[::stride]), args.passes, **grid)
        for n_eval, what in ((args.evaluations, "assumed"), (fev, "dry count")):
            proj = n_eval * (t + t_eval)
            ratio = proj / t_dry
            say(f"{label:42s} {1e6 * t:8.1f} us/call | {what:9s} {n_eval:9.3g} evals: "
                  f"{proj:8.1f} s here = {ratio:7.1f} x dry -> ~{proj * scale:7.1f} s idle")

    c = squeeze_damping(params, states)
    m = params.piston.mass
    c_pos = c[c > 0]
    if c_pos.size:
        dt = 3.3 * m / c_pos
        say(f"squeeze damping c = -dF_lat/de': median {np.median(c_pos):.3g}, max {c_pos.max():.3g} N s/m "
              f"-> explicit DOPRI5 step <= 3.3 m/c: median {np.median(dt):.3g} s, min {dt.min():.3g} s "
              f"(cycle {params.engine.cycle_time:.3g} s)")


    if not args.no_wet:
        time_wet_run(params, t_dry, wet_extra)
    if args.write:
        _bench_speed().write_section(_LINES, command.strip(), name="bench_film",
                                     title="The lubricated skirt's 60-cycle wet run, issue 16 (scripts/bench_film.py)")


def _bench_speed():
    """scripts/bench_speed.py as a module (its bare loop and its docs writer)."""
    import importlib.util
    from pathlib import Path
    spec = importlib.util.spec_from_file_location("bench_speed", Path(__file__).with_name("bench_speed.py"))
    bs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bs)
    return bs


def bare_us_per_attempt(params, repeat=3):
    """CPU us per attempt of scripts/bench_speed.py's bare Dormand-Prince loop (best of ``repeat``)."""
    bs = _bench_speed()
    args = bs.bare_args(params, True)
    bs.bare_dopri(*args[:6], args[6][:1], args[6][:1] + 1e-4, *args[8:])     # compile / load
    best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        n = bs.bare_dopri(*args)
        best = min(best, (time.process_time() - c0) / n * 1e6)
    return best, bs.IDLE_BARE_US


def time_wet_run(params, t_dry, extra=None):
    """The coupled wet 3-DOF run (``run.cycles``, 60 by default) against the dry baseline ``t_dry`` (s),
    normalised; ``extra`` parameters apply to the wet run only."""
    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet

    wet_params = params.with_values({"contact.model": "reynolds", **(extra or {})})
    warm_up_wet()
    before, idle_us = bare_us_per_attempt(params)
    c0 = time.process_time()
    res = simulate(wet_params, nes=True, store="default", evaluate="stats")
    cpu = time.process_time() - c0
    after, _ = bare_us_per_attempt(params)
    ratio = res.solve_s / t_dry
    st = res.stats
    say(f"wet: 3-DOF {params.run.cycles} cycles {', '.join(f'{k}={v}' for k, v in (extra or {}).items()) or 'default film'}: "
        f"{res.solve_s:.1f} s wall, {cpu:.1f} s CPU ({res.message}), {st['steps']} steps, "
          f"{st['rejected']} rejected, {st['film_solves']} film solves ({1e6 * res.solve_s / st['film_solves']:.1f} us "
          f"each) = {ratio:.1f} x dry; rtol {params.solver.rtol:g}, atol {params.solver.atol:g} m")
    mean = 0.5 * (before + after)
    # a shorter run is projected to the target's 60 cycles (the per-cycle cost is steady after the first)
    cpu60 = cpu * 60.0 / params.run.cycles
    norm = cpu60 * idle_us / mean
    lo, hi = cpu60 * idle_us / max(before, after), cpu60 * idle_us / min(before, after)
    say(f"    bare DOPRI baseline: {before:.2f} us CPU/attempt before, {after:.2f} after -> normalised to the idle "
          f"machine ({idle_us} us/attempt){'' if params.run.cycles == 60 else ', projected to 60 cycles'}: "
          f"{norm:.1f} s [{lo:.1f}, {hi:.1f}] -> {norm / TARGET_WET_S:.2f}x the "
          f"{TARGET_WET_S:g} s target ({'met' if hi <= TARGET_WET_S else 'not met' if lo > TARGET_WET_S else 'undecided'})")
    return res


if __name__ == "__main__":
    main()
