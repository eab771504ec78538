"""The files the design studies write: CSV, JSON and Markdown, from their results.

The NSGA-II search's (``pistones optimise``, :func:`.optimise.run_optimise`): ``pareto.csv``
(:func:`pareto_csv`), ``evaluations.csv`` (:func:`evaluations_csv`), ``optimise.json``
(:func:`summary_doc`) and ``report.md`` (:func:`report_markdown`). The dry/wet comparison's
(``pistones lubrication``, :func:`.lubrication.run_contact_comparison`): ``lubrication.csv``
(:func:`comparison_csv`), ``lubrication.json`` (:func:`comparison_doc`) and ``lubrication.md``
(:func:`comparison_markdown`, its :func:`findings`). The studies compute; the commands write
these texts through :mod:`pistones.analysis.io`.
"""
from __future__ import annotations

import math
from typing import Any

from pistones.analysis.study.lubrication import CONTACTS, GROUPS, THREE_WAY_GROUPS, ContactComparison
from pistones.analysis.study.design_space import UNITS
from pistones.analysis.study.evaluation import HARDWARE, LABELS, NVH_OBJECTIVES, OBJECTIVES, SENSE, Evaluation
from pistones.analysis.study.optimise import OptimiseResult


# --------------------------------------------------------------------------- the search (optimise)

VALUE_COLUMNS = ("epsilon", "k_t", "c_t", "length")


def _row(e: Evaluation) -> dict[str, Any]:
    row = {n: e.values[n] for n in VALUE_COLUMNS}
    for o in OBJECTIVES + NVH_OBJECTIVES:
        name = "power_loss_increase" if o == "power_loss" else o
        row[name], row[f"{name}_low"], row[f"{name}_high"] = e.objectives.get(o, (math.nan,) * 3)
    row.update(power_loss_w=e.power_loss_w, gamma_amplitude=e.gamma_amplitude, within_swing=e.within_swing,
               **{m: e.hardware.get(m, math.nan) for m, _ in HARDWARE},
               generation=e.generation, status=e.status, key=e.key)
    return row


def _csv(rows: list[dict]) -> str:
    if not rows:
        return ""
    keys = list(rows[0])

    def cell(v):
        if isinstance(v, float):
            return "" if not math.isfinite(v) else repr(v)
        return str(v)

    return "\n".join([",".join(keys)] + [",".join(cell(r[k]) for k in keys) for r in rows]) + "\n"


def pareto_csv(result: OptimiseResult) -> str:
    """The non-dominated designs, one row each: parameters (%, Nm/rad^3, Nms/rad, m),
    objectives with intervals (%), mean power loss (W), generation, status, cache key."""
    return _csv([_row(e) for e in result.front_evaluations()])


def evaluations_csv(result: OptimiseResult) -> str:
    """Every evaluated design in proposal order (same columns as :func:`pareto_csv`)."""
    return _csv([_row(e) for e in result.evaluations])


