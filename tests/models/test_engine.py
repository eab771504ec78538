"""Slider-crank kinematics and the gas model."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import ParameterError, default_params, read_pressure_csv, slider_crank, wiebe_pressure


def test_kinematics_against_finite_differences():
    p = default_params()
    w, r, l = p.engine.omega, p.engine.crank_radius, p.engine.conrod
    t = np.linspace(0, p.engine.cycle_time, 997)
    h = 1e-7
    x, xd, xdd, tphi = slider_crank(w * t, w, r, l)
    xp, xdp, _, _ = slider_crank(w * (t + h), w, r, l)
    xm, xdm, _, _ = slider_crank(w * (t - h), w, r, l)
    assert np.allclose((xp - xm) / (2 * h), xd, rtol=0, atol=1e-7 * np.abs(xd).max())
    assert np.allclose((xdp - xdm) / (2 * h), xdd, rtol=0, atol=1e-6 * np.abs(xdd).max())
    # exact endpoints: TDC x = r + l, BDC x = l - r; tan(phi) from sin(phi) = (r/l) sin(theta)
    assert x[0] == pytest.approx(r + l)
    assert slider_crank(math.pi, w, r, l)[0] == pytest.approx(l - r)
    th = 0.7
    phi = math.asin(r / l * math.sin(th))
    assert slider_crank(th, w, r, l)[3] == pytest.approx(math.tan(phi))
    # TDC acceleration of the exact slider crank: -r w^2 (1 + r/l)
    assert xdd[0] == pytest.approx(-r * w * w * (1 + r / l))


def test_wiebe_peak_matches_spec():
    """docs/model.md s.2: about 58.7 bar near 11 deg ATDC with the defaults."""
    p = default_params()
    peak, angle = wiebe_pressure(p.engine, p.gas).peak()
    assert peak / 1e5 == pytest.approx(58.7, abs=0.2)
    assert angle == pytest.approx(11.0, abs=1.0)


def test_motored_compression_is_isentropic():
    """No heat release: p V^gamma is constant over the closed part of the cycle."""
    from pistones.models.pressure import cylinder_volume

    p = default_params().with_values({"gas.q_in": 0.0})
    tab = wiebe_pressure(p.engine, p.gas)
    th = np.linspace(-179.0, 179.0, 37)
    v, _ = cylinder_volume(np.radians(th), p.engine, p.gas)
    pv = tab(th) * v**p.gas.gamma
    assert np.ptp(pv) / pv.mean() < 1e-8


def test_pressure_csv_roundtrip_and_errors(tmp_path):
    p = default_params()
    tab = wiebe_pressure(p.engine, p.gas)
    th = np.arange(0, 720.01, 0.25)
    f = tmp_path / "trace.csv"
    f.write_text("crank_angle_deg,pressure_pa\n" + "\n".join(f"{a},{float(b)!r}" for a, b in zip(th, tab.at_cycle_angle(th))))
    meas = read_pressure_csv(f)
    probe = np.array([5.0, 11.3, 40.0, 400.0, 700.0])
    assert np.allclose(meas.at_cycle_angle(probe), tab.at_cycle_angle(probe), rtol=2e-3)
    for body, frag in [("0,1e5\n10,2e5\n5,1e5\n720,1e5\n", "must increase"),
                       ("0,1e5\n100,nan\n200,1e5\n720,1e5\n", "non-finite"),
                       ("0,1e5\n100,2e5\n200,1e5\n300,1e5\n", "cover 0-720"),
                       ("0,1e5\n1,x\n", "not a number"),
                       ("0,1e5\n200,-1\n400,1e5\n720,1e5\n", "must be > 0")]:
        f.write_text(body)
        with pytest.raises(ParameterError, match=frag):
            read_pressure_csv(f)
