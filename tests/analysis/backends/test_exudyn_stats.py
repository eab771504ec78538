"""Issue 3 acceptance, later cycles: the Exudyn backend and the direct ODE agree beyond the first stroke.

The dry model at the default damping (``contact.zeta = 0.003``) is chaotic: after the first
power stroke its trajectory depends on floating-point details that differ between CPUs and
compilers, so no test here compares a chaotic trajectory's later cycles, nor a few cycles of
statistics at a fixed bound (issue 25: a 5-cycle z-bound of 3 failed deterministically on an
AMD EPYC). Two tests, each robust by design:

- **A periodic orbit, compared exactly.** At ``contact.zeta = 0.3`` the dry response settles
  into a periodic motion within a few cycles (measured: cycle-to-cycle spread of every metric
  below 5e-6 relative in both backends by cycle 6). Its later cycles do not depend on
  rounding, so both backends must land on the same orbit: over cycles 6..8 the impact counts
  equal, the smooth acceleration maxima within 1e-6 relative (measured <= 5e-8), and the
  metrics read at impacts from the 0.1-deg sampled history (the acceleration minima at
  impact peaks, the energy transfers' trapezoid over contact onsets) within 1e-3 (measured
  <= 7.6e-5 over cycles 2..10, also from a state perturbed by 1e-12 in engine speed and with
  numba's generic CPU target at -O0); each backend's metrics from its sampled history (the
  in-loop energy transfers of the ODE are a different quadrature, 1.4 % away, see
  ``test_in_loop_metrics_match_history_metrics``). The bounds fail a real model difference:
  1 % more contact damping in one backend gives 2.1e-3 in et_ts, 1 % more piston inertia
  9.7e-4 in eb_acc_max and 3.5e-3 in et_ats. The premise is checked too: a run that is not
  periodic fails with that message instead of a coin toss.
- **The chaotic default, compared statistically.** 60 cycles of each backend, statistics
  over the stationary cycles 21..60 (n = 40, the default ``run.stat_cycles``), Welch's test
  per metric and Holm's rule over the eight metrics at family error 1e-3
  (``validation.statistics_agree``). Lag-1 correlation between cycles, measured on 8 direct
  ODE runs from perturbed states: -0.27..0.03 (the i.i.d. test is not optimistic). Measured
  on those 28 pairs of perturbed runs: smallest p 0.003 against the rejection bound
  1.25e-4, no pair rejected; a real model change is (``test_the_rule_separates_...``).

Both backends at the default tolerances (ODE rtol 1e-8; Exudyn's minimal-coordinate model,
DOPRI5 at the same rtol, the default of ``compare``).
"""
import numpy as np
import pytest

from pistones.analysis.backends.simulate import simulate
from pistones.analysis.validation.backends import (FAMILY_ALPHA, STAT_METRICS, cycle_statistics_comparison,
                                                   statistics_agree)
from pistones.models import default_params

#: the damped, periodic configuration and the cycles compared
PERIODIC = {"contact.zeta": 0.3}
PERIODIC_CYCLES, PERIODIC_LAST = 8, 3
COUNTS = ("noi_top", "noi_bottom")
#: relative bounds: smooth maxima; values read at impacts from the sampled history (module docstring)
SMOOTH, SMOOTH_REL = ("et_acc_max", "eb_acc_max"), 1e-6
SAMPLED_REL = 1e-3
PERIODIC_REL = SAMPLED_REL                 # the premise: cycle-to-cycle spread of each run

STATIONARY_CYCLES, STATIONARY_FIRST = 60, 21


