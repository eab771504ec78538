"""Engine-speed robustness of an NES design (beyond the paper; ``pistones speeds``)

For each engine speed the 2-DOF baseline and one NES design are simulated; the docs/model.md s.5
improvements ``100 (|V_2dof| - |V_3dof|)/|V_2dof|`` are taken of the **means over the last
``run.stat_cycles`` cycles** of each metric (single cycles scatter by 15-25 %), averaged
into mean severity (four values), mean NoI (two) and mean ET (two) improvement, beside
the % increase of the cycle-mean friction power loss. Writes ``speeds.json`` (one row per
speed plus a verdict), ``speeds.nc`` (the same over dim ``rpm``) and ``speeds.png``.

Uncertainty: each improvement carries the delta-method standard error and 95 % interval
of :func:`pistones.analysis.metrics.improvements.group_improvement` (the design study's estimator:
cycles of a run treated as independent draws, the two runs as independent samples).
"""
from __future__ import annotations

import math

import numpy as np

from pistones.analysis.metrics.improvements import ET, GROUPS, NOI, SEVERITY
from pistones.analysis.study.designs import Design




def _cycles(res, key) -> np.ndarray:
    return np.asarray(res.cycle_values(key), float) if key in res.cycle_metrics else np.array([])


def compare(base: dict, nes: dict) -> dict:
    """One speed's row from the per-cycle metrics of the two runs.

    ``base`` and ``nes`` map metric name -> values over the evaluated (last) cycles.
    Improvements and their standard errors / 95 % intervals come from
    :func:`pistones.analysis.metrics.improvements.group_improvement` (ratio of cycle means, delta
    method with the members' covariance, Welch degrees of freedom), the same estimator the
    design study uses; ``*_last`` is the last cycle alone (the paper's basis).
    """
    from pistones.analysis.metrics.improvements import group_improvement, improvement

    def stats(keys):
        b = np.stack([base[k] for k in keys], axis=-1)
        n = np.stack([nes[k] for k in keys], axis=-1)
        return group_improvement(b, n)

    row = {}
    for group, keys in GROUPS.items():
        for k in keys:
            s = stats((k,))
            row[f"imp_{k}"], row[f"imp_{k}_std"] = float(s.mean), float(s.se)
            row[f"imp_{k}_last"] = float(improvement(base[k][-1], nes[k][-1]))
        s = stats(keys)
        row[group], row[f"{group}_std"] = float(s.mean), float(s.se)
        row[f"{group}_low"], row[f"{group}_high"] = float(s.low), float(s.high)
        row[f"{group}_last"] = float(np.mean([row[f"imp_{k}_last"] for k in keys]))
    # power: an increase is positive when the NES loses more (the opposite sign of an improvement)
    s = stats(("power_loss_mean",))
    row["power"], row["power_std"] = -float(s.mean), float(s.se)
    row["power_low"], row["power_high"] = -float(s.high), -float(s.low)
    pb, pn = base["power_loss_mean"], nes["power_loss_mean"]
    row["power_last"] = 100.0 * (pn[-1] / pb[-1] - 1.0) if pb[-1] else math.nan
    for name, v in (("power_2dof", pb), ("power_nes", pn)):
        row[name] = float(v.mean())
        row[f"{name}_std"] = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    row["feasible"] = bool(all(row[f"imp_{k}"] >= 0 for keys in GROUPS.values() for k in keys))
    return row


KEYS = SEVERITY + NOI + ET + ("power_loss_mean",)


def run_speed(params, design: Design, rpm: float) -> dict:
    """Baseline and NES at one speed: per-cycle metrics of the evaluated (last) cycles."""
    from pistones.analysis.backends.ode.run import simulate

    p = params.with_values({"engine.rpm": rpm}, source="--rpm")
    base = simulate(p, nes=False, store="none", evaluate="stats")
    nes = simulate(design.apply(p), nes=True, store="none", evaluate="stats")
    return {"rpm": rpm, "base": {k: _cycles(base, k) for k in KEYS}, "nes": {k: _cycles(nes, k) for k in KEYS},
            "success": bool(base.success and nes.success),
            "message": "; ".join(m for m, ok in ((f"2-DOF: {base.message}", base.success),
                                                 (f"NES: {nes.message}", nes.success)) if not ok),
            "solve_s": base.solve_s + nes.solve_s}


def verdict(rows: list[dict]) -> dict:
    """Where all three mean improvements stay positive, and how far they move with speed."""
    ok = [r for r in rows if r["success"]]
    good = [r["rpm"] for r in ok if all(r[g] > 0 for g in GROUPS)]
    feas = [r["rpm"] for r in ok if r["feasible"]]
    spread = {g: (min(r[g] for r in ok), max(r[g] for r in ok)) if ok else (math.nan, math.nan) for g in GROUPS}
    spread["power"] = (min(r["power"] for r in ok), max(r["power"] for r in ok)) if ok else (math.nan, math.nan)
    # an interval (95 %) excluding zero: the sign of the change is resolved at that speed
    significant = {g: {"better": [r["rpm"] for r in ok if r[f"{g}_low"] > 0],
                       "worse": [r["rpm"] for r in ok if r[f"{g}_high"] < 0]} for g in GROUPS}
    robust = bool(ok) and len(good) == len(ok)
    text = (f"all three mean improvements positive at {len(good)} of {len(ok)} speeds"
            + (f" ({', '.join(f'{v:g}' for v in good)} rpm)" if good and not robust else "")
            + f"; every improvement non-negative (docs/model.md s.5 feasibility) at {len(feas)} of {len(ok)}; "
            + "; ".join(f"{g} {lo:+.1f}..{hi:+.1f} %" for g, (lo, hi) in spread.items()))
    text += "; 95 % interval above / below zero at " + ", ".join(
        f"{g} {len(v['better'])}/{len(v['worse'])}" for g, v in significant.items()) + f" of {len(ok)} speeds"
    return {"robust": robust, "positive_at_rpm": good, "feasible_at_rpm": feas, "significant": significant,
            "range_pct": {g: list(v) for g, v in spread.items()}, "text": text}
