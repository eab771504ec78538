"""The liner's modal response, its band levels and the hardware-cost formulas (docs/nvh.md).

Each is checked against something independent: ``a_liner`` of a run against a hand-integrated
single-degree-of-freedom response to the recorded ``F_liner`` (the closed-form solution of
``m x'' + c x' + k x = F`` on each linear piece of the force, carried sample to sample, not the
matrix exponential the model uses); band levels against pure tones of known level; the
A-weighting against the IEC 61672-1 table; the pivot reaction against finite differences of the
bob's path.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import hardware, liner
from pistones.models.params import ParameterError, default_params, load_params


def sdof_piecewise_linear(F, dt, f_hz, zeta, m, start="rest"):
    """Acceleration of ``m x'' + c x' + k x = F(t)``, F linear between samples (closed form per
    piece: particular solution A + B tau plus the damped free vibration), from rest or (``start =
    "quasi-static"``) from the first piece's particular solution, x = A, v = B (no free vibration)."""
    w = 2.0 * math.pi * f_hz
    k, c = m * w * w, 2.0 * zeta * w * m
    wd = w * math.sqrt(1.0 - zeta * zeta)
    x, v = 0.0, 0.0
    if start == "quasi-static":
        v = (F[1] - F[0]) / dt / k
        x = (F[0] - c * v) / k
    acc = np.empty(len(F))
    acc[0] = (F[0] - c * v - k * x) / m
    e = math.exp(-zeta * w * dt)
    cs, sn = math.cos(wd * dt), math.sin(wd * dt)
    for i in range(len(F) - 1):
        s = (F[i + 1] - F[i]) / dt
        B = s / k
        A = (F[i] - c * B) / k
        C1 = x - A
        C2 = (v - B + zeta * w * C1) / wd
        x = A + B * dt + e * (C1 * cs + C2 * sn)
        v = B + e * ((-zeta * w * C1 + wd * C2) * cs + (-zeta * w * C2 - wd * C1) * sn)
        acc[i + 1] = (F[i + 1] - c * v - k * x) / m
    return acc


ONE_MODE = {"liner.freq_hz": "1800", "liner.damping": "0.04", "liner.modal_mass": "3.0",
            "liner.shape_top": "1", "liner.shape_bottom": "1", "liner.shape_response": "1"}


@pytest.fixture(scope="module")
def one_mode_run():
    from pistones.analysis.backends.simulate import simulate

    p = default_params().with_values({**ONE_MODE, "run.cycles": 2, "run.stat_cycles": 1})
    return simulate(p, store="all")


def test_a_liner_matches_hand_integrated_sdof(one_mode_run):
    """One mode with unit shapes: a_liner is the SDOF response to F_liner = F_liner_top + F_liner_bottom."""
    h = one_mode_run.history
    t, F, a = h["time"].values, h["F_liner"].values, h["a_liner"].values
    dt = float(np.median(np.diff(t)))
    assert np.allclose(np.diff(t), dt, rtol=1e-9)               # one contiguous block on a uniform grid
    assert np.abs(F).max() > 100.0                              # the run has slaps to respond to
    # the run's liner starts each mode on the forced response to the first step's force (docs/nvh.md s.1)
    ref = sdof_piecewise_linear(F, dt, 1800.0, 0.04, 3.0, start="quasi-static")
    err = np.abs(a - ref).max() / np.abs(ref).max()
    assert err < 1e-8, err


def test_a_ramp_load_gives_no_ringing_from_the_quasi_static_start():
    """A load already acting when the record starts: from the quasi-static state a ramp load
    F = F0 + s t has no free vibration, a_liner = 0 (q_p'' = 0) to round-off; from rest it rings
    at the mode's amplitude F0 / m."""
    two = load_params(overrides={"liner.freq_hz": "1000,3000", "liner.damping": "0.02,0.05",
                                 "liner.modal_mass": "2,1", "liner.shape_top": "1,0.5",
                                 "liner.shape_bottom": "-0.3,2", "liner.shape_response": "0.7,-1.5"}).liner
    dt, n = 1e-5, 4000
    t = np.arange(n) * dt
    Ft, Fb = 2000.0 + 3e4 * t, -500.0 + 1e4 * t
    a = liner.liner_acceleration(two, Ft, Fb, dt)
    assert np.abs(a).max() < 1e-9 * 2000.0
    rest = liner.liner_acceleration(two, Ft, Fb, dt, start="rest")
    assert np.abs(rest).max() > 100.0
    ref = (0.7 * sdof_piecewise_linear(1.0 * Ft - 0.3 * Fb, dt, 1000.0, 0.02, 2.0)
           - 1.5 * sdof_piecewise_linear(0.5 * Ft + 2.0 * Fb, dt, 3000.0, 0.05, 1.0))
    assert np.abs(rest - ref).max() < 1e-9 * np.abs(ref).max()


