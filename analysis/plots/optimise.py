"""Figures of the NES design search (:mod:`.optimise`): Pareto fronts and progress.

Functions take an :class:`~.optimise.OptimiseResult`, return a matplotlib Figure and
never solve anything or call ``plt.show()``.
"""
from __future__ import annotations

import numpy as np

from pistones.analysis.study.optimise import IMPACT, LABELS, OptimiseResult, pareto_mask

_MARKERS = {"paper": ("s", "tab:red"), "grid": ("D", "tab:green")}


def _xy(evals, obj):
    x = np.array([e.objectives["power_loss"][0] for e in evals], dtype=float)
    y = np.array([e.objectives[obj][0] for e in evals], dtype=float)
    return x, y


def front_figure(result: OptimiseResult, objective: str, ax=None, unstable=None):
    """One impact objective against the power-loss increase.

    Grey: every evaluated design; blue: the designs non-dominated in all four objectives
    (coloured by mass ratio when it varies); black line: the two-objective front of this pair
    (more improvement for less power loss: up and to the left is better); squares: the
    paper's Table 1 designs, diamonds: the grid optima (as evaluated by our model).

    ``unstable``, optional: a test ``unstable(epsilon, c_t) -> bool`` (e.g.
    :func:`pistones.analysis.plots.stability.unstable_predicate` at the run's speed); the
    designs it flags are crossed out in red (the linearised pendulum is parametrically
    unstable there, docs/stability.md).
    """
    import matplotlib.pyplot as plt

    if objective not in IMPACT:
        raise ValueError(f"objective {objective!r}: use one of {IMPACT}")
    fig = ax.figure if ax is not None else plt.figure(figsize=(6.4, 4.6))
    ax = ax if ax is not None else fig.add_subplot()
    ok = [e for e in result.evaluations if e.ok]
    x, y = _xy(ok, objective)
    ax.scatter(x, y, s=8, c="0.75", label=f"evaluated ({len(ok)})", zorder=1)
    if len(ok):
        two = pareto_mask(np.c_[x, -y])
        o = np.argsort(x[two])
        ax.step(x[two][o], y[two][o], where="post", color="k", lw=1.0, label="front of this pair", zorder=2)
    front = result.front_evaluations()
    if front:
        fx, fy = _xy(front, objective)
        eps = np.array([e.values["epsilon"] for e in front])
        varies = eps.min() != eps.max()
        sc = ax.scatter(fx, fy, s=22, c=eps if varies else "tab:blue", cmap="viridis" if varies else None,
                        edgecolors="k", linewidths=0.4, label=f"non-dominated, 4 objectives ({len(front)})"
                        + ("" if varies else f", eps {eps[0]:g} %"), zorder=3)
        if varies:
            fig.colorbar(sc, ax=ax, label="mass ratio (%)")
    if unstable is not None and len(ok):
        flag = np.array([unstable(e.values["epsilon"], e.values["c_t"]) for e in ok], dtype=bool)
        if flag.any():
            ax.scatter(x[flag], y[flag], marker="x", s=18, color="tab:red", linewidths=0.8, zorder=3.5,
                       label=f"parametrically unstable ({int(flag.sum())})")
    for r in result.references:
        if not r.evaluation.ok:
            continue
        m, c = _MARKERS.get(r.kind, ("o", "tab:orange"))
        rx, ry = _xy([r.evaluation], objective)
        ax.scatter(rx, ry, marker=m, s=40, facecolors="none", edgecolors=c, linewidths=1.4, zorder=4)
        ax.annotate(r.label, (rx[0], ry[0]), xytext=(3, 3), textcoords="offset points", fontsize=7, color=c)
    for kind, (m, c) in _MARKERS.items():
        if any(r.kind == kind for r in result.references):
            ax.scatter([], [], marker=m, facecolors="none", edgecolors=c,
                       label="paper Table 1" if kind == "paper" else "grid optimum")
    ax.axhline(0, color="0.5", lw=0.5)
    ax.axvline(0, color="0.5", lw=0.5)
    ax.set_xlabel(LABELS["power_loss"])
    ax.set_ylabel(LABELS[objective])
    s = result.settings
    ax.set_title(f"{LABELS[objective].split(' (')[0]} vs power loss ({s['rpm']:g} rpm, last {s['eval_cycles']} cycles)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return fig


def progress_figure(result: OptimiseResult, ax=None):
    """Front size (non-dominated designs in the archive) against evaluations."""
    import matplotlib.pyplot as plt

    fig = ax.figure if ax is not None else plt.figure(figsize=(5.0, 3.4))
    ax = ax if ax is not None else fig.add_subplot()
    n = [g.evaluations for g in result.progress]
    f = [g.front_size for g in result.progress]
    ax.plot(n, f, "o-", ms=3)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("front size")
    ax.set_title("NSGA-II progress", fontsize=9)
    ax.grid(alpha=0.3)
    return fig


def optimise_figures(result: OptimiseResult, unstable=None) -> dict:
    """All figures by file stem: ``pareto_severity``, ``pareto_noi``, ``pareto_et``, ``progress``.

    ``unstable``: see :func:`front_figure`.
    """
    figs = {f"pareto_{o}": front_figure(result, o, unstable=unstable) for o in IMPACT}
    figs["progress"] = progress_figure(result)
    return figs
