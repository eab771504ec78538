"""Figures of the design study (paper Figs 5-14). Plotting only: every function takes results.

- :func:`plot_improvement_contours`: improvement of each criterion over (c_t, k_t) for one
  mass ratio, deteriorating regions hatched, the designs feasible on all eight criteria
  marked (Figs 5-10).
- :func:`plot_ranked_population`: the feasible designs in the paper's ascending
  (c_t, k_t) order, last-cycle values with the multi-cycle means and intervals (Figs 11-13).
- :func:`plot_optimum_comparison`: each mass ratio's optimum, criterion by criterion (Fig 14).
- :func:`study_figures`: all of them for a :class:`~pistones.analysis.study.selection.StudyReport`.
"""
from __future__ import annotations

import numpy as np

from pistones.analysis.metrics.improvements import CRITERIA, ET, LABELS, NOI, SEVERITY
from pistones.analysis.study.selection import feasible_mask, ranked_population

#: (figure name, criteria, mass ratio) of the paper's contour figures
CONTOUR_FIGURES = (("fig05_severity_eps7.5", SEVERITY, 7.5), ("fig06_severity_eps12.5", SEVERITY, 12.5),
                   ("fig07_severity_eps20", SEVERITY, 20.0), ("fig08_noi_eps7.5", NOI, 7.5),
                   ("fig09_noi_eps12.5", NOI, 12.5), ("fig10_et_eps12.5", ET, 12.5))
RANKED_FIGURES = (("fig11_ranked_severity", SEVERITY), ("fig12_ranked_noi", NOI), ("fig13_ranked_et", ET))


#: what each criterion is, in words (the panel titles add the symbol)
CRITERION_WORDS = {"et_acc_max": "severity, top TS", "et_acc_min": "severity, top ATS",
                   "eb_acc_max": "severity, bottom TS", "eb_acc_min": "severity, bottom ATS",
                   "noi_top": "impacts, top", "noi_bottom": "impacts, bottom",
                   "et_ts": "energy to liner, TS", "et_ats": "energy to liner, ATS"}


def _nice_limit(v: float) -> float:
    """The colour range: ``v`` rounded up to 1, 2, 2.5 or 5 times a power of ten (readable colour-bar ticks)."""
    if not np.isfinite(v) or v <= 0:
        return 1.0
    mag = 10.0 ** np.floor(np.log10(v))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if v <= m * mag * (1 + 1e-12):
            return float(m * mag)
    return float(10 * mag)


def _new_fig(n_panels: int, *, width=4.2, height=3.4, ncols=None):
    import matplotlib.pyplot as plt

    ncols = ncols or min(n_panels, 2)
    nrows = int(np.ceil(n_panels / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False,
                             constrained_layout=True)
    for ax in axes.flat[n_panels:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n_panels])


