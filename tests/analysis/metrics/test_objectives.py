"""Objective functions on synthetic signals with known answers, and the improvement statistics."""
import math

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.metrics.improvements import (CRITERIA, compare_designs, cycle_scores, group_improvement,
                                            improvement, improvements_dataset)
from pistones.analysis.metrics.objectives import contact_work, cycle_metrics_from_samples, onset_count


# --------------------------------------------------------------------------- objectives

def test_onset_count_known_onsets():
    # penetration with 3 positive lobes, the first starting exactly at d = 0 (counts: 0 -> >0)
    t = np.linspace(0, 1, 30001)
    d = np.sin(2 * np.pi * 3 * t)
    assert onset_count(d) == 3
    assert onset_count(-np.abs(d)) == 0
    assert onset_count(np.array([1.0, 1.0, -1.0, 0.0, 2.0, 0.0, 0.5])) == 2


def test_cycle_metrics_known_work_and_onsets():
    """Hertz + viscous contact on prescribed motion: work and onsets have closed forms.

    e_t = c + D sin(w t) (corner A), e_b = 0.5 c (no contact). With f = k d^1.5 + ch d' on
    d > 0: net work per lobe int ch d'^2 dt = ch D^2 w pi/2; loading part (d' > 0)
    = 0.4 k D^2.5 + ch D^2 w pi/4.
    """
    c, D, k, ch = 20e-6, 15e-6, 1.8e10, 50.0
    lobes, T = 4, 0.04
    w = 2 * np.pi * lobes / T
    t = np.linspace(0, T, 400001)
    e_t = c + D * np.sin(w * t)
    v_t = D * w * np.cos(w * t)
    a_t = -D * w * w * np.sin(w * t)
    dA = e_t - c
    fA = np.where(dA > 0, k * np.maximum(dA, 0) ** 1.5 + ch * v_t, 0.0)
    zero = np.zeros_like(t)
    e_b = 0.5 * c + zero
    m = cycle_metrics_from_samples(t, e_t, e_b, v_t, zero, a_t, zero, fA, zero, zero, zero, c)
    assert m["noi_top"] == lobes and m["noi_bottom"] == 0
    net = lobes * ch * D**2 * w * np.pi / 2
    load = lobes * (0.4 * k * D**2.5 + ch * D**2 * w * np.pi / 4)
    # trapezoid on 1e5 samples per lobe; the force jump at the lobe ends costs O(h)
    assert m["et_ts"] == pytest.approx(net, rel=2e-3)
    assert m["et_ts_loading"] == pytest.approx(load, rel=2e-3)
    assert m["et_ats"] == 0.0 and m["et_ats_loading"] == 0.0
    assert m["et_acc_max"] == pytest.approx(D * w * w, rel=1e-8)
    assert m["et_acc_min"] == pytest.approx(-D * w * w, rel=1e-8)
    assert m["max_penetration"] == pytest.approx(D, rel=1e-8)


def test_contact_work_exact_for_linear_integrand():
    t = np.linspace(0.0, 2.0, 11)
    # f d' = t (exact under the trapezoid rule): integral 2; loading part only where d' > 0
    w, wl = contact_work(np.ones_like(t), t, t)
    assert w == pytest.approx(2.0, abs=1e-14) and wl == pytest.approx(2.0, abs=1e-14)
    w, wl = contact_work(np.ones_like(t), -t, t)
    assert w == pytest.approx(-2.0, abs=1e-14) and wl == 0.0


# --------------------------------------------------------------------------- improvements

def test_single_cycle_improvement_sign_and_abs():
    assert improvement(10.0, 8.0) == pytest.approx(20.0)
    assert improvement(-10.0, -12.0) == pytest.approx(-20.0)       # |V| of the negative severities
    np.testing.assert_allclose(improvement([40, 50], [30, 60]), [25.0, -20.0])


def test_group_improvement_zero_spread_is_exact():
    base = np.full((10, 2), [10.0, 20.0])
    des = np.full((10, 2), [8.0, 19.0])
    st = group_improvement(base, des)
    # mean of 20 % and 5 %
    assert st.mean == pytest.approx(12.5, abs=1e-12)
    assert st.low == st.mean == st.high and st.se == 0.0
    assert st.significance == 1
    assert group_improvement(base, base).significance == 0


