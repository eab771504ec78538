"""Does the cubic spring do the work? Each optimum rerun with ``k_t = 0`` (and ``c_t = 0`` where stable).

The NES is meant to work through its nonlinear (cubic) torsion spring. At the paper's designs
the damper's torque is orders of magnitude larger than the spring's (docs/model.md s.12), so
the question is answered by experiment: every selected optimum is rerun

- with ``k_t = 0`` (the same pendulum and damper, no spring), and
- with ``c_t = 0`` (the spring alone) where the linearised pendulum is then still parametrically
  stable (``max |mu| <= 1`` at the sweep's speed; otherwise that rerun is skipped and says why),

with the sweep's settings, together with the design itself and the baseline, so the three share
one set of cycles and tolerances. Per criterion group (severity, NoI, ET) the design's and the
variant's per-cycle scores are compared by Welch's t-test
(:func:`pistones.analysis.metrics.improvements.compare_designs`). The spring *matters* at a
design when, for some group, removing it changes the mean improvement by at least ``min_effect``
percentage points with ``p < 1 - confidence``; otherwise the nonlinearity does not measurably
contribute there. Every run is cached in the sweep's ``runs/`` directory.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Sequence

from pistones.models import Params

from pistones.analysis.metrics.improvements import GROUPS, MIN_EFFECT, compare_designs, cycle_scores, members
from pistones.analysis.study.cost import interval, max_multiplier, record_cycles, run_cached
from pistones.analysis.study.cache import Task, read_run, task_maker
from pistones.analysis.study.executor import run_task


def _tasks(params: Params, designs, *, backend: str, pressure, model, model_sha):
    make, inputs = task_maker(backend=backend, pressure=pressure, model=model, model_sha=model_sha)

    base = make(params, False, None)
    plan = {}
    for e, k, c in designs:
        d = (float(e), float(k), float(c))
        mm0 = max_multiplier(params, d[0], 0.0, params.engine.rpm)
        plan[d] = {
            "design": make(params.with_values({"nes.mass_ratio": d[0], "nes.k_t": d[1], "nes.c_t": d[2]},
                                              source="spring check"), True, d),
            "k_t_zero": make(params.with_values({"nes.mass_ratio": d[0], "nes.k_t": 0.0, "nes.c_t": d[2]},
                                                source="spring check: k_t = 0"), True, (d[0], 0.0, d[2])),
            "c_t_zero": (make(params.with_values({"nes.mass_ratio": d[0], "nes.k_t": d[1], "nes.c_t": 0.0},
                                                 source="spring check: c_t = 0"), True, (d[0], d[1], 0.0))
                         if mm0 <= 1.0 else None),
            "max_multiplier_c_t_zero": mm0,
        }
    return base, plan, inputs


def compare_variant(base_rec: dict, design_rec: dict, variant_rec: dict, *, confidence: float = 0.95,
                    min_effect: float = MIN_EFFECT) -> dict[str, Any]:
    """The design against one variant (run records with the same cycles), per group (module docstring)."""
    ok = all(r and r.get("status") == "ok" for r in (base_rec, design_rec, variant_rec))
    if not ok:
        bad = next(n for n, r in (("baseline", base_rec), ("design", design_rec), ("variant", variant_rec))
                   if not (r and r.get("status") == "ok"))
        return {"status": "failed", "message": f"{bad} run failed", "matters": None}
    alpha = 1.0 - confidence
    groups, matters = {}, False
    for g in GROUPS:
        mem = members(g)
        b, d, v = (record_cycles(r, mem) for r in (base_rec, design_rec, variant_rec))
        imp_d = interval(b, d, confidence=confidence)
        imp_v = interval(b, v, confidence=confidence)
        diff, p = compare_designs(cycle_scores(b, d), cycle_scores(b, v))
        big = (imp_d["mean"] is not None and imp_v["mean"] is not None
               and abs(imp_d["mean"] - imp_v["mean"]) >= min_effect)
        m = bool(big and p is not None and p < alpha)
        matters |= m
        groups[g] = {"design": imp_d, "variant": imp_v, "difference": None if diff != diff else float(diff),
                     "p": None if p != p else float(p), "matters": m}
    return {"status": "ok", "groups": groups, "matters": matters}


def run_spring_check(params: Params, designs: Sequence[tuple[float, float, float]], out_dir: str | Path, *,
                     confidence: float = 0.95, min_effect: float = MIN_EFFECT, backend: str = "ode", pressure=None,
                     model: str | None = None, model_sha: str | None = None, workers: int | None = None,
                     scheduler: str | None = None, progress: bool = True,
                     runner: Callable[[Task], dict] = run_task) -> dict[str, Any]:
    """Rerun ``designs`` with ``k_t = 0`` and ``c_t = 0`` (where stable); the ``spring_check`` block of
    ``selection.json``.

    Returns
    -------
    dict
        ``designs``: one record per design (``epsilon``, ``k_t``, ``c_t``, ``k_t_zero`` and
        ``c_t_zero`` from :func:`compare_variant` or a ``skipped`` reason), ``n_matters`` /
        ``n_checked`` (designs where removing the spring matters), settings and run counts.
    """
    out_dir = Path(out_dir)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    base, plan, inputs = _tasks(params, designs, backend=backend, pressure=pressure, model=model, model_sha=model_sha)
    tasks = [base] + [t for p in plan.values() for t in (p["design"], p["k_t_zero"], p["c_t_zero"]) if t is not None]
    n_computed, n_cached = run_cached(out_dir, tasks, inputs, runner, workers=workers, scheduler=scheduler,
                                      progress=progress)

    def rec(t):
        return (read_run(out_dir, t.key) or {}).get("result")

    b = rec(base)
    rows = []
    for d, p in plan.items():
        r: dict[str, Any] = {"epsilon": d[0], "k_t": d[1], "c_t": d[2]}
        r["k_t_zero"] = compare_variant(b, rec(p["design"]), rec(p["k_t_zero"]), confidence=confidence,
                                        min_effect=min_effect)
        if p["c_t_zero"] is None:
            r["c_t_zero"] = {"status": "skipped", "matters": None,
                             "message": f"parametrically unstable at c_t = 0 (max abs(mu) = {p['max_multiplier_c_t_zero']:.3f})"}
        else:
            r["c_t_zero"] = compare_variant(b, rec(p["design"]), rec(p["c_t_zero"]), confidence=confidence,
                                            min_effect=min_effect)
        rows.append(r)
    checked = [r for r in rows if r["k_t_zero"]["status"] == "ok"]
    return {"definition": "each optimum rerun with k_t = 0 (and c_t = 0 where stable); the spring matters where a "
                          f"group's mean improvement changes by >= {min_effect:g} points with Welch p < {1 - confidence:.2g}",
            "min_effect": float(min_effect), "confidence": float(confidence), "cycles": int(params.run.cycles),
            "eval_cycles": int(params.run.stat_cycles), "designs": rows,
            "n_checked": len(checked), "n_matters": sum(bool(r["k_t_zero"]["matters"]) for r in checked),
            "n_computed": n_computed, "n_cached": n_cached}


def spring_text(doc: dict | None) -> tuple[str, str]:
    """Verdict and reason of the row "does the cubic spring do the work" from a ``spring_check`` block."""
    if not doc or not doc.get("designs"):
        return "not testable", "no spring check ran (select --no-spring-check, or no optimum selected)"
    n, m = doc.get("n_checked", 0), doc.get("n_matters", 0)
    if not n:
        return "not testable", "every k_t = 0 rerun failed"
    parts = []
    for r in doc["designs"]:
        kz = r["k_t_zero"]
        if kz["status"] != "ok":
            continue
        sev = kz["groups"]["severity"]
        parts.append(f"{r['epsilon']:g} % ({r['k_t']:g}, {r['c_t']:g}): severity {sev['design']['mean']:+.1f} % with "
                     f"the spring, {sev['variant']['mean']:+.1f} % without" + (" (matters)" if kz["matters"] else ""))
    why = (f"removing the spring (k_t = 0) changes an improvement measurably at {m} of {n} optima; "
           + "; ".join(parts[:6]) + (f"; and {len(parts) - 6} more" if len(parts) > 6 else ""))
    verdict = "yes" if m == n else ("partly" if m else "no")
    return verdict, why
