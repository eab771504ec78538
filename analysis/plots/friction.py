"""Plots of friction and power loss (paper Figs 17-19) and of the engine-speed sweep.

Plot functions only: each takes results (a :class:`~pistones.models.friction.FrictionResult`
or the plain tables the ``friction`` and ``speeds`` commands build), draws on an optional
``ax``/``fig`` and returns the figure. Nothing here solves or reads files; nothing calls
``plt.show()``. Callers choose the backend (the commands use Agg).
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from pistones.models.friction import LAMBDA_MIXED, MIXED, SIDES, FrictionResult

__all__ = ["plot_power_loss", "plot_regime", "plot_power_increase", "plot_speed_sweep",
           "PAPER_POWER_W", "PAPER_INCREASE_PCT"]

#: paper's cycle-mean power loss (W), p. "Time history and power loss analyses"
PAPER_POWER_W = {"2dof": 107.0, 12.5: 113.0, 20.0: 119.0}
#: paper's increase (%) over the 2-DOF baseline for the mass ratios its text quotes
PAPER_INCREASE_PCT = {12.5: 6.0, 20.0: 12.0}


def _figure(ax=None, nrows=1, ncols=1, figsize=(8, 4), sharex=False):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, sharex=sharex, constrained_layout=True)
    return fig, axes


def _angle(r: FrictionResult, start_deg: float | None):
    if r.crank_angle_deg is None:
        raise ValueError("the FrictionResult has no crank_angle_deg to plot against")
    th = np.asarray(r.crank_angle_deg, float)
    # Plot the stored cycles from the start of the first one shown, as the paper's Figs 17-18
    # do for the last three cycles.
    start = np.floor(th[0] / 720.0) * 720.0 if start_deg is None else start_deg
    return th - start


def _gaps(theta, y):
    """NaN where consecutive samples are more than one step apart (stored cycles are not contiguous)."""
    theta = np.asarray(theta, float)
    y = np.asarray(y, float).copy()
    if theta.size > 2:
        d = np.diff(theta)
        step = np.median(d)
        jump = np.flatnonzero(d > 1.5 * step)
        if jump.size:
            theta = np.insert(theta, jump + 1, np.nan)
            y = np.insert(y, jump + 1, np.nan)
    return theta, y


def plot_power_loss(baseline: FrictionResult, nes: FrictionResult, *, nes_label="3-DOF (NES)",
                    means: Mapping[str, float] | None = None, start_deg=None, ax=None):
    """Instantaneous power loss against crank angle, 2-DOF vs NES (paper Figs 17-18).

    Parameters
    ----------
    baseline, nes : FrictionResult
        With ``crank_angle_deg`` (deg), e.g. the last three stored cycles.
    nes_label : str
        Legend text of the NES curve.
    means : mapping, optional
        ``{"2dof": W, "nes": W}`` cycle-mean losses for the legend (default: the results'
        own ``mean_power``).
    start_deg : float, optional
        Crank angle shown as 0 (default: start of the first cycle plotted).
    """
    fig, ax = _figure(ax)
    means = dict(means or {"2dof": baseline.mean_power, "nes": nes.mean_power})
    for r, lab, key, style in ((baseline, "2-DOF", "2dof", dict(color="k", lw=0.9)),
                               (nes, nes_label, "nes", dict(color="tab:red", lw=0.9, alpha=0.85))):
        th, p = _gaps(_angle(r, start_deg), r.power)
        ax.plot(th, p, label=f"{lab}: mean {means[key]:.1f} W", **style)
    ax.set_xlabel("crank angle (deg, 0 = firing TDC)")
    ax.set_ylabel("instantaneous power loss $P_L$ (W)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def plot_regime(results: Mapping[str, FrictionResult], *, start_deg=None, fig=None):
    """Film ratio Lambda per side along the cycle; strips at the bottom mark the mixed regime (Lambda < 3).

    Parameters
    ----------
    results : mapping label -> FrictionResult
        E.g. ``{"2-DOF": base, "NES 12.5 %": nes}``; one row per side (TS, ATS).
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    else:
        axes = fig.subplots(2, 1, sharex=True)
    colors = ["k", "tab:red", "tab:blue", "tab:green"]
    band = 0.035                                   # height of each result's mixed-regime strip (axes fraction)
    for side, ax in enumerate(axes):
        for i, (label, r) in enumerate(results.items()):
            color = colors[i % len(colors)]
            th = _angle(r, start_deg)
            mixed = r.regime[side] == MIXED
            tg, lam = _gaps(th, np.maximum(r.lam[side], 1e-3))
            ax.semilogy(tg, lam, color=color, lw=0.8,
                        label=f"{label}: mixed {100 * mixed.mean():.1f} % of samples")
            # a strip along the bottom marks where this result is in the mixed regime
            ax.fill_between(th, i * band, (i + 0.8) * band, where=mixed,
                            transform=ax.get_xaxis_transform(), color=color, lw=0)
        ax.axhline(LAMBDA_MIXED, color="0.4", ls="--", lw=0.8, label="Λ = 3 (mixed below)")
        ax.set_ylabel(f"Λ = h/σ, {SIDES[side]}")
        ax.legend(loc="center right", fontsize="x-small")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("crank angle (deg, 0 = firing TDC)")
    axes[-1].set_xlim(left=0)
    return fig