def _f(x, nd=2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def _design_text(v: dict, with_length: bool) -> str:
    s = f"{v['epsilon']:g} % / {v['k_t']:g} / {v['c_t']:g}"
    return s + (f" / {1000 * v['length']:g} mm" if with_length else "")


def summary_doc(result: OptimiseResult) -> dict[str, Any]:
    """JSON-ready summary (what ``optimise.json`` holds)."""
    def ev_doc(e: Evaluation):
        return {"values": e.values, "key": e.key, "status": e.status, "message": e.message,
                "objectives": {o: [None if not math.isfinite(x) else x for x in e.objectives[o]] for o in e.objectives},
                "hardware": {m: None if not math.isfinite(v) else v for m, v in e.hardware.items()},
                "power_loss_w": None if not math.isfinite(e.power_loss_w) else e.power_loss_w,
                "gamma_amplitude": None if not math.isfinite(e.gamma_amplitude) else e.gamma_amplitude,
                "within_swing": e.within_swing, "generation": e.generation}

    return {
        "schema": "pistones.optimise/1",
        "settings": result.settings,
        "space": [{"name": v.name, "key": v.key, "lower": v.lower, "upper": v.upper, "fixed": v.fixed,
                   "decimals": v.decimals, "unit": UNITS[v.name]} for v in result.space.variables],
        "objectives": {o: {"label": LABELS[o], "sense": "maximise" if SENSE[o] > 0 else "minimise"}
                       for o in result.settings.get("objectives", OBJECTIVES)},
        "n_evaluations": len(result.evaluations), "n_simulations": result.n_simulations,
        "n_failed": sum(not e.ok for e in result.evaluations),
        "n_computed_now": result.n_computed, "n_cached_now": result.n_cached,
        "progress": [{"generation": g.index, "evaluations": g.evaluations, "front_size": g.front_size,
                      "computed": g.computed, "cached": g.cached} for g in result.progress],
        "front": [ev_doc(e) for e in result.front_evaluations()],
        "references": [{"label": r.label, "kind": r.kind, "design": ev_doc(r.evaluation),
                        "dominated_by": [ev_doc(result.evaluations[i])["values"] for i in r.dominated_by],
                        "dominated_by_lighter": [ev_doc(result.evaluations[i])["values"] for i in r.dominated_by_lighter]}
                       for r in result.references],
    }


def report_markdown(result: OptimiseResult) -> str:
    """The search's report: settings, progress, the front, the references and whether they are dominated."""
    s = result.settings
    with_len = any(v.name == "length" and not v.fixed for v in result.space.variables)
    free = ", ".join(f"{v.name} {v.lower:g}..{v.upper:g} {UNITS[v.name]}" for v in result.space.free)
    fixed = ", ".join(f"{v.name} = {v.lower:g} {UNITS[v.name]}" for v in result.space.variables if v.fixed)
    lines = ["# NES design search: Pareto front", "",
             f"NSGA-II (pymoo), budget {s['budget']} evaluations, population {s['pop_size']}, seed {s['seed']}; "
             f"{s['rpm']:g} rpm, {s['cycles']} cycles, objectives over the last {s['eval_cycles']} cycles "
             f"(cycle means; {100 * s['confidence']:g} % intervals); objectives "
             f"{', '.join(s.get('objectives', OBJECTIVES))}. Searched: {free}"
             + (f"; fixed: {fixed}" if fixed else "") + ".",
             f"Baseline (2-DOF) mean power loss {s['baseline_power_loss_w']:.2f} W. "
             f"{len(result.evaluations)} evaluations = {result.n_simulations} distinct simulations "
             f"({sum(not e.ok for e in result.evaluations)} failed); this invocation computed {result.n_computed} "
             f"runs and took {result.n_cached} from the cache."
             + ("" if s.get("max_gamma_amplitude_deg") is None else
                f" Swing constraint: gamma_amplitude <= {s['max_gamma_amplitude_deg']:g} deg "
                f"({s['n_outside_swing']} evaluated designs outside it, kept off the front)."), "",
             "## Progress", "", "| generation | evaluations | front size | computed | cached |", "|---|---|---|---|---|"]
    for g in result.progress:
        lines.append(f"| {g.index} | {g.evaluations} | {g.front_size} | {g.computed} | {g.cached} |")
    head = "| # | eps (%) / k_t / c_t" + (" / L_t" if with_len else "") + \
           " | severity (%) | NoI (%) | ET (%) | power-loss increase (%) | P_L (W) |"
    lines += ["", f"## Non-dominated designs ({len(result.front)})", "",
              "Improvements: mean [interval]; larger is better. Power-loss increase: smaller is better.", "",
              head, "|---|---|---|---|---|---|---|"]

    def cells(e: Evaluation) -> str:
        return " | ".join(f"{_f(e.objectives[o][0])} [{_f(e.objectives[o][1])}, {_f(e.objectives[o][2])}]"
                          for o in OBJECTIVES) + f" | {_f(e.power_loss_w)}"

    for n, e in enumerate(result.front_evaluations(), 1):
        lines.append(f"| {n} | {_design_text(e.values, with_len)} | {cells(e)} |")
    if result.references:
        lines += ["", "## Reference designs (paper Table 1, grid optima) against the front", "",
                  "| design | eps (%) / k_t / c_t | severity (%) | NoI (%) | ET (%) | power-loss increase (%) | P_L (W) "
                  "| dominated by (front designs) | of them with eps <= its eps |", "|---|---|---|---|---|---|---|---|---|"]
        pos = {int(i): n for n, i in enumerate(result.front, 1)}
        for r in result.references:
            e = r.evaluation
            if not e.ok:
                lines.append(f"| {r.label} | {_design_text(e.values, False)} | run {e.status}: {e.message} |||||||")
                continue
            dom = ", ".join(f"#{pos[i]}" for i in r.dominated_by) or "none"
            lig = ", ".join(f"#{pos[i]}" for i in r.dominated_by_lighter) or "none"
            lines.append(f"| {r.label} | {_design_text(e.values, False)} | {cells(e)} | {dom} | {lig} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- the dry/wet comparison (lubrication)

def comparison_csv(comp: ContactComparison) -> str:
    """``lubrication.csv``: one row per design; per contact model each group's mean and interval (%)."""
    head = ["epsilon", "k_t", "c_t"]
    for lab in CONTACTS:
        head += [f"{lab}_status"]
        for g in (*GROUPS, "power_loss_change"):
            head += [f"{lab}_{g}_mean", f"{lab}_{g}_ci_low", f"{lab}_{g}_ci_high"]
    head += ["wet_min_film_thickness_m"]
    # the three ways (issue 21 item 8): liner RMS dry and wet, then the full slap model where it ran
    head += [f"{lab}_a_liner_rms_{q}" for lab in CONTACTS for q in ("mean", "ci_low", "ci_high")]
    head += ["full_status"] + [f"full_{g}_{q}" for g in THREE_WAY_GROUPS for q in ("mean", "ci_low", "ci_high")]
    head += ["full_refined_status"] + [f"full_refined_{g}_{q}" for g in THREE_WAY_GROUPS
                                       for q in ("mean", "ci_low", "ci_high")]
    head += [f"full_{g}_grid_verdict" for g in THREE_WAY_GROUPS]
    head += ["full_periodic", "full_min_film_thickness_m", "full_min_fill_fraction"]
    full = {(f["epsilon"], f["k_t"], f["c_t"]): f for f in ((comp.full or {}).get("rows") or [])}
    lines = [",".join(head)]

    def cell(v):
        return "" if v is None else (repr(v) if isinstance(v, float) else str(v))
    for r in comp.rows:
        vals = [r["epsilon"], r["k_t"], r["c_t"]]
        for lab in CONTACTS:
            vals.append(r[lab]["status"])
            for g in (*GROUPS, "power_loss_change"):
                st = r[lab].get(g) or {}
                vals += [st.get("mean"), st.get("ci_low"), st.get("ci_high")]
        vals.append(r["wet"].get("min_film_thickness"))
        for lab in CONTACTS:
            st = r[lab].get("a_liner_rms") or {}
            vals += [st.get("mean"), st.get("ci_low"), st.get("ci_high")]
        f = full.get((r["epsilon"], r["k_t"], r["c_t"])) or {}
        for grid in ("default", "refined"):
            run = f.get(grid) or {}
            vals.append(run.get("status") or "not run")
            for g in THREE_WAY_GROUPS:
                st = (run.get("improvements") or {}).get(g) or {}
                vals += [st.get("mean"), st.get("ci_low"), st.get("ci_high")]
        vals += [(f.get("verdict") or {}).get(g) for g in THREE_WAY_GROUPS]
        run = f.get("default") or {}
        vals += [run.get("periodic"), run.get("min_film_thickness"), run.get("min_fill_fraction")]
        lines.append(",".join(cell(v) for v in vals))
    return "\n".join(lines) + "\n"


def comparison_doc(comp: ContactComparison) -> dict[str, Any]:
    """``lubrication.json``: settings, baselines, the summary counts and every row."""
    doc = {"schema": "pistones.lubrication/1", "contacts": dict(CONTACTS), "settings": comp.settings,
           "baselines": comp.baselines, "summary": comp.summary, "rows": comp.rows}
    if comp.full is not None:
        doc["full"] = comp.full
        doc["three_ways"] = three_way_verdicts(doc)
    return doc


#: the three ways' metrics, in words
THREE_WAY_NAMES = {"severity": "severity", "noi": "NoI", "et": "ET", "a_liner_rms": "liner RMS"}
#: the three contact physics, in words
PHYSICS = {"dry": "Dry Hertz corners", "wet": "Flooded rigid film (Swift-Stieber)", "full": "Full slap model"}


def _design(r) -> str:
    return f"{r['epsilon']:g} % / {r['k_t']:g} / {r['c_t']:g}"


def _um(x) -> str:
    return "-" if x is None else f"{1e6 * x:.2f} um"


def three_way_verdicts(doc: dict[str, Any]) -> dict[str, str]:
    """One sentence per contact physics (Markdown), each naming the physics and the designs it rests on.

    Dry and flooded: over the grid's parametrically stable designs (or all, when none is stable),
    how many improve / worsen each metric by the verdict rule
    (:func:`pistones.analysis.study.lubrication.verdict_class`), and the class at the full model's
    designs. Full: per metric of each full-model design, the class where the two film grids agree
    (:func:`pistones.analysis.study.lubrication.grid_agreement`), else "not resolved on this grid".
    Read from a ``lubrication.json`` document, so the report can write them from the file alone.
    """
    from pistones.analysis.study.lubrication import verdict_class

    full = doc.get("full") or {}
    fs = full.get("settings") or {}
    me = fs.get("min_effect", 5.0)
    frows = full.get("rows") or []
    picked = {(f["epsilon"], f["k_t"], f["c_t"]) for f in frows}
    out = {}
    names = dict(PHYSICS)
    wf = (doc.get("settings") or {}).get("wet_film") or {}
    if wf and (wf.get("cavitation"), wf.get("supply")) != ("swift-stieber", "flooded"):
        # a --set changed the wet sweep's film: say which it is
        names["wet"] = f"Rigid film (lube.cavitation = {wf.get('cavitation')}, lube.supply = {wf.get('supply')})"
    for lab in CONTACTS:
        rows = [r for r in doc.get("rows", []) if r[lab]["status"] == "ok"]
        stable = [r for r in rows if r.get("max_multiplier") is not None and r["max_multiplier"] <= 1.0]
        pool, which = (stable, "parametrically stable") if stable else (rows, "")
        if not pool:
            out[lab] = f"**{names[lab]}**: no design ran."
            continue
        parts = []
        for g, name in THREE_WAY_NAMES.items():
            cls = [verdict_class(r[lab].get(g), me) for r in pool]
            n = sum(c is not None for c in cls)
            if n:
                parts.append(f"{name} improves at {cls.count('better')} and worsens at {cls.count('worse')} of {n}")
        text = (f"**{names[lab]}** ({len(pool)} {which + ' ' if which else ''}design{'s' if len(pool) > 1 else ''} "
                f"of the grid, each against "
                f"its own baseline): " + "; ".join(parts))
        at = [r for r in rows if (r["epsilon"], r["k_t"], r["c_t"]) in picked]
        if at:
            text += "; at " + "; at ".join(
                f"{_design(r)}: " + ", ".join(f"{name} {verdict_class(r[lab].get(g), me) or 'undefined'}"
                                              for g, name in THREE_WAY_NAMES.items()) for r in at)
        out[lab] = text + "."
    if frows:
        m, g2 = full.get("model") or {}, fs.get("grids") or {}
        grids = " and ".join(f"{a} x {b}" for a, b in g2.values()) if fs.get("refine") else \
            "x".join(map(str, g2.get("default", []))) + " only"
        per = []
        sigma = (doc.get("settings") or {}).get("sigma")
        touching = False
        for f in frows:
            d = f.get("default") or {}
            if d.get("status") != "ok":
                per.append(f"{_design(f)}: the run failed ({d.get('reason')})")
                continue
            bits = ", ".join(f"{name} {(f.get('verdict') or {}).get(g, '-')}" for g, name in THREE_WAY_NAMES.items())
            h = d.get("min_film_thickness")
            contact = ""
            if sigma is not None and h is not None and h < 4.0 * sigma:
                touching = True
                share = d.get("asperity_share_max")
                contact = (f", below 4 sigma = {_asperity_onset_um(doc['settings'])}: in asperity contact"
                           + ("" if share is None else f", the asperities carrying up to {_share(share)} of the normal "
                                                       f"load over a cycle"))
            per.append(f"{_design(f)}: {bits} (thinnest film {_um(h)}{contact}, fill down to "
                       f"{'-' if d.get('min_fill_fraction') is None else format(d['min_fill_fraction'], '.2f')}, "
                       f"evaluated cycles {'periodic' if d.get('periodic') else 'not periodic'})")
        out["full"] = (f"**{PHYSICS['full']}** ({m.get('note', '')}; {fs.get('cycles')} cycles, last "
                       f"{fs.get('eval_cycles')} evaluated; film grids {grids}), at {len(frows)} design"
                       f"{'s' if len(frows) > 1 else ''} ({fs.get('picked_by', 'as given')}): " + "; ".join(per) + "."
                       + (" Where the film is below 4 sigma, this answer rests on the Greenwood-Tripp asperity "
                          "contact (`friction.sigma`, an estimate, and the paper's roughness group and slope ratio) as much "
                          "as on the film."
                          if touching else ""))
    return out


def three_way_markdown(doc: dict[str, Any], *, heading: bool = True) -> str:
    """The three ways side by side (Markdown): the verdicts, then per full-model design and metric the
    improvement on each physics and grid with the grid check, then the full model's runs (``heading``:
    open with a level-2 heading, else with a bold line)."""
    full = doc.get("full")
    if not full or not full.get("rows"):
        return ""
    fs = full["settings"]
    g2 = fs["grids"]
    rows = {(r["epsilon"], r["k_t"], r["c_t"]): r for r in doc.get("rows", [])}
    v = three_way_verdicts(doc)
    title = "The NES question three ways: dry Hertz, flooded rigid film, full slap model"
    lines = [f"## {title}" if heading else f"**{title}.**", "",
             f"The full slap model: {full['model']['note']}. Grid check: {fs['rule']}.", "",
             *(f"- {v[k]}" for k in ("dry", "wet", "full") if k in v), "",
             "| design | metric | dry Hertz | flooded film | full "
             f"{g2['default'][0]} x {g2['default'][1]} | full {g2['refined'][0]} x {g2['refined'][1]} | grid check |",
             "|---|---|---|---|---|---|---|"]
    for f in full["rows"]:
        r = rows.get((f["epsilon"], f["k_t"], f["c_t"])) or {"dry": {}, "wet": {}}
        for g, name in THREE_WAY_NAMES.items():
            cells = [_design(f), name, _iv(r["dry"].get(g)), _iv(r["wet"].get(g))]
            for grid in ("default", "refined"):
                run = f.get(grid)
                cells.append("not run" if run is None else _iv((run.get("improvements") or {}).get(g))
                             if run.get("status") == "ok" else run.get("status", "-"))
            a = (f.get("agreement") or {}).get(g)
            cells.append(f.get("verdict", {}).get(g, "-") if a is None else
                         a["verdict"] + ("" if a["difference"] is None else f" (difference {a['difference']:+.1f} pp)"))
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"Improvements (%) against each physics' own 2-DOF baseline, mean [{100 * fs['confidence']:g} % "
              f"interval], significant in bold; the full model {fs['cycles']} cycles, the last {fs['eval_cycles']} "
              "evaluated (the flooded and dry runs: the sweep's length); liner RMS of the dry and flooded runs over "
              "their evaluated cycles but the first (a sweep record starts the liner from rest there).", "",
              "| full-model run | grid | status | evaluated cycles periodic | thinnest film | lowest fill fraction | "
              "asperity share (max) | liner film at the end (mean) | oil balance residual (max) |",
              "|---|---|---|---|---|---|---|---|---|"]

    def run_line(label, grid, run):
        if run is None:
            return None
        if run.get("status") != "ok":
            return f"| {label} | {grid} | {run.get('status')}: {run.get('reason')} |||||||"
        fill, res = run.get("min_fill_fraction"), run.get("mass_balance_rel_residual")
        share = run.get("asperity_share_max")
        return (f"| {label} | {grid} | ok | {'yes' if run.get('periodic') else 'no'} | "
                f"{_um(run.get('min_film_thickness'))} | {'-' if fill is None else f'{fill:.3f}'} | "
                f"{'-' if share is None else _share(share)} | "
                f"{_um(run.get('liner_film_mean_end'))} | {'-' if res is None else f'{res:.1e}'} |")
    for grid, (a, b) in g2.items():
        lines.append(run_line("baseline (2-DOF)", f"{a} x {b}", full["baseline"].get(grid)))
        for f in full["rows"]:
            lines.append(run_line(_design(f), f"{a} x {b}", f.get(grid)))
    return "\n".join(x for x in lines if x is not None) + "\n"


def _iv(st) -> str:
    if not st or st.get("mean") is None:
        return "-"
    s = f"{st['mean']:+.1f} [{st['ci_low']:+.1f}, {st['ci_high']:+.1f}]"
    return f"**{s}**" if st.get("significance") else s


def _share(x) -> str:
    """A load share (0..1) as a percentage, small ones with their exponent."""
    return f"{100 * x:.1f} %" if x >= 1e-3 else f"{100 * x:.1e} %"


def _asperity_onset_um(settings: dict) -> str:
    sigma = settings.get("sigma")
    return "-" if sigma is None else f"{4e6 * sigma:.2f} um"


def _watts(base: dict) -> str:
    w = base.get("power_loss_mean_W")
    return "baseline failed" if w is None else f"{w:.1f} W"


def _span(values, fmt: str = "{:+.1f}", unit: str = " %") -> str:
    """``lo to hi`` as printed (one value when both print alike; no ``-0.0``)."""
    lo, hi = (fmt.format(v + 0.0 if float(fmt.format(v)) != 0.0 else 0.0) for v in (min(values), max(values)))
    return lo + unit if lo == hi else f"{lo} to {hi}{unit}"


def findings(doc: dict[str, Any]) -> list[str]:
    """What the pendulum does on the film and what it costs, in sentences (Markdown).

    Read from a ``lubrication.json`` document (:func:`comparison_doc`), so the report can
    write them from the file alone. The designs are split by the linearised pendulum's
    stability (``max_multiplier``, docs/stability.md); each group gets its thinnest film, how
    many designs reach asperity contact, and the ranges of its wet improvements and friction
    change. Nothing is said that the rows do not show.
    """
    rows = [r for r in doc.get("rows", []) if r["wet"]["status"] == "ok"]
    if not rows:
        return []
    onset = 4.0 * doc.get("settings", {}).get("sigma", float("nan"))

    def mean(r, g):
        return (r["wet"].get(g) or {}).get("mean")

    def film(r):
        return r["wet"].get("min_film_thickness")

    def touches(r):
        return film(r) is not None and film(r) < onset

    def values(group, g):
        return [v for v in (mean(r, g) for r in group) if v is not None]

    def describe(group, label):
        text = f"**{label} ({len(group)} of {len(rows)})**:"
        films = [film(r) for r in group if film(r) is not None]
        if films:
            lo, hi = 1e6 * min(films), 1e6 * max(films)
            text += (f" the thinnest wet film is {_span([lo, hi], '{:.2f}', ' um')}" if lo >= 0.0 else
                     f" the thinnest wet film ranges from {hi:.2f} um down to a nominal overlap of {-lo:.2f} um")
            touch = [r for r in group if touches(r)]
            if touch:
                over = sum(film(r) < 0.0 for r in touch)
                text += (f"; {len(touch)} reach asperity contact (film below 4 sigma = "
                         f"{_asperity_onset_um(doc['settings'])}"
                         + (f", {over} with a nominal overlap of skirt and liner" if over else "") + ")")
            text += ";"
        sev, et, fr = values(group, "severity"), values(group, "et"), values(group, "power_loss_change")
        if sev:
            text += f" wet severity improves by {_span(sev)}"
        if et:
            text += f", ET by {_span(et)}"
        if fr:
            text += f"; the friction power changes by {_span(fr)}"
            fr_touch = values([r for r in group if touches(r)], "power_loss_change")
            if fr_touch and len(fr_touch) < len(fr):
                text += f" ({_span(fr_touch)} where asperities touch)"
        return text + "."

    known = [r for r in rows if r.get("max_multiplier") is not None]
    stable = [r for r in known if r["max_multiplier"] <= 1.0]
    unstable = [r for r in known if r["max_multiplier"] > 1.0]
    out = []
    if stable:
        out.append(describe(stable, "Parametrically stable designs, max abs(mu) <= 1"))
    if unstable:
        only_unstable_touch = any(map(touches, unstable)) and not any(map(touches, stable))
        out.append(describe(unstable, "Parametrically unstable designs, max abs(mu) > 1")
                   + (" Every asperity contact of the wet grid is at an unstable design, where the pendulum "
                      "swings up parametrically (docs/stability.md)." if only_unstable_touch else ""))
    if len(known) < len(rows):
        out.append(describe([r for r in rows if r.get("max_multiplier") is None], "Designs without a stability result"))
    # an improvement is defined at every design once the baseline has impacts: only 0 (0 against 0)
    # or undefined (only the design has them) means the wet baseline never reaches asperity contact
    if all(mean(r, "noi") in (None, 0.0) for r in rows):
        out.append("**NoI says nothing wet**: it counts onsets of asperity contact, which the wet baseline never "
                   "reaches, so it is 0 against 0 (or undefined where only the design reaches it).")
    return out


def comparison_markdown(comp: ContactComparison) -> str:
    """A short Markdown report: the counts, then one table row per design (significant in bold)."""
    s = comp.settings
    names = {"severity": "severity", "noi": "NoI", "et": "ET", "power_loss_change": "friction power"}
    lines = ["# The NES dry and wet: the same designs on the Hertz corners and on the oil film", "",
             f"{s.get('rpm', 0):g} rpm, {s.get('cycles')} cycles, statistics over the last {s.get('eval_cycles')} "
             f"({100 * s.get('confidence', 0.95):g} % intervals); each contact model against its own 2-DOF baseline "
             f"(friction power: dry {_watts(comp.baselines['dry'])}, wet {_watts(comp.baselines['wet'])}).", "",
             *(f"- {t}" for t in findings(comparison_doc(comp))), "",
             "| criterion | dry: better / worse / neither | wet: better / worse / neither | same verdict | "
             "better dry only | better wet only |", "|---|---|---|---|---|---|"]
    for g in (*GROUPS, "power_loss_change"):
        d, w, a = comp.summary["dry"][g], comp.summary["wet"][g], comp.summary["agreement"][g]
        lines.append(f"| {names[g]}{' (better: lower)' if g == 'power_loss_change' else ''} | "
                     f"{d['better']} / {d['worse']} / {d['neither']} | {w['better']} / {w['worse']} / {w['neither']} | "
                     f"{a['same']} of {a['n']} | {a['dry_only']} | {a['wet_only']} |")
    failed = {lab: comp.summary[lab]["failed"] for lab in CONTACTS}
    if any(failed.values()):
        lines += ["", f"Failed runs: dry {failed['dry']}, wet {failed['wet']} (excluded from the counts)."]
    lines += ["", "Improvements (%) per design, mean [interval], significant in bold; friction power is the "
              "increase over the baseline; max abs(mu) is the linearised pendulum's largest Floquet multiplier "
              "(above 1: parametrically unstable, docs/stability.md). A wet skirt that never reaches asperity "
              "contact has no impacts: NoI 0 against 0 counts as 0 %, and NoI is undefined where only the design "
              "has impacts. An interval of zero width means the runs repeat themselves from cycle to cycle (the wet "
              "response is periodic), not that the estimate is exact beyond the model. Min film is the thinnest "
              f"oil film of the wet run over the evaluated cycles (um; asperity contact starts below 4 sigma = "
              f"{_asperity_onset_um(s)}).", "",
              "| epsilon (%) | k_t | c_t | max abs(mu) | severity dry | severity wet | NoI dry | NoI wet | ET dry | "
              "ET wet | friction dry | friction wet | min film wet (um) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in comp.rows:
        mu = r.get("max_multiplier")
        cells = [f"{r['epsilon']:g}", f"{r['k_t']:g}", f"{r['c_t']:g}",
                 "-" if mu is None else f"{mu:.2f}" + (" unstable" if mu > 1.0 else "")]
        for g in (*GROUPS, "power_loss_change"):
            cells += [_iv(r["dry"].get(g)) if r["dry"]["status"] == "ok" else "failed",
                      _iv(r["wet"].get(g)) if r["wet"]["status"] == "ok" else "failed"]
        h = r["wet"].get("min_film_thickness")
        cells.append("-" if h is None else f"{1e6 * h:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    three = three_way_markdown(comparison_doc(comp))
    return "\n".join(lines) + "\n" + ("\n" + three if three else "")
