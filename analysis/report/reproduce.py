"""Assemble ``report.md`` / ``report.html`` of ``pistones reproduce`` from the stage outputs."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pistones.models.params import Params

from pistones.analysis.io import write_text
from pistones.analysis.report.document import Report, figures_in, parameter_table, read_json

PAPER_T1 = {5: (20, 0.005), 7.5: (80, 0.01), 10: (105, 0.01), 12.5: (80, 0.02), 15: None, 17.5: (40, 0.025),
            20: (60, 0.035)}
PAPER_T2 = {5: (8.11, 7.69, 3.94), 7.5: (8.98, 17.42, 6.15), 10: (9.14, 21.55, 5.57), 12.5: (13.60, 34.03, 11.20),
            17.5: (11.89, 33.80, 8.29), 20: (14.77, 37.94, 13.50)}


def _verification(params: Params) -> list[list]:
    """Quick live checks (seconds): energy conservation through impacts, gas-model peak."""
    from pistones.analysis.backends.ode.run import free_response, pressure_table
    from pistones.models.energy import model_energy

    rows = []
    p = params.with_values({"engine.gravity": 0.0, "contact.zeta": 0.0, "nes.c_t": 0.0})
    for nes in (False, True):
        ds = free_response(p, nes=nes, y0=[0, 5e-6, 0.3 if nes else 0, 0.08, -0.05, 2.0 if nes else 0],
                           t_end=0.05, grid_dt=2e-6, rtol=1e-12, atol=1e-16)
        ke, pe = model_energy(ds["e_t"].values, ds["e_b"].values, ds["gamma"].values, ds["e_t_dot"].values,
                              ds["e_b_dot"].values, ds["gamma_dot"].values, p, nes=nes, gravity=False)
        e = ke + pe
        drift = float(np.max(np.abs(e - e[0])) / e[0])
        rows.append([f"energy drift, free undamped {'3-DOF' if nes else '2-DOF'} run through impacts, 0.05 s",
                     f"{drift:.1e}", "≤ 1e-8", "pass" if drift <= 1e-8 else "FAIL"])
    pk, ang = pressure_table(params).peak()
    ok = abs(pk / 1e5 - 58.7) < 0.5 and abs(ang - 11) < 1.5
    rows.append(["Wiebe peak pressure (docs/model.md s.2: ~58.7 bar near 11 deg)", f"{pk / 1e5:.2f} bar at {ang:.2f} deg",
                 "±0.5 bar, ±1.5 deg", "pass" if ok else "differs (parameters changed)"])
    return rows


def _grid_significance(out: Path, group: str) -> str:
    """How many designs of the whole grid improve a criterion group significantly (either sign)."""
    import xarray as xr

    from pistones.analysis.metrics.improvements import improvements_dataset

    path = out / "sweep" / "sweep.nc"
    if not path.exists():
        return ""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        imp = improvements_dataset(ds.load())
    if group not in imp["criterion"].values:
        return ""
    sig = imp["significance"].sel(criterion=group).values
    best = imp["improvement_mean"].sel(criterion=group)
    k = int(np.nanargmax(best.values))
    idx = np.unravel_index(k, best.shape)
    coords = {d: float(best[d].values[i]) for d, i in zip(best.dims, idx)}
    return (f"over the whole grid {int((sig > 0).sum())} of {sig.size} designs improve it significantly and "
            f"{int((sig < 0).sum())} worsen it significantly; best multi-cycle mean {float(best.values.flat[k]):+.1f} % "
            f"at eps {coords['epsilon']:g} %, k_t {coords['k_t']:g}, c_t {coords['c_t']:g}")


def _claims(out: Path, claims) -> list[list]:
    sel = read_json(out / "selection" / "selection.json")
    fr = read_json(out / "friction" / "friction.json")
    sp = read_json(out / "speeds" / "speeds.json")
    rows = []
    recs = (sel or {}).get("mass_ratios", [])
    for key, text in claims:
        verdict, why = "not testable", "stage output missing"
        if key in ("severity", "noi", "et") and recs:
            sig = tot = 0
            for r in recs:
                o = r.get("optimum_multicycle") or {}
                if o.get("na"):
                    continue
                st = (o.get("improvements") or {}).get(key)
                if st is None:
                    continue
                tot += 1
                sig += (st.get("ci_low") or -1) > 0
            grid = _grid_significance(out, key)
            if tot:
                verdict = "reproduced" if sig == tot else ("partly reproduced" if sig else "not reproduced")
                why = (f"{sig} of {tot} multi-cycle optima improve it significantly (95 % interval above zero, "
                       f"last-{sel.get('eval_cycles')}-cycle means)")
            else:
                verdict = "not reproduced"
                why = "no design passes the all-criteria filter at any mass ratio of this grid (every optimum NA)"
            if grid:
                why += "; " + grid
        elif key == "na15" and recs:
            r15 = [r for r in recs if abs(r["epsilon"] - 15.0) < 1e-9]
            if r15:
                na = (r15[0].get("optimum") or {}).get("na")
                verdict = "reproduced" if na else "not reproduced"
                why = f"our 15 % grid has {r15[0]['n_feasible']['last']} feasible designs on the last cycle"
            else:
                why = "15 % not in this grid (--quick)"
        elif key == "power" and fr:
            incs = []
            for e in fr.get("fig19", []) + fr.get("nes", []):
                if e.get("increase_pct") is not None:
                    incs.append(f"{e.get('mass_ratio', '?'):g} % ({e.get('k_t', 0):g}, {e.get('c_t', 0):g}): "
                                f"{e['increase_pct']:+.1f} %")
            if incs:
                verdict = "compared"
                why = "our increases: " + ", ".join(dict.fromkeys(incs)) + " (engine data are estimates)"
        elif key == "speed" and sp:
            v = sp.get("verdict")
            verdict, why = "see verdict", (v.get("text") if isinstance(v, dict) else str(v))
        elif key == "pareto":
            op = read_json(out / "optimise" / "optimise.json")
            if op:
                refs = op.get("references") or []
                dom = [r.get("label", "?") for r in refs if r.get("dominated_by")]
                verdict = "see comparison"
                why = (f"{len(dom)} of {len(refs)} reference designs (paper Table 1, our grid optima) are dominated by a "
                       f"design the search found with {op.get('n_simulations')} simulations"
                       + (f" ({', '.join(dom)})" if dom else "")
                       + "; single estimates, compare the intervals in pareto.csv before trusting a dominance")
        elif key == "fep":
            verdict, why = "not testable", ("a qualitative reading of a figure; the FEP and cloud are drawn in "
                                            "Fig 20 below for inspection")
        rows.append([text, verdict, why])
    return rows


def _validation_rows(out: Path) -> list[list]:
    rows = []
    for name, label in (("tight_2dof", "2-DOF"), ("tight_nes", "3-DOF NES")):
        v = read_json(out / "validation" / name / "validation.json")
        if not v:
            continue
        d = v["max_abs_diff"]
        rows.append([f"Exudyn vs direct ODE, {label}, max abs(de_t), abs(de_b) over 0-180 deg (Exudyn step "
                     f"{v['exudyn_step_deg']:g} deg, ODE rtol {v['ode_solver']['rtol']:g})",
                     f"{d['e_t']:.2e} m, {d['e_b']:.2e} m", f"≤ {v['tolerance_m']:g} m",
                     "pass" if v["passed"] else "FAIL"])
    for name, label in (("stats_2dof", "2-DOF"), ("stats_nes", "3-DOF NES")):
        v = read_json(out / "validation" / name / "validation.json")
        if not v:
            continue
        st = v.get("cycle_statistics") or {}
        rows_ok = [x.get("within_scatter") for x in (st.values() if isinstance(st, dict) else st)
                   if isinstance(x, dict) and "within_scatter" in x]
        if rows_ok:
            rows.append([f"Exudyn vs direct ODE, {label}, per-cycle metrics over later cycles",
                         f"{sum(bool(x) for x in rows_ok)} of {len(rows_ok)} within scatter",
                         "difference of means within the cycle-to-cycle scatter",
                         "pass" if all(rows_ok) else "differs"])
    return rows


def write_report(out: Path, params: Params, record: dict, *, quick: bool, claims) -> None:
    rep = Report("pistones: reproduction of Dolatabadi, Theodossiades & Rothberg (2018)")
    rep.p(f"Parameter set {params.name!r}; {'quick (coarse grid, fewer cycles)' if quick else 'full'} run. "
          "Engine data are estimates (the paper does not publish them), so numbers differ from the paper's; "
          "they stand beside them below.")
    rep.h("Stages")
    rep.table(["stage", "status", "wall time (s)", "command", "message"],
              [[s, r["status"], round(r["seconds"], 1), r["command"], r["message"]] for s, r in record.items()])
    failed = [s for s, r in record.items() if r["status"] == "failed"]
    if failed:
        rep.p("FAILED stages: " + ", ".join(failed) + ". Outputs of the other stages are kept.")

    rep.h("Verdicts on the paper's claims")
    rep.p("A claimed improvement counts as reproduced only where ours is significant beyond the cycle-to-cycle "
          "scatter (95 % interval of the multi-cycle improvement above zero).")
    rep.table(["claim", "verdict", "reason"], _claims(out, claims))

    rep.h("Verification")
    try:
        rep.table(["check", "result", "tolerance", "verdict"], _verification(params) + _validation_rows(out))
    except Exception as exc:  # a report must still be written
        rep.p(f"verification checks failed to run: {exc}")
    rep.p("Further checks run in the test suite (`pytest`): convergence of the first power stroke, an independent "
          "scipy integration, the vanishing-pendulum limit, NNM periods against elliptic integrals; "
          "docs/convergence.md has the tolerance study.")

    sections = [("histories", "Time histories (Figs 2, 15, 16)", None),
                ("validation", "Exudyn multibody model against the direct ODE", None),
                ("sweep", "Design sweep", None),
                ("selection", "Selection: Tables 1-2, Figs 5-14", out / "selection" / "tables.md"),
                ("friction", "Friction and power loss (Figs 17-19)", None),
                ("speeds", "Engine-speed robustness (beyond the paper)", None),
                ("optimise", "Multi-objective search: Pareto front (beyond the paper)", None),
                ("fep", "Frequency-energy plot and wavelet cloud (Fig 20)", None)]
    for stage, title, table_md in sections:
        if stage not in record:
            continue
        rep.h(title)
        if stage == "histories":
            _histories(rep, out)
        if stage == "selection":
            _tables_vs_paper(rep, out)
        if table_md is not None and table_md.exists():
            rep.pre(table_md.read_text())
        for md in sorted((out / stage).rglob("*.md")) if (out / stage).is_dir() else []:
            if table_md is None or md != table_md:
                rep.pre(md.read_text())
        for fig in figures_in(out / stage, out):
            rep.image(fig, f"{stage}: {Path(fig).stem}")

    rep.h("Parameter set")
    rep.table(["key", "value", "unit", "source"], parameter_table(params))
    write_text(out / "report.md", rep.markdown())
    write_text(out / "report.html", rep.html())


def _histories(rep: Report, out: Path) -> None:
    a = read_json(out / "histories" / "summary_2dof.json")
    b = read_json(out / "histories" / "summary.json")
    if not (a and b):
        return
    rows = []
    for k in ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom", "et_ts", "et_ats",
              "power_loss_mean"):
        sa, sb = a["metrics_stats"].get(k) or {}, b["metrics_stats"].get(k) or {}
        rows.append([k, sa.get("mean"), sa.get("std"), sb.get("mean"), sb.get("std"),
                     (b.get("improvement_vs_2dof") or {}).get(k)])
    cyc = a["metrics_stats"].get("cycles") or []
    span = f"cycles {cyc[0]}-{cyc[-1]}" if cyc else "evaluated cycles"
    rep.table(["metric", f"2-DOF mean ({span})", "std", "NES mean", "std", "last-cycle improvement %"], rows)


def _tables_vs_paper(rep: Report, out: Path) -> None:
    sel = read_json(out / "selection" / "selection.json")
    if not sel:
        return
    rows = []
    for r in sel.get("mass_ratios", []):
        eps = r["epsilon"]
        o, om = r.get("optimum") or {}, r.get("optimum_multicycle") or {}
        paper = PAPER_T1.get(eps, "absent")
        ours = "NA" if o.get("na") else f"{o.get('k_t'):g}, {o.get('c_t'):g}"
        ours_m = "NA" if om.get("na") else f"{om.get('k_t'):g}, {om.get('c_t'):g}"
        pp = "–" if paper == "absent" else ("NA" if paper is None else f"{paper[0]}, {paper[1]}")
        t2 = PAPER_T2.get(eps)
        imp = (o.get("improvements") or {})
        ours2 = " / ".join(f"{(imp.get(g) or {}).get('last') or float('nan'):.1f}" for g in ("severity", "noi", "et"))
        rows.append([eps, ours, ours_m, pp, r["n_feasible"]["last"], ours2,
                     "–" if not t2 else " / ".join(f"{v:.2f}" for v in t2)])
    rep.table(["ε (%)", "ours k_t, c_t (last cycle)", "ours (multi-cycle)", "paper Table 1", "feasible (ours)",
               "ours Table 2 sev/NoI/ET %", "paper Table 2"], rows)
    rep.p("Paper: 84 of 189 designs feasible at 7.5 %, 12 at 12.5 %.")
