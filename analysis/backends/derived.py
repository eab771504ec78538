"""Quantities every backend derives from its recorded history: the noise at the liner and the NES's
hardware cost (docs/nvh.md; the physics is in :mod:`pistones.models.liner` and
:mod:`pistones.models.hardware`).

:func:`add_derived` is called by each backend on the history of the cycles it kept (the stored and
the evaluated ones, before the history is cut to the stored cycles), so the metrics exist for every
evaluated cycle whatever ``store`` is. It adds

- history variables ``F_liner_top``, ``F_liner_bottom``, ``F_liner`` (N, positive as ``e``) and
  ``a_liner`` (m/s^2, the liner's response point);
- per-cycle metrics :data:`NVH_METRICS` and :data:`HARDWARE_METRICS` (the pendulum's only on NES
  runs);
- the ``nvh`` document of ``summary.json``: band levels and spectrum over the statistics cycles.

Each contiguous block of kept cycles is integrated from rest; the ringing carried over from the
cycle before the block (decay time ``1/(zeta w)``, 4.2 ms for the lowest default mode against a
40 ms cycle at 3000 rpm) is left out of the block's first cycle only.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from pistones.models import hardware, liner as liner_model
from pistones.models.kinematics import slider_crank

#: per-cycle noise metrics: RMS and peak of a_liner (m/s^2), its 250 Hz - 10 kHz level (dB and dB(A)
#: re 1e-6 m/s^2) and the slap kinetic energy (J)
NVH_METRICS = ("a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a", "slap_energy")
#: per-cycle hardware cost: the rod's peak axial load and its change from the pendulum's mass (N), the
#: pivot reaction's peak and mean (N) and the bob's largest distance from the cylinder axis (m)
HARDWARE_METRICS = ("rod_force_peak", "rod_force_peak_change", "pivot_force_peak", "pivot_force_mean",
                    "swing_envelope")
DERIVED_UNITS = {"a_liner_rms": "m/s^2", "a_liner_peak": "m/s^2", "a_liner_level": "dB re 1e-6 m/s^2",
                 "a_liner_level_a": "dB(A) re 1e-6 m/s^2", "slap_energy": "J", "rod_force_peak": "N",
                 "rod_force_peak_change": "N", "pivot_force_peak": "N", "pivot_force_mean": "N",
                 "swing_envelope": "m"}
#: the summary's spectrum stops here (Hz): above the 10 kHz band's upper edge
SPECTRUM_MAX_HZ = 11500.0
HISTORY_UNITS = {"F_liner_top": "N", "F_liner_bottom": "N", "F_liner": "N", "a_liner": "m/s^2"}


def _blocks(cycles: np.ndarray) -> list[np.ndarray]:
    """Sample indices of each run of consecutive cycle numbers."""
    if cycles.size == 0:
        return []
    cut = np.flatnonzero((np.diff(cycles) != 0) & (np.diff(cycles) != 1)) + 1
    return np.split(np.arange(cycles.size), cut)


def _onset_energy(part: xr.Dataset, params) -> float:
    """Slap kinetic energy of one cycle: dry corners, or asperity-contact onsets of the film."""
    m = params.piston.mass
    if "h_min_TS" in part:
        t = part["time"].values
        lim = 4.0 * params.friction.sigma
        out = 0.0
        for side in ("h_min_TS", "h_min_ATS"):
            h = part[side].values
            out += liner_model.slap_energy(lim - h, -np.gradient(h, t), m)
        return out
    c = params.contact.clearance
    et, eb = part["e_t"].values, part["e_b"].values
    vt, vb = part["e_t_dot"].values, part["e_b_dot"].values
    return (liner_model.slap_energy(et - c, vt, m) + liner_model.slap_energy(-et - c, -vt, m)
            + liner_model.slap_energy(eb - c, vb, m) + liner_model.slap_energy(-eb - c, -vb, m))


def add_derived(cycle_metrics: xr.Dataset, history: xr.Dataset | None, params, nes: bool
                ) -> tuple[xr.Dataset, xr.Dataset | None, dict[str, Any]]:
    """The liner's response and the hardware cost of a run (module docstring).

    Parameters
    ----------
    cycle_metrics : xarray.Dataset
        Per-cycle metrics over ``cycle`` (the evaluated cycles).
    history : xarray.Dataset or None
        The kept cycles' history (``time``, ``e_t``, ``e_b`` and their rates and accelerations,
        ``f_A`` .. ``f_D``, ``F_G``; ``gamma`` and its rates on NES runs).
    params : Params
    nes : bool

    Returns
    -------
    cycle_metrics, history, nvh
        With the new metrics (NaN on cycles not in the history) and history variables, and the
        ``nvh`` document (empty without a history).
    """
    if history is None or "f_A" not in history or history.sizes.get("crank_angle_deg", 0) < 2:
        return cycle_metrics, history, {}
    cyc = history["cycle"].values
    t = history["time"].values
    F_top, F_bot = liner_model.liner_loads(*(history[k].values for k in ("f_A", "f_B", "f_C", "f_D")))
    a = np.full(t.size, np.nan)
    for idx in _blocks(cyc):
        if idx.size < 2:
            continue
        dt = float(np.median(np.diff(t[idx])))
        a[idx] = liner_model.liner_acceleration(params.liner, F_top[idx], F_bot[idx], dt)
    history = history.assign({
        "F_liner_top": ("crank_angle_deg", F_top, {"units": "N", "long_name": "lateral load on the liner at the skirt top (positive towards TS)"}),
        "F_liner_bottom": ("crank_angle_deg", F_bot, {"units": "N", "long_name": "lateral load on the liner at the skirt bottom (positive towards TS)"}),
        "F_liner": ("crank_angle_deg", F_top + F_bot, {"units": "N", "long_name": "F_liner_top + F_liner_bottom"}),
        "a_liner": ("crank_angle_deg", a, {"units": "m/s^2", "long_name": "liner acceleration at the response point (docs/nvh.md)"}),
    })

    e, pis = params.engine, params.piston
    g = e.gravity
    theta = e.omega * t
    _, _, xpdd, tan_phi = slider_crank(theta, e.omega, e.crank_radius, e.conrod)
    fric = history["F_fric"].values if "F_fric" in history else 0.0
    pend_x = 0.0
    if nes and "gamma" in history:
        L, lam = params.nes.length, pis.a / pis.skirt_length
        epdd = (1.0 - lam) * history["e_t_ddot"].values + lam * history["e_b_ddot"].values
        gam, gd, gdd = (history[k].values for k in ("gamma", "gamma_dot", "gamma_ddot"))
        Rz, Rx = hardware.pivot_reaction(params.m_t, L, g, epdd, xpdd, gam, gd, gdd)
        pend_x = Rx
        ep = (1.0 - lam) * history["e_t"].values + lam * history["e_b"].values
        zm = hardware.bob_lateral(ep, L, gam)
        pivot = np.hypot(Rz, Rx)
    rod = hardware.rod_force(history["F_G"].values, pis.mass, g, xpdd, tan_phi, pend_x, fric)
    rod0 = hardware.rod_force(history["F_G"].values, pis.mass, g, xpdd, tan_phi, 0.0, fric)

    keys = NVH_METRICS + (HARDWARE_METRICS if nes and "gamma" in history else HARDWARE_METRICS[:2])
    out = {k: np.full(cycle_metrics.sizes.get("cycle", 0), np.nan) for k in keys}
    bands = []
    for i, c in enumerate(cycle_metrics["cycle"].values):
        sel = np.flatnonzero(cyc == c)
        if sel.size < 2 or not np.isfinite(a[sel]).all():
            bands.append(None)
            continue
        dt = float(np.median(np.diff(t[sel])))
        nv = liner_model.cycle_nvh(a[sel], dt)
        for k in ("a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a"):
            out[k][i] = nv[k]
        out["slap_energy"][i] = _onset_energy(history.isel(crank_angle_deg=sel), params)
        out["rod_force_peak"][i] = float(np.max(np.abs(rod[sel])))
        out["rod_force_peak_change"][i] = out["rod_force_peak"][i] - float(np.max(np.abs(rod0[sel])))
        if "pivot_force_peak" in out:
            out["pivot_force_peak"][i] = float(np.max(pivot[sel]))
            out["pivot_force_mean"][i] = float(np.mean(pivot[sel]))
            out["swing_envelope"][i] = float(np.max(np.abs(zm[sel])))
        keep = nv["freq"] <= SPECTRUM_MAX_HZ
        bands.append((nv["band_ms"], nv["freq"][keep], nv["ms"][keep]))
    cycle_metrics = cycle_metrics.assign({k: ("cycle", v) for k, v in out.items()})
    return cycle_metrics, history, _nvh_document(cycle_metrics, bands, params)


def _nvh_document(cycle_metrics: xr.Dataset, bands: list, params) -> dict[str, Any]:
    """Band levels and spectrum over the statistics cycles (energy means over the cycles)."""
    n = params.run.stat_cycles
    pairs = [(int(c), b) for c, b in list(zip(cycle_metrics["cycle"].values, bands))[-n:] if b is not None]
    if not pairs:
        return {}
    cycles = [c for c, _ in pairs]
    ms = np.mean(np.vstack([b[0] for _, b in pairs]), axis=0)
    freq = pairs[0][1][1]
    same = [b[2] for _, b in pairs if b[1].size == freq.size]
    line_rms = np.sqrt(np.mean(np.vstack(same), axis=0))
    fm = liner_model.band_centres()
    lvl = liner_model.level_db(ms)
    lvl_a = lvl + liner_model.a_weighting_db(fm)
    return {"cycles": cycles, "reference": "dB re 1e-6 m/s^2 (ISO 1683); 1/3-octave bands, IEC 61260-1 base 10",
            "band_nominal_hz": list(liner_model.BAND_NOMINAL), "band_centre_hz": [float(x) for x in fm],
            "band_levels_db": [float(x) for x in lvl], "band_levels_dba": [float(x) for x in lvl_a],
            "level_db": float(liner_model.level_db(ms.sum())),
            "level_dba": float(liner_model.level_db((ms * 10.0 ** (liner_model.a_weighting_db(fm) / 10.0)).sum())),
            "spectrum_hz": [float(x) for x in freq], "spectrum_rms": [float(x) for x in line_rms],
            "spectrum": "RMS amplitude of each line of a cycle's spectrum (m/s^2), the cycle as one period, "
                        "averaged in energy over the cycles",
            "modes": {k: list(getattr(params.liner, k)) for k in ("freq_hz", "damping", "modal_mass", "shape_top",
                                                                  "shape_bottom", "shape_response")},
            "response": "one-way: the liner's motion does not act back on the piston (docs/nvh.md)"}
