"""Issue 11, items 3-4: cost of an optimum, candidate restriction, the hold-out check, the swing constraint."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import ParameterError, default_params
from pistones.analysis.study.cost import (_max_multiplier, candidate_mask, interval, optimum_costs,
                                          power_loss_change, sweep_params)
from pistones.analysis.study.holdout import build_holdout_tasks, design_record, holdout_params, run_holdout, verdict
from pistones.analysis.study.design_space import design_space
from pistones.analysis.study.optimise import run_optimise
from pistones.analysis.study.selection import add_costs, format_tables, optimum_designs, study_report, table_rows
from pistones.analysis.study.cache import METRICS, Task

import trust_data


# --------------------------------------------------------------------------- the multiplier adapter (analysis.stability)

def test_multiplier_matches_the_model_reference():
    """docs/model.md s.12: 12.5 %, c_t 0.02 gives max|mu| 0.83 at 4000 rpm and 1.06 at 4500 rpm;
    c_t,crit ~ 0.00111 epsilon at 3000 rpm (the multiplier crosses 1 within 3 % of it)."""
    p = default_params()
    assert _max_multiplier(p, 12.5, 0.02, 4000.0) == pytest.approx(0.83, abs=0.005)
    assert _max_multiplier(p, 12.5, 0.02, 4500.0) == pytest.approx(1.06, abs=0.005)
    crit = 0.00111 * 12.5
    assert _max_multiplier(p, 12.5, 0.97 * crit, 3000.0) > 1.0 > _max_multiplier(p, 12.5, 1.03 * crit, 3000.0)
    # k_t does not enter: only the set's NES length and the piston mass do
    assert _max_multiplier(p.with_values({"nes.k_t": 10.0}), 12.5, 0.02, 3000.0) == _max_multiplier(p, 12.5, 0.02, 3000.0)


# --------------------------------------------------------------------------- candidate restriction

def _select(ds, **kw):
    p = sweep_params(ds)
    mask, info = candidate_mask(ds, p, **kw)
    rep = study_report(ds, allowed=mask)
    return rep, p, info


@pytest.mark.parametrize("kw, want", [({}, (40.0, 0.005)), ({"stable_only": True}, (40.0, 0.02)),
                                      ({"max_swing_deg": 10.0}, (80.0, 0.02)), ({"max_swing_deg": 30.0}, (40.0, 0.02))])
def test_restrictions_pick_the_constructed_optima(kw, want):
    ds = trust_data.dataset()
    rep, _, info = _select(ds, **kw)
    for o in rep.mean.optima + rep.last.optima:
        assert (o.k_t, o.c_t) == want
    if kw:
        assert sum(info["n_allowed"].values()) == {"stable_only": 4, "max_swing_deg": 2 if kw.get("max_swing_deg") == 10 else 4}[
            next(iter(kw))]


def test_max_swing_needs_a_recorded_swing():
    ds = trust_data.dataset(swing=False)
    with pytest.raises(ParameterError, match="gamma_amplitude"):
        candidate_mask(ds, sweep_params(ds), max_swing_deg=10.0)
    with pytest.raises(ParameterError, match="max-swing"):
        candidate_mask(trust_data.dataset(), sweep_params(ds), max_swing_deg=-1.0)


def test_costs_of_the_optima_are_reported():
    ds = trust_data.dataset()
    rep, p, info = _select(ds)
    add_costs(rep, ds, p, restrictions=info)
    o = rep.details["mass_ratios"][1]["optimum"]
    c = o["cost"]
    assert c["gamma_amplitude"]["max"] == pytest.approx(0.8 * 1.01) and c["gamma_amplitude"]["source"] == "sweep"
    assert c["max_multiplier"] > 1 and c["stable"] is False and c["rpm"] == 3000.0
    # the design's power loss is the baseline's x 1.2 cycle by cycle: exactly +20 %
    assert c["power_loss_change"]["mean"] == pytest.approx(20.0, abs=1e-9)
    assert c["power_loss_change"]["ci_low"] < 20.0 < c["power_loss_change"]["ci_high"]
    t1, t2 = table_rows(rep)
    assert {"gamma_amplitude", "max_multiplier", "stable"} <= set(t1[0]) and "power_loss_change" in t2[0]
    assert "Table 3" in format_tables(rep) and "hold-out check off" in format_tables(rep)
    assert optimum_designs(rep) == [(10.0, 40.0, 0.005), (12.5, 40.0, 0.005)]


def test_power_loss_change_is_minus_the_improvement():
    base = np.array([100.0, 110.0, 90.0, 105.0])
    des = base * 1.3 + np.array([1.0, -1.0, 0.5, -0.5])
    st = power_loss_change(base, des)
    imp = interval(base[:, None], des[:, None])
    assert st["mean"] == pytest.approx(-imp["mean"]) and st["ci_low"] == pytest.approx(-imp["ci_high"])
    assert st["mean"] == pytest.approx(100 * (des.mean() / base.mean() - 1))


# --------------------------------------------------------------------------- the hold-out check

def fresh_runner(task: Task) -> dict:
    """Stand-in: evaluated cycles as the task asks; the design improves every metric by 10 % in cycles <= 4
    (what the selection saw) and worsens them by 5 % afterwards (the winner's curse)."""
    n, c = task.params.run.stat_cycles, task.params.run.cycles
    cycles = list(range(c - n + 1, c + 1))
    metrics = {}
    for m in METRICS:
        vals = []
        for k in cycles:
            v = 100.0 + (k % 3)                      # some spread
            if task.nes:
                v *= 0.9 if k <= 4 else 1.05
            vals.append(v)
        metrics[m] = vals
    metrics["gamma_amplitude"] = [0.01] * n if task.nes else [None] * n
    return {"status": "ok", "message": "success", "cycles": cycles, "metrics": metrics, "solve_s": 0.0, "stats": {}}


def test_holdout_reruns_fresh_cycles_and_catches_the_winners_curse(tmp_path):
    p = trust_data.params(cycles=4, stat=2)
    assert holdout_params(p, 3).run.cycles == 7 and holdout_params(p, 3).run.stat_cycles == 3
    res = run_holdout(p, [(12.5, 80.0, 0.02)], tmp_path, 3, runner=fresh_runner, progress=False)
    assert res.cycles == [5, 6, 7] and res.n_computed == 2 and res.baseline["status"] == "ok"
    rec = res.designs[(12.5, 80.0, 0.02)]
    assert rec["cycles"] == [5, 6, 7]
    # improvements there are exactly -5 %: not confirmed
    assert rec["improvements"]["severity"]["mean"] == pytest.approx(-5.0)
    assert rec["confirmed"] == {"severity": False, "noi": False, "et": False}
    assert verdict(rec) == "none confirmed"
    assert rec["gamma_amplitude"]["max"] == 0.01
    again = run_holdout(p, [(12.5, 80.0, 0.02)], tmp_path, 3, runner=fresh_runner, progress=False)
    assert again.n_computed == 0 and again.n_cached == 2


def test_confirmed_means_interval_above_zero():
    base = {"status": "ok", "cycles": [5, 6, 7], "metrics": {m: [100.0, 102.0, 98.0] for m in METRICS}}
    good = {"status": "ok", "cycles": [5, 6, 7], "metrics": {m: [80.0, 81.0, 79.0] for m in METRICS}}
    rec = design_record(base, good)
    assert all(rec["confirmed"].values()) and rec["improvements"]["noi"]["ci_low"] > 0
    assert verdict(rec) == "all confirmed"
    assert design_record(base, {"status": "failed", "message": "boom"})["status"] == "failed"


def test_holdout_cycles_continue_the_same_trajectory():
    """The premise of the check: a run of C + N cycles repeats the C-cycle run's cycles exactly
    (same deterministic integration), so cycles C+1..C+N are new data."""
    from pistones.analysis.backends.simulate import simulate

    p = default_params().with_values({"run.cycles": 3, "run.stat_cycles": 3})
    short = simulate(p, nes=True, store="none", evaluate="all").cycle_metrics
    long = simulate(holdout_params(p, 2).with_values({"run.stat_cycles": 5}), nes=True, store="none",
                    evaluate="all").cycle_metrics
    for m in ("et_acc_max", "noi_top", "et_ts", "max_penetration"):
        np.testing.assert_allclose(long[m].values[:3], short[m].values, rtol=1e-9, atol=0)


def test_holdout_tasks_share_the_sweep_hashing():
    p = trust_data.params()
    b1, t1, _ = build_holdout_tasks(p, [(10.0, 40.0, 0.02)], 4)
    b2, t2, _ = build_holdout_tasks(p, [(10.0, 40.0, 0.02)], 4)
    assert b1.key == b2.key and t1[(10.0, 40.0, 0.02)].key == t2[(10.0, 40.0, 0.02)].key
    assert build_holdout_tasks(p, [], 5)[0].key != b1.key


# --------------------------------------------------------------------------- the optimiser's swing constraint

def swing_runner(task: Task) -> dict:
    """Analytic stand-in: severity improves with the mass ratio; the swing is 0.5 u rad, u = (eps - 5)/15."""
    n, c = task.params.run.stat_cycles, task.params.run.cycles
    cycles = list(range(c - n + 1, c + 1))
    vals = {m: 1.0 for m in METRICS}
    vals["power_loss_mean"] = 100.0
    vals["gamma_amplitude"] = None
    if task.nes:
        u = (task.params.nes.mass_ratio - 5.0) / 15.0
        for m in ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min"):
            vals[m] = 1.0 - 0.5 * u
        vals["power_loss_mean"] = 100.0 * (1 + 0.5 * u * u + task.params.nes.c_t)
        vals["gamma_amplitude"] = 0.5 * u
    return {"status": "ok", "message": "success", "cycles": cycles,
            "metrics": {m: [x] * n for m, x in vals.items()}, "solve_s": 0.0, "stats": {}}


def test_optimiser_swing_constraint_keeps_swinging_designs_off_the_front(tmp_path):
    p = trust_data.params(cycles=4, stat=3)
    res = run_optimise(p, design_space(p), tmp_path, budget=80, pop_size=20, seed=2, runner=swing_runner,
                       max_gamma_amplitude_deg=10.0)
    limit = math.radians(10.0)
    front = res.front_evaluations()
    assert front and all(e.gamma_amplitude <= limit for e in front)
    # u <= limit / 0.5: the mass ratio is bounded by the constraint
    assert max(e.values["epsilon"] for e in front) <= 5 + 15 * limit / 0.5 + 1e-9
    outside = [e for e in res.evaluations if not e.within_swing]
    assert outside and res.settings["n_outside_swing"] == len(outside)
    assert all(np.isnan(e.vector).all() for e in outside)
    # without the constraint the largest mass ratios (most severity improvement) reach the front
    free = run_optimise(p, design_space(p), tmp_path, budget=80, pop_size=20, seed=2, runner=swing_runner)
    assert max(e.values["epsilon"] for e in free.front_evaluations()) > 5 + 15 * limit / 0.5
