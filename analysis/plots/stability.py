"""Figures of the stability study. Plotting only: functions take the tables, return figures.

- :func:`stability_figure`: ``max |mu|`` over (epsilon, c_t), one panel per engine speed,
  the unstable region shaded, the critical-damping boundary drawn, the paper's Table 1
  optima and (when given) our selected optima marked (``stability.png``).
- :func:`draw_stability_boundary`: the boundary ``c_t,crit(epsilon)`` on an existing
  epsilon x c_t axes, or, for one mass ratio, a line at ``c_t,crit`` on a k_t x c_t map
  (the sweep's contour maps, Figs 5-10).
- :func:`unstable_predicate`: a ``(epsilon, c_t) -> bool`` test built from a critical-damping
  table, for marking designs on plots whose axes are not design variables (Pareto fronts).

Tables are the dicts of 1-D arrays of :mod:`pistones.analysis.stability.study`
(``stability``: epsilon, c_t, rpm, max_multiplier, stable; ``critical``: epsilon, rpm,
c_t_critical).
"""
from __future__ import annotations

import numpy as np

CT_LABEL = r"$c_t$ (N m s/rad)"
EPS_LABEL = r"mass ratio $\varepsilon$ (%)"
_OURS_MARKERS = {"last": ("^", "tab:orange"), "mean": ("D", "tab:purple")}


def _sorted_unique(a) -> np.ndarray:
    return np.unique(np.asarray(a, dtype=float))


def _critical_curve(critical, rpm):
    sel = np.asarray(critical["rpm"], dtype=float) == float(rpm)
    e = np.asarray(critical["epsilon"], dtype=float)[sel]
    c = np.asarray(critical["c_t_critical"], dtype=float)[sel]
    o = np.argsort(e)
    return e[o], c[o]


def critical_at(critical, rpm: float, epsilon: float) -> float:
    """``c_t,crit`` at one mass ratio: the table value, or linear interpolation in epsilon
    (the critical damping is proportional to epsilon, so this is exact up to the root
    tolerance); NaN outside the table's epsilon range or when the speed is absent."""
    e, c = _critical_curve(critical, rpm)
    if len(e) == 0 or not e[0] <= epsilon <= e[-1]:
        return float("nan")
    return float(np.interp(epsilon, e, c))


def draw_stability_boundary(ax, critical, rpm: float, *, epsilon: float | None = None, c_t_axis: str = "y",
                            color: str = "k", label: str | None = "stability boundary", shade: bool = True):
    """Draw the parametric-stability boundary on an existing axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    critical : dict of str to array_like
        Critical-damping table (``epsilon``, ``rpm``, ``c_t_critical``).
    rpm : float
        Engine speed (rpm), a value of ``critical["rpm"]``.
    epsilon : float, optional
        None: draw ``c_t,crit(epsilon)`` as a curve on an epsilon x c_t axes (epsilon on x,
        c_t on y). A mass ratio (%): draw a straight line at ``c_t,crit(epsilon)`` across a
        k_t x c_t map.
    c_t_axis : {"x", "y"}
        With ``epsilon`` given, the axis that carries c_t (the sweep's contour maps put c_t
        on x: use ``"x"``).
    shade : bool
        Hatch the unstable side (``c_t < c_t,crit``).

    Returns
    -------
    float or ndarray
        The c_t,crit drawn (N m s/rad): one value, or the curve's values.
    """
    if c_t_axis not in ("x", "y"):
        raise ValueError(f"c_t_axis {c_t_axis!r}: use 'x' or 'y'")
    text = label and f"{label} ({rpm:g} rpm)"
    if epsilon is None:
        e, c = _critical_curve(critical, rpm)
        if len(e) == 0:
            return c
        ax.plot(e, c, color=color, lw=1.6, label=text, zorder=5)
        if shade:
            ax.fill_between(e, 0.0, c, facecolor="none", edgecolor=color, hatch="\\\\", lw=0.0, alpha=0.35,
                            zorder=2)
        return c
    cc = critical_at(critical, rpm, epsilon)
    if not np.isfinite(cc):
        return cc
    line = ax.axvline if c_t_axis == "x" else ax.axhline
    line(cc, color=color, lw=1.4, ls="--", label=text and f"{text}: $c_{{t,crit}}$ = {cc:.3g}", zorder=5)
    if shade and cc > 0:
        span = ax.axvspan if c_t_axis == "x" else ax.axhspan
        lo = min(0.0, ax.get_xlim()[0] if c_t_axis == "x" else ax.get_ylim()[0])
        span(lo, cc, facecolor="none", edgecolor=color, hatch="..", lw=0.0, alpha=0.25, zorder=1)
    return cc


