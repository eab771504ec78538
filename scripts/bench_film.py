"""Benchmark: cost of the skirt film kernel per call and the projected 60-cycle wet run.

Usage: python scripts/bench_film.py [--evaluations 4e5] [--passes 3] [--no-kernel] [--no-wet] [--write]
       [--cycles N] [--wet-set KEY=VALUE ...]
       python scripts/bench_film.py --full-model [--cycles N] [--method ROS34PW2|Radau|BDF|both] [--scatter] [--write]
       python scripts/bench_film.py --full-model --jac-every 1,4,16,32

``--full-model`` (issue 21 item 3, issue 26's targets) times the full slap model
(``lube.cavitation = "mass-conserving"``, ``lube.supply = "liner-film"``, ``lube.skirt = "elastic"``,
``lube.elasticity = "dynamic"``: the content film of docs/lubrication.md s.11.3.4, as the lubrication
study runs it) beside the flooded rigid wet run and the dry run, all in this process, and writes its own
block (``bench_film_full``) with ``--write``. ``--method`` picks the dynamic run's stepper: the compiled
Rosenbrock-W ``ROS34PW2`` (analysis/backends/ode/content_rosw.py), scipy's ``Radau`` or ``BDF``, or
``both`` (the default: ROS34PW2 and scipy's, Radau with the liner film, BDF with ``--wet-set
lube.supply=flooded``), timed one after the other with the evaluated cycles' metrics compared (the largest
relative difference per group); ``--scatter`` runs scipy's once more at a tenth of ``solver.rtol`` and compares
it with itself at ``solver.rtol`` (its own tolerance sensitivity, the scale for the first comparison) and
ROS34PW2 with both, metric by metric. ``--jac-every`` instead times ROS34PW2 over the first 180 deg with the
Jacobian re-evaluated every N accepted steps (how :data:`content_rosw.JAC_EVERY` was chosen).
       python scripts/bench_film.py --full-model --rigid-skirt [--cycles N] [--write]
       python scripts/bench_film.py --profile [--full-model --rigid-skirt] [--cycles N] [--write]

``--rigid-skirt`` (with ``--full-model``, issue 26 item 5) times the full slap model on a rigid skirt
(``analysis/study/lubrication.py``'s ``FULL_MODEL`` without its skirt keys: mass-conserving cavitation
and the liner film, the wet integrator's Rosenbrock-W run; the study's full model until the elastic
skirt joined it), block ``bench_film_full_rigid``;
with ``--profile`` it profiles that model's run instead of the flooded one (block
``bench_film_profile_full``).

       python scripts/bench_film.py --steps-by-cycles 1,2,4,8 [--write]

``--steps-by-cycles`` (issue 26 item 5) runs the flooded rigid model and the full model on a rigid
skirt for each run length and prints their steps, film solves and CPU with the increments
between lengths: a late cycle's cost, which a short run's average understates when the cost grows
along the run (block ``bench_film_steps``).

``--profile`` (issue 26 item 1) measures instead where the wet run's time goes and writes its own
block (``bench_film_profile``) with ``--write``; see :func:`profile`.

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
from pistones.models.equations import evaluate_given_loads
from pistones.models.film import skirt as sk
from pistones.models.film.reynolds import solve_active_set_ws

#: issue 16: a 60-cycle 3-DOF wet run on one core of the idle machine
TARGET_WET_S = 60.0
#: issue 21 item 3 / issue 26: the full slap model (mass-conserving, liner film, Winkler skirt)
FULL_MODEL = {"lube.cavitation": "mass-conserving", "lube.supply": "liner-film", "lube.skirt": "elastic",
              "lube.elasticity": "dynamic"}
#: issue 26: the 60-cycle 3-DOF wet run within 10x the dry run
TARGET_X_DRY = 10.0
#: issue 26: the full slap model within 25x the dry run
TARGET_FULL_X_DRY = 25.0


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
    ap.add_argument("--full-model", action="store_true",
                    help="also the full slap model (lube.cavitation=mass-conserving, lube.supply=liner-film, "
                         "lube.skirt=elastic, lube.elasticity=dynamic) beside the flooded rigid run and the dry run (issue 21 / 26 targets); "
                         "implies --no-kernel, its own block bench_film_full with --write")
    ap.add_argument("--method", choices=("ROS34PW2", "Radau", "BDF", "both"), default="both",
                    help="with --full-model (elastic skirt): the dynamic run's stepper, the compiled Rosenbrock-W "
                         "ROS34PW2 (analysis/backends/ode/content_rosw.py), scipy's Radau or BDF, or both ROS34PW2 and "
                         "scipy's (Radau with the liner film, BDF flooded) in this process with the cycle metrics "
                         "compared (default both)")
    ap.add_argument("--jac-every", metavar="N,N,...",
                    help="with --full-model: instead, ROS34PW2 over the first 180 deg (rtol 1e-6) with the Jacobian "
                         "re-evaluated every N accepted steps, for each N: steps, rejections, film solves, CPU")
    ap.add_argument("--scatter", action="store_true",
                    help="with --full-model --method Radau|both: run Radau once more at a tenth of solver.rtol and "
                         "compare the cycle metrics (Radau's own tolerance sensitivity)")
    ap.add_argument("--rigid-skirt", action="store_true",
                    help="with --full-model: the full model on a rigid skirt (the study's full model without its "
                         "skirt keys): mass-conserving cavitation and the liner film, the Rosenbrock-W wet run "
                         "(issue 26 item 5); its own blocks bench_film_full_rigid / bench_film_profile_full with --write")
    ap.add_argument("--write", action="store_true",
                    help="replace the bench_film block of docs/benchmarks.md with this run's lines")
    ap.add_argument("--profile", action="store_true",
                    help="where the wet run's time goes (film pieces, stages, Jacobian, step ends); "
                         "its own block bench_film_profile with --write")
    ap.add_argument("--steps-by-cycles", metavar="N,N,...",
                    help="the steps, film solves and CPU of the flooded rigid run and of the full model on a "
                         "rigid skirt at these run lengths, e.g. 1,2,4,8: how a cycle's cost grows along "
                         "the run; its own block bench_film_steps with --write")
    ap.add_argument("--error-split", action="store_true",
                    help="which states bound the full slap model's steps on ROS34PW2 (the error norm split into "
                         "the mechanical states and the film contents), with the liner film and flooded, "
                         "--cycles 2 unless given; its own block bench_film_error_split with --write")
    ap.add_argument("--compliance", action="store_true",
                    help="the full slap model with a compliance matrix (lube.compliance_file) against the Winkler "
                         "wall: the diagonal I/k (the same wall, the matrix path's cost) and a spread wall "
                         "(models/film/profile.py spread_compliance, --spread-length, --spread-share), --cycles 2 "
                         "unless given; its own block bench_film_compliance with --write")
    ap.add_argument("--spread-length", type=float, default=8.6e-3, metavar="M",
                    help="--compliance: the spread wall's length (m; default 8.6e-3, a shell's bending decay length "
                         "sqrt(R t) / (3 (1 - nu^2))^(1/4) at R = 48 mm, t = 2.5 mm, an estimate)")
    ap.add_argument("--spread-share", type=float, default=0.7, metavar="S",
                    help="--compliance: the share of the Winkler compliance spread over the neighbours (default 0.7)")
    args = ap.parse_args(argv)
    import sys
    command = "python scripts/bench_film.py " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.steps_by_cycles:
        try:
            counts = sorted({int(c) for c in args.steps_by_cycles.split(",")})
        except ValueError:
            ap.error(f"--steps-by-cycles {args.steps_by_cycles!r}: give run lengths in cycles, e.g. 1,2,4,8")
        if not counts or counts[0] < 1:
            ap.error(f"--steps-by-cycles {args.steps_by_cycles!r}: run lengths must be >= 1 cycle")
        lines = steps_by_cycles(counts)
        if args.write:
            _bench_speed().write_section(lines, command.strip(), name="bench_film_steps", script="bench_film.py",
                                         title="How a wet cycle's cost grows along the run, issue 26 item 5 "
                                               "(scripts/bench_film.py --steps-by-cycles)")
        return
    if args.compliance:
        if args.cycles < 1:
            ap.error(f"--cycles {args.cycles}: must be >= 1")
        if not (args.spread_length > 0.0 and math.isfinite(args.spread_length)):
            ap.error(f"--spread-length {args.spread_length!r}: must be finite and > 0 m")
        if not 0.0 <= args.spread_share < 1.0:
            ap.error(f"--spread-share {args.spread_share!r}: must lie in [0, 1)")
        lines = compliance_runs(2 if args.cycles == 60 else args.cycles, args.spread_length, args.spread_share)
        if args.write:
            _bench_speed().write_section(lines, command.strip(), name="bench_film_compliance", script="bench_film.py",
                                         title="The full slap model with a compliance matrix, issue 21 item 3 "
                                               "(scripts/bench_film.py --compliance)")
        return
    if args.error_split:
        if args.cycles < 1:
            ap.error(f"--cycles {args.cycles}: must be >= 1")
        lines = error_split(2 if args.cycles == 60 else args.cycles)
        if args.write:
            _bench_speed().write_section(lines, command.strip(), name="bench_film_error_split", script="bench_film.py",
                                         title="What bounds the full slap model's steps, issue 26 items 1 and 4 "
                                               "(scripts/bench_film.py --error-split)")
        return
    if args.rigid_skirt and not args.full_model:
        ap.error("--rigid-skirt needs --full-model")
    if args.profile:
        rigid = args.full_model and args.rigid_skirt
        if args.full_model and not rigid:
            ap.error("--profile --full-model needs --rigid-skirt (the profile is of the Rosenbrock-W wet run; the "
                     "dynamic elastic skirt runs on scipy's solvers)")
        lines = profile(args.cycles if args.cycles != 60 else (2 if rigid else 10), args.passes,
                        extra=rigid_skirt_full_model() if rigid else None)
        if args.write:
            sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
            from docblock import write_block
            if rigid:
                write_block("docs/benchmarks.md", "bench_film_profile_full", "bench_film.py", command.strip(),
                            ["```", *lines, "```"], title="Where the full slap model's time goes, issue 26 item 5 "
                            "(scripts/bench_film.py --profile --full-model --rigid-skirt)")
            else:
                write_block("docs/benchmarks.md", "bench_film_profile", "bench_film.py", command.strip(),
                            ["```", *lines, "```"], title="Where the wet run's time goes, issue 26 item 1 "
                            "(scripts/bench_film.py --profile)")
        return

    if args.jac_every:
        if not args.full_model:
            ap.error("--jac-every needs --full-model")
        try:
            every = [int(x) for x in args.jac_every.split(",")]
        except ValueError:
            every = []
        if not every or min(every) < 1:
            ap.error(f"--jac-every {args.jac_every!r}: give accepted-step counts >= 1, e.g. 1,4,16,32")
        jacobian_reuse({**FULL_MODEL, **dict(item.split("=", 1) for item in args.wet_set)}, every)
        return
    if args.full_model:
        args.no_kernel = True
    params = default_params()
    if args.cycles != 60:
        params = params.with_values({"run.cycles": args.cycles, "run.stat_cycles": max(1, min(40, args.cycles - 1))})
    wet_extra = dict(item.split("=", 1) for item in args.wet_set)
    warm_up()
    c0 = time.process_time()
    dry = simulate(params, nes=True, store="default", evaluate="stats")
    cpu_dry = time.process_time() - c0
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


    if args.full_model:
        flooded, cpu_fl, _ = time_wet_run(params, t_dry, wet_extra, cpu_dry)
        model = rigid_skirt_full_model() if args.rigid_skirt else FULL_MODEL
        supply = params.with_values({**model, **wet_extra}).lube.supply
        scipy_m = "Radau" if supply == "liner-film" else "BDF"
        methods = [None] if args.rigid_skirt else (["ROS34PW2", scipy_m] if args.method == "both" else [args.method])
        runs = {}
        for meth in methods:
            runs[meth] = time_wet_run(params, t_dry, {**model, **wet_extra}, cpu_dry, TARGET_FULL_X_DRY, method=meth)
            full_model_lines(params, t_dry, flooded, cpu_fl, *runs[meth], meth)
        if len(runs) == 2:
            compare_cycle_metrics(runs["ROS34PW2"][0], runs[scipy_m][0], "ROS34PW2", scipy_m)
        if args.scatter and scipy_m in runs:
            # scipy's own sensitivity to its tolerance: the scale against which ROS34PW2's difference is read
            tight = params.solver.rtol / 10.0
            say(f"{scipy_m}'s own scatter: the full model again at rtol {tight:g}")
            rt = time_wet_run(params, t_dry, {**model, **wet_extra, "solver.rtol": tight}, cpu_dry, TARGET_FULL_X_DRY,
                              method=scipy_m)[0]
            compare_cycle_metrics(rt, runs[scipy_m][0], f"{scipy_m} at rtol {tight:g}", scipy_m)
            if "ROS34PW2" in runs:
                compare_cycle_metrics(runs["ROS34PW2"][0], rt, "ROS34PW2", f"{scipy_m} at rtol {tight:g}")
                within_scatter(runs["ROS34PW2"][0], runs[scipy_m][0], rt, scipy_m)
        if args.write and args.rigid_skirt:
            _bench_speed().write_section(_LINES, command.strip(), name="bench_film_full_rigid",
                                         script="bench_film.py",
                                         title="The full slap model on a rigid skirt, issue 26 "
                                               "item 5 (scripts/bench_film.py --full-model --rigid-skirt)")
        elif args.write:
            _bench_speed().write_section(_LINES, command.strip(), name="bench_film_full", script="bench_film.py",
                                         title="The full slap model's wet run, issues 21 and 26 (scripts/bench_film.py "
                                               "--full-model)")
        return
    if not args.no_wet:
        time_wet_run(params, t_dry, wet_extra, cpu_dry)
    if args.write:
        _bench_speed().write_section(_LINES, command.strip(), name="bench_film",
                                     title="The lubricated skirt's 60-cycle wet run, issue 16 (scripts/bench_film.py)")


def full_model_lines(params, t_dry, flooded, cpu_fl, full, cpu_full, cpu_dry, method=None):
    """The full model's verdict lines: wall and CPU against the dry run and the flooded rigid run, the 60-cycle
    projection (``method`` names the dynamic run's stepper, None: the model's default)."""
    tag = f" ({method})" if method else ""
    r_dry = full.solve_s / t_dry
    t60 = full.solve_s * 60.0 / params.run.cycles
    say(f"full slap model{tag}: {full.solve_s:.1f} s wall = {r_dry:.1f} x dry (target <= {TARGET_FULL_X_DRY:g} x: "
        f"{'met' if r_dry <= TARGET_FULL_X_DRY else 'not met'}), {full.solve_s / flooded.solve_s:.2f} x the flooded "
        f"rigid run; {t60:.1f} s wall for 60 cycles{'' if params.run.cycles == 60 else ' (projected)'} against "
        f"the {TARGET_WET_S:g} s target ({'met' if t60 <= TARGET_WET_S else 'not met'} raw; the normalised figure "
        f"is on the line above)")
    say(f"full slap model{tag}, CPU: {cpu_full / cpu_dry:.1f} x dry (target <= {TARGET_FULL_X_DRY:g} x: "
        f"{'met' if cpu_full / cpu_dry <= TARGET_FULL_X_DRY else 'not met'}), {cpu_full / cpu_fl:.2f} x the flooded "
        f"rigid run; {full.stats['steps'] / max(flooded.stats['steps'], 1):.2f} x its steps, "
        f"{full.stats['film_solves'] / max(flooded.stats['film_solves'], 1):.2f} x its film solves")
    st = full.stats
    say(f"full slap model{tag}, per cycle: {st['steps'] / params.run.cycles:,.0f} steps, "
        f"{st.get('rejected', 'n/a')} rejected in all, {st['film_solves'] / max(st['steps'], 1):.2f} film solves "
        f"a step, {1e3 * cpu_full / max(st['steps'], 1):.3f} ms CPU a step")
    if st.get("error_mech_bound") is not None:
        rej = st.get("rejected_mech_bound")
        say(f"full slap model{tag}, what bounds the steps (the error norm's sum of squares split, every attempt): "
            f"the mechanical states' part the larger in {100 * st['error_mech_bound']:.1f} % of the attempts "
            f"(mean share {100 * st['error_mech_share']:.1f} %), the film contents' in the rest; of the rejected "
            f"attempts {'n/a' if rej is None else f'{100 * rej:.1f} %'} mechanical")


def metric_group(name):
    """The group a packaged cycle metric is compared in (:func:`compare_cycle_metrics`)."""
    from pistones.analysis.backends.result import FILL_METRICS, FILM_METRICS, SUPPLY_METRICS

    if "residual" in name:
        return "oil balances (absolute)"
    if name in FILM_METRICS or name in FILL_METRICS or name in ("power_loss_mean",):
        return "film (minima, fill, asperity share, friction power)"
    if name in SUPPLY_METRICS:
        return "liner film (oil volume, film, side leakage)"
    if name in ("gamma_amplitude", "spring_torque_max", "damper_torque_max"):
        return "NES (amplitude, torques)"
    if name.startswith("onsets") or name == "max_penetration":
        return "contact onsets"
    return "slap (accelerations, severities, works)"


def within_scatter(a, b, c, label="Radau"):
    """Per cycle metric (the last evaluated cycle; balances left out): whether run ``a``'s value lies within the band
    of runs ``b`` and ``c`` widened by their difference, ``[min(b, c) - |b - c|, max(b, c) + |b - c|]``; and in how
    many metrics ``a`` is closer to ``c`` than ``b`` is."""
    def last(res, name):
        v = np.asarray(res.cycle_metrics[name].values, float)
        v = v[np.isfinite(v)]
        return float(v[-1]) if v.size else math.nan

    names = [k for k in b.cycle_metrics.data_vars if "residual" not in k and k in a.cycle_metrics.data_vars]
    inside, closer, out = 0, 0, []
    for k in names:
        va, vb, vc = last(a, k), last(b, k), last(c, k)
        if not all(map(math.isfinite, (va, vb, vc))):
            continue
        s = abs(vb - vc)
        if min(vb, vc) - s <= va <= max(vb, vc) + s:
            inside += 1
        else:
            out.append(f"{k} {abs(va - vb) / max(abs(vb), 1e-300):.2e} off, the {label} pair {s / max(abs(vb), 1e-300):.2e}")
        closer += abs(va - vc) < abs(vb - vc)
    say(f"ROS34PW2 within {label}'s scatter (the two {label} runs' band widened by their difference): {inside} of "
        f"{inside + len(out)} metrics; closer to the tighter {label} run than the default {label} run is: {closer}"
        + (f"; outside: {'; '.join(out)}" if out else ""))


def compare_cycle_metrics(a, b, label_a="ROS34PW2", label_b="Radau"):
    """The largest relative difference of the evaluated cycles' metrics of run ``a`` against run ``b`` per group of
    :func:`metric_group`, each metric's difference over its size in ``b`` (balances, rounding-level,
    are compared absolutely)."""
    ca, cb = a.cycle_metrics, b.cycle_metrics
    ev = np.isfinite(np.asarray(cb[list(cb.data_vars)[0]].values, float))
    worst = {}
    for name in cb.data_vars:
        if name not in ca.data_vars:
            continue
        va = np.asarray(ca[name].values, float)
        vb = np.asarray(cb[name].values, float)
        mask = np.isfinite(va) & np.isfinite(vb)
        if not mask.any():
            continue
        if "residual" in name:
            d = float(np.abs(va[mask] - vb[mask]).max())
        else:
            den = np.maximum(np.abs(vb[mask]), 1e-300)
            d = float((np.abs(va[mask] - vb[mask]) / den).max()) if np.abs(vb[mask]).max() > 0 else \
                float(np.abs(va[mask]).max())
        group = metric_group(name)
        if group not in worst or d > worst[group][0]:
            worst[group] = (d, name)
    cycles = ", ".join(str(int(c)) for c in np.asarray(cb["cycle"].values)[ev]) if "cycle" in cb.coords else "?"
    say(f"cycle metrics, {label_a} against {label_b} (evaluated cycles {cycles}), largest relative difference per "
        f"group:")
    for g, (d, name) in sorted(worst.items()):
        say(f"    {g}: {d:.2e} ({name})")


def steps_by_cycles(counts):
    """Steps, rejected steps, film solves and CPU of whole runs of ``counts`` cycles, flooded rigid and the
    study's full model, with the increments between consecutive lengths (a cycle's cost late in the run)."""
    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet

    warm_up_wet()
    base = default_params()
    for label, extra in (("flooded rigid (Swift-Stieber)", {}), ("full model, rigid skirt",
                                                                  rigid_skirt_full_model())):
        say(f"{label}: " + ", ".join(f"{k} = {v}" for k, v in extra.items()) if extra else f"{label}:")
        prev = None
        for n in counts:
            p = base.with_values({"contact.model": "reynolds", **extra, "run.cycles": n,
                                  "run.stat_cycles": max(1, min(40, n - 1))})
            c0 = time.process_time()
            st = simulate(p, nes=True, store="default", evaluate="stats").stats
            cpu = time.process_time() - c0
            row = (st["steps"], st["rejected"], st["film_solves"], cpu)
            inc = ""
            if prev is not None:
                dn = n - prev[0]
                inc = (f" | cycles {prev[0] + 1}-{n}: {(row[0] - prev[1][0]) / dn:,.0f} steps, "
                       f"{(row[2] - prev[1][2]) / dn:,.0f} film solves a cycle")
            say(f"    {n:3d} cycles: {row[0]:,} steps ({row[1]:,} rejected), {row[2]:,} film solves, {cpu:.2f} s CPU{inc}")
            prev = (n, row)
    return list(_LINES)


def error_split(cycles):
    """The full slap model (elastic skirt, ROS34PW2, default tolerances) with the liner film and flooded, for
    ``cycles``: per run the steps, the rejections and which states' part of the error norm bounds the attempts
    (``stats['error_mech_bound']`` of :mod:`pistones.analysis.backends.ode.content_rosw`). Returns the printed lines."""
    from pistones.analysis.backends.ode.content_run import simulate_dynamic

    _LINES.clear()
    base = default_params().with_values({"run.cycles": cycles, "run.stat_cycles": max(1, cycles - 1)})
    say(f"full slap model, 3-DOF, {cycles} cycles, ROS34PW2, rtol {base.solver.rtol:g}, mechanical atol "
        f"{base.solver.atol:g} m, contents' atol {base.solver.content_atol:g} m (solver.content_atol); the error "
        f"norm's sum of squares split into the 6 mechanical states and the film contents with the inflow integral")
    import dataclasses
    # the key's plausibility bound (models/params.py): far above any content's local error
    loose = next(f.metadata["hi"] for f in dataclasses.fields(base.solver) if f.name == "content_atol")
    steps = {}
    for supply, content_atol in (("liner-film", None), ("flooded", None), ("liner-film", loose), ("flooded", loose)):
        extra = {} if content_atol is None else {"solver.content_atol": content_atol}
        p = base.with_values({"contact.model": "reynolds", **FULL_MODEL, "lube.supply": supply, **extra})
        warm_up_dynamic(p, "ROS34PW2")
        c0 = time.process_time()
        r = simulate_dynamic(p, nes=True, store="none", evaluate="stats", method="ROS34PW2")
        cpu = time.process_time() - c0
        st = r.stats
        att = st["steps"] + st["rejected"]
        rej = st.get("rejected_mech_bound")
        steps[supply, content_atol] = st["steps"]
        what = ("" if content_atol is None else
                f", the contents out of the norm (solver.content_atol = {content_atol:g} m, the key's upper bound, "
                f"against contents of ~1e-5 m): the mechanical states alone bound the steps")
        say(f"lube.supply = {supply}{what}: {st['steps'] / cycles:,.0f} steps a cycle"
            + ("" if content_atol is None else f" ({st['steps'] / steps[supply, None]:.2f} x the default's)")
            + f", {100 * st['rejected'] / att:.1f} % of {att:,} attempts rejected, {st['film_solves']:,} film solves, "
            f"{cpu:.1f} s CPU ({r.message})")
        if content_atol is None:
            say(f"    mechanical part the larger in {100 * st['error_mech_bound']:.1f} % of the attempts (mean share "
                f"of the norm {100 * st['error_mech_share']:.1f} %); of the rejected attempts "
                f"{'n/a' if rej is None else f'{100 * rej:.1f} %'}; the film contents' in the rest")
    return list(_LINES)


def compliance_runs(cycles, length, share):
    """The full slap model (liner film, elastic skirt, ROS34PW2, default tolerances), ``cycles``, on the Winkler wall,
    on a compliance file ``I / k`` (the same wall through the matrix path) and on
    :func:`~pistones.models.film.profile.spread_compliance` (``length``, ``share``): CPU, steps, film solves and the
    last cycle's film metrics of each, the CPU against the Winkler run's in the same process. Returns the lines."""
    import tempfile
    from pathlib import Path

    from pistones.analysis.backends.ode.content_run import simulate_dynamic
    from pistones.models.film.profile import spread_compliance

    _LINES.clear()
    base = default_params().with_values({"run.cycles": cycles, "run.stat_cycles": max(1, cycles - 1),
                                         "contact.model": "reynolds", **FULL_MODEL})
    lube = base.lube
    n = (lube.n_circ + 1) * (lube.n_axial + 1)
    say(f"full slap model (liner film, elastic skirt, dynamic film), 3-DOF, {cycles} cycles, ROS34PW2, rtol "
        f"{base.solver.rtol:g}; lube.skirt_stiffness {lube.skirt_stiffness:g} Pa/m; film grid {lube.n_circ} x "
        f"{lube.n_axial} per side (the half grid's {(lube.n_circ // 2 + 1) * (lube.n_axial + 1)} nodes)")
    cpu0 = None
    with tempfile.TemporaryDirectory() as tmp:
        walls = [("Winkler wall (lube.skirt_stiffness)", None),
                 ("compliance file I / k (the same wall through the matrix path)", np.eye(n) / lube.skirt_stiffness),
                 (f"spread wall (spread_compliance: length {length:g} m, share {share:g}; the same uniform-load "
                  f"stiffness)", spread_compliance(base, length, share))]
        for q, (label, C) in enumerate(walls):
            p = base
            if C is not None:
                path = Path(tmp) / f"c{q}.npz"
                np.savez(path, C=C, n_circ=lube.n_circ, n_axial=lube.n_axial)
                p = base.with_values({"lube.compliance_file": str(path)})
            warm_up_dynamic(p, "ROS34PW2")
            c0 = time.process_time()
            r = simulate_dynamic(p, nes=True, store="none", evaluate="stats", method="ROS34PW2")
            cpu = time.process_time() - c0
            st = r.stats
            cpu0 = cpu if cpu0 is None else cpu0
            last = r.metrics
            film = {k: float(r.cycle_metrics[k].values[-1]) for k in ("min_film_thickness", "asperity_share",
                                                                     "min_fill_fraction")
                    if k in r.cycle_metrics}
            say(f"{label}: {cpu:.1f} s CPU ({cpu / cpu0:.2f} x the Winkler run's; {r.message}), "
                f"{st['steps'] / cycles:,.0f} steps a cycle, {st['rejected']:,} rejected, {st['film_solves']:,} film "
                f"solves ({st['jacobians']:,} Jacobians), {1e6 * cpu / st['film_solves']:.1f} us CPU a solve")
            say(f"    last cycle: thinnest film {1e6 * film['min_film_thickness']:.3f} um, asperity share "
                f"{100 * film['asperity_share']:.1f} %, smallest fill {film['min_fill_fraction']:.3f}; NoI (top) "
                f"{last.get('noi_top', math.nan):.4g}, liner RMS {last.get('a_liner_rms', math.nan):.4g} m/s^2, "
                f"friction power {last.get('power_loss_mean', math.nan):.4g} W")
    return list(_LINES)


def study_full_model():
    """The full slap model as the lubrication study runs it (analysis/study/lubrication.py's ``full_model``),
    as wet-run parameters (``contact.model`` is the wet run's own)."""
    from pistones.analysis.study.lubrication import full_model

    fm = full_model(default_params())
    return {k: v for k, v in fm.overrides.items() if k != "contact.model"}


def rigid_skirt_full_model():
    """:func:`study_full_model` on a rigid skirt (its skirt keys dropped): the Rosenbrock-W wet run's full model."""
    return {k: v for k, v in study_full_model().items() if k not in ("lube.skirt", "lube.elasticity")}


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
    bs.bare_dopri(*args[:2], args[2][:1], args[2][:1] + 1e-4, *args[4:])     # compile / load (one short segment)
    best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        n = bs.bare_dopri(*args)
        best = min(best, (time.process_time() - c0) / n * 1e6)
    return best, bs.IDLE_BARE_US


def jacobian_reuse(extra, every):
    """ROS34PW2 on the full model (``extra``) over its schedule's first segment (0..180 deg, 3-DOF, rtol 1e-6,
    the grid evaluated and stored) with the Jacobian re-evaluated every ``N`` accepted steps, for each ``N`` in
    ``every`` (and, for the last, also after every rejected step): steps, rejections, film solves, Jacobians, CPU."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode.content_rosw import integrate_rosw
    from pistones.models.pressure import pressure_table

    p = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1, **extra})
    tab = pressure_table(p)
    s = ode.cycle_schedule(p, tab, 1)
    one = s._replace(seg_t0=s.seg_t0[:1], seg_t1=s.seg_t1[:1], seg_off=s.seg_off[:1], seg_cycle=s.seg_cycle[:1],
                     seg_j0=s.seg_j0[:1], seg_j1=s.seg_j1[:1], n_cycles=1)
    m = np.ones(1, np.bool_)
    warm_up_dynamic(p, "ROS34PW2")
    say(f"ROS34PW2, 0..180 deg, 3-DOF, rtol 1e-6, {', '.join(f'{k}={v}' for k, v in extra.items())}:")
    for n, on_reject in [(n, False) for n in every] + [(every[-1], True)]:
        c0 = time.process_time()
        r = integrate_rosw(p, nes=True, schedule=one, eval_mask=m, keep_mask=m, table=tab, rtol=1e-6, jac_every=n,
                           jac_on_reject=on_reject)
        cpu = time.process_time() - c0
        st = r.stats
        say(f"    Jacobian every {n:3d} steps{' and after each rejection' if on_reject else ''}: {st['steps']} steps, "
            f"{st['rejected']} rejected, {st['film_solves']} film solves, {st['jacobians']} Jacobians, "
            f"{st['pivoted_lu']} pivoted block LUs, {cpu:.2f} s CPU ({r.message})")


def warm_up_dynamic(params, method):
    """Load (or compile) the dynamic run's compiled pieces for ``method`` outside the timing: a few steps."""
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode.content_run import integrate_dynamic
    from pistones.models.pressure import pressure_table

    tab = pressure_table(params)
    sched = ode.cycle_schedule(params, tab, 1)
    none = np.zeros(1, np.bool_)
    integrate_dynamic(params, nes=True, schedule=sched, eval_mask=none, keep_mask=none, table=tab, method=method,
                      t_stop=float(sched.seg_t0[0]) + 2e-5)


def time_wet_run(params, t_dry, extra=None, cpu_dry=None, target_x=TARGET_X_DRY, method=None):
    """The coupled wet 3-DOF run (``run.cycles``, 60 by default) against the dry baseline ``t_dry`` (s),
    normalised; ``extra`` parameters apply to the wet run only. With ``cpu_dry`` (the dry run's CPU s)
    the dry run is timed once more after the wet one and the wet CPU time is also given against the
    smaller of the two dry CPU times (on a shared machine the wall ratio mostly measures the load).
    Returns the wet result, its CPU s and the dry CPU s used."""
    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet

    wet_params = params.with_values({"contact.model": "reynolds", **(extra or {})})
    warm_up_wet()
    before, idle_us = bare_us_per_attempt(params)
    c0 = time.process_time()
    if method is None:
        res = simulate(wet_params, nes=True, store="default", evaluate="stats")
    else:
        from pistones.analysis.backends.ode.content_run import simulate_dynamic

        warm_up_dynamic(wet_params, method)
        res = simulate_dynamic(wet_params, nes=True, store="default", evaluate="stats", method=method)
    cpu = time.process_time() - c0
    after, _ = bare_us_per_attempt(params)
    ratio = res.solve_s / t_dry
    st = res.stats
    say(f"wet: 3-DOF {params.run.cycles} cycles {', '.join(f'{k}={v}' for k, v in (extra or {}).items()) or 'default film'}"
        f"{f' on {method}' if method else ''}: "
        f"{res.solve_s:.1f} s wall, {cpu:.1f} s CPU ({res.message}), {st['steps']} steps, "
          f"{st.get('rejected', 'n/a')} rejected, {st['film_solves']} film solves ({1e6 * res.solve_s / st['film_solves']:.1f} us "
          f"each) = {ratio:.1f} x dry; rtol {wet_params.solver.rtol:g}, atol {wet_params.solver.atol:g} m")
    mean = 0.5 * (before + after)
    # a shorter run is projected to the target's 60 cycles (the per-cycle cost is steady after the first)
    cpu60 = cpu * 60.0 / params.run.cycles
    norm = cpu60 * idle_us / mean
    lo, hi = cpu60 * idle_us / max(before, after), cpu60 * idle_us / min(before, after)
    say(f"    bare DOPRI baseline: {before:.2f} us CPU/attempt before, {after:.2f} after -> normalised to the idle "
          f"machine ({idle_us} us/attempt){'' if params.run.cycles == 60 else ', projected to 60 cycles'}: "
          f"{norm:.1f} s [{lo:.1f}, {hi:.1f}] -> {norm / TARGET_WET_S:.2f}x the "
          f"{TARGET_WET_S:g} s target ({'met' if hi <= TARGET_WET_S else 'not met' if lo > TARGET_WET_S else 'undecided'})")
    if cpu_dry is not None:
        c0 = time.process_time()
        simulate(params, nes=True, store="default", evaluate="stats")
        cpu_dry = min(cpu_dry, time.process_time() - c0)
        say(f"    CPU: wet {cpu:.2f} s against dry {cpu_dry:.3f} s (the smaller of the dry runs before and after, same "
            f"process) = {cpu / cpu_dry:.1f} x dry (target <= {target_x:g} x: "
            f"{'met' if cpu / cpu_dry <= target_x else 'not met'})")
    return res, cpu, cpu_dry


@numba.njit(cache=True)
def _film_loop(states, P, work, out, passes, again):
    """Film calls along ``states``; ``again`` = 1: after each, one more active-set solve of the
    fine grid's last side (ATS) on its own coefficients from its solution (one factorisation);
    2: the mechanical rows instead (:func:`evaluate_given_loads` at a fixed crank time)."""
    m = int(P[sk.FP_NC]) // 2
    ny = int(P[sk.FP_NY])
    nh = (m + 1) * (ny + 1)
    sc = 6 * nh
    o = sc + m * (ny + 1) + (m + 1) * ny + nh
    acc = 0.0
    for _ in range(passes):
        for k in range(states.shape[0]):
            sk.skirt_film_loads(states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4], P, work, out)
            acc += out[0]
            if again == 1:
                aw = work[o:o + nh].reshape((m + 1, ny + 1))
                ae = work[o + nh:o + 2 * nh].reshape((m + 1, ny + 1))
                as_ = work[o + 2 * nh:o + 3 * nh].reshape((m + 1, ny + 1))
                an = work[o + 3 * nh:o + 4 * nh].reshape((m + 1, ny + 1))
                f = work[o + 4 * nh:o + 5 * nh].reshape((m + 1, ny + 1))
                p = work[3 * nh:4 * nh].reshape((m + 1, ny + 1))
                acc += solve_active_set_ws(aw, ae, as_, an, f, p, True, 100, True, work[o + 5 * nh:], work[:0])
    return acc


@numba.njit(cache=True)
def _rows_loop(states, PP, th0, step, ptab, dptab, t0, out, passes):
    acc = 0.0
    y = np.zeros(6)
    for _ in range(passes):
        for k in range(states.shape[0]):
            y[0] = states[k, 0]
            y[1] = states[k, 1]
            y[3] = states[k, 2]
            y[4] = states[k, 3]
            evaluate_given_loads(t0 + 1e-6 * k, y, PP, th0, step, ptab, dptab, 0.0, 1.0, 0.1, 1.0, out)
            acc += out[0]
    return acc


def _time_best(fn, repeat=3):
    best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        best = min(best, time.process_time() - c0)
    return best


def profile(cycles, passes=3, extra=None):
    """Where the wet 3-DOF run's time goes: returns the block's lines (``extra``: wet-run parameters,
    e.g. the full slap model's; its per-call costs then use fill fractions at 1, and item 4 is skipped).

    1. The run itself (``cycles`` cycles, default tolerance): CPU time, exact counts of step
       attempts and film solves by kind (stages, step ends with damping derivatives,
       Jacobian displacement columns), against the dry run of the same length in this process.
    2. Per-call costs (CPU, best of 3) of the pieces, from compiled loops over the film states
       of the wet run's last cycle: the film call as a stage makes it (no derivatives) and as
       a step end makes it (with them); the same without the Richardson pass (its cost is the
       difference); one active-set step (banded Cholesky factorisation, solve, set check) on
       the fine grid; the mechanical rows (:func:`evaluate_given_loads`, 5 per Jacobian).
    3. The run's time split by those costs times the exact counts, with the measured total
       next to it (on a loaded machine the two differ by tens of %, so the integrator's own
       work, their difference, is only resolved on a quiet one).
    4. The W-method reuse of the whole Jacobian over 1, 2, 3 steps: exact counts and the
       last cycle's metrics against the default's.
    """
    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet
    from pistones.models.equations import pack_params
    from pistones.models.pressure import pressure_table

    out_lines = []
    params = default_params().with_values({"run.cycles": cycles, "run.stat_cycles": max(1, cycles - 1)})
    wet_p = params.with_values({"contact.model": "reynolds", **(extra or {})})
    warm_up()
    warm_up_wet()
    # dry and wet alternated twice, the smaller CPU time of each (the machine is shared)
    cpu_dry = cpu = math.inf
    for _ in range(2):
        c0 = time.process_time()
        simulate(params, nes=True, store="default", evaluate="stats")
        cpu_dry = min(cpu_dry, time.process_time() - c0)
        c0 = time.process_time()
        wet = simulate(wet_p, nes=True, store="default", evaluate="stats")
        cpu = min(cpu, time.process_time() - c0)
    st = wet.stats
    att = st["steps"] + st["rejected"]
    n_stage = 3 * att
    n_end = st["steps"]
    n_jac = st["film_solves"] - n_stage - n_end
    if extra:
        out_lines.append("model: " + ", ".join(f"{k} = {v}" for k, v in extra.items()))
    out_lines.append(f"run: 3-DOF {cycles} cycles, rtol {params.solver.rtol:g}, atol {params.solver.atol:g} m: "
                     f"wet {cpu:.2f} s CPU = {cpu / cpu_dry:.1f} x dry ({cpu_dry:.3f} s CPU, same process; "
                     f"each the smaller of 2 alternated runs)")
    out_lines.append(f"    {st['steps']} steps ({st['steps'] / cycles:.0f} a cycle), {st['rejected']} rejected, "
                     f"{st['film_solves']} film solves = {n_stage} stage solves (3 an attempt) + {n_end} step ends "
                     f"(with damping derivatives) + {n_jac} for Jacobian displacement columns ({st['jacobians']} "
                     f"Jacobians); {st['film_solves'] / st['steps']:.2f} solves a step; {st['factorisations']} "
                     f"active-set factorisations in the stage and step-end solves = "
                     f"{st['factorisations'] / (n_stage + n_end):.2f} a solve (the floor: 4, two sides x two grids)")
    one = wet_p.with_values({"run.cycles": 2, "run.stat_cycles": 1})
    h = simulate(one, nes=True, store="all", evaluate="stats").history
    last = h.isel(crank_angle_deg=h["cycle"].values == 2)
    states = np.ascontiguousarray(np.column_stack([last[k].values for k in
                                                    ("e_t", "e_b", "e_t_dot", "e_b_dot", "x_pin_dot")]))
    n = states.shape[0]
    costs = {}

    def film_cost(label, again=0, **grid):
        P = sk.pack_film_params(wet_p, **grid)
        work = sk.film_work(P)
        out = np.zeros(sk.N_OUT)
        _film_loop(states[:3], P, work, out, 1, again)
        t = _time_best(lambda: _film_loop(states, P, work, out, passes, again)) / (passes * n)
        costs[label] = t
        return P, work, out

    P, work, out = film_cost("stage", derivatives=False)
    iters = np.zeros(2)
    for k in range(n):
        sk.skirt_film_loads(*states[k], P, work, out)
        iters += out[[sk.OUT_ITER_TS, sk.OUT_ITER_ATS]]
    film_cost("end", derivatives=True)
    film_cost("fine", derivatives=False, richardson=False)
    film_cost("fine+1", again=1, derivatives=False, richardson=False)
    PP = pack_params(wet_p, True)
    tab = pressure_table(wet_p)
    o = np.zeros(64)
    _rows_loop(states[:3], PP, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, 0.001, o, 1)
    costs["rows"] = _time_best(lambda: _rows_loop(states, PP, tab.theta0_deg, tab.step_deg, tab.p, tab.dp,
                                                  0.001, o, passes)) / (passes * n)
    us = {k: 1e6 * v for k, v in costs.items()}
    fact = us["fine+1"] - us["fine"]
    it_side = iters.sum() / (2 * n)
    out_lines.append(f"per call (CPU, best of 3, {n} film states of the last of 2 wet cycles, {passes} passes"
                     f"{'; fill fractions at 1: the states carry no fill field, so these are the full film calls' if sk.n_theta(P) else ''}):")
    out_lines.append(f"    (the run's own CPU per film solve, integrator included: {1e6 * cpu / st['film_solves']:.2f} us)")
    out_lines.append(f"    film call, stage (no derivatives)      {us['stage']:7.2f} us")
    out_lines.append(f"    film call, step end (derivatives)      {us['end']:7.2f} us -> derivatives "
                     f"{us['end'] - us['stage']:.2f} us")
    out_lines.append(f"    fine grid only (no Richardson pass)    {us['fine']:7.2f} us -> coarse grid "
                     f"{us['stage'] - us['fine']:.2f} us")
    n_unknowns = (int(P[sk.FP_NC]) // 2) * (int(P[sk.FP_NY]) - 1)
    out_lines.append(f"    one active-set step, fine grid side   {fact:7.2f} us (banded Cholesky n = {n_unknowns}, "
                     f"solve, set check); {it_side:.2f} steps a side and grid pair a call (fine + coarse)")
    fine_fact = 2 * fact * (it_side / 2.0)
    out_lines.append(f"    -> fine grid, both sides: factorisations ~{fine_fact:.2f} us, assembly and integrals "
                     f"~{us['fine'] - fine_fact:.2f} us")
    out_lines.append(f"    mechanical rows (evaluate_given_loads) {us['rows']:7.2f} us (5 a Jacobian, 1 a grid point)")
    # the run split by counts x costs (CPU)
    parts = [("stage film solves", n_stage * costs["stage"]),
             ("step-end film solves (derivatives)", n_end * costs["end"]),
             ("Jacobian displacement columns (film)", n_jac * costs["stage"]),
             ("Jacobian velocity columns (rows)", 5 * st["steps"] * costs["rows"])]
    film_total = parts[0][1] + parts[1][1] + parts[2][1]
    modelled = sum(v for _, v in parts)
    out_lines.append(f"run split (exact counts x per-call costs = {modelled:.2f} s CPU, against the run's measured "
                     f"{cpu:.2f} s; measured at other moments of a shared machine, so the integrator's own work "
                     f"(grid, Hermite, 6x6 LU, control), their difference, is not resolved here):")
    for label, v in parts:
        out_lines.append(f"    {label:40s} {v:7.2f} s {100 * v / modelled:5.1f} % of the modelled")
    coarse = (n_stage + n_jac + n_end) * (costs["stage"] - costs["fine"])
    out_lines.append(f"    of the film's {film_total:.2f} s: Richardson coarse pass {coarse:.2f} s, "
                     f"damping derivatives "
                     f"{n_end * (costs['end'] - costs['stage']):.2f} s, fine-grid factorisations "
                     f"~{(n_stage + n_jac + n_end) * fine_fact * 1e-6:.2f} s")
    # W-method reuse of the whole Jacobian (issue 26 item 3): exact counts, same run
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet as wet_mod
    from pistones.analysis.backends.ode.loop import S_ACCEPTED, S_REJECTED
    from pistones.analysis.backends.ode.wet_run import run_wet
    from pistones.analysis.backends.result import cycle_masks

    sched = ode.cycle_schedule(wet_p, tab, cycles)
    store_mask, eval_mask = cycle_masks(cycles, "default", "stats", wet_p.run.stat_cycles)
    base_cyc = None
    for jv in ((1, 2, 3) if not extra else ()):
        c0 = time.process_time()
        _, cyc, _, s = run_wet(wet_p, nes=True, schedule=sched, eval_mask=eval_mask, keep_mask=store_mask | eval_mask,
                               table=tab, jac_vel_every=jv)
        c1 = time.process_time() - c0
        if base_cyc is None:
            base_cyc = cyc
        dev = np.nanmax(np.abs(cyc[-1] - base_cyc[-1]) / np.maximum(np.abs(base_cyc[-1]), 1e-300))
        out_lines.append(f"Jacobian velocity columns every {jv} step(s){' (default)' if jv == 1 else ''}: "
                         f"{s[S_ACCEPTED]} steps, {s[S_REJECTED]} rejected, {s[wet_mod.S_FILM]} film "
                         f"solves, {c1:.2f} s CPU; last cycle's metrics within {dev:.1e} (relative) of the default's")
    for s_ in out_lines:
        print(s_, flush=True)
    return out_lines


if __name__ == "__main__":
    main()
