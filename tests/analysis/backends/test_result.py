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
