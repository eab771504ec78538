"""Complex-Morlet continuous wavelet transform (PyWavelets), with its frequency axis,
amplitude normalisation and cone of influence made explicit.

PyWavelets' ``cmorB-C`` wavelet is ``psi(t) = (pi B)^-1/2 exp(-t^2/B) exp(2j pi C t)``
(``B`` bandwidth, ``C`` centre frequency, both per unit of ``t``). ``pywt.cwt`` returns, at
scale ``s`` (in samples), ``W(s, n) = s^-1/2 sum_m x_m psi((n - m)/s)`` (it differentiates
the convolution of ``x`` with the integrated wavelet, times ``sqrt(s)``):

- **frequency**: ``psi((t)/s)`` peaks in frequency at ``f = C / (s dt)`` Hz, so for a
  wanted frequency grid ``s = C / (f dt)`` (``pywt.scale2frequency`` gives ``C/s`` cycles per
  sample; we state it directly);
- **amplitude**: ``psi`` integrates to 1, so a tone ``A cos(2 pi f0 t)`` at its matched scale
  gives ``|W| = sqrt(s) A/2``. The ``sqrt(s)`` is the L2 normalisation of pywt; we divide it
  out and double: ``amplitude = 2 |W| / sqrt(s)`` is the tone amplitude, comparable across
  frequencies (with pywt's raw ``|W|``, low frequencies would look stronger);
- **resolution of the sampled wavelet**: pywt tabulates the integrated wavelet on
  ``2^precision`` points over its support ``[-8, 8]`` and reads it at ``k/s`` per sample; if
  ``16 s > 2^precision`` consecutive samples repeat table entries and the kernel becomes a
  comb (spacing ``16 s / 2^precision`` samples) that aliases high-frequency content into low
  frequencies. We pass ``precision >= log2(16 s_max) + 1`` (pywt's default, 12, is only good
  to ``s ~ 256``);
- **cone of influence**: the wavelet power ``|psi(t/s)|^2 = exp(-2 t^2/(B s^2))`` has an
  autocorrelation that decays by ``e`` at ``|t| = sqrt(B) s`` (Torrence & Compo 1998, Sec. 3g,
  for their Morlet ``B = 2``); cells closer than ``sqrt(B) s dt = sqrt(B) C / f`` seconds to
  either end of the record feel the edges and are flagged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CWTResult:
    """A complex-Morlet scalogram.

    Attributes
    ----------
    time : ndarray, shape (nt,)
        Sample times (s).
    frequency_hz : ndarray, shape (nf,)
        Analysis frequencies (Hz).
    scales : ndarray, shape (nf,)
        pywt scales (samples), ``C / (f dt)``.
    coefficients : ndarray of complex, shape (nf, nt)
        Raw ``pywt.cwt`` output (L2-normalised, ``sqrt(scale)`` weighting).
    amplitude : ndarray, shape (nf, nt)
        ``2 |W| / sqrt(s)``: the amplitude of a tone (signal units).
    coi_time : ndarray, shape (nf,)
        Cone-of-influence half-width ``sqrt(B) C / f`` (s).
    inside_coi : ndarray of bool, shape (nf, nt)
        True where the cell is at least ``coi_time`` from both ends (edge-free).
    wavelet : str
        pywt name, ``cmorB-C``.
    """

    time: np.ndarray
    frequency_hz: np.ndarray
    scales: np.ndarray
    coefficients: np.ndarray
    amplitude: np.ndarray
    coi_time: np.ndarray
    inside_coi: np.ndarray
    wavelet: str

    @property
    def frequency_resolution(self) -> np.ndarray:
        """Spacing of the frequency grid at each frequency (Hz), the ridge's resolution."""
        f = self.frequency_hz
        return np.abs(np.gradient(f)) if len(f) > 1 else np.zeros(1)

    def ridge(self):
        """Frequency of maximum amplitude at each time (Hz), NaN outside the cone of influence."""
        amp = np.where(self.inside_coi, self.amplitude, -np.inf)
        idx = np.argmax(amp, axis=0)
        out = self.frequency_hz[idx].astype(float)
        out[~self.inside_coi.any(axis=0)] = np.nan
        return out


