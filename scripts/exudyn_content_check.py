"""The numbers docs/exudyn.md and docs/lubrication.md s.11.3.5 quote for the dynamic elastic skirt in Exudyn.

Usage: python scripts/exudyn_content_check.py [--quick] [--write]

Exudyn's ``SkirtFilm`` content film (``lube.skirt = elastic``, ``lube.elasticity = dynamic``, flooded,
``lube.richardson = 0``; docs/exudyn.md, "The dynamic elastic skirt in SkirtFilm") against the direct ODE's
content run (``analysis.backends.ode.content_run.run_content``: scipy BDF, an independent integration of the
same equations, same ``k`` and grid), default design, from the firing TDC. Printed, as Markdown tables:

1. *First power stroke* (0-180 deg): max |de_t|, |de_b| on the output grid at GA steps 0.1 / 0.05 / 0.025
   deg, k = 7.6e10 (the estimate) and 1e13 Pa/m, 2-DOF and 3-DOF (NES); the ODE at rtol 1e-10, contents'
   atol 1e-15 m, and the ODE's own convergence (rtol 1e-9 against 1e-10, 2-DOF).
2. *Early stroke and oil bookkeeping* (0-60 deg, the default test's settings: 0.05 deg at the estimate,
   0.025 deg at 1e13, the ODE at rtol 1e-9): max |de|, and ``max |V - V(0) - (Q - Q(0))| / V(0)``, the
   oil of both whole sides' films against the integrated edge inflow (the extra ODE1 coordinate), with
   how far the oil itself moves. The balance holds by construction (the kernel's inflow is the areas
   times the content rates, and the Newton hook's inflow row the areas times the content rows), so it
   checks that bookkeeping (and the Newton tolerance), not the accuracy of the time integration.
3. *Whole first cycle* (2-DOF, estimate, GA 0.1 and 0.05 deg; the ODE at rtol 1e-8): max |de| over the
   cycle, the thinnest film TS / ATS, the skirt's acceleration peaks, and the cost (solve s, steps,
   Jacobians, Newton iterations and kernel calls per step; the ODE's wall time in the same process).
4. *Two cycles* at the defaults (0.1 deg): thinnest film per cycle, 2-DOF (and 3-DOF for the time) against
   the direct content ODE's two-cycle run (rtol 1e-8).
5. *Rod linkages* (``distance``, ``rigid_rod``), 0-40 deg at 0.05 deg: how far from the reduced linkage
   (they run; this is no validation).
6. *Cost of one Newton Jacobian* at a state 15 deg into the stroke: the hook (``ContentStates.
   newton_jacobian``: Exudyn's own with the rate function frozen, plus the analytic content block and the
   couplings), its content block and load columns alone, and Exudyn's system-wide numerical Jacobian.
7. *Liner-film supply* (``lube.supply = liner-film``, the default 2-um film), 2-DOF, 0-180 deg: Exudyn at GA
   steps 0.05 / 0.025 / 0.0125 deg against the direct ODE (Radau, rtol 1e-10) with its steps capped at the
   same value (both exchange the liner between steps, first order in the step); each backend against itself
   at half the step (Exudyn down to 0.00625 deg); the oil balance over the step starts (film, liner, side leakage, deficit); the liner oil moved;
   a 1-mm film against the flooded run.

``--quick``: a cheap subset (the first power stroke at the estimate at 0.1 deg only, the oil bookkeeping at
the estimate, the liner film at 0.05 deg, the Jacobian cost; ~1.5 min). ``--write`` replaces the block ``exudyn_content_check`` of
docs/exudyn.md (scripts/docblock.py) with the tables (refused with ``--quick``). Timings are wall times on
a shared machine: compare only within one run.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docblock import parse_one_line, print_and_write, run_check  # noqa: E402

K_EST = 7.6e10
K_STIFF = 1e13
BLOCK = "exudyn_content_check"


def _params(k, **extra):
    from pistones.models import default_params

    return default_params().with_values(
        {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.skirt": "elastic",
         "lube.elasticity": "dynamic", "lube.richardson": 0, "lube.skirt_stiffness": k, **extra},
        source="exudyn_content_check")


def _liner(k=K_EST, film=None):
    extra = {"lube.supply": "liner-film"}
    if film is not None:
        extra["lube.liner_film"] = film
    return _params(k, **extra)


def _run(params, *, nes=False, end_deg=None, step, cycles=1, keep=None):
    """``run_exudyn``; ``keep`` (a dict) receives the model's film (its ``oil`` record) and the wall time."""
    import pistones.analysis.backends.exudyn.run as R

    orig = R._solve_components

    def spy(mbs, model, p, **kw):
        out = orig(mbs, model, p, **kw)
        if keep is not None:
            keep["film"] = model.film
        return out

    R._solve_components = spy
    t0 = time.perf_counter()
    try:
        x = R.run_exudyn(params, nes=nes, cycles=cycles, store="all", end_deg=end_deg, step=step)
    finally:
        R._solve_components = orig
    if keep is not None:
        keep["wall_s"] = time.perf_counter() - t0
    if not x.success:
        raise RuntimeError(f"Exudyn run failed (k = {params.lube.skirt_stiffness:g}, step {step} deg): {x.message}")
    return x


