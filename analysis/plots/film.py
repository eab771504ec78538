"""Plots of the skirt oil film: film-thickness and pressure maps of both sides.

Plot functions only: they take :class:`pistones.models.film.SkirtFilmResult` objects
(computed elsewhere, e.g. at chosen crank angles of a run) and return a figure. Nothing
here solves or reads files; nothing calls ``plt.show()``.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["plot_film_maps", "plot_film_convergence", "plot_film_history", "plot_fill_maps", "plot_liner_film"]

_SIDE_LABELS = ("thrust side (TS)", "anti-thrust side (ATS)")


def plot_film_maps(results, labels: Sequence[str] | None = None, *, fig=None,
                   pressure_units: float = 1e6, h_units: float = 1e-6):
    """Film thickness and total pressure ``p + p_a`` over both skirt sides.

    One row per result; columns: TS film thickness, TS pressure, ATS film thickness, ATS
    pressure. Film thickness shares one colour scale; pressure has one per row. Axes: circumferential angle from the side's axis (deg) against the axial
    position from the skirt top (mm, downward as on the piston).

    Parameters
    ----------
    results : SkirtFilmResult or sequence of them
    labels : sequence of str, optional
        Row titles (e.g. ``"theta = 372 deg"``).
    fig : matplotlib.figure.Figure, optional
        Drawn into (cleared) instead of a new figure.
    pressure_units, h_units : float
        Display scales (default MPa and um).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not isinstance(results, (list, tuple)):
        results = [results]
    n = len(results)
    if labels is not None and len(labels) != n:
        raise ValueError(f"{len(labels)} labels for {n} results")
    if fig is None:
        fig = plt.figure(figsize=(13, 2.9 * n + 0.6), constrained_layout=True)
    else:
        fig.clear()
    axes = np.atleast_2d(fig.subplots(n, 4, squeeze=False))
    h_all = np.concatenate([np.ravel(r.h) for r in results]) / h_units
    h_lo, h_hi = float(h_all.min()), float(h_all.max())
    for row, r in enumerate(results):
        # pressure scale per row (loads differ by orders of magnitude along a cycle)
        p_max = float((r.pressure + r.asperity_pressure).max()) / pressure_units
        y_mm = r.y * 1e3
        for side in range(2):
            axis = 0.0 if side == 0 else np.pi
            psi_deg = np.degrees(r.psi[side] - axis)
            ax_h, ax_p = axes[row, 2 * side], axes[row, 2 * side + 1]
            mh = ax_h.pcolormesh(psi_deg, y_mm, (r.h[side] / h_units).T, shading="gouraud",
                                 vmin=h_lo, vmax=h_hi, cmap="viridis")
            mp = ax_p.pcolormesh(psi_deg, y_mm, ((r.pressure[side] + r.asperity_pressure[side]) / pressure_units).T,
                                 shading="gouraud", vmin=0.0, vmax=max(p_max, 1e-12), cmap="inferno")
            for ax in (ax_h, ax_p):
                ax.invert_yaxis()
                ax.set_xlabel("angle from side axis (deg)")
            ax_h.set_ylabel("from skirt top (mm)")
            name = _SIDE_LABELS[side]
            w = r.loads.get("W_TS" if side == 0 else "W_ATS", float("nan"))
            ax_h.set_title(f"{name}: h (um), min {r.loads.get('h_min_TS' if side == 0 else 'h_min_ATS', np.nan) * 1e6:.2f}",
                           fontsize=9)
            ax_p.set_title(f"p + p_a (MPa), W = {w:.0f} N", fontsize=9)
            if row == n - 1:
                fig.colorbar(mh, ax=ax_h, orientation="horizontal", shrink=0.8)
            fig.colorbar(mp, ax=ax_p, orientation="vertical", shrink=0.9)
        if labels is not None:
            axes[row, 0].annotate(labels[row], (0.0, 1.18), xycoords="axes fraction", fontsize=10,
                                  fontweight="bold")
    return fig


