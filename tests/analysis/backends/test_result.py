"""SimulationResult: the penetration plausibility check and the short repr."""
import numpy as np
import xarray as xr

from pistones.analysis.backends.result import SimulationResult
from pistones.models import default_params


def _result(penetrations):
    cyc = xr.Dataset({"max_penetration": ("cycle", np.asarray(penetrations, float))},
                     coords={"cycle": np.arange(1, len(penetrations) + 1)})
    return SimulationResult(params=default_params(), nes=False, backend="ode", history=None, cycle_metrics=cyc,
                            success=True, message="success", solve_s=0.0)


def test_penetration_beyond_the_clearance_warns_naming_the_contact_parameters():
    c = default_params().contact.clearance
    check = _result([0.5 * c, 2.5 * c, np.nan]).penetration_check()
    assert check["max_penetration"] == 2.5 * c and abs(check["ratio_to_clearance"] - 2.5) < 1e-12
    assert check["exceeds_clearance"] and "contact.e_mod" in check["warning"] and "contact.radius" in check["warning"]


def test_penetration_within_the_clearance_is_quiet():
    c = default_params().contact.clearance
    check = _result([0.2 * c, 0.9 * c]).penetration_check()
    assert not check["exceeds_clearance"] and "warning" not in check and abs(check["ratio_to_clearance"] - 0.9) < 1e-12


def test_repr_is_one_short_line():
    r = repr(_result([1e-6]))
    assert "\n" not in r and len(r) < 120 and "2-DOF" in r


def test_gap_markers_break_lines_between_non_consecutive_cycles():
    from pistones.analysis.backends.result import with_gap_markers

    theta = np.r_[np.arange(0, 720, 90.0), np.arange(5 * 720, 6 * 720, 90.0)]
    cycle = np.r_[np.full(8, 1), np.full(8, 6)]
    h = xr.Dataset({"e_t": ("crank_angle_deg", np.arange(16.0))},
                   coords={"crank_angle_deg": theta, "cycle": ("crank_angle_deg", cycle)})
    g = with_gap_markers(h)
    assert g.sizes["crank_angle_deg"] == 17
    i = int(np.flatnonzero(g["cycle"].values == 0)[0])
    assert i == 8 and np.isnan(g["e_t"].values[i]) and g["crank_angle_deg"].values[i] == 630 + 45
    assert np.all(np.diff(g["crank_angle_deg"].values) > 0)
    # the real samples are untouched
    assert np.array_equal(g["e_t"].values[np.isfinite(g["e_t"].values)], np.arange(16.0))
    # consecutive cycles need no marker
    assert with_gap_markers(h.isel(crank_angle_deg=slice(0, 8))).sizes["crank_angle_deg"] == 8


def _wet_result(fills, backend="ode", rtol=None):
    p = default_params().with_values({"contact.model": "reynolds", "lube.cavitation": "mass-conserving",
                                      **({"solver.rtol": rtol} if rtol else {})})
    n = len(fills)
    cyc = xr.Dataset({"min_film_thickness": ("cycle", np.full(n, 3e-6)),
                      "min_fill_fraction": ("cycle", np.asarray(fills, float))},
                     coords={"cycle": np.arange(1, n + 1)})
    return SimulationResult(params=p, nes=False, backend=backend, history=None, cycle_metrics=cyc,
                            success=True, message="success", solve_s=0.0)


def test_a_negative_fill_fraction_warns_with_the_step_to_use():
    # Exudyn's fixed step: the warning names the cycle, the value and the solver.rtol that halves the step
    # (step_deg = 0.1 deg * sqrt(rtol / 1e-8): 0.1 deg at 1e-8, so 0.05 deg at 2.5e-9)
    check = _wet_result([0.3, -0.228, 0.07], backend="exudyn").penetration_check()
    assert check["min_fill_fraction"] == -0.228
    assert "-0.228 in cycle 2" in check["warning"] and "solver.rtol=2.5e-09" in check["warning"]
    from pistones.analysis.backends.exudyn.run import step_deg

    p = default_params().with_values({"solver.rtol": 2.5e-9})
    assert abs(step_deg(p) - 0.05) < 1e-12
    # the direct ODE: tighten the tolerance
    assert "tighten solver.rtol" in _wet_result([-0.01]).penetration_check()["warning"]


def test_a_fill_within_the_floor_is_quiet():
    from pistones.analysis.backends.result import FILL_FLOOR

    check = _wet_result([0.5, -0.5 * FILL_FLOOR, 0.0], backend="exudyn").penetration_check()
    assert "warning" not in check and check["min_fill_fraction"] == -0.5 * FILL_FLOOR
    assert "min_fill_fraction" not in _result([1e-6]).penetration_check()