def frequency_grid(f_min: float, f_max: float, n: int, *, log: bool = True) -> np.ndarray:
    """``n`` analysis frequencies (Hz) from ``f_min`` to ``f_max``, log- or linearly spaced."""
    if not 0 < f_min < f_max or n < 2:
        raise ValueError(f"need 0 < f_min < f_max and n >= 2, got {f_min!r}, {f_max!r}, {n!r}")
    return np.geomspace(f_min, f_max, n) if log else np.linspace(f_min, f_max, n)


def morlet_cwt(signal, dt: float, frequencies_hz, *, bandwidth: float = 1.5, center: float = 1.0,
               method: str = "fft") -> CWTResult:
    """Complex-Morlet CWT of a uniformly sampled signal at given frequencies.

    Parameters
    ----------
    signal : array_like, shape (nt,)
    dt : float
        Sampling interval (s).
    frequencies_hz : array_like, shape (nf,)
        Analysis frequencies (Hz); each must lie below the Nyquist frequency ``1/(2 dt)``.
    bandwidth, center : float
        Morlet ``B`` and ``C`` (dimensionless); frequency resolution improves with ``B``, time
        resolution worsens. Default ``cmor1.5-1.0``.
    method : str
        ``"fft"`` or ``"conv"`` (pywt).

    Returns
    -------
    CWTResult
    """
    import pywt

    x = np.asarray(signal, float)
    f = np.asarray(frequencies_hz, float)
    if x.ndim != 1 or x.size < 4:
        raise ValueError("signal must be one-dimensional with at least 4 samples")
    if not dt > 0:
        raise ValueError(f"dt = {dt!r}: must be > 0")
    if np.any(f <= 0) or np.any(f >= 0.5 / dt):
        raise ValueError(f"frequencies must lie in (0, Nyquist = {0.5 / dt:g} Hz)")
    name = f"cmor{bandwidth:g}-{center:g}"
    scales = center / (f * dt)
    precision = max(12, int(math.ceil(math.log2(16.0 * scales.max()))) + 1)
    coef, freq_pywt = pywt.cwt(x, scales, name, sampling_period=dt, method=method, precision=precision)
    # pywt's own conversion must agree with ours (guards against a change of convention)
    if not np.allclose(freq_pywt, f, rtol=1e-9):
        raise RuntimeError("pywt scale-to-frequency convention differs from C/(s dt)")
    amplitude = 2.0 * np.abs(coef) / np.sqrt(scales)[:, None]
    t = dt * np.arange(x.size)
    coi = math.sqrt(bandwidth) * center / f
    inside = (t[None, :] >= coi[:, None]) & (t[None, :] <= t[-1] - coi[:, None])
    return CWTResult(t, f, scales, coef, amplitude, coi, inside, name)


def resample_uniform(t, x, dt_new: float):
    """Anti-aliased decimation of a uniformly sampled signal to a coarser step ``dt_new`` (s).

    Uses ``scipy.signal.resample_poly`` (polyphase FIR low-pass) with the integer down-factor
    nearest ``dt_new / dt``. Returns ``(t_new, x_new)``.
    """
    from scipy.signal import resample_poly

    t = np.asarray(t, float)
    dt = (t[-1] - t[0]) / (t.size - 1)
    q = max(1, int(round(dt_new / dt)))
    if q == 1:
        return t, np.asarray(x, float)
    y = resample_poly(np.asarray(x, float), 1, q, axis=-1)
    return t[0] + dt * q * np.arange(y.shape[-1]), y


__all__ = ["CWTResult", "frequency_grid", "morlet_cwt", "resample_uniform"]