def plot_film_convergence(convergence: dict, *, fig=None):
    """Grid refinement of the film solver: squeeze-load error against grid spacing (log-log).

    Parameters
    ----------
    convergence : dict
        :func:`pistones.analysis.validation.film.convergence_study`'s result (``n``,
        ``rel_error``, ``order``).
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = np.asarray(convergence["n"], float)
    err = np.asarray(convergence["rel_error"], float)
    if fig is None:
        fig = plt.figure(figsize=(5.5, 4), constrained_layout=True)
    else:
        fig.clear()
    ax = fig.subplots()
    ax.loglog(n, err, "o-", label=f"finite volumes (observed order {convergence['order']:.2f})")
    ref = err[0] * (n[0] / n) ** 2                 # the second-order slope through the coarsest point
    ax.loglog(n, ref, "k--", lw=0.8, label="second order")
    ax.set_xlabel("intervals along the short plate side")
    ax.set_ylabel("relative error of the squeeze load")
    ax.set_title("Squeeze film between parallel plates: grid refinement", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_film_history(results, *, fig=None):
    """A wet run's film over its last cycle: minimum film, side loads and friction force.

    Parameters
    ----------
    results : SimulationResult or sequence of them
        Wet runs with a stored history (variables ``h_min_TS``, ``h_min_ATS``, ``W_TS``,
        ``W_ATS``, ``F_fric``); one line style per run (e.g. 2-DOF and 3-DOF).
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not isinstance(results, (list, tuple)):
        results = [results]
    if fig is None:
        fig = plt.figure(figsize=(10, 8), constrained_layout=True)
    else:
        fig.clear()
    ax_h, ax_w, ax_f = fig.subplots(3, 1, sharex=True)
    styles = ("-", "--", ":")
    for k, r in enumerate(results):
        h = r.history
        last = h.where(h["cycle"] == int(h["cycle"].max()), drop=True)
        ang = last["cycle_angle_deg"].values
        name = "3-DOF NES" if r.nes else "2-DOF"
        ls = styles[k % len(styles)]
        ax_h.plot(ang, last["h_min_TS"].values * 1e6, ls, color="C0", lw=1, label=f"TS, {name}")
        ax_h.plot(ang, last["h_min_ATS"].values * 1e6, ls, color="C1", lw=1, label=f"ATS, {name}")
        ax_w.plot(ang, last["W_TS"].values, ls, color="C0", lw=1, label=f"TS, {name}")
        ax_w.plot(ang, last["W_ATS"].values, ls, color="C1", lw=1, label=f"ATS, {name}")
        ax_f.plot(ang, last["F_fric"].values, ls, color="C2", lw=1, label=name)
    sigma = results[0].params.friction.sigma * 1e6
    ax_h.axhline(4 * sigma, color="0.4", lw=0.7, ls="--")
    ax_h.annotate("asperity contact begins (h = 4 sigma)", (5, 4 * sigma), fontsize=8, color="0.3",
                  va="bottom")
    ax_h.set_ylabel("minimum film (um)")
    ax_w.set_ylabel("side load, film + asperities (N)")
    ax_f.set_ylabel("friction force on the piston, + up (N)")
    ax_f.set_xlabel("crank angle in the last cycle (deg, 0 = firing TDC)")
    for ax in (ax_h, ax_w, ax_f):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2, loc="upper right")
        ax.set_xlim(0, 720)
    ax_h.set_title("Skirt oil film over the last cycle", fontsize=10)
    return fig