def _ode(params, *, nes=False, end_deg=None, cycles=1, rtol, **kwargs):
    from pistones.analysis.backends.ode.content_run import run_content

    o = run_content(params, k=params.lube.skirt_stiffness, nes=nes, cycles=cycles,
                    deg_end=None if end_deg is None else end_deg + 0.5, rtol=rtol, atol_content=1e-15, dense=True,
                    **kwargs)
    if not o.success:
        raise RuntimeError(f"direct content ODE failed: {o.message}")
    return o


def _diff(x, o, end_deg=None, nes=False):
    """Max |de_t|, |de_b| (m), the ODE's max |e_t| (m) and, with the NES, max |d gamma| on the output grid."""
    h = x.history
    if end_deg is not None:
        n = int(round(end_deg / float(h["crank_angle_deg"].values[1] - h["crank_angle_deg"].values[0]))) + 1
        h = h.isel(crank_angle_deg=slice(0, n))
    Y = o.at(h["time"].values)
    if not np.isfinite(Y).all():
        raise RuntimeError("the ODE's dense output does not cover the Exudyn grid")
    return (np.abs(h["e_t"].values - Y[0]).max(), np.abs(h["e_b"].values - Y[1]).max(), np.abs(Y[0]).max(),
            np.abs(h["gamma"].values - Y[2]).max() if nes else None)


def _nm(v):
    return f"{v * 1e9:.3g}"


def power_stroke(quick, log):
    """Table 1."""
    rows = ([("2-DOF", K_EST, 0.1)] if quick else
            [("2-DOF", K_EST, 0.1), ("2-DOF", K_EST, 0.05), ("2-DOF", K_EST, 0.025), ("3-DOF", K_EST, 0.025),
             ("2-DOF", K_STIFF, 0.05), ("2-DOF", K_STIFF, 0.025), ("3-DOF", K_STIFF, 0.025)])
    odes, out = {}, ["| model | k (Pa/m) | GA step (deg) | max e_t (um) | e_t (nm) | e_b (nm) | gamma (rad) | solve (s) |",
                     "|---|---|---|---|---|---|---|---|"]
    for model, k, step in rows:
        nes = model == "3-DOF"
        p = _params(k)
        if (k, nes) not in odes:
            odes[(k, nes)] = _ode(p, nes=nes, end_deg=180.0, rtol=1e-10)
        x = _run(p, nes=nes, end_deg=180.0, step=step)
        dt, db, sc, dg = _diff(x, odes[(k, nes)], 180.0, nes)
        out.append(f"| {model} | {k:.3g} | {step:g} | {sc * 1e6:.1f} | {_nm(dt)} | {_nm(db)} | "
                   f"{'' if dg is None else f'{dg:.1e}'} | {x.solve_s:.1f} |")
        log(out[-1])
    if not quick:
        out += ["", "The ODE's own convergence (2-DOF, 0-180 deg, rtol 1e-9 against 1e-10, max |de_t|, |de_b|):"]
        for k in (K_EST, K_STIFF):
            a, b = odes[(k, False)], _ode(_params(k), end_deg=180.0, rtol=1e-9)
            t = np.linspace(0.0, math.radians(180.0) / _params(k).engine.omega, 1801)
            Ya, Yb = a.at(t), b.at(t)
            out.append(f"k = {k:.3g}: {np.abs(Ya[0] - Yb[0]).max() * 1e9:.2g} / {np.abs(Ya[1] - Yb[1]).max() * 1e9:.2g} nm")
            log(out[-1])
    return out