def _periodic_spread(cm, key, last):
    v = cm[key].values[-last:]
    return float(np.ptp(v) / max(np.abs(v).max(), 1e-300))


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True], ids=["2dof", "3dof"])
def test_later_cycles_agree_on_a_periodic_orbit(nes):
    pytest.importorskip("exudyn")
    from pistones.analysis.metrics.objectives import cycle_metrics_from_history
    from pistones.analysis.validation.backends import compare

    p = default_params().with_values(PERIODIC)
    c = compare(p, nes=nes, cycles=PERIODIC_CYCLES)
    ode = cycle_metrics_from_history(c.ode.history, p.contact.clearance)   # the estimator Exudyn's metrics use
    exu = c.exudyn.cycle_metrics
    for key in STAT_METRICS:
        for name, cm in (("ode", ode), ("exudyn", exu)):
            assert _periodic_spread(cm, key, PERIODIC_LAST) <= PERIODIC_REL, \
                f"premise: the {name} run is not periodic in {key}: {cm[key].values[-PERIODIC_LAST:]}"
        a, b = ode[key].values[-PERIODIC_LAST:], exu[key].values[-PERIODIC_LAST:]
        if key in COUNTS:
            assert np.array_equal(a, b), (key, a, b)
        else:
            np.testing.assert_allclose(b, a, rtol=SMOOTH_REL if key in SMOOTH else SAMPLED_REL, atol=0, err_msg=key)


@pytest.mark.slow
@pytest.mark.parametrize("nes", [False, True], ids=["2dof", "3dof"])
def test_stationary_statistics_agree_with_holm_rule(nes):
    pytest.importorskip("exudyn")
    from pistones.analysis.validation.backends import compare

    c = compare(default_params(), nes=nes, cycles=STATIONARY_CYCLES, first_cycle=STATIONARY_FIRST)
    n = STATIONARY_CYCLES - STATIONARY_FIRST + 1
    assert set(c.stats) == set(STAT_METRICS)
    for key, s in c.stats.items():
        assert s["n"] == [n, n], key
        assert s["ode_std"] > 0 and s["exudyn_std"] > 0, (key, s)       # chaotic: the cycles scatter
    agree, rejected = statistics_agree(c.stats)
    assert agree, {k: c.stats[k] for k in rejected}


def _stats(params, nes, other=None):
    a = simulate(params, nes=nes, store="none", evaluate="all")
    b = simulate(other or params, nes=nes, store="none", evaluate="all")
    return cycle_statistics_comparison(a, b, first_cycle=STATIONARY_FIRST)


@pytest.mark.slow
def test_the_rule_separates_a_model_change_from_a_perturbed_state():
    """The rule can fail: two direct-ODE runs 1e-12 apart in engine speed (a different
    floating-point path: the trajectories part after the first stroke) agree; a clearance of
    25 instead of 20 um (a real model change) is rejected, in several metrics."""
    p = default_params().with_values({"run.cycles": STATIONARY_CYCLES, "run.stat_cycles": 40})
    perturbed = p.with_values({"engine.rpm": p.engine.rpm * (1 + 1e-12)})
    same = _stats(p, True, perturbed)
    assert any(s["diff"] != 0 for s in same.values())                # the runs did part
    assert statistics_agree(same)[0], same
    changed = _stats(p, True, p.with_values({"contact.clearance": 25e-6}))
    agree, rejected = statistics_agree(changed)
    assert not agree and len(rejected) >= 2, rejected


def test_holm_rule_steps_down():
    from pistones.analysis.validation.backends import holm_rejections

    a, m = FAMILY_ALPHA, 8
    base = {f"m{i}": 0.5 for i in range(m)}
    assert holm_rejections(base) == set()
    # rank 1 against a/8, rank 2 against a/7 (Bonferroni's a/8 would keep it), rank 3 misses a/6: stop
    p = base | {"m0": 0.9 * a / 8, "m1": 0.9 * a / 7, "m2": 1.1 * a / 6}
    assert holm_rejections(p) == {"m0", "m1"}
    # the smallest p misses a/8: nothing is rejected, however small the next ones are against a/7
    p = base | {"m0": 1.01 * a / 8, "m1": 1.02 * a / 8}
    assert holm_rejections(p) == set()
    agree, rejected = statistics_agree({k: {"p_value": v} for k, v in (base | {"m0": 0.9 * a / 8}).items()})
    assert not agree and rejected == {"m0"}