def test_liner_loads_sign_and_sum(one_mode_run):
    h = one_mode_run.history
    assert np.array_equal(h["F_liner_top"].values, h["f_A"].values - h["f_B"].values)
    assert np.array_equal(h["F_liner_bottom"].values, h["f_C"].values - h["f_D"].values)
    assert np.allclose(h["F_liner"].values, h["F_liner_top"].values + h["F_liner_bottom"].values)


def test_modes_superpose_and_shapes_scale():
    """Two modes driven separately add up; the shapes scale force and response linearly."""
    rng = np.random.default_rng(1)
    Ft, Fb = rng.normal(size=2000), rng.normal(size=2000)
    dt = 1e-5
    two = load_params(overrides={"liner.freq_hz": "1000,3000", "liner.damping": "0.02,0.05",
                                 "liner.modal_mass": "2,1", "liner.shape_top": "1,0.5",
                                 "liner.shape_bottom": "-0.3,2", "liner.shape_response": "0.7,-1.5"}).liner
    a = liner.liner_acceleration(two, Ft, Fb, dt, start="rest")
    ref = (0.7 * sdof_piecewise_linear(1.0 * Ft - 0.3 * Fb, dt, 1000.0, 0.02, 2.0)
           - 1.5 * sdof_piecewise_linear(0.5 * Ft + 2.0 * Fb, dt, 3000.0, 0.05, 1.0))
    assert np.abs(a - ref).max() < 1e-9 * np.abs(ref).max()


@pytest.mark.parametrize("f_tone", [250.0, 1000.0, 4000.0, 10000.0])
def test_band_level_of_a_pure_tone(f_tone):
    """A sine of amplitude A on a spectral line: its band reads 20 log10(A / sqrt2 / 1e-6), the others nothing."""
    dt, n = 1e-5, 4000                         # 40 ms record, 25 Hz lines
    t = np.arange(n) * dt
    A = 3.7
    nv = liner.cycle_nvh(A * np.sin(2 * np.pi * f_tone * t + 0.3), dt)
    lvl = liner.level_db(nv["band_ms"])
    k = list(liner.BAND_NOMINAL).index(int(f_tone))
    assert lvl[k] == pytest.approx(20 * math.log10(A / math.sqrt(2) / 1e-6), abs=1e-9)
    assert np.all(np.delete(lvl, k) < lvl[k] - 200.0)
    assert nv["a_liner_level"] == pytest.approx(lvl[k], abs=1e-9)
    assert nv["a_liner_rms"] == pytest.approx(A / math.sqrt(2), rel=1e-12)


def test_a_weighting_against_the_iec_table():
    """IEC 61672-1 Table 3 (dB, at the exact base-10 mid-band frequencies, rounded to 0.1 dB):
    250 Hz -8.6, 1 kHz 0.0, 4 kHz +1.0, 10 kHz -2.5."""
    fm = liner.band_centres()
    idx = [list(liner.BAND_NOMINAL).index(f) for f in (250, 1000, 4000, 10000)]
    w = liner.a_weighting_db(fm[idx])
    assert np.allclose(w, [-8.6, 0.0, 1.0, -2.5], atol=0.05)


def test_band_edges_tile_the_range():
    lo, hi = liner.band_edges()
    assert np.allclose(lo[1:], hi[:-1])
    assert lo[0] == pytest.approx(223.9, abs=0.1) and hi[-1] == pytest.approx(11220.2, abs=0.1)


def test_slap_energy_of_a_constructed_onset():
    """A gap closing at 0.2 m/s then 0.1 m/s: two onsets, 1/2 m (0.2^2 + 0.1^2)."""
    t = np.linspace(0.0, 1.0, 1001)
    d = np.where(t < 0.5, 0.2 * (t - 0.25), 0.1 * (t - 0.75))
    d[(t >= 0.35) & (t < 0.5)] = -1.0                            # contact ends before the second onset
    v = np.where(t < 0.5, 0.2, 0.1)
    assert liner.slap_energy(d, v, 0.365) == pytest.approx(0.5 * 0.365 * (0.2 ** 2 + 0.1 ** 2), rel=1e-12)


