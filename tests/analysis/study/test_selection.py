"""Selection procedure (docs/model.md s.5) on small hand-made improvement grids with known optima."""
import json
import math

import numpy as np
import pytest
import xarray as xr

from pistones.analysis.metrics.improvements import CRITERIA, GROUPS
from pistones.analysis.study.selection import (format_tables, group_means, ranked_population, select_optima, study_report,
                                         tables_csv)

EPS = [5.0, 10.0, 15.0]
KT = [10.0, 20.0, 30.0]
CT = [0.0, 0.01]


def grid(fill=-1.0):
    """Improvements (criterion, epsilon, k_t, c_t), every design infeasible by default."""
    return xr.DataArray(np.full((len(CRITERIA), len(EPS), len(KT), len(CT)), fill),
                        dims=("criterion", "epsilon", "k_t", "c_t"),
                        coords={"criterion": list(CRITERIA), "epsilon": EPS, "k_t": KT, "c_t": CT})


def put(v, eps, kt, ct, sev, noi, et):
    """Set a design's eight improvements so the group means are sev, noi, et."""
    for g, val in (("severity", sev), ("noi", noi), ("et", et)):
        for c in GROUPS[g]:
            v.loc[dict(criterion=c, epsilon=eps, k_t=kt, c_t=ct)] = val


@pytest.fixture
def values():
    v = grid()
    # eps 5: best severity 20 -> candidates need >= 10 (threshold 0.5)
    put(v, 5.0, 10.0, 0.0, sev=10.0, noi=5.0, et=1.0)
    put(v, 5.0, 20.0, 0.0, sev=20.0, noi=1.0, et=1.0)
    put(v, 5.0, 30.0, 0.0, sev=15.0, noi=9.0, et=3.0)    # ties with the next two on NoI and ET
    put(v, 5.0, 10.0, 0.01, sev=11.0, noi=9.0, et=3.0)   # same NoI/ET, higher c_t -> loses
    put(v, 5.0, 20.0, 0.01, sev=12.0, noi=9.0, et=3.0)
    put(v, 5.0, 30.0, 0.01, sev=8.0, noi=50.0, et=9.0)   # best NoI but below the severity threshold
    # eps 10: the highest severity is infeasible (one negative ET), another failed (NaN)
    put(v, 10.0, 10.0, 0.0, sev=40.0, noi=40.0, et=5.0)
    v.loc[dict(criterion="et_ats", epsilon=10.0, k_t=10.0, c_t=0.0)] = -0.1
    put(v, 10.0, 20.0, 0.0, sev=90.0, noi=90.0, et=90.0)
    v.loc[dict(criterion="noi_top", epsilon=10.0, k_t=20.0, c_t=0.0)] = np.nan
    put(v, 10.0, 30.0, 0.0, sev=6.0, noi=7.0, et=1.0)
    put(v, 10.0, 30.0, 0.01, sev=5.0, noi=7.0, et=2.0)   # NoI tie -> larger ET wins
    put(v, 10.0, 10.0, 0.01, sev=0.0, noi=0.0, et=0.0)    # feasible (>= 0) but no candidate
    # eps 15: nothing feasible -> NA
    put(v, 15.0, 10.0, 0.0, sev=30.0, noi=30.0, et=30.0)
    v.loc[dict(criterion="eb_acc_min", epsilon=15.0, k_t=10.0, c_t=0.0)] = -1e-9
    return v


def test_known_optima(values):
    sel = select_optima(values).by_epsilon()
    o5 = sel[5.0]
    assert (o5.k_t, o5.c_t) == (30.0, 0.0)          # lowest c_t beats lower k_t
    assert o5.n_feasible == 6 and o5.n_candidates == 5
    assert (o5.severity, o5.noi, o5.et) == (15.0, 9.0, 3.0)
    o10 = sel[10.0]
    assert (o10.k_t, o10.c_t) == (30.0, 0.01)       # ET tie-break
    assert o10.n_feasible == 3
    assert sel[15.0].na and sel[15.0].n_feasible == 0 and math.isnan(sel[15.0].severity)


def test_threshold_and_lowest_kt_tiebreak(values):
    # threshold 0.9: only the 20-severity design is a candidate
    assert (select_optima(values, threshold=0.9).by_epsilon()[5.0].k_t) == 20.0
    # remove the c_t = 0 winner: the two c_t = 0.01 ties resolve to the lowest k_t
    put(values, 5.0, 30.0, 0.0, sev=15.0, noi=-1.0, et=3.0)
    o = select_optima(values).by_epsilon()[5.0]
    assert (o.k_t, o.c_t) == (10.0, 0.01)
    # threshold 0: every feasible design competes, the NoI of 50 wins
    o0 = select_optima(values, threshold=0.0).by_epsilon()[5.0]
    assert (o0.k_t, o0.c_t) == (30.0, 0.01)
    with pytest.raises(ValueError):
        select_optima(values, threshold=1.5)


