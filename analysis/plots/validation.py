"""Figures of a backend comparison (:class:`pistones.analysis.validation.backends.Comparison`).

Each function takes the comparison (and optionally an ``ax``/``fig``), returns the figure,
and never solves anything or shows a window.
"""
from __future__ import annotations

import numpy as np

from pistones.analysis.plots.labels import METRIC_NAMES, metric_label


def _window(hist, lo, hi):
    return hist.sel(crank_angle_deg=slice(lo - 1e-9, hi + 1e-9))


def overlay_figure(comparison, variables=("e_t", "e_b", "gamma", "f_A", "f_B", "f_C", "f_D"), window_deg=None):
    """Overlay of both backends (top rows) and their difference (bottom rows) per variable."""
    import matplotlib.pyplot as plt

    lo, hi = window_deg or comparison.window_deg
    a = _window(comparison.ode.history, lo, hi)
    b = _window(comparison.exudyn.history, lo, hi)
    ia = np.rint(a["crank_angle_deg"].values * 1e6).astype(np.int64)
    ib = np.rint(b["crank_angle_deg"].values * 1e6).astype(np.int64)
    _, ja, jb = np.intersect1d(ia, ib, return_indices=True)
    th = a["crank_angle_deg"].values[ja]
    variables = [v for v in variables if v in a and (v != "gamma" or comparison.nes)]
    scale = {"e_t": (1e6, "µm"), "e_b": (1e6, "µm"), "gamma": (1e3, "mrad")}
    fig, axes = plt.subplots(2, len(variables), figsize=(3.2 * len(variables), 5.5), sharex=True, squeeze=False,
                             constrained_layout=True)
    for k, v in enumerate(variables):
        f, unit = scale.get(v, (1.0, "N"))
        ya, yb = a[v].values[ja] * f, b[v].values[jb] * f
        axes[0, k].plot(th, ya, lw=1.2, label="direct ODE")
        axes[0, k].plot(th, yb, lw=0.8, ls="--", label="Exudyn")
        axes[0, k].set_title(f"{v} ({unit})")
        axes[1, k].plot(th, yb - ya, lw=0.8, color="C3")
        axes[1, k].set_title(f"Exudyn - ODE ({unit})")
        axes[1, k].set_xlabel("crank angle (deg)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{'3-DOF NES' if comparison.nes else '2-DOF'}: direct ODE vs Exudyn, {lo:g}-{hi:g} deg")
    return fig


def cycle_statistics_figure(comparison):
    """Per-cycle metrics of both backends over the cycles (scatter is the yardstick)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    keys = list(comparison.stats)
    if not keys:
        return None
    ncols = min(4, len(keys))                      # rows of four: a page-wide strip of eight is unreadable
    nrows = -(-len(keys) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.0 * ncols, 2.8 * nrows), squeeze=False, constrained_layout=True)
    for ax in axes.flat[len(keys):]:
        ax.set_visible(False)
    for ax, key in zip(axes.flat, keys):
        for res, m in ((comparison.ode, "o"), (comparison.exudyn, "x")):
            cm = res.cycle_metrics[key]
            ax.plot(cm["cycle"].values, cm.values, m, ms=3, label=res.backend)
        ax.set_title(METRIC_NAMES.get(key, key), fontsize=8, wrap=True)
        ax.set_ylabel(metric_label(key, short=True), fontsize=8)
        ax.set_xlabel("cycle")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0, 0].legend(fontsize=8)
    return fig
