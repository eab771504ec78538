"""Figures of the NES design search (:mod:`.optimise`): Pareto fronts and progress.

Functions take an :class:`~.optimise.OptimiseResult`, return a matplotlib Figure and
never solve anything or call ``plt.show()``.
"""
from __future__ import annotations

import numpy as np

from pistones.analysis.study.evaluation import IMPACT, LABELS
from pistones.analysis.study.optimise import OptimiseResult
from pistones.analysis.study.pareto import pareto_mask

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
    fig = ax.figure if ax is not None else plt.figure(figsize=(7.0, 5.2), layout="constrained")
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
    pts, texts, colors = [], [], []
    for r in result.references:
        if not r.evaluation.ok:
            continue
        m, c = _MARKERS.get(r.kind, ("o", "tab:orange"))
        rx, ry = _xy([r.evaluation], objective)
        ax.scatter(rx, ry, marker=m, s=40, facecolors="none", edgecolors=c, linewidths=1.4, zorder=4)
        pts.append((rx[0], ry[0]))
        texts.append(_short_label(r.label))
        colors.append(c)
    for kind, (m, c) in _MARKERS.items():
        if any(r.kind == kind for r in result.references):
            ax.scatter([], [], marker=m, facecolors="none", edgecolors=c,
                       label="paper Table 1 (ε)" if kind == "paper" else "grid optimum (ε)")
    _place_labels(ax, pts, texts, colors)
    ax.axhline(0, color="0.5", lw=0.5)
    ax.axvline(0, color="0.5", lw=0.5)
    ax.set_xlabel(LABELS["power_loss"])
    ax.set_ylabel(LABELS[objective])
    s = result.settings
    ax.set_title(f"{LABELS[objective].split(' (')[0]} vs power loss ({s['rpm']:g} rpm, last {s['eval_cycles']} cycles)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="best", framealpha=0.85)
    return fig


def _short_label(label: str) -> str:
    """``"paper 12.5 %"`` -> ``"12.5 %"``: the marker already says paper or grid."""
    for prefix in ("paper ", "grid "):
        if label.startswith(prefix):
            return label[len(prefix):]
    return label


#: candidate label offsets (points) around a marker, tried in order
_OFFSETS = ((6, 4), (6, -11), (-8, 4), (-8, -11), (6, 14), (-8, 14), (6, -21), (-8, -21), (18, 24), (18, -31),
            (-20, 24), (-20, -31), (30, 4), (-32, 4))


def _place_labels(ax, pts, texts, colors, fontsize=7):
    """Annotate ``pts`` so that no two labels overlap (greedy over a few offsets, leader lines when far).

    Labels are placed in display space: each takes the first offset whose box overlaps no
    label placed before it, so crowded references stay readable.
    """
    if not pts:
        return
    ax.autoscale_view()
    fig = ax.figure
    fig.canvas.draw_idle()
    to_px = ax.transData.transform
    scale = fig.dpi / 72.0
    placed = []                                    # boxes (x0, y0, x1, y1) in pixels
    frame = ax.get_window_extent()                 # labels stay inside the axes (never over the tick labels)
    w_char, h = 0.6 * fontsize * scale, 1.2 * fontsize * scale
    order = np.argsort([-p[1] for p in pts])       # top to bottom, so neighbours step down together
    for i in order:
        px, py = to_px(pts[i])
        w = w_char * len(texts[i])
        choice = _OFFSETS[-1]
        for dx, dy in _OFFSETS:
            x0 = px + dx * scale if dx >= 0 else px + dx * scale - w
            y0 = py + dy * scale
            box = (x0, y0, x0 + w, y0 + h)
            inside = frame.x0 <= box[0] and box[2] <= frame.x1 and frame.y0 <= box[1] and box[3] <= frame.y1
            if inside and not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in placed):
                choice = (dx, dy)
                break
        dx, dy = choice
        x0 = px + dx * scale if dx >= 0 else px + dx * scale - w
        placed.append((x0, py + dy * scale, x0 + w, py + dy * scale + h))
        far = abs(dx) > 10 or abs(dy) > 15
        ax.annotate(texts[i], pts[i], xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                    color=colors[i], ha="left" if dx >= 0 else "right", va="bottom", zorder=5,
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.75),
                    arrowprops=dict(arrowstyle="-", color=colors[i], lw=0.5) if far else None)


def progress_figure(result: OptimiseResult, ax=None):
    """Front size (non-dominated designs in the archive) against evaluations."""
    import matplotlib.pyplot as plt

    fig = ax.figure if ax is not None else plt.figure(figsize=(5.0, 3.4), layout="constrained")
    ax = ax if ax is not None else fig.add_subplot()
    n = [g.evaluations for g in result.progress]
    f = [g.front_size for g in result.progress]
    ax.plot(n, f, "o-", ms=3)
    ax.set_xlabel("designs evaluated (simulations)")
    ax.set_ylabel("non-dominated designs (count)")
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