def plot_power_increase(rows: Sequence[Mapping], *, paper_rows: Sequence[Mapping] | None = None,
                        rows_label: str = "our optimum", ax=None):
    """Cycle-mean power-loss increase of each optimum over the 2-DOF baseline (paper Fig. 19).

    Parameters
    ----------
    rows : sequence of mappings
        One per design with ``mass_ratio`` (%), ``k_t``, ``c_t``, ``increase_pct`` (mean
        over the last cycles, %) and optionally ``increase_pct_std`` (its standard error, %)
        and ``increase_pct_last`` (last cycle, %).
    paper_rows : sequence of mappings, optional
        The paper's own Table 1 designs run in this model, same keys: drawn beside ``rows``
        so that a difference from the paper's numbers can be told apart from a different
        optimum.
    rows_label : str
        Legend text of ``rows`` (e.g. ``"paper Table 1 design"`` when they are the paper's).

    One group of bars per mass ratio: ``rows`` (red), ``paper_rows`` (orange), and the
    paper's quoted +6 % (12.5 %) and +12 % (20 %) (grey).
    """
    fig, ax = _figure(ax, figsize=(8, 4.2))
    series = [(sorted(rows, key=lambda r: r["mass_ratio"]), f"{rows_label}, this model", "tab:red")]
    if paper_rows:
        series.append((sorted(paper_rows, key=lambda r: r["mass_ratio"]), "paper Table 1 design, this model",
                       "tab:orange"))
    eps = sorted({float(r["mass_ratio"]) for rs, _, _ in series for r in rs})
    x = {e: i for i, e in enumerate(eps)}
    n_bars = len(series) + 1
    width = 0.8 / n_bars
    for j, (rs, label, color) in enumerate(series):
        pos = np.array([x[float(r["mass_ratio"])] for r in rs]) - 0.4 + width * (j + 0.5)
        ours = np.array([r["increase_pct"] for r in rs], float)
        err = np.array([r.get("increase_pct_std", np.nan) for r in rs], float)
        ax.bar(pos, ours, width, yerr=np.where(np.isfinite(err), err, 0), capsize=3, color=color,
               label=label)
        last = [r.get("increase_pct_last") for r in rs]
        if any(v is not None for v in last):
            ax.plot(pos, [np.nan if v is None else v for v in last], "kx",
                    label="last cycle alone" if j == 0 else None)
        for p, r in zip(pos, rs):               # each bar names its design: k_t, c_t
            ax.annotate(f"{r['k_t']:g}\n{r['c_t']:g}", (p, 0), xycoords=ax.get_xaxis_transform(), xytext=(0, -3),
                        textcoords="offset points",
                        ha="center", va="top", fontsize=6, color=color)
    paper = [PAPER_INCREASE_PCT.get(e, np.nan) for e in eps]
    ax.bar(np.arange(len(eps)) - 0.4 + width * (n_bars - 0.5), paper, width, color="0.6",
           label="paper's value (12.5, 20 % only)")
    ax.set_xticks(np.arange(len(eps)), [f"ε = {e:g} %" for e in eps])
    ax.tick_params(axis="x", pad=22)
    ax.set_xlabel("NES mass ratio; small numbers under the bars: k_t (Nm/rad³) and c_t (Nms/rad) of the design")
    ax.set_ylabel("increase in mean power loss (%)\n(bars: mean of the last cycles)")
    ax.axhline(0, color="k", lw=0.6)
    ax.margins(y=0.25)                             # head room for the legend above the bars
    ax.legend(fontsize="x-small", loc="upper left", ncol=2)
    ax.grid(alpha=0.3, axis="y")
    return fig


def plot_speed_sweep(table: Mapping[str, Sequence[float]], *, title=None, fig=None):
    """Improvements and power-loss increase against engine speed (the ``speeds`` command).

    Parameters
    ----------
    table : mapping of column name -> sequence over rpm
        Needs ``rpm`` and, for each of ``severity``, ``noi``, ``et``, ``power``, the columns
        ``<name>`` (mean over the last cycles, %) and optionally ``<name>_std``; ``power`` is
        the power-loss increase (%). ``power_2dof`` and ``power_nes`` (W) go on a second panel.
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, constrained_layout=True)
    else:
        axes = fig.subplots(2, 1, sharex=True)
    rpm = np.asarray(table["rpm"], float)
    spec = (("severity", "mean severity improvement", "tab:blue", "o"),
            ("noi", "mean NoI improvement", "tab:green", "s"),
            ("et", "mean ET improvement", "tab:purple", "^"),
            ("power", "power-loss increase", "tab:red", "D"))
    ax = axes[0]
    for key, label, color, marker in spec:
        if key not in table:
            continue
        y = np.asarray(table[key], float)
        e = np.asarray(table.get(f"{key}_std", np.full_like(y, np.nan)), float)
        ax.errorbar(rpm, y, yerr=np.where(np.isfinite(e), e, 0), color=color, marker=marker,
                    ms=4, capsize=2, lw=1, label=label)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel("NES vs 2-DOF (%)\n(improvement > 0 is better)")
    ax.legend(fontsize="x-small", ncol=2)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title, fontsize="small")
    ax = axes[1]
    for key, label, color in (("power_2dof", "2-DOF", "k"), ("power_nes", "NES", "tab:red")):
        if key in table:
            y = np.asarray(table[key], float)
            e = np.asarray(table.get(f"{key}_std", np.full_like(y, np.nan)), float)
            ax.errorbar(rpm, y, yerr=np.where(np.isfinite(e), e, 0), color=color, marker="o", ms=4,
                        capsize=2, lw=1, label=label)
    ax.set_xlabel("engine speed (rpm)")
    ax.set_ylabel("cycle-mean power loss (W)")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig
