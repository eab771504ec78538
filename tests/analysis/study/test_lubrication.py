"""The dry/wet comparison of ``pistones lubrication`` on synthetic sweep datasets (no model is run)."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.metrics.improvements import CRITERIA
from pistones.analysis.study.lubrication import compare_contact_models
from pistones.analysis.study.writers import comparison_csv, comparison_doc, comparison_markdown

GRID = {"epsilon": [12.5], "k_t": [40.0, 80.0], "c_t": [0.01]}


def _sweep(scale, *, power_scale=1.0, seed=0, failed=()):
    """A sweep dataset: baseline metrics ~ 1 with scatter; design = baseline x ``scale`` (per k_t)."""
    rng = np.random.default_rng(seed)
    n = 20
    shape = (1, 2, 1, n)
    data = {}
    for m in CRITERIA:
        base = 1.0 + 0.05 * rng.standard_normal(n)
        design = np.empty(shape)
        for j, s in enumerate(scale):
            design[0, j, 0] = s * base * (1.0 + 0.01 * rng.standard_normal(n))
        data[m] = (("epsilon", "k_t", "c_t", "cycle"), design)
        data[f"baseline_{m}"] = (("cycle",), base)
    pb = 120.0 + rng.standard_normal(n)
    data["baseline_power_loss_mean"] = (("cycle",), pb)
    pd = np.empty(shape)
    for j in range(2):
        pd[0, j, 0] = power_scale * pb * (1.0 + 0.005 * rng.standard_normal(n))
    data["power_loss_mean"] = (("epsilon", "k_t", "c_t", "cycle"), pd)
    status = np.ones((1, 2, 1), dtype=np.int8)
    for j in failed:
        status[0, j, 0] = 0
    data["status"] = (("epsilon", "k_t", "c_t"), status)
    return xr.Dataset(data, coords={**GRID, "cycle": np.arange(41, 41 + n)})


def test_same_sweep_dry_and_wet_agrees_everywhere():
    ds = _sweep([0.8, 1.2])
    comp = compare_contact_models(ds, ds)
    for r in comp.rows:
        for g in ("severity", "noi", "et", "power_loss_change"):
            assert r["dry"][g] == r["wet"][g]
    for g in ("severity", "noi", "et", "power_loss_change"):
        a = comp.summary["agreement"][g]
        assert a["same"] == a["n"] == 2 and a["dry_only"] == a["wet_only"] == 0


def test_a_design_that_helps_only_dry_is_counted_and_exact():
    # k_t 40: 20 % lower metrics dry, 10 % higher wet; the improvement is 100 (1 - mean ratio)
    dry, wet = _sweep([0.8, 1.0], seed=1), _sweep([1.1, 1.0], seed=2, power_scale=1.05)
    comp = compare_contact_models(dry, wet)
    r = comp.rows[0]
    assert r["k_t"] == 40.0
    assert r["dry"]["severity"]["mean"] == pytest.approx(20.0, abs=1.0)
    assert r["wet"]["severity"]["mean"] == pytest.approx(-10.0, abs=1.0)
    assert r["dry"]["severity"]["significance"] == 1 and r["wet"]["severity"]["significance"] == -1
    assert r["wet"]["power_loss_change"]["mean"] == pytest.approx(5.0, abs=0.5)
    assert r["wet"]["power_loss_change"]["significance"] == 1
    for g in ("severity", "noi", "et"):
        assert comp.summary["agreement"][g]["dry_only"] == 1
        assert comp.summary["dry"][g]["better"] == 1 and comp.summary["wet"][g]["worse"] == 1
    # a friction rise is worse, not better: both wet designs cost 5 % more, the dry ones nothing
    pl = comp.summary["wet"]["power_loss_change"]
    assert pl["rise"] == 2 and pl["fall"] == 0 and pl["worse"] == 2 and pl["better"] == 0
    assert comp.summary["dry"]["power_loss_change"]["better"] == 0
    assert comp.summary["agreement"]["power_loss_change"]["wet_only"] == 0
    assert "| friction power (better: lower) | 0 / 0 / 2 | 0 / 2 / 0 |" in comparison_markdown(comp)


def test_failed_runs_are_recorded_and_excluded():
    comp = compare_contact_models(_sweep([0.8, 0.9]), _sweep([0.8, 0.9], failed=(1,)))
    assert comp.rows[1]["wet"]["status"] == "failed"
    assert comp.summary["wet"]["failed"] == 1 and comp.summary["agreement"]["severity"]["n"] == 1
    md = comparison_markdown(comp)
    assert "Failed runs: dry 0, wet 1" in md and "| failed |" in md
    csv = comparison_csv(comp).splitlines()
    assert len(csv) == 3 and csv[0].startswith("epsilon,k_t,c_t,dry_status")
    assert comparison_doc(comp)["schema"] == "pistones.lubrication/1"


def test_different_grids_are_refused():
    a = _sweep([0.8, 0.9])
    b = a.assign_coords(k_t=[40.0, 90.0])
    with pytest.raises(ValueError, match="k_t"):
        compare_contact_models(a, b)


def test_zero_in_both_runs_is_no_change():
    """A wet skirt has no impacts: NoI 0 against 0 is 0 %, with no spread; 0 against 1 is infinitely worse."""
    from pistones.analysis.metrics.improvements import group_improvement
    from pistones.analysis.metrics.objectives import improvement

    assert improvement(0.0, 0.0) == 0.0 and improvement(0.0, 1.0) == -np.inf and improvement(2.0, 1.0) == 50.0
    base = np.column_stack([np.zeros(10), 1.0 + 0.1 * np.arange(10)])     # member 1 always zero, member 2 not
    design = base * np.array([0.0, 0.8])
    st = group_improvement(base, design)
    assert st.mean == pytest.approx(10.0)                                  # (0 % + 20 %) / 2
    assert st.low < st.mean < st.high
    st0 = group_improvement(np.zeros(10), np.zeros(10))
    assert st0.mean == 0.0 and st0.low == 0.0 and st0.high == 0.0
    assert np.isnan(group_improvement(np.zeros(10), np.ones(10)).mean)


def test_wet_rows_carry_the_thinnest_film():
    """The wet sweep's ``min_film_thickness`` (m, per cycle) becomes each row's minimum over the cycles."""
    dry = _sweep([0.8, 0.9])
    wet = _sweep([0.8, 0.9], seed=3)
    film = np.full((1, 2, 1, wet.sizes["cycle"]), 6e-6)
    film[0, 0, 0, 7] = 2.5e-6                       # one thin cycle at k_t 40
    film[0, 1, 0, :] = np.nan                       # no film values at k_t 80
    wet["min_film_thickness"] = (("epsilon", "k_t", "c_t", "cycle"), film)
    comp = compare_contact_models(dry, wet, settings={"sigma": 0.5e-6})
    assert comp.rows[0]["wet"]["min_film_thickness"] == 2.5e-6
    assert comp.rows[1]["wet"]["min_film_thickness"] is None
    assert all(r["dry"]["min_film_thickness"] is None for r in comp.rows)
    md = comparison_markdown(comp)
    assert "min film wet (um)" in md and "| 2.50 |" in md and "4 sigma = 2.00 um" in md
    csv = comparison_csv(comp).splitlines()
    assert csv[0].endswith(",wet_min_film_thickness_m") and csv[1].endswith(",2.5e-06") and csv[2].endswith(",")


def _row(mu, film, sev, et, fric, noi=0.0, status="ok"):
    st = lambda m: {"mean": m, "ci_low": m, "ci_high": m, "significance": 0}    # noqa: E731
    wet = {"status": status, "min_film_thickness": film, "severity": st(sev), "et": st(et),
           "power_loss_change": st(fric), "noi": None if noi is None else st(noi)}
    dry = {"status": "ok", "severity": st(0.0), "et": st(0.0), "power_loss_change": st(0.0), "noi": st(5.0)}
    return {"epsilon": 12.5, "k_t": 40.0, "c_t": 0.01, "max_multiplier": mu, "dry": dry, "wet": wet}


def test_findings_split_the_designs_by_pendulum_stability():
    """The findings state each group's film and cost ranges exactly, and where asperities touch."""
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 5.97e-6, 1.1, 0.3, -0.3), _row(0.8, 5.98e-6, 4.0, 1.3, 0.2),
                    _row(1.9, 5.88e-6, 9.6, -0.6, 0.1), _row(3.3, 1.6e-6, 54.8, 17.7, 29.9, noi=None),
                    _row(3.3, -1.24e-6, 9.0, -11.1, 782.5), _row(2.0, 1e-6, 1.0, 1.0, 1.0, status="failed")]}
    stable, unstable, noi = findings(doc)
    assert stable.startswith("**Parametrically stable designs, max abs(mu) <= 1 (2 of 5)**")
    assert "film is 5.97 to 5.98 um" in stable and "severity improves by +1.1 to +4.0 %" in stable
    assert "friction power changes by -0.3 to +0.2 %" in stable and "asperity" not in stable
    assert "(3 of 5)" in unstable                                # the failed wet run is left out
    assert "from 5.88 um down to a nominal overlap of 1.24 um" in unstable
    assert "2 reach asperity contact (film below 4 sigma = 2.16 um, 1 with a nominal overlap" in unstable
    assert "changes by +0.1 to +782.5 % (+29.9 to +782.5 % where asperities touch)" in unstable
    assert "Every asperity contact of the wet grid is at an unstable design" in unstable
    assert noi.startswith("**NoI says nothing wet**")


