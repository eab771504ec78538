"""Complex-Morlet CWT: frequency axis, sqrt(scale) weighting, cone of influence; the cloud."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.spectral.wavelet import frequency_grid, morlet_cwt, resample_uniform
from pistones.models import default_params
from pistones.models.energy import model_energy


@pytest.mark.parametrize("f0, amp", [(7.3, 2.0), (37.3, 0.7), (131.0, 1e-3)])
def test_ridge_of_pure_tone_recovers_frequency_and_amplitude(f0, amp):
    dt = 2e-4  # >= 38 samples per period: pywt's sampled wavelet is accurate to < 0.5 %
    t = dt * np.arange(30000)
    res = morlet_cwt(amp * np.cos(2 * np.pi * f0 * t + 0.3), dt, frequency_grid(2.0, 200.0, 240))
    mid = (t >= res.coi_time.max()) & (t <= t[-1] - res.coi_time.max())
    ridge = res.ridge()[mid]
    i0 = np.argmin(np.abs(res.frequency_hz - f0))
    # within the grid's resolution (one grid spacing) everywhere edge-free
    assert np.max(np.abs(ridge - f0)) <= res.frequency_resolution[i0]
    # amplitude normalisation 2|W|/sqrt(s): the tone's amplitude, independent of frequency
    peak = res.amplitude[:, mid].max(axis=0)
    assert np.allclose(peak, amp, rtol=5e-3)


def test_raw_pywt_coefficients_carry_sqrt_scale():
    dt = 1e-3
    t = dt * np.arange(8000)
    f = frequency_grid(5.0, 80.0, 60)
    res = morlet_cwt(np.cos(2 * np.pi * 10 * t) + np.cos(2 * np.pi * 60 * t), dt, f)
    mid = slice(3000, 5000)
    i10, i60 = np.argmin(abs(f - 10)), np.argmin(abs(f - 60))
    raw = np.abs(res.coefficients[:, mid]).mean(axis=1)
    # equal tones: raw |W| ratio is sqrt(s10/s60) = sqrt(6); the normalised amplitude is equal
    assert raw[i10] / raw[i60] == pytest.approx(np.sqrt(res.scales[i10] / res.scales[i60]), rel=0.02)
    amp = res.amplitude[:, mid].mean(axis=1)
    assert amp[i10] / amp[i60] == pytest.approx(1.0, rel=0.02)


@pytest.mark.parametrize("f0, dt", [(20.0, 1e-3), (4.0, 2e-4)])
def test_cone_of_influence_flags_edge_cells(f0, dt):
    # a tone cut off by the record's start: at distance d from the edge the Gaussian envelope
    # |psi| ~ exp(-u^2/B) still covers the fraction (1 + erf(d / (sqrt(B) s dt)))/2 of itself,
    # i.e. 1/2 at the edge and (1 + erf(1))/2 = 0.92 at the cone-of-influence width sqrt(B) s dt
    from scipy.special import erf

    n = int(round(4.0 / (f0 * dt))) * 10
    t = dt * np.arange(n)
    res = morlet_cwt(np.cos(2 * np.pi * f0 * t), dt, np.array([f0]), bandwidth=1.5, center=1.0)
    assert res.coi_time == pytest.approx([np.sqrt(1.5) / f0])
    a = res.amplitude[0]
    k_coi = int(round(res.coi_time[0] / dt))
    assert a[0] == pytest.approx(0.5, abs=0.02)
    assert a[k_coi] == pytest.approx(0.5 * (1 + erf(1.0)), abs=0.02)
    assert a[n // 2] == pytest.approx(1.0, abs=0.005)
    assert not res.inside_coi[0, k_coi - 1] and res.inside_coi[0, k_coi + 1]
    assert not res.inside_coi[0, n - k_coi + 1] and res.inside_coi[0, n // 2]


def test_bad_frequencies_refused():
    with pytest.raises(ValueError):
        morlet_cwt(np.zeros(100), 1e-3, [600.0])


def test_resample_keeps_a_low_tone():
    t = 1e-5 * np.arange(200000)
    x = np.sin(2 * np.pi * 30 * t)
    tr, xr_ = resample_uniform(t, x, 1e-3)
    assert tr[1] - tr[0] == pytest.approx(1e-3)
    sel = slice(20, -20)
    assert np.max(np.abs(xr_[sel] - np.sin(2 * np.pi * 30 * tr[sel]))) < 1e-3


def test_energy_wavelet_cloud_on_synthetic_history():
    from pistones.analysis.spectral.cloud import energy_wavelet_cloud

    p = default_params()
    rpm = 3500.0
    n_cycles, step = 4, 0.5
    theta = np.arange(0, 720 * n_cycles, step)
    t = np.radians(theta) / (rpm * 2 * np.pi / 60)
    f0, g0 = 45.0, 0.02
    gam = g0 * np.sin(2 * np.pi * f0 * t)
    gam_dot = g0 * 2 * np.pi * f0 * np.cos(2 * np.pi * f0 * t)
    zero = np.zeros_like(t)
    h = xr.Dataset({"time": ("crank_angle_deg", t), "e_t": ("crank_angle_deg", zero), "e_b": ("crank_angle_deg", zero),
                    "gamma": ("crank_angle_deg", gam), "e_t_dot": ("crank_angle_deg", zero),
                    "e_b_dot": ("crank_angle_deg", zero), "gamma_dot": ("crank_angle_deg", gam_dot)},
                   coords={"crank_angle_deg": theta, "cycle": ("crank_angle_deg", 1 + (theta // 720).astype(int))})
    cloud = energy_wavelet_cloud(h, p, f_min=5.0, f_max=150.0, n_freq=120)
    amp = np.where(cloud.inside_coi, cloud.amplitude, -np.inf)
    i, j = np.unravel_index(np.argmax(amp), amp.shape)
    assert abs(cloud.frequency_hz[i] - f0) <= np.abs(np.gradient(cloud.frequency_hz))[i]
    assert cloud.amplitude[i, j] == pytest.approx(g0, rel=0.01)
    # the energy axis is the model's exact energy of the sampled state (constant for a free tone
    # of this small-angle, fixed-piston motion only to O(g0^2); compare with model_energy)
    ke, pe = model_energy(zero, zero, gam, zero, zero, gam_dot, p)
    assert np.median(cloud.energy) == pytest.approx(np.median((ke + pe)[t > t[-1] / 4]), rel=0.05)
