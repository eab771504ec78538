"""Noise at the liner: a modal model of the liner/block driven by the skirt's lateral loads (docs/nvh.md).

The liner is a set of ``n`` modes (TOML group ``liner``, :class:`pistones.models.params.Liner`),
mode ``i`` with natural frequency ``f_i`` (Hz), damping ratio ``zeta_i``, modal mass ``m_i`` (kg)
and the mode shape's values at the skirt-top contact height, at the skirt-bottom contact height
and at the response point (dimensionless). Its modal coordinate obeys::

    m_i (q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i) = phi_top,i F_liner_top + phi_bottom,i F_liner_bottom
    a_liner = sum_i phi_response,i q_i''

with ``w_i = 2 pi f_i`` and the lateral loads the skirt puts on the liner, positive as ``e``
(towards TS): ``F_liner_top = f_A - f_B`` and ``F_liner_bottom = f_C - f_D`` (docs/model.md s.3;
with the lubricated skirt f_A..f_D are the film's statically equivalent corner loads, so the same
formula holds). The coupling is one way: the block's motion does not feed back into the piston
(its amplitudes are micrometres' fractions against a 20 um clearance), so the response is
computed from a recorded history of either backend and either contact model.

The recorded force is known at the output grid (``run.output_step_deg``); between samples it is
taken as linear, and :func:`liner_acceleration` integrates each mode exactly for that
piecewise-linear force (the first-order-hold recurrence, its matrices from the matrix
exponential of the mode's augmented state matrix over one sample step, :func:`scipy.linalg.expm`),
so the result has no time-step error beyond the force's own sampling.

Per cycle (:func:`cycle_nvh`): the RMS and peak of ``a_liner``, its amplitude spectrum (the
cycle taken as one period, rectangular window), the 1/3-octave band levels from 250 Hz to
10 kHz in dB re 1e-6 m/s^2 (exact base-10 band edges of IEC 61260-1, bands summed from the
spectrum's lines by Parseval), the same levels A-weighted (IEC 61672-1 at the band centres),
their energy sums over the bands, and the slap kinetic energy ``sum 1/2 m v_n^2`` over the
contact onsets of the cycle (``m = m_pis + m_pin``, ``v_n`` the approach speed at the onset).
"""
from __future__ import annotations

import functools
import math

import numba
import numpy as np

#: reference acceleration of the band levels (m/s^2), ISO 1683
A_REF = 1e-6
#: 1/3-octave band numbers (IEC 61260-1, base 10): centre f_m = 1000 * 10^(n/10) Hz, n = -6 .. 10
BAND_NUMBERS = tuple(range(-6, 11))
#: nominal centre frequencies of those bands (Hz), the labels
BAND_NOMINAL = (250, 315, 400, 500, 630, 800, 1000, 1250, 1600, 2000, 2500, 3150, 4000, 5000, 6300, 8000, 10000)


def band_centres() -> np.ndarray:
    """Exact mid-band frequencies of the 17 bands 250 Hz .. 10 kHz (Hz)."""
    return 1000.0 * 10.0 ** (np.asarray(BAND_NUMBERS, float) / 10.0)


