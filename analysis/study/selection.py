"""Selection of the optimum NES design per mass ratio (docs/model.md s.5) and Tables 1-2 (docs/model.md s.10).

Procedure, for each mass ratio on one *basis* of improvements (``"last"``: the paper's
single last cycle; ``"mean"``: the multi-cycle means of :mod:`.improvements`):

1. drop designs with any of the eight improvements negative (four severities, two NoI,
   two ET) or not finite (failed runs); none left gives NA;
2. candidates: mean severity improvement at least ``threshold`` times the best remaining
   (default 0.5);
3. among them the largest mean NoI improvement;
4. ties: the largest mean ET improvement, then the lowest ``c_t``, then the lowest ``k_t``.

Values within ``tie_tol`` percentage points count as equal in steps 3-4 (group means of
integer NoI counts tie exactly in exact arithmetic but can differ in the last bit).

:func:`study_report` runs it on both bases and adds the statistics the paper lacks: each
optimum's improvements with confidence intervals and significance, whether the optimum
moves between the bases, and whether it is distinguishable from its grid neighbours
(Welch's t-test on the per-cycle group scores, :func:`.improvements.compare_designs`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pistones.analysis.study import paper as paper_tables
from pistones.analysis.metrics.improvements import CRITERIA, GROUPS, compare_designs, cycle_scores, improvements_dataset, members


GROUP_NAMES = tuple(GROUPS)          # ("severity", "noi", "et")


@dataclass(frozen=True)
class Optimum:
    """The selected design of one mass ratio.

    Attributes
    ----------
    epsilon : float
        Mass ratio (%).
    k_t, c_t : float or None
        The optimum (Nm/rad^3, Nms/rad); None when no design is feasible (NA).
    n_feasible, n_candidates : int
        Designs left after step 1 and after step 2.
    severity, noi, et : float
        Mean improvements (%) of the optimum on the basis used (NaN for NA).
    """

    epsilon: float
    k_t: float | None
    c_t: float | None
    n_feasible: int
    n_candidates: int
    severity: float = math.nan
    noi: float = math.nan
    et: float = math.nan

    @property
    def na(self) -> bool:
        """No design of this mass ratio passed step 1 (the paper's NA)."""
        return self.k_t is None


@dataclass(frozen=True)
class Selection:
    """Optima of every mass ratio on one basis.

    Attributes
    ----------
    basis : str
        ``"last"`` or ``"mean"`` (or any label the caller gave).
    threshold : float
        Step 2's fraction of the best mean severity improvement.
    optima : tuple of Optimum
        One per mass ratio, ascending.
    """

    basis: str
    threshold: float
    optima: tuple[Optimum, ...]

    def by_epsilon(self) -> dict[float, Optimum]:
        """The optima by mass ratio ``{epsilon (%): Optimum}``."""
        return {o.epsilon: o for o in self.optima}


def group_means(values) -> dict[str, np.ndarray]:
    """Mean severity, NoI and ET improvements from the member criteria.

    ``values``: DataArray with dim ``criterion`` holding at least :data:`CRITERIA`.
    Returns arrays over the remaining dims (in their order).
    """
    return {g: values.sel(criterion=list(mem)).mean("criterion", skipna=False).values
            for g, mem in GROUPS.items()}


def feasible_mask(values) -> np.ndarray:
    """Step 1: all eight improvements finite and >= 0 (bool over the remaining dims)."""
    v = values.sel(criterion=list(CRITERIA)).values
    return (np.isfinite(v) & (v >= 0)).all(axis=0)


#: what step 3 may rank the candidates by: the paper's NoI group, or a noise criterion (docs/nvh.md)
RANK_BY = ("noi", "a_liner_rms", "a_liner_peak", "slap_energy")


def select_optima(values, *, threshold: float = 0.5, tie_tol: float = 1e-9, basis: str = "last",
                  allowed=None, rank_by: str = "noi") -> Selection:
    """Apply the selection procedure to every mass ratio.

    Parameters
    ----------
    values : xarray.DataArray, dims (criterion, epsilon, k_t, c_t)
        Improvements (%), ``criterion`` containing the eight of :data:`CRITERIA`.
    threshold : float, default 0.5
        Candidates need a mean severity improvement >= ``threshold`` x the best feasible one.
    tie_tol : float
        Percentage points within which values tie (steps 3-4).
    basis : str
        Label stored in the result.
    allowed : ndarray of bool, dims (epsilon, k_t, c_t), optional
        Designs that may be candidates at all (``--stable-only``, ``--max-swing``:
        :func:`.cost.candidate_mask`); the others count as infeasible in step 1.
    rank_by : str, default "noi"
        Step 3's criterion (:data:`RANK_BY`): the paper's mean NoI improvement, or the
        improvement of a noise criterion at the liner (``a_liner_rms``, ``a_liner_peak``,
        ``slap_energy``; docs/nvh.md), which ``values`` must then hold.

    Returns
    -------
    Selection
    """
    if rank_by not in RANK_BY:
        raise ValueError(f"rank_by = {rank_by!r}: use one of {', '.join(RANK_BY)}")
    if rank_by != "noi" and rank_by not in values["criterion"].values:
        raise ValueError(f"rank_by = {rank_by!r}: the sweep's runs do not record it (rerun the sweep with this version)")
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold = {threshold!r}: must lie in [0, 1]")
    missing = [c for c in CRITERIA if c not in values["criterion"].values]
    if missing:
        raise ValueError(f"improvements lack {missing}")
    values = values.transpose("criterion", "epsilon", "k_t", "c_t")
    kt = values["k_t"].values
    ct = values["c_t"].values
    feas = feasible_mask(values)
    if allowed is not None:
        feas = feas & np.asarray(allowed, dtype=bool)
    groups = group_means(values)
    rank = (groups["noi"] if rank_by == "noi" else values.sel(criterion=rank_by).values)
    optima = []
    for i, eps in enumerate(values["epsilon"].values):
        f = feas[i]
        n_feas = int(f.sum())
        if n_feas == 0:
            optima.append(Optimum(float(eps), None, None, 0, 0))
            continue
        sev, noi, et = (groups[g][i] for g in GROUP_NAMES)
        rk = rank[i]
        best = sev[f].max()
        cand = f & (sev >= threshold * best - tie_tol)
        n_cand = int(cand.sum())
        if rank_by != "noi":
            cand &= np.isfinite(rk)
            if not cand.any():
                optima.append(Optimum(float(eps), None, None, n_feas, 0))
                continue
        cand &= rk >= rk[cand].max() - tie_tol
        cand &= et >= et[cand].max() - tie_tol
        jk, jc = np.nonzero(cand)
        # lowest c_t, then lowest k_t
        order = np.lexsort((kt[jk], ct[jc]))
        a, b = jk[order[0]], jc[order[0]]
        optima.append(Optimum(float(eps), float(kt[a]), float(ct[b]), n_feas, n_cand,
                              float(sev[a, b]), float(noi[a, b]), float(et[a, b])))
    return Selection(basis=basis, threshold=float(threshold), optima=tuple(optima))


def ranked_population(values, epsilon: float) -> dict[str, Any]:
    """The feasible designs of one mass ratio in the order of the paper's Figs 11-13.

    Designs are sorted ascending by ``c_t``, then ``k_t`` (the "step-like" order).

    Returns
    -------
    dict
        ``k_t``, ``c_t`` (arrays, one per feasible design) and ``index`` (1-based rank).
    """
    v = values.sel(epsilon=epsilon).transpose("criterion", "k_t", "c_t")
    f = feasible_mask(v)
    jk, jc = np.nonzero(f)
    kt, ct = v["k_t"].values[jk], v["c_t"].values[jc]
    order = np.lexsort((kt, ct))
    return {"k_t": kt[order], "c_t": ct[order], "index": np.arange(1, len(order) + 1)}


# --------------------------------------------------------------------------- the report

@dataclass(frozen=True)
class StudyReport:
    """Both selections with their statistics (what ``selection.json`` holds).

    Attributes
    ----------
    last, mean : Selection
        On the last-cycle improvements (the paper's procedure) and on the multi-cycle means.
    improvements : xarray.Dataset
        :func:`.improvements.improvements_dataset` of the sweep.
    details : dict
        JSON-ready per-mass-ratio records (see docs/design_study.md).
    """

    last: Selection
    mean: Selection
    improvements: Any = field(repr=False)
    details: dict = field(repr=False)


def _stats_at(imp, eps, kt, ct) -> dict[str, dict[str, Any]]:
    out = {}
    point = imp.sel(epsilon=eps, k_t=kt, c_t=ct)
    for c in point["criterion"].values:
        p = point.sel(criterion=c)
        out[str(c)] = {"last": _num(p["improvement_last"]), "mean": _num(p["improvement_mean"]),
                       "ci_low": _num(p["improvement_low"]), "ci_high": _num(p["improvement_high"]),
                       "significance": int(p["significance"])}
    return out


def _plain(x):
    """NetCDF attributes come back as numpy scalars; JSON wants Python ones."""
    return x.item() if isinstance(x, np.generic) else x


def _num(x) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def _scores(ds, n_eval: int, eps, kt, ct) -> dict[str, np.ndarray]:
    sub = ds.isel(cycle=slice(ds.sizes["cycle"] - n_eval, None))
    out = {}
    for g in GROUP_NAMES:
        mem = members(g)
        base = np.stack([sub[f"baseline_{m}"].values for m in mem], axis=-1)
        des = np.stack([sub[m].sel(epsilon=eps, k_t=kt, c_t=ct).values for m in mem], axis=-1)
        out[g] = cycle_scores(base, des)
    return out


def neighbour_comparison(ds, imp, eps: float, kt: float, ct: float, *, alpha: float) -> dict[str, Any]:
    """Is the design ``(eps, kt, ct)`` distinguishable from its 8 grid neighbours?

    For each neighbour (adjacent ``k_t`` and/or ``c_t`` index, same mass ratio), Welch's
    t-test of the per-cycle severity, NoI and ET group scores. A neighbour is
    distinguishable when at least one group differs with ``p < alpha``.
    """
    n_eval = int(imp.attrs["eval_cycles"])
    kts, cts = list(ds["k_t"].values), list(ds["c_t"].values)
    i, j = kts.index(kt), cts.index(ct)
    mine = _scores(ds, n_eval, eps, kt, ct)
    feas = imp["feasible_mean"].sel(epsilon=eps)
    rows = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            a, b = i + di, j + dj
            if (di, dj) == (0, 0) or not (0 <= a < len(kts) and 0 <= b < len(cts)):
                continue
            other = _scores(ds, n_eval, eps, kts[a], cts[b])
            tests = {}
            for g in GROUP_NAMES:
                diff, p = compare_designs(mine[g], other[g])
                tests[g] = {"diff": _num(diff), "p": _num(p)}
            dist = any(t["p"] is not None and t["p"] < alpha for t in tests.values())
            rows.append({"k_t": float(kts[a]), "c_t": float(cts[b]),
                         "feasible_mean": bool(feas.sel(k_t=kts[a], c_t=cts[b])), "tests": tests,
                         "distinguishable": dist})
    n_ind = sum(not r["distinguishable"] for r in rows)
    return {"n_neighbours": len(rows), "n_indistinguishable": n_ind, "distinguishable": n_ind == 0,
            "neighbours": rows}


def study_report(ds, *, threshold: float = 0.5, confidence: float = 0.95, eval_cycles: int | None = None,
                 tie_tol: float = 1e-9, allowed=None, rank_by: str = "noi") -> StudyReport:
    """Select on both bases and collect the statistics of each optimum.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep dataset (:func:`pistones.analysis.study.sweep.gather`).
    threshold, tie_tol : see :func:`select_optima`
    confidence : float
        Level of the intervals; neighbour tests use ``alpha = 1 - confidence``.
    eval_cycles : int, optional
        Cycles used for the statistics (default: all stored).
    allowed : ndarray of bool, optional
        Candidate restriction (see :func:`select_optima`).
    rank_by : str, default "noi"
        Step 3's criterion (see :func:`select_optima`).
    """
    imp = improvements_dataset(ds, confidence=confidence, eval_cycles=eval_cycles)
    sel_last = select_optima(imp["improvement_last"], threshold=threshold, tie_tol=tie_tol, basis="last",
                             allowed=allowed, rank_by=rank_by)
    sel_mean = select_optima(imp["improvement_mean"], threshold=threshold, tie_tol=tie_tol, basis="mean",
                             allowed=allowed, rank_by=rank_by)
    alpha = 1.0 - confidence
    records = []
    for o_last, o_mean in zip(sel_last.optima, sel_mean.optima):
        eps = o_last.epsilon
        rec: dict[str, Any] = {"epsilon": eps, "n_designs": int(ds.sizes["k_t"] * ds.sizes["c_t"]),
                               "n_failed": int((ds["status"].sel(epsilon=eps).values != 1).sum()),
                               "n_feasible": {"last": o_last.n_feasible, "mean": o_mean.n_feasible}}
        for name, o in (("optimum", o_last), ("optimum_multicycle", o_mean)):
            if o.na:
                rec[name] = {"na": True, "k_t": None, "c_t": None, "n_candidates": 0}
                continue
            rec[name] = {"na": False, "k_t": o.k_t, "c_t": o.c_t, "n_candidates": o.n_candidates,
                         "basis": "last" if name == "optimum" else "mean",
                         "improvements": _stats_at(imp, eps, o.k_t, o.c_t),
                         "neighbours": neighbour_comparison(ds, imp, eps, o.k_t, o.c_t, alpha=alpha)}
        rec["optimum_changes"] = (o_last.k_t, o_last.c_t) != (o_mean.k_t, o_mean.c_t)
        row = paper_tables.TABLE1.get(eps, "absent")
        rec["paper"] = None if row == "absent" else {
            "na": row is None, "k_t": None if row is None else row[0], "c_t": None if row is None else row[1],
            "table2": dict(zip(GROUP_NAMES, paper_tables.TABLE2[eps])) if eps in paper_tables.TABLE2 else None,
            "n_feasible": paper_tables.FEASIBLE.get(eps)}
        records.append(rec)
    details = {
        "schema": "pistones.selection/1",
        "rank_by": rank_by,
        "threshold": float(threshold), "confidence": float(confidence), "tie_tol": float(tie_tol),
        "eval_cycles": int(imp.attrs["eval_cycles"]), "cycles_used": imp.attrs["cycles_used"],
        "backend": _plain(ds.attrs.get("backend")), "rpm": _plain(ds.attrs.get("rpm")),
        "cycles": _plain(ds.attrs.get("cycles")), "code_version": _plain(ds.attrs.get("code_version")),
        "baseline": _baseline_stats(ds, int(imp.attrs["eval_cycles"]), confidence),
        "mass_ratios": records,
    }
    return StudyReport(last=sel_last, mean=sel_mean, improvements=imp, details=details)


OPTIMUM_FIELDS = ("optimum", "optimum_multicycle")


def optimum_designs(report: StudyReport) -> list[tuple[float, float, float]]:
    """Every selected design (both bases, NA skipped, each once, in mass-ratio order)."""
    out: list[tuple[float, float, float]] = []
    for rec in report.details["mass_ratios"]:
        for name in OPTIMUM_FIELDS:
            o = rec[name]
            d = (float(rec["epsilon"]), o["k_t"], o["c_t"])
            if not o["na"] and d not in out:
                out.append(d)
    return out


def add_costs(report: StudyReport, ds, params, *, confidence: float = 0.95, eval_cycles: int | None = None,
              holdout=None, restrictions: dict | None = None) -> None:
    """Add to each optimum of ``report.details`` what it costs and its hold-out check (in place).

    Each optimum record gains ``cost`` (:func:`.cost.optimum_costs`: ``gamma_amplitude``,
    ``max_multiplier``, ``stable``, ``power_loss_change``, ``max_penetration``) and ``holdout``
    (:func:`.holdout.design_record`, or None when the check is off); the document gains
    ``holdout`` (settings and the baseline rerun) and ``restrictions``.

    Parameters
    ----------
    holdout : HoldoutResult, optional
        :func:`.holdout.run_holdout` of :func:`optimum_designs`.
    restrictions : dict, optional
        The ``info`` of :func:`.cost.candidate_mask`.
    """
    from pistones.analysis.study.cost import optimum_costs

    for rec in report.details["mass_ratios"]:
        for name in OPTIMUM_FIELDS:
            o = rec[name]
            if o["na"]:
                continue
            d = (float(rec["epsilon"]), o["k_t"], o["c_t"])
            ho = None if holdout is None else holdout.designs.get(d)
            o["holdout"] = ho
            o["cost"] = optimum_costs(ds, params, *d, eval_cycles=eval_cycles, confidence=confidence, holdout=ho)
    report.details["holdout"] = None if holdout is None else {
        "n": holdout.n, "cycles": holdout.cycles, "baseline": holdout.baseline,
        "n_computed": holdout.n_computed, "n_cached": holdout.n_cached,
        "definition": "each optimum and the baseline rerun for n fresh cycles after the evaluated ones; an "
                      "improvement is confirmed when its interval there lies above zero"}
    report.details["restrictions"] = restrictions or {"stable_only": False, "max_swing_deg": None, "n_allowed": None}


def _baseline_stats(ds, n_eval: int, confidence: float) -> dict[str, Any]:
    from pistones.analysis.metrics.objectives import cycle_statistics

    sub = ds.isel(cycle=slice(ds.sizes["cycle"] - n_eval, None))
    out = {}
    for v in ds.data_vars:
        if str(v).startswith("baseline_"):
            vals = sub[v].values
            st = cycle_statistics(vals, confidence)
            m = st["mean"]
            out[str(v)[len("baseline_"):]] = {
                "last": _num(vals[-1]), "mean": _num(m), "std": _num(st["std"]),
                "cv_percent": _num(100 * st["std"] / abs(m)) if m and math.isfinite(m) and math.isfinite(st["std"]) else None,
                "ci_low": _num(st["ci_low"]), "ci_high": _num(st["ci_high"])}
    return out


# --------------------------------------------------------------------------- tables

def _fmt(x, nd=2) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def _design(o: dict | None) -> str:
    if o is None:
        return "-"
    if o.get("na"):
        return "NA"
    return f"{o['k_t']:g} / {o['c_t']:g}"


def table_rows(report: StudyReport) -> tuple[list[dict], list[dict]]:
    """Rows of Table 1 and Table 2 (ours beside the paper's), as plain dicts."""
    t1, t2 = [], []
    for rec in report.details["mass_ratios"]:
        eps = rec["epsilon"]
        paper = rec["paper"] or {}
        o, om = rec["optimum"], rec["optimum_multicycle"]
        c1, cm = o.get("cost") or {}, om.get("cost") or {}
        t1.append({"epsilon": eps, "k_t": o["k_t"], "c_t": o["c_t"],
                   "gamma_amplitude": (c1.get("gamma_amplitude") or {}).get("max"),
                   "max_multiplier": c1.get("max_multiplier"), "stable": c1.get("stable"),
                   "gamma_amplitude_multicycle": (cm.get("gamma_amplitude") or {}).get("max"),
                   "max_multiplier_multicycle": cm.get("max_multiplier"), "stable_multicycle": cm.get("stable"),
                   "k_t_multicycle": om["k_t"], "c_t_multicycle": om["c_t"],
                   "optimum_changes": rec["optimum_changes"],
                   "n_feasible": rec["n_feasible"]["last"], "n_feasible_multicycle": rec["n_feasible"]["mean"],
                   "paper_k_t": paper.get("k_t"), "paper_c_t": paper.get("c_t"), "paper_na": paper.get("na"),
                   "paper_n_feasible": paper.get("n_feasible")})
        row = {"epsilon": eps}
        for g in GROUP_NAMES:
            imp = o.get("improvements", {}).get(g, {}) if not o["na"] else {}
            row[f"{g}_last"] = imp.get("last")
            row[f"{g}_mean"] = imp.get("mean")
            row[f"{g}_ci_low"] = imp.get("ci_low")
            row[f"{g}_ci_high"] = imp.get("ci_high")
            row[f"{g}_significance"] = imp.get("significance")
            tab2 = paper.get("table2") or {}
            row[f"paper_{g}"] = tab2.get(g)
        plc = (o.get("cost") or {}).get("power_loss_change") or {}
        row["power_loss_change"] = plc.get("mean")
        row["power_loss_change_ci_low"] = plc.get("ci_low")
        row["power_loss_change_ci_high"] = plc.get("ci_high")
        ho = o.get("holdout") or {}
        for g in GROUP_NAMES:
            hi = (ho.get("improvements") or {}).get(g) or {}
            row[f"holdout_{g}_mean"] = hi.get("mean")
            row[f"holdout_{g}_ci_low"] = hi.get("ci_low")
            row[f"holdout_{g}_ci_high"] = hi.get("ci_high")
            row[f"holdout_{g}_confirmed"] = hi.get("confirmed") if ho else None
        t2.append(row)
    return t1, t2


def format_tables(report: StudyReport) -> str:
    """Tables 1 and 2 and the feasible counts as Markdown (what ``pistones select`` prints)."""
    t1, t2 = table_rows(report)
    d = report.details
    lines = [f"Table 1 - optimum per mass ratio, k_t (Nm/rad^3) / c_t (Nms/rad); threshold {d['threshold']:g}, "
             f"statistics over cycles {d['cycles_used']} ({d['eval_cycles']} cycles, {100 * d['confidence']:g} % intervals)",
             "",
             "| eps (%) | ours: last cycle | ours: multi-cycle mean | changes | feasible (last / mean) | paper | paper feasible |",
             "|---|---|---|---|---|---|---|"]
    for r, rec in zip(t1, d["mass_ratios"]):
        paper = rec["paper"]
        lines.append(f"| {r['epsilon']:g} | {_design(rec['optimum'])} | {_design(rec['optimum_multicycle'])} | "
                     f"{'yes' if r['optimum_changes'] else 'no'} | {r['n_feasible']} / {r['n_feasible_multicycle']} "
                     f"of {rec['n_designs']} | {_design(paper)} | {r['paper_n_feasible'] if r['paper_n_feasible'] is not None else '-'} |")
    lines += ["", "Table 2 - mean improvement (%) of each optimum (last-cycle optimum): last cycle; multi-cycle mean "
              "[interval] (* significant); paper", "",
              "| eps (%) | severity | NoI | ET | paper severity / NoI / ET |", "|---|---|---|---|---|"]
    for r in t2:
        cells = []
        for g in GROUP_NAMES:
            if r[f"{g}_last"] is None and r[f"{g}_mean"] is None:
                cells.append("NA")
                continue
            star = "*" if r[f"{g}_significance"] == 1 else ("(-)" if r[f"{g}_significance"] == -1 else "")
            cells.append(f"{_fmt(r[f'{g}_last'])}; {_fmt(r[f'{g}_mean'])} [{_fmt(r[f'{g}_ci_low'])}, "
                         f"{_fmt(r[f'{g}_ci_high'])}]{star}")
        paper = " / ".join(_fmt(r[f"paper_{g}"]) for g in GROUP_NAMES) if r["paper_severity"] is not None else "-"
        lines.append(f"| {r['epsilon']:g} | " + " | ".join(cells) + f" | {paper} |")
    lines += ["", "Optimum vs its grid neighbours (Welch t-test on per-cycle severity/NoI/ET scores, "
              f"alpha {1 - d['confidence']:.2g}):", ""]
    for rec in d["mass_ratios"]:
        parts = []
        for name, label in (("optimum", "last-cycle optimum"), ("optimum_multicycle", "multi-cycle optimum")):
            o = rec[name]
            if o["na"]:
                parts.append(f"{label} NA")
            else:
                nb = o["neighbours"]
                parts.append(f"{label} {_design(o)}: {nb['n_indistinguishable']} of {nb['n_neighbours']} "
                             f"neighbours indistinguishable")
        lines.append(f"- eps {rec['epsilon']:g} %: " + "; ".join(parts))
    lines += cost_table(report)
    if d.get("spring_check"):
        from pistones.analysis.study.spring_check import spring_text

        verdict, why = spring_text(d["spring_check"])
        lines += ["", f"Does the cubic spring do the work (each optimum rerun with k_t = 0)? {verdict}: {why}"]
    b = d["baseline"]
    cv = {k: b[k]["cv_percent"] for k in ("noi_top", "noi_bottom", "et_acc_max", "eb_acc_min") if k in b}
    lines += ["", "Baseline cycle-to-cycle spread (std/mean, %): " +
              ", ".join(f"{k} {_fmt(v, 1)}" for k, v in cv.items())]
    return "\n".join(lines) + "\n"


def _interval_text(st: dict | None, nd: int = 1) -> str:
    if not st or st.get("mean") is None:
        return "-"
    return f"{st['mean']:+.{nd}f} [{_fmt(st.get('ci_low'), nd)}, {_fmt(st.get('ci_high'), nd)}]"


def cost_table(report: StudyReport) -> list[str]:
    """Markdown lines of Table 3: swing, stability, friction cost and hold-out check of each optimum."""
    import math as _m

    d = report.details
    if not any("cost" in rec[n] for rec in d["mass_ratios"] for n in OPTIMUM_FIELDS):
        return []
    ho = d.get("holdout")
    r = d.get("restrictions") or {}
    restr = ", ".join(x for x in ("stable designs only (max_multiplier <= 1)" if r.get("stable_only") else "",
                                  f"max swing {r['max_swing_deg']:g} deg" if r.get("max_swing_deg") is not None else "")
                      if x) or "none"
    head = (f"hold-out: cycles {ho['cycles'][0]}-{ho['cycles'][-1]} ({ho['n']} fresh cycles; confirmed = interval "
            "above zero)") if ho else "hold-out check off (--holdout 0)"
    lines = ["", f"Table 3 - what each optimum costs, and the hold-out check (winner's curse); {head}; "
             f"candidate restrictions: {restr}", "",
             "| eps (%) | basis | k_t / c_t | swing max (deg) | max_multiplier | power-loss change % [interval] | "
             "hold-out severity | hold-out NoI | hold-out ET | hold-out verdict |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    from pistones.analysis.study.holdout import verdict

    for rec in d["mass_ratios"]:
        for name, basis in zip(OPTIMUM_FIELDS, ("last", "mean")):
            o = rec[name]
            if o["na"]:
                lines.append(f"| {rec['epsilon']:g} | {basis} | NA | | | | | | | |")
                continue
            c = o.get("cost") or {}
            sw = c.get("gamma_amplitude")
            swing = "-" if not sw else f"{_m.degrees(sw['max']):.1f}" + (" (hold-out)" if sw.get("source") == "holdout" else "")
            mm = c.get("max_multiplier")
            mm_t = "-" if mm is None else f"{mm:.3f}" + ("" if c.get("stable") else " unstable")
            h = o.get("holdout")
            cells = [_interval_text(((h or {}).get("improvements") or {}).get(g)) if h else "-" for g in GROUP_NAMES]
            lines.append(f"| {rec['epsilon']:g} | {basis} | {_design(o)} | {swing} | {mm_t} | "
                         f"{_interval_text(c.get('power_loss_change'))} | " + " | ".join(cells) +
                         f" | {verdict(h) if ho else '-'} |")
    return lines + nvh_hardware_table(report)


def nvh_hardware_table(report: StudyReport) -> list[str]:
    """Markdown lines of Table 4: each optimum's noise at the liner and hardware cost (docs/nvh.md)."""
    d = report.details
    rows = [(rec, name, basis) for rec in d["mass_ratios"] for name, basis in zip(OPTIMUM_FIELDS, ("last", "mean"))
            if not rec[name]["na"] and ((rec[name].get("cost") or {}).get("nvh") or (rec[name].get("cost") or {}).get("hardware"))]
    if not rows:
        return []
    lines = ["", "Table 4 - noise at the liner (improvement %, positive = quieter; level change dB) and hardware cost "
             "(pivot load, the bob's swing envelope against the bore radius, change of the peak rod load)", "",
             "| eps (%) | basis | k_t / c_t | a_liner RMS % [interval] | level change dB (dB(A)) | slap energy % | "
             "pivot force peak / mean (N) | swing envelope / bore radius (mm) | peak rod force change N (%) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for rec, name, basis in rows:
        o = rec[name]
        n = o["cost"].get("nvh") or {}
        hw = o["cost"].get("hardware") or {}
        lv, la = n.get("a_liner_level") or {}, n.get("a_liner_level_a") or {}
        level = (f"{lv['change_db']:+.1f} ({la['change_db']:+.1f})" if lv and la else "-")
        piv = ("-" if hw.get("pivot_force_peak") is None else f"{hw['pivot_force_peak']:.0f} / {hw['pivot_force_mean']:.0f}")
        env = ("-" if hw.get("swing_envelope") is None else
               f"{1e3 * hw['swing_envelope']:.2f} / {1e3 * hw['bore_radius']:.0f}" + ("" if hw.get("fits_bore") else " HITS"))
        rod = ("-" if hw.get("rod_force_peak_change") is None else
               f"{hw['rod_force_peak_change']:+.0f} ({_fmt(hw.get('rod_force_peak_change_percent'), 2)})")
        lines.append(f"| {rec['epsilon']:g} | {basis} | {_design(o)} | {_interval_text(n.get('a_liner_rms'))} | {level} | "
                     f"{_interval_text(n.get('slap_energy'))} | {piv} | {env} | {rod} |")
    return lines


def tables_csv(report: StudyReport) -> tuple[str, str]:
    """Table 1 and Table 2 as CSV text."""
    out = []
    for rows in table_rows(report):
        keys = list(rows[0]) if rows else []
        text = [",".join(keys)]
        for r in rows:
            text.append(",".join("" if r[k] is None else (str(r[k]).lower() if isinstance(r[k], bool) else f"{r[k]!r}"
                                                        if isinstance(r[k], float) else str(r[k])) for k in keys))
        out.append("\n".join(text) + "\n")
    return out[0], out[1]