def unstable_predicate(critical, rpm: float):
    """``f(epsilon, c_t) -> bool``: True when ``c_t < c_t,crit(epsilon)`` at ``rpm`` (NaN-safe: False)."""
    def f(epsilon: float, c_t: float) -> bool:
        cc = critical_at(critical, rpm, float(epsilon))
        return bool(np.isfinite(cc) and c_t < cc)

    return f


def compact_speeds(rpms, keep: float | None = None, n: int = 4) -> list[float]:
    """At most ``n`` of the speeds for a figure read at half width: the lowest, the highest, ``keep``
    (the engine speed of the study) and evenly spaced ones between."""
    r = sorted({float(x) for x in rpms})
    if len(r) <= n:
        return r
    pick = {r[0], r[-1]}
    if keep is not None and float(keep) in r:
        pick.add(float(keep))
    for x in np.linspace(r[0], r[-1], n):
        if len(pick) >= n:
            break
        pick.add(min(r, key=lambda v: abs(v - x) + (1e9 if v in pick else 0.0)))
    return sorted(pick)[:n]


def _panel(ax, stability, critical, rpm, *, paper, ours, norm, cmap, show_labels, font=1.0):
    sel = np.asarray(stability["rpm"], dtype=float) == float(rpm)
    e = np.asarray(stability["epsilon"], dtype=float)[sel]
    c = np.asarray(stability["c_t"], dtype=float)[sel]
    mu = np.asarray(stability["max_multiplier"], dtype=float)[sel]
    eu, cu = _sorted_unique(e), _sorted_unique(c)
    Z = np.full((len(cu), len(eu)), np.nan)
    Z[np.searchsorted(cu, c), np.searchsorted(eu, e)] = mu
    if len(eu) >= 2 and len(cu) >= 2:
        E, C = np.meshgrid(eu, cu)
        cs = ax.contourf(E, C, Z, levels=np.linspace(norm.vmin, norm.vmax, 23), cmap=cmap, norm=norm, extend="both")
        if np.nanmax(Z) > 1.0:
            ax.contourf(E, C, Z, levels=[1.0, np.inf], colors=[(0.8, 0.1, 0.1, 0.18)])
            ax.contour(E, C, Z, levels=[1.0], colors="0.3", linewidths=0.6, linestyles=":")
    else:
        cs = ax.scatter(e, c, c=mu, cmap=cmap, norm=norm, s=60, marker="s")
    unst = mu > 1.0
    ax.scatter(e[unst], c[unst], marker="x", s=10, color="k", lw=0.6, zorder=3)
    draw_stability_boundary(ax, critical, rpm, label="c_t,crit" if show_labels else None, shade=False)
    for (pe, pk, pc) in paper:
        ax.scatter([pe], [pc], marker="s", s=34, facecolors="white", edgecolors="k", lw=1.0, zorder=6)
        if show_labels and font <= 1.0:
            ax.annotate(f"{pk:g}/{pc:g}", (pe, pc), xytext=(3, 3), textcoords="offset points", fontsize=5.5)
    for o in ours:
        basis = o.get("basis", "last")
        m, col = _OURS_MARKERS.get(basis, ("^", "tab:orange"))
        if basis == "last":     # open and larger, so that a multi-cycle optimum at the same design shows
            ax.scatter([o["epsilon"]], [o["c_t"]], marker=m, s=70, facecolors="none", edgecolors=col, lw=1.6,
                       zorder=8)
        else:
            ax.scatter([o["epsilon"]], [o["c_t"]], marker=m, s=24, color=col, edgecolors="k", lw=0.5, zorder=7)
    ax.set_title(f"{rpm:g} rpm", fontsize=9 * font)
    ax.set_xlabel(EPS_LABEL, fontsize=8 * font)
    ax.set_ylabel(CT_LABEL, fontsize=8 * font)
    ax.tick_params(labelsize=7 * font)
    if len(eu) and len(cu):
        pad_e = 0.03 * max(eu[-1] - eu[0], 1e-12)
        pad_c = 0.03 * max(cu[-1] - cu[0], 1e-12)
        ax.set_xlim(eu[0] - pad_e, eu[-1] + pad_e)
        ax.set_ylim(max(cu[0] - pad_c, -pad_c), cu[-1] + pad_c)
    return cs