def plot_improvement_contours(imp, epsilon: float, criteria=SEVERITY, *, basis: str = "last", optimum=None,
                              fig=None, title: str | None = None, boundary=None):
    """Contour maps of improvements over (c_t, k_t) for one mass ratio.

    Parameters
    ----------
    imp : xarray.Dataset
        :func:`~pistones.analysis.metrics.improvements.improvements_dataset` output.
    epsilon : float
        Mass ratio (%), a value of ``imp.epsilon``.
    criteria : sequence of str
        One panel each.
    basis : {"last", "mean"}
        Last-cycle improvements (the paper) or multi-cycle means; with ``"mean"`` the
        designs whose interval includes zero are dotted.
    optimum : (k_t, c_t), optional
        Marked with a star.
    boundary : callable, optional
        ``boundary(ax, epsilon)`` draws on every panel before the legend, e.g. the
        parametric-stability boundary (:func:`pistones.analysis.plots.stability.draw_stability_boundary`
        with ``c_t_axis="x"``).

    Returns
    -------
    matplotlib.figure.Figure
        Hatched: this criterion deteriorates (< 0). Circles: feasible on all eight criteria.
        Crosses: failed runs (no value).
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.ticker import MaxNLocator

    sub = imp.sel(epsilon=epsilon)
    vals = sub[f"improvement_{basis}"].transpose("criterion", "k_t", "c_t")
    kt, ct = sub["k_t"].values, sub["c_t"].values
    feas = feasible_mask(vals)
    if fig is None:
        fig, axes = _new_fig(len(criteria))
    else:
        axes = fig.axes
    C, K = np.meshgrid(ct, kt)
    for ax, crit in zip(axes, criteria):
        z = vals.sel(criterion=crit).values
        finite = np.isfinite(z)
        lim = _nice_limit(float(np.nanmax(np.abs(z))) if finite.any() else 1.0)
        norm = TwoSlopeNorm(vmin=-lim, vcenter=0.0, vmax=lim)
        if len(kt) >= 2 and len(ct) >= 2 and finite.sum() >= 4:
            zf = np.where(finite, z, np.nan)
            cs = ax.contourf(C, K, np.ma.masked_invalid(zf), levels=np.linspace(-lim, lim, 21), cmap="RdBu", norm=norm)
            ax.contourf(C, K, np.ma.masked_invalid(zf), levels=[-np.inf, 0.0], colors="none", hatches=["///"])
            ax.contour(C, K, np.ma.masked_invalid(zf), levels=[0.0], colors="k", linewidths=0.8)
        else:
            cs = ax.pcolormesh(ct, kt, np.ma.masked_invalid(z), cmap="RdBu", norm=norm, shading="nearest")
            neg = finite & (z < 0)
            ax.scatter(C[neg], K[neg], marker="_", color="k", s=30)
        fig.colorbar(cs, ax=ax, label="improvement (%)", ticks=MaxNLocator(6, symmetric=True))
        # every grid point, so the map is read as what it is: an interpolation between these runs
        ax.scatter(C.ravel(), K.ravel(), s=16, marker="+", color="k", linewidths=0.9, zorder=2, clip_on=False,
                   label=f"grid point ({C.size} runs)")
        ax.scatter(C[feas], K[feas], s=14, facecolors="white", edgecolors="k", linewidths=0.6, zorder=3,
                   label="feasible (all 8 >= 0)")
        ax.scatter(C[~finite], K[~finite], marker="x", color="m", s=18, zorder=3, label="failed run")
        if basis == "mean":
            ns = sub["significance"].sel(criterion=crit).transpose("k_t", "c_t").values == 0
            ax.scatter(C[ns & finite], K[ns & finite], marker=".", color="0.3", s=4, zorder=3,
                       label="not significant")
        if optimum is not None and optimum[0] is not None:
            ax.scatter([optimum[1]], [optimum[0]], marker="*", s=160, color="gold", edgecolors="k", zorder=4,
                       label="optimum")
        ax.set_xlabel(r"$c_t$ (Nms/rad)")
        ax.set_ylabel(r"$k_t$ (Nm/rad$^3$)")
        ax.set_title(f"{CRITERION_WORDS.get(crit, crit)}: {LABELS.get(crit, crit)}", fontsize=9)
        if boundary is not None:
            boundary(ax, epsilon)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=5, fontsize=7, frameon=False)
    what = "last cycle" if basis == "last" else f"mean of {imp.attrs.get('eval_cycles', '?')} cycles"
    fig.suptitle(title or rf"Improvement vs 2-DOF, $\varepsilon$ = {epsilon:g} % ({what}; blue: better, hatched red: worse)",
                 fontsize=11)
    return fig


def plot_ranked_population(imp, epsilons=(7.5, 12.5), criteria=SEVERITY, *, fig=None, title: str | None = None):
    """The feasible designs of each mass ratio in ascending (c_t, k_t) order (Figs 11-13).

    Lines with markers: last-cycle improvements (the paper's values); error bars: the
    multi-cycle mean and its interval for the same designs. The top axis labels where
    the damping steps up.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.ticker import MaxNLocator

    if fig is None:
        fig, axes = _new_fig(len(epsilons), width=max(5.0, 8.0 / len(epsilons)), height=3.8, ncols=len(epsilons))
    else:
        axes = fig.axes
    for panel, (ax, eps) in enumerate(zip(axes, epsilons)):
        sel_vals = imp["improvement_last"]
        pop = ranked_population(sel_vals, eps)
        n = len(pop["index"])
        ax.set_title(f"({chr(97 + panel)}) " + rf"$\varepsilon$ = {eps:g} %, {n} feasible")
        ax.axhline(0.0, color="0.5", lw=0.6)
        if n == 0:
            ax.text(0.5, 0.5, "no feasible design (NA)", transform=ax.transAxes, ha="center")
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        pts = imp.sel(epsilon=eps)
        for j, crit in enumerate(criteria):
            pick = dict(criterion=crit)
            last = np.array([float(pts["improvement_last"].sel(**pick, k_t=k, c_t=c)) for k, c in zip(pop["k_t"], pop["c_t"])])
            mean = np.array([float(pts["improvement_mean"].sel(**pick, k_t=k, c_t=c)) for k, c in zip(pop["k_t"], pop["c_t"])])
            lo = np.array([float(pts["improvement_low"].sel(**pick, k_t=k, c_t=c)) for k, c in zip(pop["k_t"], pop["c_t"])])
            hi = np.array([float(pts["improvement_high"].sel(**pick, k_t=k, c_t=c)) for k, c in zip(pop["k_t"], pop["c_t"])])
            line, = ax.plot(pop["index"], last, marker="o", ms=3, lw=1.0, label=f"{LABELS.get(crit, crit)} last cycle")
            off = (j - (len(criteria) - 1) / 2) * 0.12
            ax.errorbar(pop["index"] + off, mean, yerr=[mean - lo, hi - mean], fmt="none", ecolor=line.get_color(),
                        alpha=0.5, lw=0.8, capsize=1.5)
        steps = np.flatnonzero(np.diff(pop["c_t"]) != 0) + 1
        for s in steps:
            ax.axvline(pop["index"][s] - 0.5, color="0.7", ls=":", lw=0.8)
        firsts = np.concatenate([[0], steps])
        top = ax.secondary_xaxis("top")
        top.set_xticks(pop["index"][firsts], [f"{c:g}" for c in pop["c_t"][firsts]], fontsize=7,
                       rotation=45 if len(firsts) > 6 else 0)
        top.set_xlabel(r"$c_t$ (Nms/rad) from this rank on", fontsize=8)
        # integer ranks only, few enough to read (a rank is a design, never a fraction)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=10, integer=True))
        ax.set_xlim(pop["index"][0] - 0.6, pop["index"][-1] + 0.6)
        ax.set_xlabel("design rank (ascending c_t, then k_t)")
        ax.set_ylabel("improvement (%)")
    handles = [h for ax in axes for h in [ax.get_legend_handles_labels()] if h[0]]
    if handles:
        fig.legend(*handles[0], loc="outside lower center", ncol=len(criteria), fontsize=7, frameon=False)
    fig.suptitle(title or f"Feasible designs: lines last cycle, bars mean of {imp.attrs.get('eval_cycles', '?')} "
                          f"cycles with {100 * imp.attrs.get('confidence', 0.95):g} % interval", fontsize=10)
    return fig


def plot_optimum_comparison(report, *, criteria=CRITERIA, fig=None):
    """Each mass ratio's optimum (last-cycle selection), criterion by criterion (Fig 14).

    Bars: last-cycle improvements (the paper's Fig 14); black marks with error bars: the
    multi-cycle means with their intervals for the same design.
    """
    import matplotlib.pyplot as plt

    recs = [r for r in report.details["mass_ratios"] if not r["optimum"]["na"]]
    if fig is None:
        fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    else:
        ax = fig.axes[0]
    x = np.arange(len(criteria))
    width = 0.8 / max(len(recs), 1)
    for i, rec in enumerate(recs):
        o = rec["optimum"]
        imp = o["improvements"]
        last = [imp[c]["last"] if imp[c]["last"] is not None else np.nan for c in criteria]
        mean = np.array([imp[c]["mean"] if imp[c]["mean"] is not None else np.nan for c in criteria])
        lo = np.array([imp[c]["ci_low"] if imp[c]["ci_low"] is not None else np.nan for c in criteria])
        hi = np.array([imp[c]["ci_high"] if imp[c]["ci_high"] is not None else np.nan for c in criteria])
        pos = x - 0.4 + width * (i + 0.5)
        ax.bar(pos, last, width, label=rf"$\varepsilon$ {rec['epsilon']:g} % ($k_t$ {o['k_t']:g}, $c_t$ {o['c_t']:g})")
        ax.errorbar(pos, mean, yerr=[mean - lo, hi - mean], fmt="_", color="k", ms=5, lw=0.8, capsize=1.5)
    na = [r["epsilon"] for r in report.details["mass_ratios"] if r["optimum"]["na"]]
    ax.axhline(0.0, color="0.4", lw=0.6)
    ax.set_xticks(x, [LABELS.get(c, c) for c in criteria])
    ax.set_ylabel("improvement vs 2-DOF (%)")
    ax.set_xlim(-0.6, len(criteria) - 0.4)
    if recs:
        ax.legend(fontsize=7, ncol=3)
    else:
        ax.text(0.5, 0.5, "no feasible optimum at any mass ratio of this grid (all NA)", transform=ax.transAxes,
                ha="center", va="center")
        ax.set_yticks([])
    note = f"; NA: {', '.join(f'{e:g} %' for e in na)}" if na else ""
    ax.set_title(f"Optimal designs: bars last cycle, marks mean of {report.details['eval_cycles']} cycles with "
                 f"{100 * report.details['confidence']:g} % interval{note}")
    return fig


def study_figures(report, *, basis: str = "last") -> dict:
    """Every figure (Figs 5-14) that the sweep's grid supports: ``{name: Figure}``.

    A contour or ranked figure whose mass ratio is not in the sweep is skipped.
    """
    imp = report.improvements
    eps_have = set(float(e) for e in imp["epsilon"].values)
    sel = (report.last if basis == "last" else report.mean).by_epsilon()
    figs = {}
    for name, crits, eps in CONTOUR_FIGURES:
        if eps in eps_have:
            o = sel[eps]
            figs[name] = plot_improvement_contours(imp, eps, crits, basis=basis,
                                                   optimum=None if o.na else (o.k_t, o.c_t))
    ranked_eps = tuple(e for e in (7.5, 12.5) if e in eps_have) or tuple(sorted(eps_have))[:2]
    for name, crits in RANKED_FIGURES:
        figs[name] = plot_ranked_population(imp, ranked_eps, crits)
    figs["fig14_optima"] = plot_optimum_comparison(report)
    return figs
