"""The noise at the liner: spectrum and 1/3-octave band levels of ``a_liner``, baseline against the design.

Reads the ``nvh`` documents of :class:`~pistones.analysis.backends.result.SimulationResult`
(docs/nvh.md); computes nothing.
"""
from __future__ import annotations

import numpy as np


def _label(res) -> str:
    if not res.nes:
        return "2-DOF baseline"
    n = res.params.nes
    return f"NES {n.mass_ratio:g} %, k_t {n.k_t:g}, c_t {n.c_t:g}"


def plot_nvh(results):
    """Two panels: the liner acceleration's line spectrum (RMS per line, log axes) and the band levels
    250 Hz - 10 kHz (dB re 1e-6 m/s^2, bars side by side); the modes' frequencies are marked."""
    import matplotlib.pyplot as plt

    results = [r for r in results if r.nvh]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.0, 4.6), constrained_layout=True)
    colours = ("0.35", "tab:red", "tab:blue", "tab:green")
    width = 0.8 / max(len(results), 1)
    for i, (res, col) in enumerate(zip(results, colours)):
        d = res.nvh
        f, rms = np.asarray(d["spectrum_hz"]), np.asarray(d["spectrum_rms"])
        ok = f > 0
        a1.loglog(f[ok], np.maximum(rms[ok], 1e-12), color=col, lw=0.9,
                  label=f"{_label(res)}: {d['level_db']:.1f} dB overall")
        x = np.arange(len(d["band_nominal_hz"]))
        lv = np.asarray(d["band_levels_db"], dtype=float)
        # a band with no level (NaN: a run that stopped before its evaluated cycles) gets no bar
        a2.bar(x + (i - (len(results) - 1) / 2) * width, np.where(np.isfinite(lv), lv, 0.0), width=width, color=col,
               label=f"{_label(res)} ({d['level_dba']:.1f} dB(A) overall)")
    if results:
        for fm in results[0].nvh["modes"]["freq_hz"]:
            a1.axvline(fm, color="0.6", lw=0.6, ls="--")
        a1.set_xlim(200.0, 12000.0)
        names = [f"{v / 1000:g}k" if v >= 1000 else f"{v:g}" for v in results[0].nvh["band_nominal_hz"]]
        a2.set_xticks(np.arange(len(names)))
        a2.set_xticklabels(names, rotation=60, fontsize=8)
        lv = np.concatenate([np.asarray(r.nvh["band_levels_db"]) for r in results])
        lv = lv[np.isfinite(lv)]
        if lv.size:
            a2.set_ylim(max(lv.min() - 10.0, 0.0), lv.max() + 5.0)
        cyc = results[0].nvh.get("cycles") or []
        span = f"cycles {cyc[0]}-{cyc[-1]}" if cyc else "the evaluated cycles"
    else:
        span = "no history"
    a1.set_xlabel("frequency (Hz)")
    a1.set_ylabel("a_liner, RMS per spectral line (m/s²)")
    a1.set_title("liner acceleration spectrum (dashed: the liner modes)", fontsize=10)
    a1.legend(fontsize=8)
    a2.set_xlabel("1/3-octave band centre (Hz)")
    a2.set_ylabel("band level (dB re 1e-6 m/s²)")
    a2.set_title("1/3-octave band levels", fontsize=10)
    a2.legend(fontsize=8, loc="upper left")
    a2.grid(axis="y", lw=0.3)
    fig.suptitle(f"Noise at the liner (energy means over {span}; estimated liner modes, docs/nvh.md)", fontsize=11)
    return fig