def band_edges() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper edges of the bands (Hz): ``f_m 10^(-1/20)`` and ``f_m 10^(1/20)``."""
    fm = band_centres()
    return fm * 10.0 ** (-0.05), fm * 10.0 ** 0.05


def a_weighting_db(f) -> np.ndarray:
    """A-weighting (dB) at frequency ``f`` (Hz), IEC 61672-1 eq. (E.6) with the 2.00 dB normalisation."""
    f2 = np.asarray(f, float) ** 2
    ra = (12194.0 ** 2 * f2 ** 2) / ((f2 + 20.6 ** 2) * np.sqrt((f2 + 107.7 ** 2) * (f2 + 737.9 ** 2))
                                     * (f2 + 12194.0 ** 2))
    return 20.0 * np.log10(ra) + 2.00


def liner_loads(f_A, f_B, f_C, f_D) -> tuple[np.ndarray, np.ndarray]:
    """The lateral loads on the liner at the skirt top and bottom (N, positive towards TS).

    The corner forces on the piston are ``-f_A, +f_B`` (top) and ``-f_C, +f_D`` (bottom)
    (docs/model.md s.3); the liner carries the reactions.
    """
    return (np.asarray(f_A, float) - np.asarray(f_B, float), np.asarray(f_C, float) - np.asarray(f_D, float))


@functools.lru_cache(maxsize=64)
def _mode_matrices(f_hz: float, zeta: float, m: float, dt: float):
    """Exact one-step matrices of one mode for a force linear over the step ``dt``:
    ``x[k+1] = Phi x[k] + G0 u[k] + G1 (u[k+1] - u[k])``, ``x = (q, q')``, from the matrix
    exponential of the augmented system (the first-order hold), and the output row of ``q''``."""
    from scipy.linalg import expm

    w = 2.0 * math.pi * f_hz
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    B = np.array([0.0, 1.0 / m])
    M = np.zeros((4, 4))
    M[:2, :2] = A * dt
    M[:2, 2] = B * dt
    M[2, 3] = 1.0
    E = expm(M)
    # E[:2, 2] = int_0^dt e^{A s} ds B; E[:2, 3] = (1/dt) int_0^dt e^{A (dt - s)} B s ds
    out = (E[:2, :2].copy(), E[:2, 2].copy(), E[:2, 3].copy(), np.array([-w * w, -2.0 * zeta * w]), 1.0 / m)
    for a in out[:4]:
        a.setflags(write=False)          # cached: shared by every call with the same mode and step
    return out


@numba.njit(cache=True)
def _march(Phi, G0, G1, crow, d, u, out, x0, x1):
    """Add ``q''`` of one mode, from ``(q, q') = (x0, x1)``, to ``out`` (the first-order-hold recurrence)."""
    n = u.size
    for k in range(n):
        out[k] += crow[0] * x0 + crow[1] * x1 + d * u[k]
        if k + 1 < n:
            du = u[k + 1] - u[k]
            y0 = Phi[0, 0] * x0 + Phi[0, 1] * x1 + G0[0] * u[k] + G1[0] * du
            y1 = Phi[1, 0] * x0 + Phi[1, 1] * x1 + G0[1] * u[k] + G1[1] * du
            x0 = y0
            x1 = y1


def quasi_static_start(u0: float, u1: float, dt: float, f_hz: float, zeta: float, m: float) -> tuple[float, float]:
    """The modal state ``(q, q')`` on the particular solution of the first sample step.

    For the force ``u0 + s t`` (``s = (u1 - u0)/dt``) of the first step, the mode's forced
    response is ``q_p = (u0 - c s/k)/k + (s/k) t`` (``k = m w^2``, ``c = 2 zeta w m``); starting
    there, the step has no free vibration. A record that begins with a load already acting
    (the film's side load never vanishes) then does not ring as if that load had been switched
    on at its first sample: only the ringing left by what happened before the record is missing.
    """
    w = 2.0 * math.pi * f_hz
    k, c = m * w * w, 2.0 * zeta * w * m
    s = (u1 - u0) / dt
    return (u0 - c * s / k) / k, s / k


def liner_acceleration(liner, F_top, F_bottom, dt: float, start: str = "quasi-static") -> np.ndarray:
    """``a_liner`` (m/s^2) at the response point for loads sampled every ``dt`` (s).

    Parameters
    ----------
    liner : pistones.models.params.Liner
        The modes.
    F_top, F_bottom : array_like, shape (n,)
        ``F_liner_top``, ``F_liner_bottom`` (N) on a uniform grid of step ``dt``.
    dt : float
        Sample step (s).
    start : {"quasi-static", "rest"}
        Each mode's state at the first sample: on the forced response to the first step's
        force (:func:`quasi_static_start`, the default), or at rest (``q = q' = 0`` with the
        force ``F(0)`` switched on at ``t = 0``, which rings).

    Returns
    -------
    ndarray, shape (n,)
        The response acceleration at the samples; exact for a force linear between samples.
    """
    if start not in ("quasi-static", "rest"):
        raise ValueError(f"start={start!r}: use 'quasi-static' or 'rest'")
    F_top = np.asarray(F_top, float)
    F_bottom = np.asarray(F_bottom, float)
    out = np.zeros_like(F_top)
    for f, z, m, st, sb, sr in zip(liner.freq_hz, liner.damping, liner.modal_mass, liner.shape_top,
                                   liner.shape_bottom, liner.shape_response):
        if sr == 0.0 or (st == 0.0 and sb == 0.0):
            continue
        Phi, G0, G1, crow, d = _mode_matrices(f, z, m, dt)
        mode = np.zeros_like(F_top)
        u = np.ascontiguousarray(st * F_top + sb * F_bottom)
        x0, x1 = (quasi_static_start(u[0], u[1], dt, f, z, m) if start == "quasi-static" and u.size > 1
                  else (0.0, 0.0))
        _march(Phi, G0, G1, crow, d, u, mode, x0, x1)
        out += sr * mode
    return out


def spectrum(a, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided mean-square spectrum of one cycle (the record taken as one period).

    Returns the line frequencies (Hz) and each line's mean-square ((m/s^2)^2), so that their sum
    is the record's mean square (Parseval); a sine of amplitude ``A`` on a line gives ``A^2/2``.
    """
    a = np.asarray(a, float)
    n = a.size
    X = np.fft.rfft(a)
    ms = np.abs(X) ** 2 / n ** 2
    ms[1:] *= 2.0
    if n % 2 == 0:
        ms[-1] /= 2.0                                    # the Nyquist line is not doubled
    return np.fft.rfftfreq(n, dt), ms


def band_mean_squares(freq, ms) -> np.ndarray:
    """Mean square in each 1/3-octave band 250 Hz .. 10 kHz ((m/s^2)^2) from spectral lines."""
    lo, hi = band_edges()
    freq = np.asarray(freq, float)
    csum = np.concatenate(([0.0], np.cumsum(ms)))       # lines with lo <= f < hi, by sorted position
    return csum[np.searchsorted(freq, hi, side="left")] - csum[np.searchsorted(freq, lo, side="left")]


def level_db(ms, ref: float = A_REF) -> np.ndarray:
    """Level in dB re ``ref`` of a mean square (``10 log10(ms / ref^2)``); -inf for zero."""
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(np.asarray(ms, float) / ref ** 2)


def slap_energy(d, d_rate, mass: float) -> float:
    """``sum 1/2 m v_n^2`` over the onsets of a sampled gap signal (J).

    ``d`` is a penetration (positive in contact) or a gap closure; an onset is a step from
    ``d <= 0`` to ``d > 0`` and ``v_n`` its rate there, interpolated linearly to the crossing.
    """
    d = np.asarray(d, float)
    v = np.asarray(d_rate, float)
    k = np.flatnonzero((d[:-1] <= 0.0) & (d[1:] > 0.0))
    if k.size == 0:
        return 0.0
    s = -d[k] / (d[k + 1] - d[k])                        # fraction of the step at the crossing
    vn = v[k] + s * (v[k + 1] - v[k])
    return float(0.5 * mass * np.sum(vn * vn))


def cycle_nvh(a, dt: float) -> dict:
    """NVH numbers of one cycle's ``a_liner`` record (module docstring).

    Returns
    -------
    dict
        ``a_liner_rms``, ``a_liner_peak`` (m/s^2), ``band_ms`` (per band, (m/s^2)^2),
        ``a_liner_level``, ``a_liner_level_a`` (dB and dB(A) re 1e-6 m/s^2 over 250 Hz .. 10 kHz),
        ``freq`` and ``ms`` (the spectrum's lines).
    """
    a = np.asarray(a, float)
    freq, ms = spectrum(a, dt)
    bms = band_mean_squares(freq, ms)
    wa = 10.0 ** (a_weighting_db(band_centres()) / 10.0)
    return {"a_liner_rms": float(np.sqrt(np.mean(a * a))), "a_liner_peak": float(np.max(np.abs(a))),
            "band_ms": bms, "a_liner_level": float(level_db(bms.sum())),
            "a_liner_level_a": float(level_db((bms * wa).sum())), "freq": freq, "ms": ms}


def read_liner_modes(path) -> dict[str, tuple[float, ...]]:
    """Modes from a CSV file (FE or measured): one row per mode, the header naming the six columns
    ``freq_hz, damping, modal_mass, shape_top, shape_bottom, shape_response`` (any order; ``#``
    starts a comment line). Returns ``{"freq_hz": (...), ...}`` for the ``liner`` group.

    Raises
    ------
    ValueError
        One line naming the file and what is wrong (a missing column, a non-number).
    """
    import csv
    from pathlib import Path

    cols = ("freq_hz", "damping", "modal_mass", "shape_top", "shape_bottom", "shape_response")
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read liner modes file {str(path)!r}: {exc}") from None
    rows = list(csv.reader(lines))
    if not rows:
        raise ValueError(f"liner modes file {str(path)!r} is empty")
    head = [h.strip() for h in rows[0]]
    missing = [c for c in cols if c not in head]
    if missing:
        raise ValueError(f"liner modes file {str(path)!r} lacks the column {missing[0]!r} (header: {', '.join(head)})")
    out: dict[str, list[float]] = {c: [] for c in cols}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(head):
            raise ValueError(f"liner modes file {str(path)!r} row {i}: {len(row)} fields, the header has {len(head)}")
        for c in cols:
            text = row[head.index(c)].strip()
            try:
                out[c].append(float(text))
            except ValueError:
                raise ValueError(f"liner modes file {str(path)!r} row {i}: {c} = {text!r} is not a number") from None
    if not out["freq_hz"]:
        raise ValueError(f"liner modes file {str(path)!r} has no mode rows")
    return {c: tuple(v) for c, v in out.items()}
