"""The tornado plot of the sensitivity study (:mod:`pistones.analysis.study.sensitivity`).

Takes a :class:`~pistones.analysis.study.sensitivity.SensitivityResult`, returns a matplotlib
Figure; computes nothing.
"""
from __future__ import annotations

import numpy as np

from pistones.analysis.study.sensitivity import SensitivityResult

PANELS = (("severity", "mean severity improvement (%)"), ("noi", "mean NoI improvement (%)"),
          ("et", "mean ET improvement (%)"), ("power_loss_change", "friction-power change (%)"))


def tornado_figure(result: SensitivityResult):
    """One panel per claim: for each varied parameter, a bar from the nominal estimate to each variation's.

    Bars below the parameter's centre line are its lower variation (factor < 1 or a negative
    step), above it the upper one; whiskers are the variation's interval; the vertical line is
    the nominal estimate and the grey band its interval. Parameters are sorted by the widest
    swing of the severity improvement (the largest on top).
    """
    import matplotlib.pyplot as plt

    params = []
    for r in result.rows:
        if r["parameter"] not in params:
            params.append(r["parameter"])

    def spread(p):
        vals = [r["severity"]["mean"] for r in result.rows if r["parameter"] == p and r["severity"]["mean"] is not None]
        nom = result.nominal["severity"]["mean"] or 0.0
        return max((abs(v - nom) for v in vals), default=0.0)

    params.sort(key=spread)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.0 * len(PANELS), 0.45 * max(len(params), 2) + 1.6),
                             sharey=True, squeeze=False)
    for ax, (key, label) in zip(axes[0], PANELS):
        nom = result.nominal[key]
        x0 = nom["mean"] if nom["mean"] is not None else np.nan
        if nom["ci_low"] is not None and nom["ci_high"] is not None:
            ax.axvspan(nom["ci_low"], nom["ci_high"], color="0.88", zorder=0)
        ax.axvline(x0, color="k", lw=1.0, zorder=2)
        ax.axvline(0.0, color="0.5", lw=0.6, ls=":", zorder=1)
        for i, p in enumerate(params):
            rows = [r for r in result.rows if r["parameter"] == p]
            for r in rows:
                st = r[key]
                if st["mean"] is None:
                    continue
                lower = r["value"] is not None and r["value"] < _nominal_value(result, p, rows)
                y = i - 0.2 if lower else i + 0.2
                colour = "tab:blue" if lower else "tab:orange"
                ax.barh(y, st["mean"] - x0, left=x0, height=0.36, color=colour, alpha=0.85, zorder=3)
                if st["ci_low"] is not None and st["ci_high"] is not None:
                    ax.plot([st["ci_low"], st["ci_high"]], [y, y], color="k", lw=0.8, zorder=4)
        ax.set_xlabel(label)
        ax.grid(axis="x", lw=0.3)
    axes[0][0].set_yticks(range(len(params)))
    axes[0][0].set_yticklabels(params)
    e, k, c = result.design
    fig.suptitle(f"sensitivity of the design {e:g} % / k_t {k:g} / c_t {c:g} (blue: lower value, orange: higher; "
                 "black line: nominal, grey: its interval)", fontsize="medium")
    fig.tight_layout()
    return fig


def _nominal_value(result: SensitivityResult, key: str, rows) -> float:
    """The nominal value of a varied parameter (recorded in the settings)."""
    return float(result.settings["nominal_values"][key])