def test_findings_claim_nothing_the_rows_do_not_show():
    from pistones.analysis.study.writers import findings

    # a stable design touching the asperities: no claim that only unstable ones do;
    # a wet NoI change: the baseline has impacts, so no "NoI says nothing"
    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 1.0e-6, 1.0, 1.0, 50.0, noi=12.0), _row(3.0, 0.5e-6, 2.0, 2.0, 90.0)]}
    out = findings(doc)
    assert len(out) == 2 and "Every asperity contact" not in out[1]
    assert "1 reach asperity contact" in out[0]
    assert findings({"rows": []}) == []


def test_findings_print_a_range_once_when_its_ends_print_alike():
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6},
           "rows": [_row(0.5, 5.97e-6, 2.3, 1.0001, -0.001), _row(0.6, 5.97e-6, 2.4, 0.9999, -0.004)]}
    (stable, _noi) = findings(doc)
    assert "film is 5.97 um;" in stable and "ET by +1.0 %;" in stable
    assert "friction power changes by +0.0 %." in stable           # no "-0.0 to -0.0 %"


def test_findings_count_a_film_of_exactly_zero_as_asperity_contact():
    from pistones.analysis.study.writers import findings

    doc = {"settings": {"sigma": 0.54e-6}, "rows": [_row(3.0, 0.0, 2.0, 2.0, 90.0), _row(3.0, 5e-6, 1.0, 1.0, 1.0)]}
    (unstable, _noi) = findings(doc)
    assert "1 reach asperity contact" in unstable and "nominal overlap" not in unstable.split("asperity contact")[1]
