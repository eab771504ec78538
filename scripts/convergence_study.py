"""Convergence study of the direct ODE: how trajectories and per-cycle metrics move with the tolerance.

Usage: python scripts/convergence_study.py [--cycles 60] [--long 150] [--wet 8] [--wet-grid] [--wet-method 8]
       [--wet-weights 8] [--content-atol 2] [--no-write] [--out FILE]

1. First power stroke (0-180 deg): max |e - e_ref| against a reference at rtol 1e-12.
2. Over the run: the mean and standard deviation of each metric over cycles 11..N and the
   last-cycle value, per tolerance. A tolerance is good enough when tightening it further
   moves the multi-cycle means by much less than their own cycle-to-cycle scatter.

With ``--long N`` instead: the check of the sweep tolerance, means ± standard error
(std/sqrt(n)) over cycles 11..N at rtol 1e-6, 1e-7, 1e-8 and 1e-10 for both models.

With ``--wet N`` instead: the lubricated model's tolerance (issue 26 item 4). Its response is
periodic, so the metrics of cycle N are deterministic: each tolerance's relative error per
metric against a reference at rtol 1e-10, next to the reference's own change from cycle N-1
to N (what is left of the transient), with steps, film solves and CPU time. This is the
evidence a looser default for the wet model would need (``WET_ACCEPT``). ``--wet-grid``: whether
the output grid's interpolated film loads limit the acceleration extremes (block
``convergence_wet_grid``). ``--wet-method N``: the wet stepper RODASP (order 4(3),
``integrate_wet(method=1)``) beside the default ROS34PW2 over N cycles, each tolerance's error of
cycle N against the ROS34PW2 rtol 1e-10 reference (the ``--wet`` study's), steps, film solves and
CPU, and the CPU against the dry run of the same cycles in the same process (block
``convergence_wet_method``). ``--wet-weights N``: the wet model at the default rtol with the skirt rates'
absolute tolerance (the dry model's weight, from the Hertz corners' ringing) scaled up, steps, film solves and
the largest errors of cycle N against the ``--wet`` reference (block ``convergence_wet_weights``).
``--content-atol N``: the dynamic elastic skirt's contents tolerance (``solver.content_atol``), flooded and with
the liner film, over N cycles against a tight reference (block ``convergence_content_atol``).

The tables are printed and written into their block of docs/convergence.md (``convergence_study``,
``convergence_long``, ``convergence_wet``, ``convergence_wet_grid``, ``convergence_wet_method``,
``convergence_wet_weights`` or ``convergence_content_atol``; scripts/docblock.py) unless ``--no-write``;
``--out`` also writes them to a file.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docblock import write_block  # noqa: E402

from pistones.analysis.backends.ode import simulate, warm_up
from pistones.models import default_params

LONG_TOLS = [(1e-6, 1e-10), (1e-7, 1e-11), (1e-8, 1e-12), (1e-10, 1e-14)]
TOLS = [(1e-5, 1e-9), (1e-6, 1e-10), (1e-7, 1e-11), (1e-8, 1e-12), (1e-9, 1e-13), (1e-10, 1e-14)]
KEYS = ["noi_top", "noi_bottom", "et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "et_ts", "et_ats"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=60)
    ap.add_argument("--long", type=int, metavar="N", help="the sweep-tolerance check over N cycles instead")
    ap.add_argument("--wet", type=int, metavar="N", help="the wet model's tolerance study over N cycles instead")
    ap.add_argument("--wet-grid", action="store_true",
                    help="instead: the wet first cycle's acceleration extremes, interpolated loads against full "
                         "film solves at the grid states, per tolerance")
    ap.add_argument("--wet-method", type=int, metavar="N",
                    help="instead: the wet stepper RODASP against ROS34PW2 over N cycles (issue 26 item 4)")
    ap.add_argument("--wet-weights", type=int, metavar="N",
                    help="instead: the wet model with the skirt rates' error weight loosened, over N cycles")
    ap.add_argument("--content-atol", type=int, metavar="N",
                    help="instead: the dynamic elastic skirt per contents atol (solver.content_atol) over N cycles")
    ap.add_argument("--no-write", action="store_true", help="do not update docs/convergence.md")
    ap.add_argument("--out", default=None, help="also write the tables to this file")
    args = ap.parse_args()
    warm_up()
    # the study each option asks for: (option's attribute, its flag, the study, its block); the default last
    chosen = next(((getattr(args, attr), flag, fn, name) for attr, flag, fn, name in (
        ("content_atol", "--content-atol", content_atol_study, "convergence_content_atol"),
        ("wet_weights", "--wet-weights", wet_weights_study, "convergence_wet_weights"),
        ("wet_method", "--wet-method", wet_method_study, "convergence_wet_method"),
        ("wet_grid", "--wet-grid", wet_grid_check, "convergence_wet_grid"),
        ("wet", "--wet", wet_study, "convergence_wet"),
        ("long", "--long", long_check, "convergence_long")) if getattr(args, attr)),
        (args.cycles, "--cycles", study, "convergence_study"))
    value, flag, fn, name = chosen
    lines = fn() if value is True else fn(value)
    command = f"python scripts/convergence_study.py {flag}" + ("" if value is True else f" {value}")
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if not args.no_write:
        write_block("docs/convergence.md", name, "convergence_study.py", command, lines)


def long_check(cycles: int) -> list[str]:
    """Means ± standard error over cycles 11..``cycles`` per model and tolerance (Markdown table)."""
    base = default_params().with_values({"run.cycles": cycles})
    lines = ["| model | rtol | " + " | ".join(KEYS) + " |", "|---" * (len(KEYS) + 2) + "|"]
    for nes in (False, True):
        for rtol, atol in LONG_TOLS:
            r = simulate(base.with_values({"solver.rtol": rtol, "solver.atol": atol}), nes=nes, store="none")
            cm = r.cycle_metrics.isel(cycle=slice(10, None))
            cells = [f"{cm[k].values.mean():.4g} ± {cm[k].values.std(ddof=1) / np.sqrt(cm[k].size):.2g}" for k in KEYS]
            lines.append(f"| {'3-DOF' if nes else '2-DOF'} | {rtol:g} | " + " | ".join(cells) + " |")
    return lines


#: the wet study's tolerances (rtol; atol = rtol x 1e-4 m, the default's ratio), reference first
WET_REF = 1e-10
WET_TOLS = [1e-9, 1e-8, 5e-8, 1e-7, 2e-7, 1e-6]
#: the accepted error of a per-cycle metric against the reference (relative): 0.1 %, the resolution
#: at which docs/results.md states improvements (one decimal of a percent), far inside its 5 % claims
WET_ACCEPT = 1e-3


def wet_study(cycles: int) -> list[str]:
    """The lubricated 3-DOF model's per-cycle metrics of cycle ``cycles`` per tolerance (Markdown)."""
    import time

    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet

    warm_up_wet()
    base = default_params().with_values({"contact.model": "reynolds", "run.cycles": cycles,
                                         "run.stat_cycles": 3})
    runs = {}
    for rtol in [WET_REF, *WET_TOLS]:
        c0 = time.process_time()
        r = simulate(base.with_values({"solver.rtol": rtol, "solver.atol": rtol * 1e-4}), nes=True,
                     store="none", evaluate="stats")
        runs[rtol] = (r, time.process_time() - c0)
    ref = runs[WET_REF][0].cycle_metrics
    keys = [k for k in ref.data_vars if np.isfinite(ref[k].values[-1]) and ref[k].values[-1] != 0.0]
    lines = [f"3-DOF NES (12.5 %, 80, 0.02), lubricated skirt (contact.model = reynolds), cycle {cycles} of {cycles}: "
             f"relative error of each metric against rtol {WET_REF:g} (atol = rtol x 1e-4 m throughout)", "",
             "| metric | reference | ref. change cycle " + f"{cycles - 1}->{cycles} | "
             + " | ".join(f"rtol {t:g}" for t in WET_TOLS) + " |", "|---" * (len(WET_TOLS) + 3) + "|"]
    worst = dict.fromkeys(WET_TOLS, 0.0)
    for k in keys:
        rv = ref[k].values
        cells = []
        for t in WET_TOLS:
            e = abs(runs[t][0].cycle_metrics[k].values[-1] - rv[-1]) / abs(rv[-1])
            worst[t] = max(worst[t], e)
            cells.append(f"{e:.1e}")
        lines.append(f"| {k} | {rv[-1]:.6g} | {abs(rv[-1] - rv[-2]) / abs(rv[-1]):.1e} | " + " | ".join(cells) + " |")
    lines.append("| **largest** | | | " + " | ".join(f"**{worst[t]:.1e}**" for t in WET_TOLS) + " |")
    lines += ["", "| rtol | steps a cycle | rejected | film solves | CPU (s) | largest error |",
              "|---|---|---|---|---|---|"]
    for t in [WET_REF, *WET_TOLS]:
        r, cpu = runs[t]
        lines.append(f"| {t:g} | {r.stats['steps'] / cycles:.0f} | {r.stats['rejected']} | {r.stats['film_solves']} | "
                     f"{cpu:.1f} | {'(reference)' if t == WET_REF else f'{worst[t]:.1e}'} |")
    ok = [t for t in WET_TOLS if worst[t] <= WET_ACCEPT]
    lines += ["", f"Loosest tolerance with every metric within {WET_ACCEPT:g} of the reference: "
              + (f"rtol {max(ok):g}." if ok else "none.")]
    return lines


