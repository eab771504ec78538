"""Energy-wavelet cloud of a 3-DOF response (docs/model.md s.7, paper Fig. 20).

The complex-Morlet CWT (:mod:`pistones.analysis.spectral.wavelet`) of the pendulum's relative angle
``gamma - beta`` gives an amplitude per (time, frequency) cell; each cell is placed at
``(E(t), f)`` where ``E = KE + PE`` is docs/model.md s.7's exact energy of the engine-stopped model
(:func:`pistones.models.energy.model_energy`, gravity on, contact potential included), and
shaded by its amplitude. Overlaid on the grounded-pendulum FEP it shows at which
energies and frequencies the response lives relative to the NNM backbones.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pistones.analysis.spectral.wavelet import CWTResult, frequency_grid, morlet_cwt, resample_uniform
from pistones.models.energy import lateral_coordinates, model_energy
from pistones.models.params import Params

#: what the cloud's energy axis shows (for plot labels)
ENERGY_LABEL = "E = KE + PE of the engine-stopped 3-DOF model (docs/model.md s.7 exact form, gravity and contact incl.)"


@dataclass(frozen=True)
class EnergyWaveletCloud:
    """Scalogram cells mapped to energy.

    Attributes
    ----------
    time : ndarray, shape (nt,)
        Times of the analysed (resampled) record (s).
    energy : ndarray, shape (nt,)
        ``E(t)`` (J), see :data:`ENERGY_LABEL`.
    frequency_hz : ndarray, shape (nf,)
    amplitude : ndarray, shape (nf, nt)
        CWT amplitude of ``gamma - beta`` (rad).
    inside_coi : ndarray of bool, shape (nf, nt)
        Cells free of edge effects; plots show only these.
    cwt : CWTResult
    signal : str
        What was transformed.
    params : Params
    """

    time: np.ndarray
    energy: np.ndarray
    frequency_hz: np.ndarray
    amplitude: np.ndarray
    inside_coi: np.ndarray
    cwt: CWTResult
    signal: str
    params: Params


def energy_wavelet_cloud(history, params: Params, *, f_min: float = 1.0, f_max: float = 500.0, n_freq: int = 160,
                         skip_cycles: int = 1, bandwidth: float = 1.5, center: float = 1.0) -> EnergyWaveletCloud:
    """Build the cloud from a 3-DOF time history (``simulate(..., nes=True, store="all")``).

    Parameters
    ----------
    history : xarray.Dataset
        With ``time``, ``e_t``, ``e_b``, ``gamma`` and their ``_dot`` rates along ``crank_angle_deg``.
    params : Params
        The parameters of the run (energy and geometry).
    f_min, f_max : float
        Frequency range of the CWT (Hz); the record is resampled (anti-aliased) to ``20 f_max``
        (pywt's sampled wavelet loses a few % of amplitude below ~10 samples per period).
    n_freq : int
        Log-spaced analysis frequencies.
    skip_cycles : int
        Leading cycles left out (the start from rest is a transient).
    bandwidth, center : float
        Morlet ``B``, ``C``.
    """
    h = history
    if "cycle" in h.coords and skip_cycles > 0:
        h = h.where(h["cycle"] > h["cycle"].min() + skip_cycles - 1, drop=True)
    t = np.asarray(h["time"], float)
    if t.size < 16:
        raise ValueError("history too short for a wavelet transform")
    steps = np.diff(t)
    if np.ptp(steps) > 1e-6 * steps.mean():
        raise ValueError("history is not uniformly sampled in time (stored cycles must be consecutive)")
    et, eb, gam = (np.asarray(h[k], float) for k in ("e_t", "e_b", "gamma"))
    etd, ebd, gamd = (np.asarray(h[k], float) for k in ("e_t_dot", "e_b_dot", "gamma_dot"))
    ke, pe = model_energy(et, eb, gam, etd, ebd, gamd, params, nes=True, gravity=True)
    beta = lateral_coordinates(et, eb, params)[1]
    tr, rel = resample_uniform(t, gam - beta, 1.0 / (20.0 * f_max))
    # E(t) is taken at the resampled instants, not low-pass filtered: the filter would ring
    # below zero where E drops quickly (impacts), and a cell's energy is the state's energy
    energy = np.interp(tr, t, ke + pe)
    cwt = morlet_cwt(rel - rel.mean(), tr[1] - tr[0], frequency_grid(f_min, f_max, n_freq),
                     bandwidth=bandwidth, center=center)
    return EnergyWaveletCloud(tr, energy, cwt.frequency_hz, cwt.amplitude, cwt.inside_coi, cwt,
                              "gamma - beta (rad)", params)
