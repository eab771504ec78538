"""Plots of simulation results (paper Figs 2, 15, 16 and the excitation).

Each function takes :class:`~pistones.analysis.backends.result.SimulationResult` objects, returns
a matplotlib Figure and never solves or shows anything.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pistones.analysis.plots.labels import METRIC_NAMES, metric_label  # noqa: E402

STYLE = {False: dict(color="black", lw=0.8, label="2-DOF (no NES)"),
         True: dict(color="tab:red", lw=0.8, label="3-DOF (NES)")}


def _edited_script(res):
    """The file name of an edited (not shipped) model script the run used, else None."""
    from pathlib import Path

    import pistones.models

    script = (res.model_record or {}).get("script")
    if not script or Path(script).resolve().parent == Path(pistones.models.__file__).resolve().parent:
        return None
    return Path(script).name


def _label(res):
    """Legend entry: the model and its pendulum design, as built (an edited script's own values and name)."""
    rec = res.model_record or {}
    script = _edited_script(res)
    built = rec.get("built", {}) if script else {}
    if res.nes:
        n = res.params.nes
        eps, kt, ct = n.mass_ratio, n.k_t, n.c_t
        if "nes.m_t" in built and "piston.m_pis" in built:
            eps = 100.0 * built["nes.m_t"] / (built["piston.m_pis"] + built.get("piston.m_pin", res.params.piston.m_pin))
            kt, ct = built.get("nes.k_t", kt), built.get("nes.c_t", ct)
        text = f"{res.label} ({eps:.3g} %, k_t {kt:g}, c_t {ct:g})"
    else:
        text = "2-DOF (no NES)"
    return f"{text}, {script}" if script else text


def last_cycles(res, n: int = 3):
    """The history restricted to the last ``n`` stored cycles."""
    h = res.history
    cycles = np.unique(h["cycle"].values)
    return h.isel(crank_angle_deg=np.isin(h["cycle"].values, cycles[-n:]))


def _n_shown(results, n: int) -> int:
    """How many cycles the plots show: ``n``, or fewer if a run stored fewer (a short run)."""
    stored = [np.unique(r.history["cycle"].values).size for r in results if r.history is not None]
    return min([n, *stored])


def _cycles_text(n: int) -> str:
    return "last cycle" if n == 1 else f"last {n} cycles"


def _overlay(results, variables, ylabels, scale, title, n_cycles=3):
    fig, axes = plt.subplots(len(variables), 1, figsize=(10, 2.6 * len(variables)), sharex=True,
                             constrained_layout=True)
    axes = np.atleast_1d(axes)
    for res in results:
        h = last_cycles(res, n_cycles)
        th = h["crank_angle_deg"].values
        for ax, var in zip(axes, variables):
            ax.plot(th, h[var].values * scale, **{**STYLE[res.nes], "label": _label(res)})
    for ax, yl in zip(axes, ylabels):
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    if variables[0] in ("e_t", "e_b"):
        c = results[0].params.contact.clearance * scale
        for ax in axes:
            ax.axhline(c, color="grey", ls="--", lw=0.6)
            ax.axhline(-c, color="grey", ls="--", lw=0.6)
    axes[-1].set_xlabel("crank angle (deg, 0 = first firing TDC)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    return fig


def plot_eccentricities(results, n_cycles: int = 3):
    """e_t and e_b over the last cycles (paper Fig 15); dashed lines mark the clearance."""
    shown = _cycles_text(_n_shown(results, n_cycles))
    return _overlay(results, ["e_t", "e_b"], ["e_t (µm)", "e_b (µm)"], 1e6,
                    f"Skirt eccentricities, {shown} (TS positive)", n_cycles)


def plot_accelerations(results, n_cycles: int = 3):
    """e_t'' and e_b'' over the last cycles (paper Fig 16)."""
    shown = _cycles_text(_n_shown(results, n_cycles))
    return _overlay(results, ["e_t_ddot", "e_b_ddot"], ["d²e_t/dt² (m/s²)", "d²e_b/dt² (m/s²)"], 1.0,
                    f"Skirt accelerations, {shown}", n_cycles)


def spectra(res, n_cycles: int = 3):
    """Amplitude spectra of e_p (m) and beta (rad) over the last cycles, Hann-windowed (Welch).

    Welch's estimate (:func:`scipy.signal.welch`) with Hann-windowed segments of one engine
    cycle (720 deg) overlapping by half: the window removes the leakage a plain FFT of a
    non-periodic record spreads over the spectrum, and averaging the segments lowers the
    variance. ``scaling="spectrum"`` gives the squared RMS per bin, so ``sqrt(2 P)`` is the
    amplitude (m, rad) of a sinusoid at that frequency.

    Returns
    -------
    f : ndarray
        Frequency (Hz); resolution one cycle frequency, ``rpm / 120``.
    a_ep, a_beta : ndarray
        Amplitudes of the pin translation (m) and of the tilt (rad).
    """
    from scipy.signal import welch

    h = last_cycles(res, n_cycles)
    p = res.params.piston
    e_t, e_b = h["e_t"].values, h["e_b"].values
    ep = (1 - p.a / p.skirt_length) * e_t + (p.a / p.skirt_length) * e_b
    beta = (e_t - e_b) / p.skirt_length
    t = h["time"].values
    dt = float(np.median(np.diff(t)))
    per_cycle = int(round(120.0 / res.rpm / dt))          # samples in one 720-deg cycle
    nseg = max(8, min(t.size, per_cycle))
    amp = lambda x: welch(x, fs=1.0 / dt, window="hann", nperseg=nseg, noverlap=nseg // 2,  # noqa: E731
                          detrend="constant", scaling="spectrum")
    f, p_ep = amp(ep)
    _, p_b = amp(beta)
    return f, np.sqrt(2.0 * p_ep), np.sqrt(2.0 * p_b)


def plot_spectra(results, n_cycles: int = 3, fmax: float = 2000.0):
    """Windowed spectra of the pin translation e_p and the tilt beta on a log frequency axis (paper Fig 2)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True, constrained_layout=True)
    fmin = None
    for res in results:
        f, a_ep, a_b = spectra(res, n_cycles)
        sel = (f > 0) & (f <= fmax)
        if not sel.any():
            # a record too short for a bin below fmax (a run that failed early): nothing to draw for it
            continue
        fmin = f[sel][0] if fmin is None else min(fmin, f[sel][0])
        axes[0].loglog(f[sel], a_ep[sel] * 1e6, **{**STYLE[res.nes], "label": _label(res)})
        axes[1].loglog(f[sel], a_b[sel] * 1e3, **{**STYLE[res.nes], "label": _label(res)})
    rpm = results[0].rpm
    if fmin is None:
        fmin = rpm / 120.0
        axes[0].text(0.5, 0.5, "no spectrum: the record is shorter than one bin below "
                     f"{fmax:g} Hz (a run that stopped early)", transform=axes[0].transAxes, ha="center")
        axes[0].set_xscale("log")
    for ax in axes:
        for k in range(1, int(fmax / (rpm / 60.0)) + 1):
            ax.axvline(k * rpm / 60.0, color="grey", lw=0.4, alpha=0.5)
        ax.grid(alpha=0.3, which="both")
        ax.set_xlim(fmin, fmax)
    axes[0].set_ylabel("amplitude of e_p (µm)")
    axes[1].set_ylabel("amplitude of β (mrad)")
    axes[1].set_xlabel("frequency (Hz, log); grey lines: engine orders (multiples of the crank frequency)")
    axes[0].set_title(f"Spectra of the secondary motion at {rpm:g} rpm: Welch, Hann window of one cycle, "
                      f"{_cycles_text(_n_shown(results, n_cycles))}", fontsize=10)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=8)
    return fig


def plot_excitation(res, cycle: int | None = None):
    """Cylinder pressure, gas force and rod side force over one cycle."""
    h = res.history
    cyc = int(h["cycle"].values[-1]) if cycle is None else cycle
    h = h.isel(crank_angle_deg=h["cycle"].values == cyc)
    th = h["cycle_angle_deg"].values
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True, constrained_layout=True)
    axes[0].plot(th, h["pressure"].values / 1e5, color="tab:blue")
    axes[0].set_ylabel("cylinder pressure (bar)")
    k = int(np.argmax(h["pressure"].values))
    axes[0].set_title(f"Excitation, cycle {cyc}: peak {h['pressure'].values[k] / 1e5:.1f} bar at {th[k]:.1f} deg "
                      f"({res.pressure_source})")
    axes[1].plot(th, h["F_side"].values / 1e3, color="tab:green", label="rod side force R_x tan φ")
    axes[1].plot(th, h["F_G"].values / 1e3 / 10.0, color="tab:blue", lw=0.7, label="gas force / 10")
    axes[1].set_ylabel("force (kN)")
    axes[1].set_xlabel("crank angle in the cycle (deg, 0 = firing TDC)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xticks(np.arange(0, 721, 90))
    return fig


def plot_cycle_metrics(results, keys=("noi_top", "noi_bottom", "et_acc_max", "eb_acc_min")):
    """Each metric per cycle: the response does not settle, so look at the scatter.

    With an NES run among ``results`` the pendulum's swing ``gamma_amplitude`` is added, so a
    parametrically unstable design (one that starts to swing) shows at a glance.
    """
    if any("gamma_amplitude" in r.cycle_metrics for r in results) and "gamma_amplitude" not in keys:
        keys = (*keys, "gamma_amplitude")
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 2.2 * len(keys)), sharex=True, constrained_layout=True)
    for res in results:
        cm = res.cycle_metrics
        for ax, k in zip(axes, keys):
            if k in cm:
                ax.plot(cm["cycle"].values, cm[k].values, marker=".", **{**STYLE[res.nes], "label": _label(res)})
    for ax, k in zip(axes, keys):
        ax.set_ylabel(metric_label(k, short=True), fontsize=8)
        ax.set_title(METRIC_NAMES.get(k, k), fontsize=8, loc="left")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("cycle")
    axes[0].legend(fontsize=8)
    fig.suptitle("Per-cycle metrics (the response does not settle: read the scatter)", fontsize=10)
    return fig