#: the method study's runs: (method name, rtol); atol = rtol x 1e-4 m; the first is the reference
WET_METHOD_RUNS = [("ROS34PW2", WET_REF), ("RODASP", WET_REF), ("ROS34PW2", 1e-9), ("ROS34PW2", 1e-8),
                   ("ROS34PW2", 1e-7), ("RODASP", 1e-9), ("RODASP", 1e-8), ("RODASP", 3e-8), ("RODASP", 1e-7),
                   ("RODASP", 1e-6)]
#: the runs timed twice, alternated with the dry run (the machine is shared): the default and RODASP's
#: candidates
WET_METHOD_TIMED = [("ROS34PW2", 1e-8), ("RODASP", 1e-8), ("RODASP", 1e-7)]


#: the weights study's scale factors on the skirt rates' absolute tolerance (1: the dry model's weights, the
#: default); the largest takes the skirt rates out of the error norm
WET_RATE_SCALES = [1.0, 3.0, 10.0, 30.0, 1e6]


def wet_weights_study(cycles: int) -> list[str]:
    """The lubricated 3-DOF model at the default rtol with the skirt rates' error weight loosened (Markdown).

    The wet run takes the dry model's absolute tolerances (:func:`.integrator.atol_vector`): the skirt rates
    weighted by half the linearised Hertz contact frequency, the corners' ringing, which the film does not
    have. Each row scales the two skirt rates' atol by a factor (the displacements', the pendulum's and rtol
    unchanged) and gives the steps, film solves and CPU, and the largest error of cycle ``cycles``'s metrics
    against the ``--wet`` study's reference (rtol 1e-10, default weights), the acceleration extremes apart."""
    import time

    from pistones.analysis.backends.ode import atol_vector
    from pistones.analysis.backends.ode.wet_run import simulate_wet, warm_up as warm_up_wet

    warm_up_wet()
    base = default_params().with_values({"contact.model": "reynolds", "run.cycles": cycles, "run.stat_cycles": 3})
    ref = simulate(base.with_values({"solver.rtol": WET_REF, "solver.atol": WET_REF * 1e-4}), nes=True,
                   store="none", evaluate="stats").cycle_metrics
    keys = [k for k in ref.data_vars if np.isfinite(ref[k].values[-1]) and ref[k].values[-1] != 0.0]
    acc = [k for k in keys if k.startswith(("et_acc", "eb_acc"))]
    w0 = atol_vector(base)
    lines = [f"3-DOF NES (12.5 %, 80, 0.02), lubricated skirt, default rtol {base.solver.rtol:g} and atol "
             f"{base.solver.atol:g} m, cycle {cycles} of {cycles}; the skirt rates' atol (default {w0[3]:.3g} m/s, "
             f"the dry model's weight) times the scale; errors relative to rtol {WET_REF:g} with the default weights",
             "", f"| rate atol scale | rate atol (m/s) | steps a cycle | rejected ({cycles} cycles) | "
             f"film solves ({cycles} cycles) | CPU (s) | "
             "largest error, accelerations (metric) | largest error, the others (metric) |", "|---" * 8 + "|"]
    for scale in WET_RATE_SCALES:
        w = w0.copy()
        w[3:5] *= scale
        c0 = time.process_time()
        r = simulate_wet(base, nes=True, store="none", evaluate="stats", atol_vector=w)
        cpu = time.process_time() - c0
        if not r.success:
            lines.append(f"| {scale:g} | {w[3]:.3g} | failed: {r.message} | | | | | |")
            continue
        err = {k: abs(r.cycle_metrics[k].values[-1] - ref[k].values[-1]) / abs(ref[k].values[-1]) for k in keys}
        ka = max(acc, key=err.get)
        ko = max((k for k in keys if k not in acc), key=err.get)
        lines.append(f"| {scale:g}{' (default)' if scale == 1.0 else ''} | {w[3]:.3g} | "
                     f"{r.stats['steps'] / cycles:.0f} | {r.stats['rejected']} | {r.stats['film_solves']} | {cpu:.1f} | "
                     f"{err[ka]:.1e} ({ka}) | {err[ko]:.1e} ({ko}) |")
    return lines


