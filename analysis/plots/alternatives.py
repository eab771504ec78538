"""The ranking figure of ``pistones alternatives`` (:mod:`pistones.analysis.study.alternatives`).

Takes an :class:`~pistones.analysis.study.alternatives.AlternativesResult`, returns a matplotlib
Figure; computes nothing.
"""
from __future__ import annotations

import numpy as np

#: the panels: (improvement key, axis label)
PANELS = (("severity", "severity improvement (%)"), ("a_liner_rms", "liner RMS acceleration improvement (%)"),
          ("power_loss_change", "friction-power change (%)"))


def ranking_figure(result):
    """One row of panels per contact model (dry, wet), one column per quantity (:data:`PANELS`).

    In each row the alternatives are sorted by their mean severity improvement, the best on top,
    the same order in the three panels; a bar is the mean, its whisker the interval. Green: the
    improvement counts (mean >= the minimum effect and interval above zero, or deterministic);
    grey: it does not; a hatched bar is a parametrically unstable absorber (never counts). Rows
    that did not run are listed with their status (``n/a``, ``skipped``, ``failed``) at zero.
    Dotted lines: zero and the +/- minimum effect. The right-hand panel is the friction-power
    change (positive = more friction); it is drawn but not judged.
    """
    import matplotlib.pyplot as plt

    from pistones.analysis.study.alternatives import counts

    contacts = list(result.settings.get("contacts") or ["dry", "wet"])
    min_effect = float(result.settings.get("min_effect", 5.0))
    by = {c: [r for r in result.rows if r["contact"] == c and r["alternative"] != "baseline"] for c in contacts}
    n = max([len(v) for v in by.values()] + [2])
    fig, axes = plt.subplots(len(contacts), len(PANELS), figsize=(11.0, len(contacts) * (0.3 * n + 1.3) + 0.6),
                             squeeze=False)
    title = {"dry": "dry (Hertz corners)", "wet": "wet (oil film)"}
    for i, c in enumerate(contacts):
        rows = sorted(by[c], key=lambda r: ((r["improvements"].get("severity") or {}).get("mean")
                                            if r["status"] == "ok" else None) or -1e9)
        y = np.arange(len(rows))
        labels = [r["label"] + ("" if r["status"] == "ok" else f" ({r['status']})") for r in rows]
        for j, (key, xlabel) in enumerate(PANELS):
            ax = axes[i, j]
            for k, r in enumerate(rows):
                st = r["improvements"].get(key) or {}
                m = st.get("mean")
                if r["status"] != "ok" or m is None:
                    continue
                ok = key != "power_loss_change" and bool(counts(r, min_effect).get(key))
                unstable = r["nes"] and r["stable"] is False
                colour = "#999999" if key == "power_loss_change" else ("#2ca02c" if ok else "#bbbbbb")
                ax.barh(k, m, color=colour, edgecolor="k", linewidth=0.5, hatch="//" if unstable else None)
                lo, hi = st.get("ci_low"), st.get("ci_high")
                if lo is not None and hi is not None:
                    ax.errorbar(m, k, xerr=[[m - lo], [hi - m]], color="k", capsize=3, lw=1)
            ax.axvline(0.0, color="k", lw=0.8)
            if key != "power_loss_change":
                for s in (-min_effect, min_effect):
                    ax.axvline(s, color="k", ls=":", lw=0.8)
            ax.set_yticks(y)
            ax.set_yticklabels(labels if j == 0 else [""] * len(rows), fontsize=8)
            ax.set_ylim(-0.6, max(len(rows), 1) - 0.4)
            ax.set_xlabel(xlabel, fontsize=9)
            ax.tick_params(axis="x", labelsize=8)
            ax.grid(axis="x", alpha=0.3)
            if j == 0:
                ax.set_title(f"{title.get(c, c)}: best on top (by severity)", fontsize=9, loc="left")
    d = result.design
    fig.suptitle(f"The NES ({d['epsilon']:g} %, k_t {d['k_t']:g}, c_t {d['c_t']:g}) against the classic cures; green: "
                 f"counts (>= {min_effect:g} %, interval above zero or deterministic); whiskers: "
                 f"{100 * result.settings['confidence']:g} % intervals", fontsize=9)
    fig.tight_layout()
    return fig