def test_cycle_scores_mean_equals_point_estimate():
    rng = np.random.default_rng(3)
    base = 10 + rng.standard_normal((12, 4))
    des = 9 + rng.standard_normal((5, 12, 4))
    st = group_improvement(base, des)
    np.testing.assert_allclose(cycle_scores(base, des).mean(axis=-1), st.mean, rtol=0, atol=1e-12)


def test_interval_matches_bootstrap():
    """Delta-method/Welch interval vs an independent percentile bootstrap over cycles."""
    rng = np.random.default_rng(7)
    n = 400
    cov = np.array([[1.0, 0.6], [0.6, 2.0]])
    base = rng.multivariate_normal([10.0, 15.0], cov, size=n)
    des = rng.multivariate_normal([9.0, 12.0], 1.5 * cov, size=n)
    st = group_improvement(base, des, confidence=0.9)
    boot = np.empty(4000)
    for b in range(boot.size):
        mb = base[rng.integers(0, n, n)].mean(axis=0)
        md = des[rng.integers(0, n, n)].mean(axis=0)
        boot[b] = 100 * (1 - (md / mb).mean())
    lo, hi = np.percentile(boot, [5, 95])
    assert st.low == pytest.approx(lo, abs=0.08 * (hi - lo))
    assert st.high == pytest.approx(hi, abs=0.08 * (hi - lo))
    assert st.se == pytest.approx(boot.std(), rel=0.06)


@pytest.mark.parametrize("k", [1, 2])
def test_interval_coverage(k):
    """95 % intervals cover the true improvement in about 95 % of repeated experiments (n = 10)."""
    rng = np.random.default_rng(11 + k)
    m2 = np.array([10.0, 40.0][:k])
    m3 = np.array([9.0, 30.0][:k])
    truth = 100 * (1 - (m3 / m2).mean())
    trials, hit = 2000, 0
    for _ in range(trials):
        base = m2 * (1 + 0.15 * rng.standard_normal((10, k)))
        des = m3 * (1 + 0.25 * rng.standard_normal((10, k)))
        st = group_improvement(base, des)
        hit += st.low <= truth <= st.high
    # binomial sd at 0.95 and 2000 trials is 0.005; the delta method is slightly liberal at n = 10
    assert 0.92 <= hit / trials <= 0.975


def test_compare_designs():
    rng = np.random.default_rng(5)
    a = rng.standard_normal(10)
    assert compare_designs(a, a) == (0.0, 1.0)
    diff, p = compare_designs(a + 5.0, a)
    assert diff == pytest.approx(5.0) and p < 1e-6
    assert compare_designs(np.ones(4), np.ones(4)) == (0.0, 1.0)
    assert compare_designs(np.ones(4), 2 * np.ones(4))[1] == 0.0


def test_improvements_dataset_last_and_feasible():
    n = 6
    cyc = np.arange(55, 61)
    rng = np.random.default_rng(2)
    ds = xr.Dataset(coords={"epsilon": [5.0], "k_t": [10.0, 20.0], "c_t": [0.0], "cycle": cyc})
    for m in CRITERIA:
        base = 100 + rng.standard_normal(n)
        ds[f"baseline_{m}"] = ("cycle", base)
        des = np.stack([0.9 * base + 0.01 * rng.standard_normal(n), 1.1 * base])[None, :, None, :]
        ds[m] = (("epsilon", "k_t", "c_t", "cycle"), des)
    imp = improvements_dataset(ds, eval_cycles=4)
    assert imp.attrs["cycles_used"] == "57 58 59 60"
    last = imp["improvement_last"].sel(criterion="noi_top", epsilon=5.0)
    b, d = ds["baseline_noi_top"].values[-1], ds["noi_top"].values[0, :, 0, -1]
    np.testing.assert_allclose(last.values[:, 0], 100 * (np.abs(b) - np.abs(d)) / np.abs(b))
    assert imp["feasible_last"].values.tolist() == [[[True], [False]]]
    assert imp["feasible_mean"].values.tolist() == [[[True], [False]]]
    sev = imp["improvement_mean"].sel(criterion="severity", k_t=20.0).item()
    assert sev == pytest.approx(-10.0, abs=1e-9)   # exactly 1.1 x baseline every cycle
    assert imp["significance"].sel(criterion="severity", k_t=20.0).item() == -1
    with pytest.raises(ValueError):
        improvements_dataset(ds, eval_cycles=7)
