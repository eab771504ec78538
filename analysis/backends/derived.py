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
from pistones.models.kinematics import kinematic_offset, slider_crank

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


def _pin_kinematics(theta: np.ndarray, omega: float, r: float, l: float, d: float = 0.0):
    """``x_pin''`` and ``tan(phi)`` on the history's crank angles; the crank angle of the stored cycles is
    a function of the angle modulo 720 deg, so one cycle's values are computed and repeated when the
    grid is the same every cycle (the output grid), else every sample."""
    n = theta.size
    cyc_rad = 4.0 * np.pi
    if n > 1:
        step = (theta[-1] - theta[0]) / (n - 1)
        per = cyc_rad / step if step > 0 else 0.0
        k = int(round(per))
        if k > 1 and abs(per - k) < 1e-6 * k and n >= k and np.allclose(np.diff(theta), step, rtol=1e-9, atol=1e-12):
            start = int(round((theta[0] % cyc_rad) / step))
            _, _, xdd, tp = slider_crank(np.arange(k) * step, omega, r, l, d)
            idx = (start + np.arange(n)) % k
            return xdd[idx], tp[idx]
    _, _, xdd, tp = slider_crank(theta, omega, r, l, d)
    return xdd, tp


def _blocks(cycles: np.ndarray) -> list[np.ndarray]:
    """Sample indices of each run of consecutive cycle numbers."""
    if cycles.size == 0:
        return []
    cut = np.flatnonzero((np.diff(cycles) != 0) & (np.diff(cycles) != 1)) + 1
    return np.split(np.arange(cycles.size), cut)


def _onset_energy(part: dict, params) -> float:
    """Slap kinetic energy of one cycle (``part``: the cycle's arrays by name): dry corners, or
    asperity-contact onsets of the film."""
    m = params.piston.mass
    if "h_min_TS" in part:
        t = part["time"]
        lim = 4.0 * params.friction.sigma
        out = 0.0
        for side in ("h_min_TS", "h_min_ATS"):
            h = part[side]
            out += liner_model.slap_energy(lim - h, -np.gradient(h, t), m)
        return out
    c = params.contact.clearance
    et, eb = part["e_t"], part["e_b"]
    vt, vb = part["e_t_dot"], part["e_b_dot"]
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
        dt = float(t[idx[-1]] - t[idx[0]]) / (idx.size - 1)        # the uniform output grid
        a[idx] = liner_model.liner_acceleration(params.liner, F_top[idx], F_bot[idx], dt)
    history = history.assign({
        "F_liner_top": ("crank_angle_deg", F_top, {"units": "N", "long_name": "lateral load on the liner at the skirt top (positive towards TS)"}),
        "F_liner_bottom": ("crank_angle_deg", F_bot, {"units": "N", "long_name": "lateral load on the liner at the skirt bottom (positive towards TS)"}),
        "F_liner": ("crank_angle_deg", F_top + F_bot, {"units": "N", "long_name": "F_liner_top + F_liner_bottom"}),
        "a_liner": ("crank_angle_deg", a, {"units": "m/s^2", "long_name": "liner acceleration at the response point (docs/nvh.md)"}),
    })

    e, pis = params.engine, params.piston
    theta = e.omega * t
    xpdd, tan_phi = _pin_kinematics(theta, e.omega, e.crank_radius, e.conrod,
                                     kinematic_offset(params))
    pend = bool(nes and "gamma" in history)
    keys = NVH_METRICS + (HARDWARE_METRICS if pend else HARDWARE_METRICS[:2])
    out = {k: np.full(cycle_metrics.sizes.get("cycle", 0), np.nan) for k in keys}
    bands = []
    # each stored cycle is one contiguous block of the history: its slice, found once
    starts = np.flatnonzero(np.r_[True, cyc[1:] != cyc[:-1]])
    ends = np.r_[starts[1:], cyc.size]
    where = {int(cyc[i]): slice(int(i), int(j)) for i, j in zip(starts, ends)}
    onset_cols = ("time", "h_min_TS", "h_min_ATS") if "h_min_TS" in history else ("e_t", "e_b", "e_t_dot", "e_b_dot")
    cols = {k: history[k].values for k in onset_cols}
    # the hardware cost of every stored cycle in one compiled pass (models/hardware.py)
    zero = np.zeros(t.size)
    arr = {k: (np.asarray(history[k].values, dtype=float) if k in history else zero)   # strided views: no copies
           for k in ("e_t", "e_b", "e_t_ddot", "e_b_ddot", "gamma", "gamma_dot", "gamma_ddot", "F_G", "F_fric")}
    # the centroidal rotor (nes.absorber = "rotor") is the pendulum's formulas with L_t = 0
    arm = 0.0 if params.nes.absorber == "rotor" else params.nes.length
    costs = hardware.cycle_costs(starts.astype(np.int64), ends.astype(np.int64), params.m_t, arm,
                                 pis.mass, e.gravity, pis.a / pis.skirt_length, arr["e_t"], arr["e_b"],
                                 arr["e_t_ddot"], arr["e_b_ddot"], arr["gamma"], arr["gamma_dot"], arr["gamma_ddot"],
                                 xpdd, tan_phi, arr["F_G"], arr["F_fric"],
                                 pend)
    block = {int(cyc[i]): j for j, i in enumerate(starts)}
    for i, c in enumerate(cycle_metrics["cycle"].values):
        sel = where.get(int(c), slice(0, 0))
        if sel.stop - sel.start < 2 or not np.isfinite(a[sel]).all():
            bands.append(None)
            continue
        dt = float(t[sel.stop - 1] - t[sel.start]) / (sel.stop - sel.start - 1)
        nv = liner_model.cycle_nvh(a[sel], dt)
        for k in ("a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a"):
            out[k][i] = nv[k]
        out["slap_energy"][i] = _onset_energy({k: v[sel] for k, v in cols.items()}, params)
        cst = costs[block[int(c)]]
        out["rod_force_peak"][i] = cst[3]
        out["rod_force_peak_change"][i] = cst[3] - cst[4]
        if "pivot_force_peak" in out:
            out["pivot_force_peak"][i], out["pivot_force_mean"][i], out["swing_envelope"][i] = cst[0], cst[1], cst[2]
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
