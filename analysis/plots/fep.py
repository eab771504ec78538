"""Frequency-energy plots (FEP) of NNM branches and the energy-wavelet cloud (paper Fig. 20).

Functions take result objects (:class:`pistones.nnm.branch.Branch`,
:class:`pistones.analysis.spectral.cloud.EnergyWaveletCloud`) and an optional ``ax``, and return the figure;
nothing here computes or shows.
"""
from __future__ import annotations

import textwrap

import numpy as np


def _axes(ax, figsize=(7.0, 4.8)):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    return ax.figure, ax


#: what the energy axis of an NNM branch is (the unit is in the axis label)
NNM_ENERGY = "kinetic + potential energy of the periodic orbit"


def plot_branches(branches, *, labels=None, ax=None, energy_label=NNM_ENERGY, title=None):
    """FEP: frequency (Hz) against energy (J, log axis); stable points solid, unstable dashed-marked."""
    fig, ax = _axes(ax)
    labels = labels or [f"{b.system} mode {b.mode}" for b in branches]
    for b, lab in zip(branches, labels):
        if not b.n_points:
            continue
        (line,) = ax.semilogx(b.energy, b.frequency_hz, "-", lw=1.6, label=lab)
        unstable = ~b.stable
        if unstable.any():
            ax.semilogx(b.energy[unstable], b.frequency_hz[unstable], "x", ms=4, color=line.get_color())
    if any((~b.stable).any() for b in branches if b.n_points):
        ax.plot([], [], "kx", ms=4, label="unstable (Floquet)")
    ax.set_xlabel(f"energy E (J): {energy_label}")
    ax.set_ylabel("frequency (Hz)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def plot_cloud(cloud, *, ax=None, max_cells: int = 200_000, cmap="Greys", threshold: float = 0.02):
    """Scatter each edge-free CWT cell at (E(t), f) shaded by its amplitude (largest drawn last).

    Cells below ``threshold`` x the maximum amplitude are left out (they would only grey the
    whole energy range); ``max_cells`` thins the rest evenly for speed.
    """
    from pistones.analysis.spectral.cloud import ENERGY_LABEL

    fig, ax = _axes(ax)
    amp = np.where(cloud.inside_coi, cloud.amplitude, np.nan)
    e = np.broadcast_to(cloud.energy[None, :], amp.shape)
    f = np.broadcast_to(cloud.frequency_hz[:, None], amp.shape)
    keep = np.isfinite(amp) & (amp >= threshold * np.nanmax(amp))
    a, e, f = amp[keep], e[keep], f[keep]
    if a.size > max_cells:
        sel = np.linspace(0, a.size - 1, max_cells).astype(int)
        a, e, f = a[sel], e[sel], f[sel]
    order = np.argsort(a)
    sc = ax.scatter(e[order], f[order], c=a[order] / np.nanmax(amp), s=2, cmap=cmap, vmin=0, vmax=1,
                    linewidths=0, rasterized=True)
    ax.set_xscale("log")
    cb = fig.colorbar(sc, ax=ax, pad=0.01)
    cb.set_label(f"CWT amplitude of {cloud.signal} / max")
    ax.set_xlabel(textwrap.fill(f"energy E (J): {ENERGY_LABEL}", 100), fontsize=8)
    ax.set_ylabel("frequency (Hz)")
    return fig


def plot_fep_with_cloud(branches, cloud, *, labels=None, title=None, ax=None, f_max=None):
    """Paper Fig. 20: grounded-pendulum backbones over the energy-wavelet cloud."""
    from pistones.analysis.spectral.cloud import ENERGY_LABEL

    fig, ax = _axes(ax, figsize=(8.0, 5.4))
    plot_cloud(cloud, ax=ax)
    plot_branches(branches, labels=labels, ax=ax,
                  energy_label="NNM: grounded-pendulum energy; cloud: " + ENERGY_LABEL)
    # the energy definitions are long: wrapped, so the label fits the figure instead of being cut off
    ax.set_xlabel(textwrap.fill(ax.get_xlabel(), 120), fontsize=7)
    ax.set_ylim(0, f_max if f_max is not None else float(cloud.frequency_hz.max()))
    if title:
        ax.set_title(title, fontsize=10)
    return fig
