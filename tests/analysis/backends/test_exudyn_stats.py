"""Issue 3 acceptance, later cycles: the per-cycle statistics of the Exudyn backend and the
direct ODE agree within their own cycle-to-cycle scatter.

Both backends at the default tolerances (ODE rtol 1e-7; Exudyn GA step 0.1 deg), 6 cycles,
statistics over cycles 2..6 (n = 5 each). Test: for every metric of
``validation.STAT_METRICS`` the mean difference lies within ``K_SE`` standard errors,
``|mean_exu - mean_ode| <= K_SE sqrt(s_ode^2/5 + s_exu^2/5)``. ``K_SE = 3``: two samples of
the same process pass with ~99.7 % probability per metric under normality (cycle-to-cycle
correlation makes the standard error somewhat optimistic, hence 3 rather than 2), while a
backend bias above ~2 cycle-to-cycle standard deviations (3 sqrt(2/5) = 1.9) fails. Measured when written: |z| <= 1.1 for
both models (e.g. 3-DOF NoI bottom 55.6 +- 3.5 vs 53.2 +- 3.5, z = -1.08).
"""
import pytest

pytest.importorskip("exudyn")

from pistones.analysis.validation.backends import STAT_METRICS, compare
from pistones.models import default_params

K_SE = 3.0
CYCLES = 6


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True], ids=["2dof", "3dof"])
def test_later_cycle_statistics_agree_within_scatter(nes):
    c = compare(default_params(), nes=nes, cycles=CYCLES)
    assert set(c.stats) == set(STAT_METRICS)
    for key, s in c.stats.items():
        assert s["n"] == [CYCLES - 1, CYCLES - 1]
        assert s["ode_std"] > 0 or s["exudyn_std"] > 0 or s["diff"] == 0, key
        assert abs(s["z"]) <= K_SE, f"{key}: {s}"
