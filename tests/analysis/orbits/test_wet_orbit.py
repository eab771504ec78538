"""The lubricated piston's one-cycle map on a frozen step sequence, its orbit and Liouville's formula.

The wet response is periodic (no chaotic trajectory is compared). The map replays the step
sequence adaptive control chose at a reference state (analysis/orbits/wetmap.py), so it is
smooth in the initial state: its finite differences agree over five decades of step, which
the adaptive map's ~1e-6 noise forbids, and Newton lands below 1e-8 relative. Liouville's
formula ``det G = exp(integral of trace(df/dz))`` is checked on short windows of the flow,
the trace from central differences of the wet right-hand side (not from the monodromy); the
difference converges at the scheme's third order as the window's steps shrink.
"""
from __future__ import annotations

import numpy as np
import pytest

from pistones.analysis.orbits.liouville import LIOUVILLE_TOL, window_check
from pistones.analysis.orbits.piston import PistonFlow
from pistones.analysis.orbits.study import find_orbit
from pistones.models.params import default_params

WET = {"contact.model": "reynolds", "nes.mass_ratio": 12.5, "nes.k_t": 80.0, "nes.c_t": 0.03}


@pytest.fixture(scope="module")
def wet2():
    """The 2-DOF wet piston at 3000 rpm (continuation parameter rpm) and its orbit from 4 settling cycles."""
    flow = PistonFlow(default_params().with_values(WET), False, "engine.rpm")
    return flow, find_orbit(flow, settle=4)


def test_wet_orbit_residual_below_1e8(wet2):
    flow, orbit = wet2
    assert orbit.converged
    assert orbit.residual < 1e-8
    assert orbit.stable
    # the residual is that of the same frozen map a new evaluation gives (not a stale number)
    z1 = flow(orbit.z0, orbit.parameter)
    assert np.max(np.abs(z1 - orbit.z0) / flow.z_scale()) < 1e-8 * max(1.0, np.max(np.abs(orbit.z0 / flow.z_scale())))


def test_frozen_map_finite_differences_agree_over_decades(wet2):
    """dF/dz along e_t and e_t' by forward differences with steps 1e-9 and 1e-5 (scaled) agree to 1e-4
    (scaled entries); the map moves by less than 1e-11 under a 1e-9 push. The adaptive map moves
    ~1e-6 under any push, so its 1e-9 difference would be off by ~1e3."""
    flow, orbit = wet2
    sc = flow.z_scale()
    z, p = orbit.z0, orbit.parameter
    base = flow(z, p)
    for k in (0, 2):
        cols = []
        for h in (1e-9, 1e-5):
            dz = np.zeros(flow.n)
            dz[k] = h * sc[k]
            cols.append((flow(z + dz, p) - base) / sc / h)
        assert np.max(np.abs(cols[0])) * 1e-9 < 1e-11
        assert np.max(np.abs(cols[0] - cols[1])) < 1e-4


def test_liouville_on_windows_converges_with_the_step(wet2):
    """Along the 2-DOF orbit, over four windows (90, 270, 450, 630 deg) whose trace integral is about
    -2, log det of the window's flow Jacobian matches the integral of the trace to LIOUVILLE_TOL at the
    default step, and the difference falls by more than 10x when the step shrinks 4x (order 3)."""
    flow, orbit = wet2
    coarse = window_check(flow, orbit.z0, orbit.parameter, angles=(90.0, 270.0, 450.0, 630.0), h_trace=0.02)
    fine = window_check(flow, orbit.z0, orbit.parameter, angles=(90.0, 270.0, 450.0, 630.0), h_trace=0.005)
    for c, f in zip(coarse, fine):
        assert -2.1 < f["trace_integral"] < -1.5
        assert f["det_sign"] > 0
        assert abs(f["difference"]) < LIOUVILLE_TOL
        assert abs(f["difference"]) < abs(c["difference"]) / 10


def test_orbit_json_carries_the_liouville_check(wet2, tmp_path):
    """The command's check at the default window angles holds on the 2-DOF orbit and lands in orbit.json."""
    import json

    from pistones.analysis.orbits.liouville import WINDOW_ANGLES, liouville_check
    from pistones.analysis.orbits.output import write_all

    flow, orbit = wet2
    check = liouville_check(flow, orbit)
    assert check["holds"], check
    assert len(check["windows"]) == len(WINDOW_ANGLES)
    assert -4e4 < check["period_trace_integral"] < -1e4      # the squeeze film's damping: not resolvable
    write_all(tmp_path, flow, orbit, [], [], None, None, command="test", plots=False, liouville=check)
    doc = json.loads((tmp_path / "orbit.json").read_text())
    assert doc["liouville"]["holds"] is True
    assert doc["liouville"]["window_max_difference"] <= doc["liouville"]["tolerance"]