def stability_figure(stability, critical, *, rpms=None, paper=(), ours=(), ncols: int = 4, title: str | None = None,
                     compact: bool = False):
    """``max |mu|`` over mass ratio and damping, one panel per engine speed (``stability.png``).

    Parameters
    ----------
    stability, critical : dict of str to array_like
        The study's tables.
    rpms : sequence of float, optional
        Speeds to show (default: every speed of the table).
    paper : sequence of (epsilon, k_t, c_t)
        Designs drawn as white squares labelled ``k_t/c_t`` (the paper's Table 1 optima).
    ours : sequence of dict
        Designs with ``epsilon``, ``c_t`` and ``basis`` ("last": triangles, "mean": diamonds).
    ncols : int
        Panels per row.
    compact : bool
        For reading at half width: at most two panels per row, fonts 1.5 times larger, the paper
        designs unlabelled (the legend names them).

    Returns
    -------
    matplotlib.figure.Figure
        Colour: ``max |mu|`` (blue stable, red unstable, white at 1); red tint and crosses:
        ``max |mu| > 1`` (grid cases); black line: ``c_t,crit(epsilon)`` from the root finding.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    rpms = list(_sorted_unique(stability["rpm"]) if rpms is None else rpms)
    n = max(len(rpms), 1)
    font = 1.5 if compact else 1.0
    ncols = min(2 if compact else ncols, n)
    nrows = int(np.ceil(n / ncols))
    size = ((4.2 * ncols + 1.4, 3.4 * nrows + 1.6) if compact else (max(3.3 * ncols + 0.8, 9.0), 2.9 * nrows + 1.2))
    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False, constrained_layout=True)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    mu = np.asarray(stability["max_multiplier"], dtype=float)
    hi = max(float(np.nanmax(mu)) if mu.size else 1.5, 1.05)
    lo = min(float(np.nanmin(mu)) if mu.size else 0.5, 0.95)
    norm = TwoSlopeNorm(vmin=lo, vcenter=1.0, vmax=hi)
    cmap = plt.get_cmap("RdBu_r")
    cs = None
    for i, (ax, rpm) in enumerate(zip(axes.flat, rpms)):
        cs = _panel(ax, stability, critical, rpm, paper=paper, ours=ours, norm=norm, cmap=cmap, show_labels=True,
                    font=font)
    if cs is not None:
        from matplotlib.ticker import MaxNLocator

        ticks = [t for t in MaxNLocator(8).tick_values(lo, hi) if lo <= t <= hi]
        cb = fig.colorbar(cs, ax=axes[:, -1].tolist(), shrink=0.9,
                          ticks=ticks if any(abs(t - 1.0) < 0.08 * (hi - lo) for t in ticks) else sorted(ticks + [1.0]))
        cb.set_label(r"largest Floquet multiplier $\max|\mu|$", fontsize=9 * font)
        cb.ax.tick_params(labelsize=7 * font)
    handles = [Line2D([], [], color="k", lw=1.6, label=r"critical damping $c_{t,crit}(\varepsilon)$"),
               Patch(facecolor=(0.8, 0.1, 0.1, 0.25), label=r"unstable: $\max|\mu| > 1$"),
               Line2D([], [], marker="s", ls="", mfc="white", mec="k", label=r"paper Table 1 ($k_t$/$c_t$)")]
    for basis in sorted({o.get("basis", "last") for o in ours}):
        m, col = _OURS_MARKERS.get(basis, ("^", "tab:orange"))
        what = "last cycle" if basis == "last" else "multi-cycle"
        style = dict(mfc="none", mec=col, mew=1.6, ms=8) if basis == "last" else dict(color=col, mec="k")
        handles.append(Line2D([], [], marker=m, ls="", label=f"ours ({what} optimum)", **style))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 2 if compact else 3),
               fontsize=7 * font, frameon=False)
    fig.suptitle(title or "Parametric stability of the pendulum NES (linearised, piston held)\n"
                          r"largest Floquet multiplier over one crank revolution", fontsize=10 * font)
    return fig