def early_and_oil(quick, log):
    """Table 2."""
    out = ["| k (Pa/m) | GA step (deg) | e_t (nm) | e_b (nm) | oil moved (of V(0)) | oil bookkeeping, max abs(V - V(0) - (Q - Q(0))) / V(0) | Jacobians |",
           "|---|---|---|---|---|---|---|"]
    for k, step in ([(K_EST, 0.05)] if quick else [(K_EST, 0.05), (K_STIFF, 0.025)]):
        p = _params(k)
        keep = {}
        x = _run(p, end_deg=60.0, step=step, keep=keep)
        dt, db, _, _ = _diff(x, _ode(p, end_deg=60.0, rtol=1e-9), 60.0)
        V, Q = keep["film"].oil
        bal = np.abs((V - V[0]) - (Q - Q[0])).max() / V[0]
        out.append(f"| {k:.3g} | {step:g} | {_nm(dt)} | {_nm(db)} | {(V.max() - V.min()) / V[0]:.1%} | {bal:.1e} | "
                   f"{x.stats['jacobians']} |")
        log(out[-1])
    return out


def liner_film(quick, log):
    """Table 7: the liner-film supply (the default 2-um film), 2-DOF, k = 7.6e10, 0-180 deg, against the direct ODE
    (Radau, rtol 1e-10) with its steps capped at Exudyn's; each backend against itself at half the step; the oil
    balance over the step starts; a 1-mm film against the flooded run."""
    p = _liner()
    steps = (0.05,) if quick else (0.05, 0.025, 0.0125)
    t = np.linspace(0.0, math.radians(180.0) / p.engine.omega, 1801)
    odes = {s: _ode(p, end_deg=180.0, rtol=1e-10, method="Radau", max_step_deg=s) for s in steps}
    out = ["| GA step = ODE step cap (deg) | e_t (nm) | e_b (nm) | Exudyn against its half step (nm, e_t / e_b) | "
           "ODE against its half-step cap (nm) | oil balance, max abs(V + L - S - D - (V + L)(0)) / (V + L)(0) | "
           "liner oil moved (of L(0)) | min fill | solve (s) |", "|---|---|---|---|---|---|---|---|---|"]
    runs, rows = {}, []
    for s in steps + (steps[-1] / 2,):
        keep = {}
        runs[s] = (_run(p, end_deg=180.0, step=s, keep=keep), keep)
    for s in steps:
        x, keep = runs[s]
        dt, db, _, _ = _diff(x, odes[s], 180.0)
        from pistones.models.components.skirt_film import STEP_COLUMNS

        st = {k: keep["film"].content.steps[:, i] for i, k in enumerate(STEP_COLUMNS)}
        tot = st["film_oil"] + st["liner_oil"] - (st["inflow"] - st["ends"]) - st["deficit"]
        n = t.size
        a, b = x.history.isel(crank_angle_deg=slice(0, n)), runs[s / 2][0].history.isel(crank_angle_deg=slice(0, n))
        self_x = f"{_nm(np.abs(a['e_t'].values - b['e_t'].values).max())} / {_nm(np.abs(a['e_b'].values - b['e_b'].values).max())}"
        if s / 2 in odes:
            Y, Z = odes[s].at(t), odes[s / 2].at(t)
            self_o = f"{_nm(np.abs(Y[0] - Z[0]).max())} / {_nm(np.abs(Y[1] - Z[1]).max())}"
        else:
            self_o = ""
        rows.append(f"| {s:g} | {_nm(dt)} | {_nm(db)} | {self_x} | {self_o} | {np.abs(tot - tot[0]).max() / tot[0]:.1e} | "
                    f"{(st['liner_oil'][-1] - st['liner_oil'][0]) / st['liner_oil'][0]:.1%} | {float(x.cycle_metrics['min_fill_fraction'][0]):.3f} | "
                    f"{x.solve_s:.1f} |")
        log(rows[-1])
    out += rows
    a, b = _run(_params(K_EST), end_deg=30.0, step=0.1), _run(_liner(film=1e-3), end_deg=30.0, step=0.1)
    d = max(np.abs(a.history[c].values - b.history[c].values).max() for c in ("e_t", "e_b"))
    out += ["", f"A 1-mm liner film (every end full) against the flooded run, 0-30 deg at 0.1 deg: max |de| {d:.1e} m."]
    log(out[-1])
    return out