#: the content-tolerance study's contents atol (m; the default's among them) and its reference
CONTENT_ATOLS = [1e-13, 1e-12, 1e-11, 1e-10]
CONTENT_REF = (1e-10, 1e-15)                 # (rtol, contents atol)


def content_atol_study(cycles: int) -> list[str]:
    """The dynamic elastic skirt (the full slap model's film, 2-DOF) per contents atol at the default rtol (Markdown).

    Flooded and with the liner film, ROS34PW2 (the compiled content stepper); each run's steps, rejections and CPU,
    and the largest relative error of its per-cycle metrics against a reference at rtol 1e-10, contents atol
    1e-15 m, in the last cycle when flooded (its response settles) and in the first with the liner film (whose
    later cycles are not converged in the step sequence, docs/lubrication.md s.11.3.4); the oil balances'
    residuals (round-off in every run) are left out, the impact counts compared as counts."""
    import time

    from pistones.analysis.backends.ode.content_run import simulate_dynamic

    lines = [f"2-DOF, dynamic elastic skirt (k = lube.skirt_stiffness, mass-conserving, no Richardson pass), {cycles} "
             f"cycles from rest, ROS34PW2, rtol 1e-08 (the default); errors relative to rtol {CONTENT_REF[0]:g}, contents "
             f"atol {CONTENT_REF[1]:g} m", "",
             "| supply | contents atol (m) | steps | rejected | CPU (s) | cycle compared | largest error (metric) | "
             "second largest (metric) | impacts top / bottom (reference) |", "|---" * 9 + "|"]
    for supply in ("flooded", "liner-film"):
        base = default_params().with_values({
            "contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.skirt": "elastic",
            "lube.elasticity": "dynamic", "lube.richardson": 0, "lube.supply": supply, "run.cycles": cycles,
            "run.stat_cycles": 1})
        row = -1 if supply == "flooded" else 0

        def run(rtol, catol):
            p = base.with_values({"solver.rtol": rtol, "solver.atol": rtol * 1e-4, "solver.content_atol": catol})
            c0 = time.process_time()
            r = simulate_dynamic(p, nes=False, store="none", evaluate="all", method="ROS34PW2")
            if not r.success:
                raise RuntimeError(f"content run failed ({supply}, contents atol {catol:g}): {r.message}")
            return r, time.process_time() - c0

        ref = run(*CONTENT_REF)[0].cycle_metrics
        # the oil balances' residuals are round-off (1e-15), not values to converge; the impact counts (integers)
        # are shown as counts
        counts = ("noi_top", "noi_bottom")
        keys = [k for k in ref.data_vars if np.isfinite(ref[k].values[row]) and ref[k].values[row] != 0.0
                and not k.endswith("_rel_residual") and k not in counts]
        for catol in CONTENT_ATOLS:
            r, cpu = run(1e-8, catol)
            cm = r.cycle_metrics
            err = sorted(((abs(cm[k].values[row] - ref[k].values[row]) / abs(ref[k].values[row]), k) for k in keys),
                         reverse=True)
            lines.append(f"| {supply} | {catol:g}{' (default)' if catol == base.solver.content_atol else ''} | "
                         f"{r.stats['steps']} | {r.stats['rejected']} | {cpu:.1f} | {row % cycles + 1} | "
                         f"{err[0][0]:.1e} ({err[0][1]}) | {err[1][0]:.1e} ({err[1][1]}) | "
                         + " / ".join(f"{cm[k].values[row]:.0f}" for k in counts) + " against "
                         + " / ".join(f"{ref[k].values[row]:.0f}" for k in counts) + " |")
    return lines


