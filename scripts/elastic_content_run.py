"""The first coupled run on the Winkler skirt at the estimated stiffness with the deflection as a state.

Usage: python scripts/elastic_content_run.py [--cycles 1] [--k 7.6e10] [--rtol 1e-6] [--atol-content M]
       [--method BDF] [--rigid-k 0] [--quasi-static] [--grid 8x16] [--out result.json]
       python scripts/elastic_content_run.py --bench [--cycles 1] [--k K] [--nes] [--supply liner-film]
       [--set solver.rtol=1e-6] [--out bench.json]

``--bench``: the production dynamic wet run (``simulate_wet`` with ``lube.elasticity = dynamic``,
docs/lubrication.md s.11.3.4) beside the production rigid mass-conserving run in the same process, both
with ``lube.richardson = 0``: steps, CPU seconds per cycle, thinnest film, asperity share, oil balances.

A prototype (docs/lubrication.md s.11.3.3): the piston's mechanical rows of the one kernel with the
content film of :mod:`pistones.models.film.content_skirt` (:mod:`pistones.analysis.backends.ode.content_run`,
scipy's implicit solver), flooded edges, the fine film grid, no Richardson extrapolation, at
``lube.skirt_stiffness`` (7.6e10 Pa/m, the estimate) or ``--k``; beside it, in the same process and
from the same start, the production wet run with the rigid mass-conserving film (``contact.model =
reynolds``, ``lube.cavitation = mass-conserving``, ``lube.supply = flooded``, ``lube.richardson = 0``;
:func:`pistones.analysis.backends.ode.wet_run.simulate_wet`). ``--rigid-k K`` adds the content run at a
stiff wall ``K`` (e.g. 1e13) as a third column, ``--quasi-static`` the production wet run with the
quasi-static elastic skirt of s.11.3.1 (``lube.skirt = elastic``) at the same ``k`` and settings;
``--grid`` sets ``lube.n_circ x lube.n_axial`` of all runs. Printed per run, over the cycles run and on
the output grid (``run.output_step_deg``): the thinnest film per side (the content film's is the deformed gap's
smallest node), the peak ``|e_t''|``, ``|e_b''|`` and ``|F_lat|``, the oil balance residual (the content
run: ``max_t |V(t) - V(0) - Q(t)| / V(0)`` with ``Q`` the integrated edge inflow; the rigid run: its
``oil_balance_rel_residual``), the solver's steps and evaluations and the wall time. Whether the run
gets through at all is the first result (a failure prints where it stopped). ``--out`` writes the
same as JSON (written to a temporary file and renamed).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from pistones.models import default_params


def _content_summary(params, r, grid_t):
    """The content run's numbers, from its dense output on the output grid (and its step points)."""
    from pistones.analysis.backends.ode import content_run as cr
    from pistones.models.equations import pack_params
    from pistones.models.film import content_skirt as cs
    from pistones.models.film.skirt import OUT_F_LAT, OUT_H_MIN_ATS, OUT_H_MIN_TS, N_OUT, pack_film_params
    from pistones.analysis.backends.ode import integrator as ode
    from pistones.models.pressure import pressure_table

    h = r.hist
    res = {"success": r.success, "message": r.message, "k": r.k, "steps": r.steps, "nfev": r.nfev,
           "njev": r.njev, "nlu": r.nlu, "wall_s": r.wall_s, "deg_reached": float(h["crank_angle_deg"][-1]),
           "oil_balance_rel": float(r.oil_balance_rel()), "oil_volume_start_m3": float(h["oil_volume"][0]),
           "oil_volume_end_m3": float(h["oil_volume"][-1])}
    # on the output grid (the rigid run's), from the dense output and the right-hand side there
    P = pack_params(params, False)
    FP = pack_film_params(params, richardson=False)
    table = pressure_table(params)
    sched = ode.cycle_schedule(params, table, max(1, int(math.ceil(h["t"][-1] / params.engine.cycle_time - 1e-9))))
    t = grid_t[grid_t <= h["t"][-1]]
    Y = r.at(t)
    from pistones.models.equations import N_OUT_FILM

    work, fout, out, extra = cs.content_work(FP), np.zeros(N_OUT), np.zeros(N_OUT_FILM), np.zeros(cs.N_EXTRA)
    d = np.zeros(Y.shape[0])
    supply = params.lube.supply == "liner-film"
    if supply:
        raise ValueError("the comparison runs the flooded film")
    g = {"e_t_ddot": [], "e_b_ddot": [], "F_lat": [], "h_TS": [], "h_ATS": []}
    for j in range(t.size):
        sg = int(np.searchsorted(sched.seg_t1, t[j], side="left"))
        sg = min(sg, sched.seg_t1.size - 1)
        cr.dynamic_rhs(t[j], Y[:, j], P, table.theta0_deg, table.step_deg, table.p, table.dp, sched.seg_off[sg], FP,
                       1.0 / r.k, work, fout, out, extra, np.zeros(4), False, d)
        g["e_t_ddot"].append(out[0])
        g["e_b_ddot"].append(out[1])
        g["F_lat"].append(fout[OUT_F_LAT])
        g["h_TS"].append(fout[OUT_H_MIN_TS])
        g["h_ATS"].append(fout[OUT_H_MIN_ATS])
    g = {k: np.array(v) for k, v in g.items()}
    res.update({"min_film_ts_um": float(g["h_TS"].min() * 1e6), "min_film_ats_um": float(g["h_ATS"].min() * 1e6),
                "et_acc_peak": float(np.abs(g["e_t_ddot"]).max()), "eb_acc_peak": float(np.abs(g["e_b_ddot"]).max()),
                "f_lat_peak": float(np.abs(g["F_lat"]).max()),
                "at_steps": {"min_film_ts_um": float(h["h_min_TS"].min() * 1e6),
                             "min_film_ats_um": float(h["h_min_ATS"].min() * 1e6),
                             "et_acc_peak": float(np.abs(h["e_t_ddot"]).max()),
                             "eb_acc_peak": float(np.abs(h["e_b_ddot"]).max()),
                             "f_lat_peak": float(np.abs(h["F_lat"]).max()),
                             "asperity_load_peak": float(np.abs(np.concatenate([h["Wa_TS"], h["Wa_ATS"]])).max())}})
    # per cycle, at the step points
    cyc = np.minimum((h["crank_angle_deg"] // 720.0).astype(int), max(0, int(math.ceil(res["deg_reached"] / 720.0)) - 1))
    res["per_cycle"] = [{"cycle": int(c) + 1, "min_film_ts_um": float(h["h_min_TS"][cyc == c].min() * 1e6),
                         "min_film_ats_um": float(h["h_min_ATS"][cyc == c].min() * 1e6),
                         "et_acc_peak": float(np.abs(h["e_t_ddot"][cyc == c]).max()),
                         "eb_acc_peak": float(np.abs(h["e_b_ddot"][cyc == c]).max()),
                         "f_lat_peak": float(np.abs(h["F_lat"][cyc == c]).max())} for c in np.unique(cyc)]
    return res


def _rigid_summary(res, wall):
    h = res.history
    flat = h["W_ATS"].values - h["W_TS"].values          # F_lat = -(res_TS + res_ATS) = W_ATS - W_TS
    cyc = res.summary()
    out = {"success": bool(res.success), "message": res.message, "wall_s": wall,
           "deg_reached": float(h["crank_angle_deg"].values[-1]),
           "min_film_ts_um": float(h["h_min_TS"].values.min() * 1e6),
           "min_film_ats_um": float(h["h_min_ATS"].values.min() * 1e6),
           "et_acc_peak": float(np.abs(h["e_t_ddot"].values).max()),
           "eb_acc_peak": float(np.abs(h["e_b_ddot"].values).max()), "f_lat_peak": float(np.abs(flat).max())}
    st = cyc.get("solver", {}) if isinstance(cyc, dict) else {}
    for key in ("steps", "rejected", "film_solves"):
        if key in st:
            out[key] = st[key]
    m = res.cycle_metrics
    out["per_cycle"] = [{"cycle": int(c), "min_film_ts_um": float(m["min_film_ts"].values[i] * 1e6),
                         "min_film_ats_um": float(m["min_film_ats"].values[i] * 1e6),
                         "et_acc_peak": float(max(abs(m["et_acc_max"].values[i]), abs(m["et_acc_min"].values[i]))),
                         "eb_acc_peak": float(max(abs(m["eb_acc_max"].values[i]), abs(m["eb_acc_min"].values[i])))}
                        for i, c in enumerate(m["cycle"].values)]
    try:
        out["oil_balance_rel"] = float(np.nanmax(np.abs(np.asarray(m["oil_balance_rel_residual"]))))
    except Exception:  # noqa: BLE001 - the key is only there for the mass-conserving model
        pass
    return out


def _bench(a, grid):
    """``--bench``: the rigid mass-conserving wet run and the dynamic one, same process, same settings."""
    from pistones.analysis.backends.ode.wet_run import simulate_wet
    from pistones.models.params import ParameterError

    sets = {}
    for item in a.set:
        key, eq, val = item.partition("=")
        if not eq or not key:
            print(f"error: --set {item!r}: use GROUP.KEY=VALUE", file=sys.stderr)
            return 2
        sets[key] = val
    base = {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.supply": a.supply,
            "lube.richardson": 0, "run.cycles": a.cycles, **grid, **sets}
    try:
        rigid = default_params().with_values(base)
        dyn = rigid.with_values({"lube.skirt": "elastic", "lube.elasticity": "dynamic",
                                 **({} if a.k is None else {"lube.skirt_stiffness": a.k})})
    except ParameterError as e:
        print(f"error: --set: {e}", file=sys.stderr)
        return 2
    # compile (or load from numba's cache) both runs outside the timed region
    import math as _m

    from pistones.analysis.backends.ode import integrator as ode
    from pistones.analysis.backends.ode.content_run import integrate_dynamic
    from pistones.analysis.backends.ode.wet_run import warm_up
    from pistones.models.pressure import pressure_table

    warm_up()
    tab = pressure_table(dyn)
    one = np.ones(1, np.bool_)
    integrate_dynamic(dyn.with_values({"run.cycles": 1}), nes=a.nes, schedule=ode.cycle_schedule(dyn, tab, 1),
                      eval_mask=one, keep_mask=one, table=tab, t_stop=_m.radians(1.0) / dyn.engine.omega)
    rows = {}
    for name, p in (("rigid mass-conserving", rigid), (f"dynamic k = {dyn.lube.skirt_stiffness:.3g}", dyn)):
        c0 = time.process_time()
        w0 = time.perf_counter()
        r = simulate_wet(p, nes=a.nes)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        m = r.cycle_metrics
        rows[name] = {"success": bool(r.success), "steps": r.stats.get("steps"), "cpu_s": cpu, "wall_s": wall,
                      "cpu_s_per_cycle": cpu / a.cycles, "min_film_um": float(np.nanmin(m["min_film_thickness"])) * 1e6,
                      "asperity_share": [float(v) for v in m["asperity_share"].values],
                      "oil_balance": [float(v) for v in m["oil_balance_rel_residual"].values],
                      **({"mass_balance": [float(v) for v in m["mass_balance_rel_residual"].values]}
                         if "mass_balance_rel_residual" in m else {}),
                      "integrator": r.stats.get("integrator")}
        print(f"{name}: " + ", ".join(f"{k} {v}" for k, v in rows[name].items()), flush=True)
    names = list(rows)
    print(f"CPU ratio dynamic / rigid: {rows[names[1]]['cpu_s'] / rows[names[0]]['cpu_s']:.2f} "
          f"({'3-DOF' if a.nes else '2-DOF'}, {a.cycles} cycle(s), supply {a.supply}, numba compiled beforehand "
          f"only if cached)")
    if a.out:
        from pistones.analysis.io import write_json

        write_json(a.out, {"bench": rows, "cycles": a.cycles, "nes": a.nes, "supply": a.supply, "set": a.set})
    return 0


def main(argv=None):
    """Run the comparison (module docstring) and print it; exit 0 whether or not the content run got through."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1, help="engine cycles (default 1)")
    ap.add_argument("--k", type=float, default=None, help="Winkler stiffness, Pa/m (default lube.skirt_stiffness)")
    ap.add_argument("--rigid-k", type=float, default=0.0, help="also the content run at this stiff wall (Pa/m)")
    ap.add_argument("--rtol", type=float, default=1e-6, help="solve_ivp's rtol for the content run (default 1e-6)")
    ap.add_argument("--atol-content", type=float, default=None,
                    help="the contents' atol, m (default solver.content_atol, 1e-13)")
    ap.add_argument("--method", default="BDF", choices=("BDF", "Radau"), help="solve_ivp's method (default BDF)")
    ap.add_argument("--quasi-static", action="store_true",
                    help="also the production wet run with the quasi-static elastic skirt (lube.skirt = elastic) at k")
    ap.add_argument("--grid", default=None, help="film grid N_CIRC x N_AXIAL per side, e.g. 16x32 (default lube.n_circ x "
                    "lube.n_axial)")
    ap.add_argument("--out", default=None, help="write the numbers as JSON here")
    ap.add_argument("--bench", action="store_true",
                    help="instead: the production dynamic wet run (simulate_wet, lube.elasticity = dynamic, at --k) "
                    "beside the rigid mass-conserving run in the same process; steps and CPU s per cycle")
    ap.add_argument("--nes", action="store_true", help="with --bench: the 3-DOF model")
    ap.add_argument("--supply", default="flooded", choices=("flooded", "liner-film"), help="with --bench: lube.supply")
    ap.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE",
                    help="with --bench: a parameter for both runs (repeatable), e.g. solver.rtol=1e-6")
    a = ap.parse_args(argv)
    if a.cycles < 1:
        print(f"error: --cycles must be >= 1, got {a.cycles}", file=sys.stderr)
        return 2
    for name, v in (("--k", a.k), ("--rtol", a.rtol), ("--atol-content", a.atol_content)):
        if v is not None and not (v > 0.0 and math.isfinite(v)):
            print(f"error: {name} must be finite and > 0, got {v}", file=sys.stderr)
            return 2
    if not a.rtol < 1.0:
        print(f"error: --rtol must be < 1, got {a.rtol}", file=sys.stderr)
        return 2
    if not (a.rigid_k >= 0.0 and math.isfinite(a.rigid_k)):
        print(f"error: --rigid-k must be finite and >= 0, got {a.rigid_k}", file=sys.stderr)
        return 2
    # the stiffnesses within lube.skirt_stiffness's bounds (--quasi-static passes --k to it; refused here
    # rather than after the rigid run)
    from pistones.models.params import ParameterError

    for name, v in (("--k", a.k), ("--rigid-k", a.rigid_k if a.rigid_k > 0.0 else None)):
        if v is not None:
            try:
                default_params().with_values({"lube.skirt_stiffness": v})
            except ParameterError as e:
                print(f"error: {name} {v:g}: {e}", file=sys.stderr)
                return 2
    if a.out is not None and not os.path.isdir(os.path.dirname(os.path.abspath(a.out))):
        print(f"error: --out {a.out}: its directory does not exist", file=sys.stderr)
        return 2
    grid = {}
    if a.grid is not None:
        try:
            nc, na = (int(v) for v in a.grid.lower().split("x"))
        except ValueError:
            nc = na = 0
        if nc < 4 or nc % 4 or na < 4 or na % 2:
            print(f"error: --grid must be N_CIRC x N_AXIAL with N_CIRC a multiple of 4 and N_AXIAL even >= 4, got "
                  f"{a.grid!r}", file=sys.stderr)
            return 2
        grid = {"lube.n_circ": nc, "lube.n_axial": na}
    from pistones.analysis.backends.ode.content_run import run_content
    from pistones.analysis.backends.ode.wet_run import simulate_wet

    if a.bench:
        return _bench(a, grid)

    params = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                           "lube.supply": "flooded", "lube.richardson": 0, "run.cycles": a.cycles,
                                           **grid})
    k = params.lube.skirt_stiffness if a.k is None else a.k
    if a.atol_content is None:
        a.atol_content = params.solver.content_atol
    print(f"2-DOF, {a.cycles} cycle(s), fine film grid {params.lube.n_circ} x {params.lube.n_axial} per side, "
          f"no Richardson, flooded edges; content run at k = {k:.3g} Pa/m, solve_ivp {a.method} rtol {a.rtol:g}, "
          f"content atol {a.atol_content:g} m", flush=True)
    t0 = time.perf_counter()
    rig = simulate_wet(params)
    rigid = _rigid_summary(rig, time.perf_counter() - t0)
    grid_t = rig.history["time"].values
    runs = {"rigid_mass_conserving": rigid}
    if a.quasi_static:
        t0 = time.perf_counter()
        qs = simulate_wet(params.with_values({"lube.skirt": "elastic", "lube.skirt_stiffness": k}))
        runs[f"quasi_static_k{k:.3g}"] = _rigid_summary(qs, time.perf_counter() - t0)
    ks = [k] + ([a.rigid_k] if a.rigid_k > 0.0 else [])
    for kk in ks:
        r = run_content(params, k=kk, cycles=a.cycles, rtol=a.rtol, atol_content=a.atol_content, method=a.method,
                        dense=True, progress=lambda d: print(f"  content k = {kk:.3g}: {d:.1f} deg", flush=True))
        runs[f"content_k{kk:.3g}"] = _content_summary(params, r, grid_t)
    keys = ("success", "deg_reached", "min_film_ts_um", "min_film_ats_um", "et_acc_peak", "eb_acc_peak", "f_lat_peak",
            "oil_balance_rel", "steps", "nfev", "njev", "wall_s")
    names = list(runs)
    print(f"{'':18s}" + "".join(f"{n:>26s}" for n in names))
    for key in keys:
        row = f"{key:18s}"
        for n in names:
            v = runs[n].get(key, "")
            row += f"{v:>26.6g}" if isinstance(v, float) else f"{str(v):>26s}"
        print(row)
    for n in names:
        for pc in runs[n].get("per_cycle", []):
            print(f"  {n} cycle {pc['cycle']}: " + ", ".join(f"{k} {v:.4g}" for k, v in pc.items() if k != "cycle"))
    for n in names:
        if not runs[n]["success"]:
            print(f"{n}: {runs[n]['message']}")
    if a.out:
        from pistones.analysis.io import write_json      # atomic (temporary file, checked, renamed); NaN as null

        write_json(a.out, {"k": k, "cycles": a.cycles, "rtol": a.rtol, "method": a.method, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
