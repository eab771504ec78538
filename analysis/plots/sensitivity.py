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
    """A 2 x 2 grid of panels, one per claim: for each variation, a bar from the nominal estimate to its own.

    One row per variation (its label: parameter and factor, offset or value; ``wet:`` for the
    lubricated skirt's), so several variations of one parameter never overlap; blue bars lower
    the parameter, orange raise it, green are the lubricated skirt's; whiskers are each
    variation's interval, the vertical line is the nominal estimate and the grey band its
    interval, the dotted lines zero and the 5 % minimum effect. Rows are sorted by the widest
    swing of the severity improvement (the largest on top). Sized to be read at half width.
    """
    import matplotlib.pyplot as plt

    rows = [r for r in result.rows]
    nom_sev = result.nominal["severity"]["mean"] or 0.0

    def spread(r):
        v = r["severity"]["mean"]
        return abs(v - nom_sev) if v is not None else -1.0

    rows.sort(key=spread)
    n = max(len(rows), 2)
    # sized for half the report's width: 7.5 in across, type of 9-10 pt
    fig, axes = plt.subplots(2, 2, figsize=(7.5, 0.2 * n * 2 + 2.2), sharey=True, squeeze=False)
    min_effect = float(result.settings.get("min_effect", 5.0))
    for ax, (key, label) in zip(axes.flat, PANELS):
        nom = result.nominal[key]
        x0 = nom["mean"] if nom["mean"] is not None else np.nan
        if nom["ci_low"] is not None and nom["ci_high"] is not None:
            ax.axvspan(nom["ci_low"], nom["ci_high"], color="0.88", zorder=0)
        ax.axvline(x0, color="k", lw=1.0, zorder=2)
        ax.axvline(0.0, color="0.4", lw=0.7, ls=":", zorder=1)
        if key != "power_loss_change":
            ax.axvline(min_effect, color="tab:green", lw=0.7, ls=":", zorder=1)
        for i, r in enumerate(rows):
            st = r[key]
            if st["mean"] is None:
                continue
            wet = str(r["label"]).startswith("wet:")
            lower = (not wet and r["value"] is not None and r["parameter"] in result.settings.get("nominal_values", {})
                     and r["value"] < _nominal_value(result, r["parameter"], [r]))
            colour = "tab:green" if wet else ("tab:blue" if lower else "tab:orange")
            ax.barh(i, st["mean"] - x0, left=x0, height=0.6, color=colour, alpha=0.85, zorder=3)
            if st["ci_low"] is not None and st["ci_high"] is not None:
                ax.plot([st["ci_low"], st["ci_high"]], [i, i], color="k", lw=0.9, zorder=4)
        ax.set_xlabel(label.replace(" improvement", "\nimprovement").replace(" change", "\nchange"), fontsize=10)
        ax.tick_params(labelsize=8.5)
        ax.grid(axis="x", lw=0.3)
    for ax in axes[:, 0]:
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels([r["label"] for r in rows], fontsize=8.5)
    e, k, c = result.design
    fig.suptitle(f"Sensitivity of the design {e:g} % / k_t {k:g} / c_t {c:g}\nblue: lower value, orange: higher, "
                 f"green: lubricated skirt\nblack line: nominal, grey: its interval; dotted: 0 and {min_effect:g} %",
                 fontsize=10)
    fig.tight_layout()
    return fig


def _nominal_value(result: SensitivityResult, key: str, rows) -> float:
    """The nominal value of a varied parameter (recorded in the settings)."""
    return float(result.settings["nominal_values"][key])