def _film_min(x, i=0):
    m = x.cycle_metrics
    return float(m["min_film_ts"][i]), float(m["min_film_ats"][i])


def first_cycle(log):
    """Table 3."""
    p = _params(K_EST)
    o = _ode(p, cycles=1, rtol=1e-8)
    h = o.hist
    mo = (h["h_min_TS"].min(), h["h_min_ATS"].min())
    out = ["| run | e_t (nm) | e_b (nm) | h_min TS (um) | h_min ATS (um) | max e_t'' (m/s^2) | max e_b'' (m/s^2) | "
           "solve (s) | steps | Jacobians | Newton it./step | kernel calls/step |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for step in (0.1, 0.05):
        keep = {}
        x = _run(p, step=step, keep=keep)
        dt, db, _, _ = _diff(x, o, 720.0 - p.run.output_step_deg)
        ts, ats = _film_min(x)
        s = x.stats
        kc = keep["film"].content.kernel_calls
        out.append(f"| Exudyn GA {step:g} deg | {_nm(dt)} | {_nm(db)} | {ts * 1e6:.4f} | {ats * 1e6:.4f} | "
                   f"{np.abs(x.history['e_t_ddot'].values).max():.1f} | {np.abs(x.history['e_b_ddot'].values).max():.1f} | "
                   f"{x.solve_s:.1f} | {s['steps']} | {s['jacobians']} | {s['newton_iterations'] / s['steps']:.2f} | "
                   f"{kc / s['steps']:.2f} |")
        log(out[-1])
    out.append(f"| direct content ODE, rtol 1e-8 | | | {mo[0] * 1e6:.4f} | {mo[1] * 1e6:.4f} | "
               f"{np.abs(h['e_t_ddot']).max():.1f} | {np.abs(h['e_b_ddot']).max():.1f} | {o.wall_s:.1f} | {o.steps} | "
               f"{o.njev} | | |")
    log(out[-1])
    return out


def two_cycles(log):
    """Table 4."""
    p = _params(K_EST).with_values({"run.cycles": 2}, source="exudyn_content_check")
    out = ["| run | h_min TS cycle 1 / 2 (um) | h_min ATS cycle 1 / 2 (um) | solve (s) |", "|---|---|---|---|"]
    for nes in (False, True):
        x = _run(p, nes=nes, step=None, cycles=None)
        (t1, a1), (t2, a2) = _film_min(x, 0), _film_min(x, 1)
        out.append(f"| Exudyn {'3-DOF' if nes else '2-DOF'}, 0.1 deg | {t1 * 1e6:.4f} / {t2 * 1e6:.4f} | "
                   f"{a1 * 1e6:.4f} / {a2 * 1e6:.4f} | {x.solve_s:.1f} |")
        log(out[-1])
    o = _ode(p, cycles=2, rtol=1e-8)
    h = o.hist
    first = h["crank_angle_deg"] <= 720.0 + 1e-9
    last = h["crank_angle_deg"] >= 720.0 - 1e-9
    out.append(f"| direct content ODE 2-DOF, rtol 1e-8 | {h['h_min_TS'][first].min() * 1e6:.4f} / "
               f"{h['h_min_TS'][last].min() * 1e6:.4f} | {h['h_min_ATS'][first].min() * 1e6:.4f} / "
               f"{h['h_min_ATS'][last].min() * 1e6:.4f} | {o.wall_s:.1f} |")
    log(out[-1])
    return out


def rod_linkages(log):
    """Table 6: the rod linkages against the reduced one, 0-40 deg at 0.05 deg (they run; not validated by this)."""
    import pistones.analysis.backends.exudyn.run as R

    p = _params(K_EST)
    h, out = {}, ["| linkage | max e_t (um) | max abs(de_t, de_b) from reduced (um) | Jacobians | Newton iterations |",
                  "|---|---|---|---|---|"]
    for link in ("reduced", "distance", "rigid_rod"):
        x = R.run_exudyn(p, nes=False, cycles=1, store="all", end_deg=40.0, step=0.05,
                         build_kwargs=None if link == "reduced" else {"linkage": link})
        if not x.success:
            raise RuntimeError(f"Exudyn run failed ({link} linkage): {x.message}")
        h[link] = x.history
        d = max(np.abs(x.history[c].values - h["reduced"][c].values).max() for c in ("e_t", "e_b"))
        out.append(f"| {link} | {np.abs(x.history['e_t'].values).max() * 1e6:.1f} | {d * 1e6:.3g} | "
                   f"{x.stats['jacobians']} | {x.stats['newton_iterations']} |")
        log(out[-1])
    return out


def jacobian_cost(log, repeat=10):
    """Table 5: ms per Jacobian at a state 15 deg into the stroke (0.05-deg steps), median of ``repeat``."""
    import exudyn as exu

    from pistones.analysis.backends.exudyn.run import build_system, simulation_settings
    from pistones.models.components.skirt_film import _load_columns
    from pistones.models.film import content_skirt as cs
    from pistones.models.pressure import pressure_table

    p = _params(K_EST)
    sc, mbs, model = build_system(p, nes=False, table=pressure_table(p))
    mbs.Assemble()
    h = math.radians(0.05) / p.engine.omega
    ss = simulation_settings(p, 300 * h, 300, h, newton_rtol=1e-8)
    solver = exu.MainSolverImplicitSecondOrder()
    solver.SetUserFunctionComputeNewtonJacobian(mbs, model.film.newton_jacobian)
    if not solver.SolveSystem(mbs, ss):
        raise RuntimeError("the 15-deg run for the Jacobian timing failed")
    ct = model.film.content

    def timed(f):
        ts = []
        for _ in range(repeat):
            ct.de, ct._key = None, None           # no cached differences or kernel call
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
        return 1e3 * float(np.median(ts))

    hook = timed(lambda: model.film.newton_jacobian(solver, mbs, ss))
    t = mbs.systemData.GetTime()
    q, q_t = ct.piston_state(mbs)
    c = np.ascontiguousarray(ct.contents(mbs), dtype=float)
    et, eb, u, _, _ = ct._state(t, q, q_t)
    block = timed(lambda: cs.content_block_jacobian(ct.P, ct.comp, et, eb, u, c, ct.jwork).toarray())
    dl = np.empty((3, ct.n))
    cols = timed(lambda: _load_columns(et, eb, u, ct.P, ct.comp, c, ct.jwork, dl, ct.g, np.empty((0, ct.n)),
                                       np.empty((0, 0))))
    dc, out_, extra, work = np.zeros(ct.n), np.zeros(ct.out.size), np.zeros(3), cs.content_work(ct.P)

    def kernel(m=200):
        for _ in range(m):
            cs.content_skirt_loads(et, eb, u, ct.P, ct.comp, c, dc, work, out_, extra)

    kern = timed(kernel) * 1e3 / 200                     # us per call
    nd = ss.timeIntegration.newton.numericalDifferentiation
    nd.doSystemWideDifferentiation, nd.minimumCoordinateSize, nd.relativeEpsilon = True, 1e-9, 1e-6
    nw = solver.newton
    nw.numericalDifferentiation = nd
    solver.newton = nw
    solver.SetUserFunctionComputeNewtonJacobian(mbs, None)
    wide = timed(lambda: solver.ComputeNewtonJacobian(mbs, ss))
    out = ["| per Newton Jacobian (ms, median of %d) | hook (ContentStates.newton_jacobian) | of it: content block | "
           "of it: load columns dQ/dc (%d kernel calls) | Exudyn's system-wide numerical Jacobian | "
           "one content_skirt_loads call (us) |" % (repeat, ct.n + 1),
           "|---|---|---|---|---|---|",
           f"| 2-DOF, k = 7.6e10, 15 deg, {mbs.systemData.ODE2Size()} + {mbs.systemData.ODE1Size()} coordinates | "
           f"{hook:.1f} | {block:.2f} | {cols:.2f} | {wide:.1f} | {kern:.1f} |"]
    log(out[-1])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 epilog="Runs for a few minutes of CPU without --quick; run it with nice.")
    ap.add_argument("--quick", action="store_true", help="a cheap subset (~1 min): see the module docstring")
    ap.add_argument("--write", action="store_true",
                    help=f"write the tables into block {BLOCK} of docs/exudyn.md (not with --quick)")
    ap.add_argument("--repeat", type=int, default=10, help="timings of one Jacobian (median; >= 1)")
    a, code = parse_one_line(ap, argv, "exudyn_content_check")
    if a is None:
        return code
    if a.repeat < 1:
        print(f"exudyn_content_check: --repeat must be >= 1, got {a.repeat}", file=sys.stderr)
        return 2
    if a.quick and a.write:
        print("exudyn_content_check: --write needs the full run, not --quick", file=sys.stderr)
        return 2

    def sections(log):
        lines = []
        for title, f in (("First power stroke (0-180 deg) against the direct content ODE (rtol 1e-10)",
                          lambda: power_stroke(a.quick, log)),
                         ("Early stroke (0-60 deg, ODE rtol 1e-9) and the oil bookkeeping", lambda: early_and_oil(a.quick, log)),
                         ("Whole first cycle, 2-DOF, k = 7.6e10", None if a.quick else lambda: first_cycle(log)),
                         ("Two cycles at the defaults, k = 7.6e10", None if a.quick else lambda: two_cycles(log)),
                         ("Rod linkages, 0-40 deg at 0.05 deg, k = 7.6e10", None if a.quick else lambda: rod_linkages(log)),
                         ("Liner-film supply (2 um), 2-DOF, k = 7.6e10, 0-180 deg against the direct ODE at the same "
                          "step (Radau, rtol 1e-10)", lambda: liner_film(a.quick, log)),
                         ("Cost of one Newton Jacobian", lambda: jacobian_cost(log, a.repeat))):
            if f is None:
                continue
            log(f"-- {title}")
            lines += [f"**{title}**", "", *f(), ""]
        return lines

    t0 = time.perf_counter()
    lines, code = run_check("exudyn_content_check", sections)
    if lines is None:
        return code
    lines.append(f"({time.perf_counter() - t0:.0f} s for the whole check.)")
    print_and_write(lines, a.write, "docs/exudyn.md", BLOCK, "exudyn_content_check.py",
                    "python scripts/exudyn_content_check.py --write")
    return 0


if __name__ == "__main__":
    sys.exit(main())
