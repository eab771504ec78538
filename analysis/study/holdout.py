"""The hold-out check of selected optima: the winner's curse (docs/model.md s.5).

An optimum picked as the best of many noisy designs is, on average, luckier on the cycles
it was picked on than it will be afterwards (selection bias, the "winner's curse"). The
check: rerun the baseline and each optimum for ``N`` *fresh* cycles after the evaluated ones
(a sweep of ``run.cycles = C`` evaluated on its last cycles is rerun for ``C + N`` cycles and
evaluated on cycles ``C+1 .. C+N`` only; the first ``C`` cycles are the same deterministic
trajectory, so the hold-out cycles are new data the selection never saw) and recompute the
improvements with their intervals there. An improvement is **confirmed** when its hold-out
interval lies above zero.

The reruns are tasks of the sweep's run cache (:mod:`.sweep`: hashed on all their inputs,
stored under ``DIR/runs/``, run by :func:`.sweep.run_tasks`), so a second ``select`` takes them
from the cache and an interrupted one resumes.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from pistones.models import Params

from pistones.analysis.metrics.improvements import CRITERIA, GROUPS, members
from pistones.analysis.study.cost import run_cached, SWING, interval, record_cycles, swing_stats
from pistones.analysis.study.cache import Task, read_run, task_maker
from pistones.analysis.study.executor import run_task

#: default hold-out length (cycles), as the default ``run.stat_cycles`` (docs/model.md s.5)
DEFAULT_HOLDOUT = 40


@dataclass(frozen=True)
class HoldoutResult:
    """Outcome of :func:`run_holdout`.

    Attributes
    ----------
    n : int
        Hold-out cycles per run.
    cycles : list of int
        Their cycle numbers (``C+1 .. C+N``).
    baseline : dict
        The baseline rerun's ``status``, ``message`` and ``key``.
    designs : dict
        ``(epsilon, k_t, c_t)`` -> record (:func:`design_record`).
    n_computed, n_cached : int
        Reruns computed now / taken from the cache.
    """

    n: int
    cycles: list
    baseline: dict
    designs: dict
    n_computed: int
    n_cached: int


def holdout_params(params: Params, n: int) -> Params:
    """``params`` run for ``n`` more cycles and evaluated on those ``n`` only."""
    c = params.run.cycles
    return params.with_values({"run.cycles": c + n, "run.stat_cycles": n}, source=f"hold-out: cycles {c + 1}-{c + n}")


def build_holdout_tasks(params: Params, designs: Sequence[tuple[float, float, float]], n: int, *,
                        backend: str = "ode", pressure=None, model: str | None = None,
                        model_sha: str | None = None) -> tuple[Task, dict, dict]:
    """The baseline rerun, the design reruns ``{design: Task}`` and every task's hashed inputs."""
    hp = holdout_params(params, n)
    make, inputs = task_maker(backend=backend, pressure=pressure, model=model, model_sha=model_sha)

    base = make(hp, False, None)
    tasks = {}
    for e, k, c in designs:
        d = (float(e), float(k), float(c))
        tasks[d] = make(hp.with_values({"nes.mass_ratio": d[0], "nes.k_t": d[1], "nes.c_t": d[2]}, source="hold-out"),
                        True, d)
    return base, tasks, inputs