def test_pivot_reaction_against_finite_differences():
    """R = m_t (a_bob - g) with a_bob from twice-differenced analytic paths of e_p, x_pin and gamma."""
    t = np.linspace(0.0, 0.02, 200001)
    dt = t[1] - t[0]
    W = 2 * np.pi * 50.0
    ep = 1e-5 * np.sin(3 * W * t)
    xp = 0.03 * np.cos(W * t)
    gam = 0.4 * np.sin(0.5 * W * t + 0.2)
    L, m, g = 0.05, 0.0456, 9.81
    zm, xm = ep - L * np.sin(gam), xp - L * np.cos(gam)
    d2 = lambda y: np.gradient(np.gradient(y, dt), dt)
    Rz, Rx = hardware.pivot_reaction(m, L, g, d2(ep), d2(xp), gam, np.gradient(gam, dt), d2(gam))
    inner = slice(10, -10)
    assert np.allclose(Rz[inner], m * d2(zm)[inner], rtol=0, atol=1e-4 * np.abs(Rz).max())
    assert np.allclose(Rx[inner], m * (g + d2(xm)[inner]), rtol=0, atol=1e-4 * np.abs(Rx).max())


@pytest.mark.parametrize("override, fragment", [
    ({"liner.modal_mass": "8,0,5,4"}, "liner.modal_mass = [8.0, 0.0, 5.0, 4.0]: entry 2 is 0.0, must be > 0"),
    ({"liner.damping": "0.03,-0.01,0.02,0.02"}, "liner.damping = [0.03, -0.01, 0.02, 0.02]: entry 2 is -0.01"),
    ({"liner.freq_hz": "1000,2000,3000"}, "liner.damping has 4 entries, liner.freq_hz has 3"),
    ({"liner.shape_top": "1,x,1,1"}, "'x' is not a number"),
])
def test_bad_liner_values_name_the_value(override, fragment):
    with pytest.raises(ParameterError) as exc:
        load_params(overrides=override)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_modes_file_replaces_the_arrays(tmp_path):
    f = tmp_path / "modes.csv"
    f.write_text("# measured\nfreq_hz,damping,modal_mass,shape_top,shape_bottom,shape_response\n"
                 "900,0.02,4,1,0.5,1\n2100,0.03,3,0.8,-0.6,0.5\n")
    toml = tmp_path / "set.toml"
    toml.write_text('[liner]\nmodes_file = "modes.csv"\n')
    p = load_params(toml)
    assert p.liner.freq_hz == (900.0, 2100.0) and p.liner.shape_bottom == (0.5, -0.6)
    assert "modes file modes.csv" in p.info["liner.freq_hz"].source
    q = load_params(overrides=[f"liner.modes_file={f}"])
    assert q.liner == p.liner
    f.write_text("freq_hz,damping,modal_mass,shape_top,shape_bottom\n900,0.02,4,1,0.5\n")
    with pytest.raises(ParameterError, match="lacks the column 'shape_response'"):
        load_params(toml)


@pytest.mark.parametrize("backend, contact", [("exudyn", "hertz"), ("ode", "reynolds")])
def test_a_liner_from_either_backend_and_contact_model(backend, contact):
    """The same one-way response from an Exudyn run and from the lubricated skirt's recorded loads."""
    from pistones.analysis.backends.simulate import simulate

    p = default_params().with_values({**ONE_MODE, "run.cycles": 1, "run.stat_cycles": 1, "contact.model": contact})
    res = simulate(p, backend=backend, store="all")
    h = res.history
    t, F, a = h["time"].values, h["F_liner"].values, h["a_liner"].values
    dt = float(np.median(np.diff(t)))
    ref = sdof_piecewise_linear(F, dt, 1800.0, 0.04, 3.0, start="quasi-static")
    assert np.abs(F).max() > 10.0
    assert np.abs(a - ref).max() < 1e-8 * np.abs(ref).max()
    doc = res.summary()["nvh"]
    assert len(doc["band_levels_db"]) == 17 and np.isfinite(doc["level_db"])
    assert doc["metrics_stats"]["a_liner_rms"]["mean"] == pytest.approx(float(np.sqrt(np.mean(a ** 2))), rel=1e-12)