def test_group_means_use_all_members():
    v = grid()
    put(v, 5.0, 10.0, 0.0, sev=10.0, noi=10.0, et=10.0)
    put(v, 5.0, 20.0, 0.0, sev=10.0, noi=10.0, et=10.0)
    # second design: same mean NoI (10) from unequal members, but a higher severity mean
    v.loc[dict(criterion="noi_top", epsilon=5.0, k_t=20.0, c_t=0.0)] = 5.0
    v.loc[dict(criterion="noi_bottom", epsilon=5.0, k_t=20.0, c_t=0.0)] = 15.0
    v.loc[dict(criterion="eb_acc_max", epsilon=5.0, k_t=20.0, c_t=0.0)] = 14.0
    g = group_means(v)
    assert g["noi"][0, 1, 0] == pytest.approx(10.0) and g["severity"][0, 1, 0] == pytest.approx(11.0)
    o = select_optima(v).by_epsilon()[5.0]
    # NoI tie (10 = 10) -> ET tie -> lowest c_t tie -> lowest k_t, despite the higher severity
    assert (o.k_t, o.c_t, o.severity) == (10.0, 0.0, 10.0)


def test_ranked_population_order(values):
    pop = ranked_population(values, 5.0)
    assert list(zip(pop["c_t"], pop["k_t"])) == [(0.0, 10.0), (0.0, 20.0), (0.0, 30.0),
                                                (0.01, 10.0), (0.01, 20.0), (0.01, 30.0)]
    assert list(pop["index"]) == [1, 2, 3, 4, 5, 6]
    assert len(ranked_population(values, 15.0)["k_t"]) == 0


def synthetic_sweep(seed=1, n=12):
    """A raw sweep dataset: baseline cycles and designs = baseline scale x factor + noise."""
    rng = np.random.default_rng(seed)
    metrics = CRITERIA
    scale = {"et_acc_max": 8e3, "et_acc_min": -1e4, "eb_acc_max": 1e4, "eb_acc_min": -1.6e4,
             "noi_top": 42.0, "noi_bottom": 58.0, "et_ts": 0.02, "et_ats": 0.003}
    shape = (len(EPS), len(KT), len(CT))
    ds = xr.Dataset(coords={"epsilon": EPS, "k_t": KT, "c_t": CT, "cycle": np.arange(50 - n + 1, 51)})
    factor = np.ones(shape)
    factor[0, 1, 0] = 0.8          # 20 % better on everything, clearly
    factor[0, 2, 1] = 0.85
    factor[2] = 1.3                # eps 15: worse everywhere
    for m in metrics:
        base = scale[m] * (1 + 0.1 * rng.standard_normal(n))
        ds[f"baseline_{m}"] = ("cycle", np.round(base) if m.startswith("noi") else base)
        des = scale[m] * factor[..., None] * (1 + 0.1 * rng.standard_normal(shape + (n,)))
        ds[m] = (("epsilon", "k_t", "c_t", "cycle"), np.round(des) if m.startswith("noi") else des)
    ds["status"] = (("epsilon", "k_t", "c_t"), np.ones(shape, np.int8))
    ds.attrs.update(backend="synthetic", rpm=3000.0, cycles=50)
    return ds


def test_study_report_on_synthetic_sweep():
    ds = synthetic_sweep()
    rep = study_report(ds, eval_cycles=10)
    d = rep.details
    assert d["eval_cycles"] == 10 and d["cycles_used"].split()[0] == "41"
    rec = {r["epsilon"]: r for r in d["mass_ratios"]}
    # the 20 %-better design is the multi-cycle optimum at eps 5, significantly better in every group
    om = rec[5.0]["optimum_multicycle"]
    assert (om["k_t"], om["c_t"]) == (20.0, 0.0)
    for g in ("severity", "noi", "et"):
        s = om["improvements"][g]
        assert s["significance"] == 1 and s["ci_low"] < s["mean"] < s["ci_high"]
        assert abs(s["mean"] - 20.0) < 3 * (s["ci_high"] - s["ci_low"])
    assert om["neighbours"]["n_neighbours"] == 5       # k_t 10/30 x c_t 0/0.01 and (20, 0.01)
    assert rec[15.0]["optimum"]["na"] and rec[15.0]["optimum_multicycle"]["na"]
    assert rec[15.0]["paper"]["na"] is True
    assert rec[5.0]["paper"]["table2"]["noi"] == 7.69
    # JSON-serialisable without NaN
    json.dumps(d, allow_nan=False)
    text = format_tables(rep)
    assert "| 15 | NA | NA |" in text and "20 / 0.005" in text
    t1, t2 = tables_csv(rep)
    assert t1.splitlines()[0].startswith("epsilon,k_t,c_t") and len(t2.splitlines()) == 4


def test_study_figures_show_the_report():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pistones.analysis.plots.study import plot_improvement_contours, study_figures

    rep = study_report(synthetic_sweep(), eval_cycles=10)
    figs = study_figures(rep)
    # no contour figure: the paper's 7.5/12.5/20 % are not on this grid
    assert sorted(figs) == ["fig11_ranked_severity", "fig12_ranked_noi", "fig13_ranked_et", "fig14_optima"]
    n_opt = sum(not r["optimum"]["na"] for r in rep.details["mass_ratios"])
    bars = [p for p in figs["fig14_optima"].axes[0].patches]
    assert len(bars) == 8 * n_opt
    fig = plot_improvement_contours(rep.improvements, 5.0, basis="mean")
    feas = int(rep.improvements["feasible_mean"].sel(epsilon=5.0).sum())
    circles = fig.axes[0].collections
    assert any(len(c.get_offsets()) == feas and c.get_label().startswith("feasible") for c in circles)
    for f in list(figs.values()) + [fig]:
        plt.close(f)