def run_holdout(params: Params, designs: Sequence[tuple[float, float, float]], out_dir: str | Path, n: int, *,
                confidence: float = 0.95, backend: str = "ode", pressure=None, model: str | None = None,
                model_sha: str | None = None, workers: int | None = None, scheduler: str | None = None,
                progress: bool = True, runner: Callable[[Task], dict] = run_task) -> HoldoutResult:
    """Rerun the baseline and ``designs`` over ``n`` fresh cycles (cached in ``out_dir/runs``).

    Parameters
    ----------
    params : Params
        The sweep's base set (``run.cycles`` = C: the cycles the selection saw end there).
    designs : sequence of (epsilon %, k_t Nm/rad^3, c_t Nms/rad)
    out_dir : path
        The run cache (the sweep's directory).
    n : int
        Hold-out cycles (>= 2 for an interval).
    confidence : float
        Level of the intervals.
    backend, pressure, model, model_sha
        As the sweep's runs.
    workers, scheduler, progress
        See :func:`.sweep.run_tasks`.
    runner : callable
        ``Task -> record`` (tests substitute stand-ins).
    """
    out_dir = Path(out_dir)
    from pistones.analysis.io import make_dirs

    make_dirs(out_dir, "runs", "histories")       # inside --out, under its lock
    base, tasks, inputs = build_holdout_tasks(params, designs, n, backend=backend, pressure=pressure, model=model,
                                              model_sha=model_sha)
    n_computed, n_cached = run_cached(out_dir, [base, *tasks.values()], inputs, runner, workers=workers, scheduler=scheduler,
               progress=progress)
    base_rec = (read_run(out_dir, base.key) or {}).get("result", {"status": "failed", "message": "not run"})
    c = params.run.cycles
    out = {d: design_record(base_rec, (read_run(out_dir, t.key) or {}).get("result"), confidence=confidence)
           for d, t in tasks.items()}
    return HoldoutResult(n=int(n), cycles=list(range(c + 1, c + n + 1)),
                         baseline={"key": base.key, "status": base_rec.get("status"), "message": base_rec.get("message")},
                         designs=out, n_computed=n_computed, n_cached=n_cached)


def design_record(base_rec: dict, rec: dict | None, *, confidence: float = 0.95) -> dict[str, Any]:
    """Improvements (criteria and groups), power-loss change and swing of one rerun against the baseline's.

    Returns
    -------
    dict
        ``status``, ``message``, ``key``-free: ``cycles`` (the hold-out cycle numbers),
        ``improvements`` ``{criterion or group: {mean, ci_low, ci_high, significance, confirmed}}``
        (%), ``confirmed`` ``{severity, noi, et: bool}`` (interval above zero),
        ``power_loss_change`` (%, :func:`.cost.power_loss_change`), ``gamma_amplitude``
        (:func:`.cost.swing_stats`, rad; None if not recorded) and ``max_penetration`` (m, the
        largest over the hold-out cycles).
    """
    ok = bool(rec) and rec.get("status") == "ok" and base_rec.get("status") == "ok"
    doc: dict[str, Any] = {"status": "ok" if ok else "failed",
                           "message": (rec or {}).get("message", "not run") if base_rec.get("status") == "ok"
                           else f"baseline: {base_rec.get('message')}",
                           "cycles": list((rec or {}).get("cycles", []))}
    imps: dict[str, Any] = {}
    for name in CRITERIA + tuple(GROUPS):
        mem = members(name)
        if ok:
            st = interval(record_cycles(base_rec, mem), record_cycles(rec, mem), confidence=confidence)
        else:
            st = {"mean": None, "ci_low": None, "ci_high": None, "significance": 0}
        st["confirmed"] = st["ci_low"] is not None and st["ci_low"] > 0
        imps[name] = st
    doc["improvements"] = imps
    doc["confirmed"] = {g: imps[g]["confirmed"] for g in GROUPS}
    if ok:
        doc["power_loss_change"] = interval(record_cycles(base_rec, ("power_loss_mean",)),
                                            record_cycles(rec, ("power_loss_mean",)), confidence=confidence,
                                            increase=True)
        pen = record_cycles(rec, ("max_penetration",))[:, 0]
        doc["max_penetration"] = float(np.nanmax(pen)) if np.isfinite(pen).any() else None
        sw = (rec.get("metrics") or {}).get(SWING)
        doc["gamma_amplitude"] = swing_stats(sw, confidence) if sw is not None else None
    else:
        doc["power_loss_change"] = None
        doc["max_penetration"] = None
        doc["gamma_amplitude"] = None
    return doc


def verdict(rec: dict | None) -> str:
    """One cell for the tables: which group improvements the hold-out confirms (``sev noi et``)."""
    if not rec:
        return "-"
    if rec.get("status") != "ok":
        return "failed"
    ok = [g for g in GROUPS if rec["confirmed"].get(g)]
    names = {"severity": "sev", "noi": "NoI", "et": "ET"}
    if len(ok) == len(GROUPS):
        return "all confirmed"
    return ("confirmed: " + ", ".join(names[g] for g in ok)) if ok else "none confirmed"