def plot_fill_maps(snapshots, *, fig=None, pressure_units: float = 1e6):
    """Film pressure and fill fraction over both skirt sides at chosen crank angles (mass-conserving film).

    Parameters
    ----------
    snapshots : sequence of (str, dict)
        :func:`pistones.analysis.backends.film_snapshots.fill_snapshots`: a label and the fields
        ``psi``, ``y``, ``pressure`` (Pa) and ``fill`` (-) of each angle.
    fig : matplotlib.figure.Figure, optional
    pressure_units : float
        Display scale (default MPa).

    Returns
    -------
    matplotlib.figure.Figure
        One row per angle; columns TS pressure, TS fill fraction, ATS pressure, ATS fill fraction
        (fill on one 0..1 scale; 1 is a full film, below 1 a ruptured or starved one; the top and bottom rows
        are the ends' fill set from the liner, the circumferential edges, which hold no oil, blank).
    """
    import matplotlib.pyplot as plt

    n = len(snapshots)
    if fig is None:
        fig = plt.figure(figsize=(13, 2.9 * n + 0.6), constrained_layout=True)
    else:
        fig.clear()
    axes = np.atleast_2d(fig.subplots(n, 4, squeeze=False))
    for row, (label, r) in enumerate(snapshots):
        y_mm = r["y"] * 1e3
        p_max = float(r["pressure"].max()) / pressure_units
        for side in range(2):
            axis = 0.0 if side == 0 else np.pi
            psi_deg = np.degrees(r["psi"][side] - axis)
            ax_p, ax_f = axes[row, 2 * side], axes[row, 2 * side + 1]
            mp = ax_p.pcolormesh(psi_deg, y_mm, (r["pressure"][side] / pressure_units).T, shading="gouraud",
                                 vmin=0.0, vmax=max(p_max, 1e-12), cmap="inferno")
            mf = ax_f.pcolormesh(psi_deg, y_mm, r["fill"][side].T, shading="nearest", vmin=0.0, vmax=1.0,
                                 cmap="Blues")
            for ax in (ax_p, ax_f):
                ax.invert_yaxis()
                ax.set_xlabel("angle from side axis (deg)")
            ax_p.set_ylabel("from skirt top (mm)")
            ax_p.set_title(f"{_SIDE_LABELS[side]}: p (MPa), max {float(r['pressure'][side].max()) / pressure_units:.3g}",
                           fontsize=9)
            ax_f.set_title(f"fill fraction, min {float(np.nanmin(r['fill'][side])):.2f}", fontsize=9)
            fig.colorbar(mp, ax=ax_p, orientation="vertical", shrink=0.9)
            if row == n - 1:
                fig.colorbar(mf, ax=ax_f, orientation="horizontal", shrink=0.8)
        axes[row, 0].annotate(label, (0.0, 1.18), xycoords="axes fraction", fontsize=10, fontweight="bold")
    return fig


def plot_liner_film(results, *, fig=None):
    """The liner's oil film along the stroke at the runs' end (liner-film supply), both sides.

    Parameters
    ----------
    results : SimulationResult or sequence of them
        Runs with ``film_state["liner"]`` (``lube.supply = "liner-film"``); others are skipped.

    Returns
    -------
    matplotlib.figure.Figure
        Liner film (um) against the liner position (mm, up from the crank axis), TS and ATS, the
        initial film ``lube.liner_film`` dashed and the range the skirt covers shaded.
    """
    import matplotlib.pyplot as plt

    from pistones.models.film.supply import pin_travel

    if not isinstance(results, (list, tuple)):
        results = [results]
    results = [r for r in results if "liner" in r.film_state]
    if fig is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True, constrained_layout=True)
    else:
        fig.clear()
        axes = fig.subplots(1, 2, sharey=True)
    for r in results:
        x_mm = r.film_state["liner_x"] * 1e3
        for side in range(2):
            axes[side].plot(x_mm, r.film_state["liner"][side] * 1e6, lw=1.2,
                            label=f"{r.label}, after {r.cycles} cycle{'' if r.cycles == 1 else 's'}")
    if results:
        p = results[0].params
        lo, hi = pin_travel(p)
        a, ls = p.piston.a, p.piston.skirt_length
        for side in range(2):
            ax = axes[side]
            ax.axhline(p.lube.liner_film * 1e6, ls="--", color="0.4", lw=0.9, label="initial (lube.liner_film)")
            ax.axvspan((lo + a - ls) * 1e3, (hi + a) * 1e3, color="0.9", zorder=0, label="swept by the skirt")
            ax.set_xlabel("liner position above the crank axis (mm)")
            ax.set_title(_SIDE_LABELS[side], fontsize=10)
        axes[0].set_ylabel("liner oil film (um)")
        axes[0].legend(fontsize=8)
    return fig