def wet_method_study(cycles: int) -> list[str]:
    """RODASP against ROS34PW2 on the lubricated 3-DOF model: cycle ``cycles``'s metrics per method and tolerance
    against the ROS34PW2 rtol 1e-10 reference, with steps, film solves and CPU; CPU against the dry run (Markdown)."""
    import time

    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode import wet
    from pistones.analysis.backends.ode.loop import S_ACCEPTED, S_REJECTED, S_STATUS
    from pistones.analysis.backends.ode.wet_run import run_wet
    from pistones.analysis.backends.ode.wet_run import warm_up as warm_up_wet
    from pistones.models.pressure import pressure_table

    warm_up_wet()
    p = default_params().with_values({"contact.model": "reynolds", "run.cycles": cycles, "run.stat_cycles": 1})
    dry_p = default_params().with_values({"run.cycles": cycles, "run.stat_cycles": 1})
    tab = pressure_table(p)
    sched = ode.cycle_schedule(p, tab, cycles)
    ev = np.zeros(cycles, np.bool_)
    ev[-1] = True
    none = np.zeros(cycles, np.bool_)

    def wet_run(name, rtol):
        c0 = time.process_time()
        out = run_wet(p, nes=True, schedule=sched, eval_mask=ev, keep_mask=none, table=tab, rtol=rtol,
                      atol=rtol * 1e-4, method=wet.WET_METHODS[name], jac_disp_every=1 if name == "RODASP" else None)
        return out, time.process_time() - c0

    def dry_run():
        c0 = time.process_time()
        simulate(dry_p, nes=True, store="none", evaluate="stats")
        return time.process_time() - c0

    # compile both paths outside the timed region (one short segment)
    short = sched._replace(seg_t0=sched.seg_t0[:1], seg_t1=sched.seg_t0[:1] + 1e-5, seg_off=sched.seg_off[:1],
                           seg_cycle=sched.seg_cycle[:1], seg_j0=sched.seg_j0[:1], seg_j1=sched.seg_j0[:1])
    for m in (0, 1):
        run_wet(p, nes=True, schedule=short, eval_mask=ev[:1], keep_mask=none[:1], table=tab, method=m)
    dry_run()
    runs = {}
    for key in WET_METHOD_RUNS:
        runs[key] = wet_run(*key)
        st = runs[key][0][3]
        if st[S_STATUS] != 0:
            raise RuntimeError(f"{key}: status {st[S_STATUS]}")
    cpu = {key: [runs[key][1]] for key in WET_METHOD_TIMED}
    dry = []
    for _ in range(2):          # alternated: dry, then each timed wet run, twice
        dry.append(dry_run())
        for key in WET_METHOD_TIMED:
            cpu[key].append(wet_run(*key)[1])
    t_dry = min(dry)
    f = wet.CYCLE_FIELDS_WET
    ref = runs[WET_METHOD_RUNS[0]][0][1][-1]
    keys = [i for i in range(len(f)) if np.isfinite(ref[i]) and ref[i] != 0.0]
    cols = WET_METHOD_RUNS[1:]
    lines = [f"3-DOF NES (12.5 %, 80, 0.02), lubricated skirt, cycle {cycles} of {cycles}: relative error of each "
             f"metric against ROS34PW2 at rtol {WET_REF:g} (atol = rtol x 1e-4 m throughout); RODASP with the "
             "exact Jacobian every step, df/dt by a difference quotient, cubic film loads on the output grid and "
             "order-4 quadratures", "",
             "| metric | reference | " + " | ".join(f"{m} {t:g}" for m, t in cols) + " |", "|---" * (len(cols) + 2) + "|"]
    worst = dict.fromkeys(cols, 0.0)
    for i in keys:
        cells = []
        for key in cols:
            e = abs(runs[key][0][1][-1, i] - ref[i]) / abs(ref[i])
            worst[key] = max(worst[key], e)
            cells.append(f"{e:.1e}")
        lines.append(f"| {f[i]} | {ref[i]:.6g} | " + " | ".join(cells) + " |")
    lines.append("| **largest** | | " + " | ".join(f"**{worst[k]:.1e}**" for k in cols) + " |")
    lines += ["", "| method | rtol | steps a cycle | rejected | film solves | solves a step | CPU (s) | x dry | "
              "largest error |", "|---|---|---|---|---|---|---|---|---|"]
    for key in WET_METHOD_RUNS:
        (_, _, _, st), c = runs[key]
        c = min(cpu.get(key, [c]))
        lines.append(f"| {key[0]} | {key[1]:g} | {st[S_ACCEPTED] / cycles:.0f} | {st[S_REJECTED]} | {st[wet.S_FILM]} | "
                     f"{st[wet.S_FILM] / st[S_ACCEPTED]:.2f} | {c:.2f} | {c / t_dry:.1f} | "
                     + ("(reference)" if key == WET_METHOD_RUNS[0] else f"{worst[key]:.1e}") + " |")
    lines += ["", f"Dry 3-DOF run of the same {cycles} cycles (default tolerance, `simulate`, store none): "
              f"{t_dry:.3f} s CPU, the smaller of {len(dry)} runs alternated with the wet runs "
              f"{', '.join(f'{m} {t:g}' for m, t in WET_METHOD_TIMED)} (their CPU the smallest of 3). "
              "CPU of the other runs: one run each."]
    return lines


def wet_grid_check() -> list[str]:
    """Whether the wet grid's film-load interpolation limits the acceleration extremes (Markdown).

    First 3-DOF cycle from rest per tolerance: the four acceleration extremes as the run
    records them (film loads interpolated linearly between step ends) and recomputed with a
    full film solve at every grid state, each against the full-solve extremes at rtol 1e-10.
    """
    from pistones.models import equations as eq
    from pistones.models.film import skirt as sk
    from pistones.models.pressure import pressure_table
    from pistones.analysis.backends.ode import wet

    p0 = default_params().with_values({"contact.model": "reynolds", "run.cycles": 1, "run.stat_cycles": 1})
    tab = pressure_table(p0)
    P, FP = eq.pack_params(p0, True), sk.pack_film_params(p0)
    fw, fo, out = sk.film_work(FP), np.zeros(sk.N_OUT), np.zeros(eq.N_OUT_FILM)

    def extremes(a):
        return np.array([a[:, 0].max(), a[:, 0].min(), a[:, 1].max(), a[:, 1].min()])

    rows = {}
    for rtol in [WET_REF, 1e-8, 1e-7, 1e-6]:
        h = simulate(p0.with_values({"solver.rtol": rtol, "solver.atol": rtol * 1e-4}), nes=True, store="all").history
        full = np.zeros((h.sizes["crank_angle_deg"], 2))
        for j in range(full.shape[0]):
            y = np.zeros(wet.N_STATE)
            y[:6] = [h[k].values[j] for k in ("e_t", "e_b", "gamma", "e_t_dot", "e_b_dot", "gamma_dot")]
            off = 0.0 if h["crank_angle_deg"].values[j] < 180.0 else 720.0
            eq.evaluate_film(h["time"].values[j], y, P, tab.theta0_deg, tab.step_deg, tab.p, tab.dp, off, FP, fw,
                             fo, out)
            full[j] = out[0], out[1]
        rows[rtol] = (extremes(np.column_stack([h["e_t_ddot"].values, h["e_b_ddot"].values])), extremes(full))
    ref = rows[WET_REF][1]
    lines = ["3-DOF, lubricated skirt, first cycle from rest: relative error of the acceleration extremes against "
             f"full film solves at rtol {WET_REF:g}", "",
             "| rtol | loads | et_acc_max | et_acc_min | eb_acc_max | eb_acc_min |", "|---|---|---|---|---|---|"]
    for rtol, (interp, full) in rows.items():
        for label, v in (("interpolated (as run)", interp), ("full solve at the grid state", full)):
            lines.append(f"| {rtol:g} | {label} | " + " | ".join(f"{e:.1e}" for e in np.abs(v - ref) / np.abs(ref))
                         + " |")
    return lines


def study(cycles: int) -> list[str]:
    """The first-power-stroke and per-cycle tables of both models (Markdown)."""
    base = default_params().with_values({"run.cycles": cycles})
    lines = []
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
        lines += ["", f"### {name}: per-cycle metrics over cycles 11-{cycles} (mean ± std) and wall time", "",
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
    return lines


if __name__ == "__main__":
    main()
