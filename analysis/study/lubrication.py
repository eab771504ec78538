"""Does the NES still pay when the skirt is lubricated? The same reduced design grid, dry and wet.

Two sweeps (:func:`pistones.analysis.study.sweep.run_sweep`) over one epsilon x k_t x c_t grid:
``contact.model = "hertz"`` (the dry corners) and ``contact.model = "reynolds"`` (the oil film,
docs/lubrication.md), each with its own 2-DOF baseline of the same contact model and its own
run cache (the contact model is part of every run's key). For each design the improvements
(severity, NoI, ET, docs/model.md s.5) and the friction-power change are compared, each as the
multi-cycle mean over the evaluated cycles with its interval (:func:`.cost.interval`). The
impact metrics of a wet run are defined in docs/lubrication.md (the film's side loads in place
of the corner forces), so "the NES reduces impacts" is asked of each contact model against its
own baseline, never across them.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pistones.models.params import Params

from pistones.analysis.metrics.improvements import MIN_EFFECT, holds, improvements_dataset, members
from pistones.analysis.study.cost import power_loss_change

__all__ = ["CONTACTS", "GROUPS", "ContactComparison", "run_contact_comparison", "compare_contact_models",
           "with_stability", "FULL_MODEL", "full_model", "run_full_model", "grid_agreement", "pick_full_designs"]

#: the two contact models compared, by label
CONTACTS = {"dry": "hertz", "wet": "reynolds"}
#: the criterion groups compared
GROUPS = ("severity", "noi", "et")
#: the full model's run length (cycles, evaluated cycles): a starved film costs ~11 s of CPU per 3-DOF
#: cycle on the default film grid and ~17 s on the refined one (docs/lubrication.md s.11.2.3), so
#: sixty cycles for four runs would take most of an hour on two cores
FULL_CYCLES, FULL_EVAL_CYCLES = 12, 6


@dataclass(frozen=True)
class ContactComparison:
    """Per design, dry against wet: improvements and friction-power change with intervals.

    Attributes
    ----------
    rows : list of dict
        One per design: ``epsilon``, ``k_t``, ``c_t``, and per contact label (``dry``, ``wet``)
        a dict with ``<group>`` (``mean``, ``ci_low``, ``ci_high``, ``significance``, %) for
        each of :data:`GROUPS`, ``power_loss_change`` (same keys, %) and ``status``.
    baselines : dict
        Per contact label: the 2-DOF baseline's mean power loss (W) and the evaluated cycles.
    summary : dict
        Per contact label and group: designs with a significant improvement, deterioration,
        neither; designs where the two contact models agree in significance; counts failed.
    settings : dict
        Grid, cycles, evaluated cycles, confidence, rpm.
    full : dict or None
        The full slap model's runs (:func:`run_full_model`), None when it was not run.
    """

    rows: list[dict[str, Any]]
    baselines: dict[str, Any]
    summary: dict[str, Any]
    settings: dict[str, Any] = field(default_factory=dict)
    full: dict[str, Any] | None = None


def run_contact_comparison(params: Params, grid, out_dir: str | Path, *, workers: int | None = None,
                           progress: bool = True, confidence: float = 0.95, pressure=None, full_designs: int = 0,
                           full_refine: int = 1, full_cycles: int = FULL_CYCLES,
                           full_eval_cycles: int = FULL_EVAL_CYCLES, min_effect: float = MIN_EFFECT) -> ContactComparison:
    """Run (or resume) the dry and the wet sweep of ``grid`` into ``out_dir/dry`` and ``out_dir/wet``,
    and with ``full_designs`` > 0 the full slap model into ``out_dir/full`` (:func:`run_full_model`).

    Parameters
    ----------
    params : Params
        Base set (engine speed, cycles, ``run.stat_cycles``, tolerances); its ``contact.model``
        is overridden per sweep.
    grid : Grid
        The reduced design grid (:class:`pistones.analysis.study.grid.Grid`).
    out_dir : path
        Holds ``dry/`` and ``wet/`` (each a sweep folder with its run cache).
    workers : int, optional
        Local worker processes per sweep.
    progress : bool
        Progress bars on stderr.
    confidence : float
        Level of the intervals.
    pressure : PressureTable, optional
        A measured pressure trace.
    full_designs : int
        How many designs (:func:`pick_full_designs`) also run on the full slap model; 0: none.
    full_refine : int
        How many of those (and their baseline) also run on the refined film grid (the grid check).
    full_cycles, full_eval_cycles : int
        The full model's run length and evaluated cycles.
    min_effect : float
        The verdict rule's minimum effect (%), also the grid check's tolerance (percentage points).
    """
    from pistones.analysis.study.sweep import SweepSpec, run_sweep

    out_dir = Path(out_dir)
    data = {}
    for label, model in CONTACTS.items():
        p = params.with_values({"contact.model": model}, source=f"contact comparison ({label})")
        res = run_sweep(SweepSpec(params=p, grid=grid, pressure=pressure), out_dir / label, workers=workers,
                        progress=progress)
        data[label] = res.dataset
    comp = compare_contact_models(data["dry"], data["wet"], confidence=confidence,
                                  settings={"rpm": float(params.engine.rpm), "cycles": int(params.run.cycles),
                                            "eval_cycles": int(params.run.stat_cycles), "confidence": confidence,
                                            "sigma": float(params.friction.sigma),
                                            "wet_film": {"cavitation": params.lube.cavitation,
                                                         "supply": params.lube.supply},
                                            "grid": {"epsilon": list(map(float, grid.epsilon)),
                                                     "k_t": list(map(float, grid.k_t)),
                                                     "c_t": list(map(float, grid.c_t))}})
    comp = with_stability(comp, params)
    if full_designs > 0:
        picked = pick_full_designs(comp.rows, full_designs)
        full = run_full_model(params, [(r["epsilon"], r["k_t"], r["c_t"]) for r in picked], out_dir / "full",
                              cycles=full_cycles, eval_cycles=full_eval_cycles, refine=full_refine,
                              confidence=confidence, min_effect=min_effect, pressure=pressure, workers=workers,
                              progress=progress)
        full["settings"]["picked_by"] = ("the parametrically stable designs with the largest mean dry severity "
                                         "improvement, best first" if any(r.get("max_multiplier") is not None and
                                                                          r["max_multiplier"] <= 1.0 for r in picked)
                                         else "the designs with the largest mean dry severity improvement "
                                              "(no parametrically stable design ran)")
        comp = ContactComparison(rows=comp.rows, baselines=comp.baselines, summary=comp.summary,
                                 settings=comp.settings, full=full)
    return comp


def with_stability(comp: ContactComparison, params: Params) -> ContactComparison:
    """``comp`` with each row's ``max_multiplier`` (linearised pendulum at the run's rpm, docs/stability.md).

    The Floquet multiplier does not depend on k_t or on the contact model; a row above 1 is a
    parametrically unstable pendulum, which explains designs whose swing (and friction) runs away.
    """
    from pistones.analysis.study.cost import max_multiplier

    rpm = float(params.engine.rpm)
    cache: dict = {}
    rows = []
    for r in comp.rows:
        key = (r["epsilon"], r["c_t"])
        if key not in cache:
            cache[key] = float(max_multiplier(params, r["epsilon"], r["c_t"], rpm))
        rows.append({**r, "max_multiplier": cache[key]})
    return ContactComparison(rows=rows, baselines=comp.baselines, summary=comp.summary, settings=comp.settings,
                             full=comp.full)


def _stat(imp, group: str, e, k, c) -> dict[str, Any]:
    pick = dict(criterion=group, epsilon=e, k_t=k, c_t=c)

    def num(name):
        v = float(imp[name].sel(**pick).values)
        return v if np.isfinite(v) else None
    return {"mean": num("improvement_mean"), "ci_low": num("improvement_low"), "ci_high": num("improvement_high"),
            "significance": int(imp["significance"].sel(**pick).values)}


def compare_contact_models(dry, wet, *, confidence: float = 0.95, settings: dict | None = None) -> ContactComparison:
    """Compare two sweep datasets of the same grid: the dry and the wet contact model.

    Parameters
    ----------
    dry, wet : xarray.Dataset
        Sweep datasets (:func:`pistones.analysis.study.sweep.load_dataset`) over the same
        ``epsilon``, ``k_t``, ``c_t`` coordinates and evaluated cycles.
    confidence : float
        Level of the intervals.
    settings : dict, optional
        Stored in the result as is.

    Raises
    ------
    ValueError
        If the two grids differ.
    """
    for d in ("epsilon", "k_t", "c_t"):
        if not np.array_equal(np.asarray(dry[d].values, float), np.asarray(wet[d].values, float)):
            raise ValueError(f"the dry and wet sweeps have different {d} grids")
    imps = {lab: improvements_dataset(ds, confidence=confidence) for lab, ds in (("dry", dry), ("wet", wet))}
    liner = {lab: _liner_improvements(ds, confidence) for lab, ds in (("dry", dry), ("wet", wet))}
    sets = {"dry": dry, "wet": wet}
    rows = []
    for e in dry["epsilon"].values:
        for k in dry["k_t"].values:
            for c in dry["c_t"].values:
                row: dict[str, Any] = {"epsilon": float(e), "k_t": float(k), "c_t": float(c)}
                for lab, ds in sets.items():
                    point = ds.sel(epsilon=e, k_t=k, c_t=c)
                    st = int(point["status"].values)                  # 1 ok, 0 failed, -1 not run
                    rec: dict[str, Any] = {"status": {1: "ok", 0: "failed"}.get(st, "not run")}
                    for g in GROUPS:
                        rec[g] = _stat(imps[lab], g, e, k, c) if g in imps[lab]["criterion"].values else None
                    if "power_loss_mean" in ds and "baseline_power_loss_mean" in ds:
                        rec["power_loss_change"] = power_loss_change(ds["baseline_power_loss_mean"].values,
                                                                     point["power_loss_mean"].values,
                                                                     confidence=confidence)
                    else:
                        rec["power_loss_change"] = None
                    rec["min_film_thickness"] = _min_film(point)
                    rec["a_liner_rms"] = (_stat(liner[lab], "a_liner_rms", e, k, c)
                                          if liner[lab] is not None and st == 1 else None)
                    row[lab] = rec
                rows.append(row)
    baselines = {}
    for lab, ds in sets.items():
        pl = ds["baseline_power_loss_mean"].values if "baseline_power_loss_mean" in ds else np.array([np.nan])
        baselines[lab] = {"power_loss_mean_W": float(np.nanmean(pl)) if np.isfinite(pl).any() else None,
                          "cycles": [int(x) for x in ds["cycle"].values]}
    return ContactComparison(rows=rows, baselines=baselines, summary=_summary(rows), settings=dict(settings or {}))


def _liner_improvements(ds, confidence: float):
    """The liner RMS improvement over the evaluated cycles but the first, or None without two of them.

    A sweep's record starts the liner's modes from rest at its first evaluated cycle, which then
    rings (docs/alternatives.md, "the liner's warm-up"); the later cycles are the liner's own response.
    """
    if "a_liner_rms" not in ds or "baseline_a_liner_rms" not in ds or ds.sizes["cycle"] < 3:
        return None
    imp = improvements_dataset(ds.isel(cycle=slice(1, None)), confidence=confidence)
    return imp if "a_liner_rms" in imp["criterion"].values else None


def _min_film(point) -> float | None:
    """The thinnest oil film over the evaluated cycles (m), None for a dry or failed run."""
    if "min_film_thickness" not in point or int(point["status"].values) != 1:
        return None
    h = np.asarray(point["min_film_thickness"].values, dtype=float)
    return float(np.nanmin(h)) if np.isfinite(h).any() else None


def _merit(g: str, significance: int) -> int:
    """+1 better, -1 worse, 0 neither: an improvement's significance, or minus a friction change's
    (``power_loss_change`` > 0 is a rise in friction power, which is worse)."""
    return -significance if g == "power_loss_change" else significance


def _summary(rows) -> dict[str, Any]:
    """Per contact model and criterion: designs better / worse / neither (for the friction power
    also ``rise`` and ``fall``); per criterion where the two contact models agree."""
    out: dict[str, Any] = {}
    for lab in CONTACTS:
        per = {}
        for g in (*GROUPS, "power_loss_change"):
            sig = [r[lab][g]["significance"] for r in rows if r[lab]["status"] == "ok" and r[lab].get(g)]
            merit = [_merit(g, s) for s in sig]
            per[g] = {"better": sum(m > 0 for m in merit), "worse": sum(m < 0 for m in merit),
                      "neither": sum(m == 0 for m in merit), "n": len(sig)}
            if g == "power_loss_change":
                per[g].update(rise=sum(s > 0 for s in sig), fall=sum(s < 0 for s in sig))
        per["failed"] = sum(r[lab]["status"] != "ok" for r in rows)
        out[lab] = per
    agree = {}
    for g in (*GROUPS, "power_loss_change"):
        both = [(_merit(g, r["dry"][g]["significance"]), _merit(g, r["wet"][g]["significance"])) for r in rows
                if r["dry"]["status"] == r["wet"]["status"] == "ok" and r["dry"].get(g) and r["wet"].get(g)]
        agree[g] = {"same": sum(a == b for a, b in both), "n": len(both),
                    "dry_only": sum(a > 0 and b <= 0 for a, b in both), "wet_only": sum(b > 0 and a <= 0 for a, b in both)}
    out["agreement"] = agree
    return out


# --------------------------------------------------------------------------- the full slap model (issue 21 item 8)

#: the full slap model of issue 21, as overrides of the base set: the ONE place that defines it (the
#: stage, its outputs, its tests and docs/lubrication.md s.11.2.3 read it here): the mass-conserving film,
#: the liner-film supply and the elastic skirt with its deflection a state (the content film of s.11.3.4;
#: the quasi-static elastic film of s.11.3.1 stops in its first cycle at the estimated stiffness)
FULL_MODEL = {"contact.model": "reynolds", "lube.cavitation": "mass-conserving", "lube.supply": "liner-film",
              "lube.skirt": "elastic", "lube.elasticity": "dynamic"}
#: parts of the full model that join it as soon as the parameter set accepts them together with
#: :data:`FULL_MODEL` (tried in order; one refused is left out, and the outputs say so)
FULL_MODEL_PENDING: dict = {}
#: parts of the full model the stage leaves out although the parameter set accepts them (key -> why)
FULL_MODEL_EXCLUDED: dict = {}
#: what the outputs say while the skirt is rigid (a --set or a future FULL_MODEL without the elastic skirt)
RIGID_SKIRT_NOTE = "rigid skirt (the full model's elastic skirt left out)"
#: what they say of the elastic skirt
ELASTIC_SKIRT_NOTE = ("elastic skirt, its deflection a state (Winkler wall, the content film of docs/lubrication.md "
                      "s.11.3.4: fine film grid, no Richardson pass)")
#: what they say of the elastic skirt on a compliance matrix (``lube.compliance_file``, its file's name)
COMPLIANCE_SKIRT_NOTE = ("elastic skirt, its deflection a state (the compliance matrix of {file}, the content film of "
                         "docs/lubrication.md s.11.3.6: fine film grid, no Richardson pass)")
#: the metrics the three ways are compared on (name -> its group's criteria); liner RMS: docs/nvh.md
THREE_WAY_GROUPS = {"severity": members("severity"), "noi": members("noi"), "et": members("et"),
                    "a_liner_rms": ("a_liner_rms",)}
#: the refined film grid of the grid check: lube.n_circ and lube.n_axial times this
REFINE_FACTOR = 2
#: the run record of a full-model run: the sweep's plus the film's own metrics, the liner warmed up
FULL_RECORD = "lubrication-full/1: fill and liner-film metrics; liner warmed up one cycle"
#: the cycle metrics a full-model run record keeps beside the sweep's (docs/lubrication.md s.11.2.2)
FULL_EXTRA_METRICS = ("min_fill_fraction", "mass_balance_rel_residual", "oil_balance_rel_residual",
                      "liner_film_mean", "liner_film_min", "asperity_share")
#: the verdict classes of one improvement (:func:`verdict_class`)
CLASSES = ("better", "worse", "no effect shown")
#: the grid check, in words (the outputs carry it)
GRID_RULE = ("a full-model metric is resolved when the default and the refined film grid give it the same verdict "
             "class (better: mean at least the minimum effect with its interval above zero, or a deterministic "
             "periodic response; worse: the mirror; else no effect shown) and their mean improvements differ by at "
             "most {tol:g} percentage points; otherwise it is not resolved on this grid")


@dataclass(frozen=True)
class FullModel:
    """The full slap model as run: its overrides, the parts left out (key -> the refusal), its words."""

    overrides: dict
    left_out: dict
    note: str


def full_model(params: Params) -> FullModel:
    """The full slap model on ``params``: :data:`FULL_MODEL` plus each of :data:`FULL_MODEL_PENDING`
    that the parameter set accepts (tried, not assumed; a refused key is left out with its reason), without
    :data:`FULL_MODEL_EXCLUDED` (left out with its reason)."""
    from pistones.models.params import ParameterError

    over, left = dict(FULL_MODEL), dict(FULL_MODEL_EXCLUDED)
    for k, v in FULL_MODEL_PENDING.items():
        try:
            params.with_values({**over, k: v}, source="full slap model")
        except ParameterError as exc:
            left[k] = str(exc)
        else:
            over[k] = v
    skirt = over.get("lube.skirt", params.lube.skirt)
    parts = [f"{k} = {v}" for k, v in over.items() if k != "contact.model"]
    parts = [p for p in parts if not p.startswith(("lube.skirt =", "lube.elasticity ="))]
    if skirt != "elastic":
        wall = RIGID_SKIRT_NOTE
    elif params.lube.compliance_file:
        wall = COMPLIANCE_SKIRT_NOTE.format(file=os.path.basename(str(params.lube.compliance_file)))
    else:
        wall = ELASTIC_SKIRT_NOTE + f", k = {params.lube.skirt_stiffness:g} Pa/m"
    note = ", ".join(parts) + "; " + wall
    return FullModel(overrides=over, left_out=left, note=note)


def full_params(params: Params, fm: FullModel, *, cycles: int, eval_cycles: int, refined: bool) -> Params:
    """The base set on the full model with its run length, on the default or the refined film grid."""
    vals = {**fm.overrides, "run.cycles": int(cycles), "run.stat_cycles": int(eval_cycles)}
    if refined:
        vals.update({"lube.n_circ": REFINE_FACTOR * int(params.lube.n_circ),
                     "lube.n_axial": REFINE_FACTOR * int(params.lube.n_axial)})
    return params.with_values(vals, source="full slap model" + (" (refined grid)" if refined else ""))


def full_runner(task):
    """The sweep's run record plus :data:`FULL_EXTRA_METRICS`, the liner's modes warmed up one cycle
    (``store="warm"``: its RMS is then valid from the first evaluated cycle, docs/alternatives.md)."""
    from pistones.analysis.study.executor import run_task

    return run_task(task, store="warm", extra_metrics=FULL_EXTRA_METRICS)


def pick_full_designs(rows, n: int) -> list[dict]:
    """The ``n`` designs the full model runs: the parametrically stable ones (``max_multiplier`` <= 1)
    with the largest mean dry severity improvement, best first (all designs whose dry run is ok when
    none is stable); ties keep the grid order."""
    ok = [r for r in rows if r["dry"]["status"] == "ok" and (r["dry"].get("severity") or {}).get("mean") is not None]
    stable = [r for r in ok if r.get("max_multiplier") is not None and r["max_multiplier"] <= 1.0]
    pool = sorted(stable or ok, key=lambda r: -r["dry"]["severity"]["mean"])
    return pool[:max(int(n), 0)]


def verdict_class(st: dict | None, min_effect: float = MIN_EFFECT) -> str | None:
    """``"better"``, ``"worse"``, ``"no effect shown"`` (:data:`CLASSES`), or None when undefined: the
    report's verdict rule (:func:`pistones.analysis.metrics.improvements.holds`; a periodic result is
    judged on its mean, :func:`.alternatives.as_judged`) and its mirror for a deterioration."""
    from pistones.analysis.study.alternatives import as_judged

    if not st or st.get("mean") is None:
        return None
    j = as_judged(st)
    if holds(j, min_effect):
        return "better"
    lo, hi = j.get("ci_low"), j.get("ci_high")
    neg = {"mean": -j["mean"], "ci_low": None if hi is None else -hi, "ci_high": None if lo is None else -lo}
    return "worse" if holds(neg, min_effect) else "no effect shown"


def grid_agreement(default: dict | None, refined: dict | None, *, min_effect: float = MIN_EFFECT,
                   tol: float | None = None) -> dict[str, Any]:
    """Whether one improvement agrees between the default and the refined film grid (:data:`GRID_RULE`).

    Returns ``agree`` (bool), ``verdict`` (the class when they agree, else ``"not resolved on this
    grid"``), ``default``/``refined`` (each grid's class), ``difference`` (refined minus default mean,
    percentage points, or None) and ``tol``; ``tol`` defaults to ``min_effect``.
    """
    tol = float(min_effect if tol is None else tol)
    a, b = verdict_class(default, min_effect), verdict_class(refined, min_effect)
    diff = None
    if a is not None and b is not None:
        diff = float(refined["mean"] - default["mean"])
    agree = a is not None and a == b and diff is not None and abs(diff) <= tol
    return {"agree": bool(agree), "verdict": a if agree else "not resolved on this grid", "default": a,
            "refined": b, "difference": diff, "tol": tol}


def _run_summary(rec: dict | None, confidence: float) -> dict[str, Any]:
    """One full-model run: status, whether its evaluated cycles repeat, its film and fill, metric means."""
    from pistones.analysis.study.alternatives import periodic
    from pistones.analysis.study.cost import record_cycles

    if not rec or rec.get("status") != "ok":
        return {"status": "failed" if rec else "not run", "reason": (rec or {}).get("message") or "no run record"}
    m = rec.get("metrics", {})

    def vals(name):
        v = np.array([np.nan if x is None else float(x) for x in m.get(name) or []], dtype=float)
        return v[np.isfinite(v)]

    def low(name):
        v = vals(name)
        return float(v.min()) if v.size else None

    def high(name):
        v = vals(name)
        return float(v.max()) if v.size else None

    def last(name):
        v = m.get(name) or []
        return None if not v or v[-1] is None else float(v[-1])
    cols = [c for mem in THREE_WAY_GROUPS.values() for c in mem]
    return {"status": "ok", "reason": None, "cycles": [int(c) for c in rec.get("cycles", [])],
            "periodic": bool(periodic(record_cycles(rec, cols))),
            "min_film_thickness": low("min_film_thickness"), "min_fill_fraction": low("min_fill_fraction"),
            "mass_balance_rel_residual": high("mass_balance_rel_residual"),
            "asperity_share_max": high("asperity_share"),
            "liner_film_mean_end": last("liner_film_mean"),
            "means": {k: (float(vals(k).mean()) if vals(k).size else None)
                      for k in ("et_acc_max", "eb_acc_max", "noi_top", "noi_bottom", "et_ts", "et_ats",
                                "a_liner_rms", "power_loss_mean")}}


def full_failed(full: dict | None) -> int:
    """How many full-model runs (baselines and designs, both grids) did not finish ok."""
    if not full:
        return 0
    runs = list(full.get("baseline", {}).values())
    runs += [r[g] for r in full.get("rows", []) for g in ("default", "refined") if r.get(g) is not None]
    return sum(run.get("status") != "ok" for run in runs)


def full_improvements(base_rec: dict | None, rec: dict | None, *, confidence: float = 0.95) -> dict[str, Any]:
    """Per :data:`THREE_WAY_GROUPS` name and ``power_loss_change``: the improvement of a full-model design
    over its baseline (``mean``, ``ci_low``, ``ci_high``, ``significance``, %; ``periodic``: both runs'
    evaluated cycles repeat). Empty when either run is not ok."""
    from pistones.analysis.study.alternatives import periodic
    from pistones.analysis.study.cost import interval, record_cycles

    if not base_rec or not rec or base_rec.get("status") != "ok" or rec.get("status") != "ok":
        return {}
    out = {}
    for name, mem in (*THREE_WAY_GROUPS.items(), ("power_loss_change", ("power_loss_mean",))):
        b, d = record_cycles(base_rec, mem), record_cycles(rec, mem)
        st = interval(b, d, confidence=confidence, increase=name == "power_loss_change")
        st["periodic"] = bool(periodic(b) and periodic(d))
        out[name] = st
    return out


def run_full_model(params: Params, designs, out_dir: str | Path, *, cycles: int = FULL_CYCLES,
                   eval_cycles: int = FULL_EVAL_CYCLES, refine: int = 1, confidence: float = 0.95,
                   min_effect: float = MIN_EFFECT, pressure=None, workers: int | None = None,
                   progress: bool = True, runner=full_runner) -> dict[str, Any]:
    """Run (or resume) the full slap model for the baseline and ``designs`` into ``out_dir/runs``.

    Every design runs on the default film grid; the first ``refine`` of them (and the baseline, if any
    is) also on the refined one (:data:`REFINE_FACTOR`), and each of their improvements gets its
    :func:`grid_agreement`. The tasks are the sweep's (:mod:`.cache`, at the sweep's tolerance,
    :func:`.sweep.sweep_params`), hashed with :data:`FULL_RECORD`, so a rerun computes nothing.

    Parameters
    ----------
    params : Params
        The base set (the dry one; :func:`full_model` sets the contact physics).
    designs : sequence of (epsilon, k_t, c_t)

    Returns
    -------
    dict
        JSON-ready: ``model`` (overrides, left-out keys, ``note``), ``settings`` (cycles, grids,
        rule), ``baseline`` (per grid: :func:`_run_summary`), ``rows`` (per design: ``epsilon``,
        ``k_t``, ``c_t``, per grid ``default``/``refined`` a run summary with its ``improvements``,
        ``agreement`` per metric, ``verdict`` per metric), ``n_computed``, ``n_cached``.
    """
    from pistones.analysis.io import make_dirs
    from pistones.analysis.provenance import code_version
    from pistones.analysis.study.cache import Task, pressure_id, read_run, task_inputs, task_key
    from pistones.analysis.study.cost import run_cached
    from pistones.analysis.study.sweep import sweep_params

    out_dir = Path(out_dir)
    make_dirs(out_dir, "runs", "histories")
    fm = full_model(params)
    designs = [tuple(float(x) for x in d) for d in designs]
    refine = max(0, min(int(refine), len(designs)))
    code, pid = code_version("ode"), pressure_id(pressure)
    inputs: dict[str, dict] = {}
    grids = {"default": False, "refined": True}
    # the refined grid's set only when it runs (a compliance file is on the default grid alone: s.11.3.6)
    sets = {g: sweep_params(full_params(params, fm, cycles=cycles, eval_cycles=eval_cycles, refined=r))
            for g, r in grids.items() if refine or not r}

    def task(p, design):
        if design is not None:
            p = p.with_values({"nes.mass_ratio": design[0], "nes.k_t": design[1], "nes.c_t": design[2]},
                              source="full slap model design")
        inp = dict(task_inputs(p, nes=design is not None, backend="ode", code=code, pressure=pid, model_sha=None),
                   record=FULL_RECORD)
        key = task_key(inp)
        inputs[key] = inp
        return Task(key=key, params=p, nes=design is not None, design=design, pressure=pressure)
    plan = {}                                       # (grid, design or None) -> Task
    if refine:                                      # the refined runs first: the longest ones start first
        plan[("refined", None)] = task(sets["refined"], None)
        for d in designs[:refine]:
            plan[("refined", d)] = task(sets["refined"], d)
    if designs:
        plan[("default", None)] = task(sets["default"], None)
        for d in designs:
            plan[("default", d)] = task(sets["default"], d)
    n_computed, n_cached = run_cached(out_dir, list(plan.values()), inputs, runner, workers=workers,
                                      progress=progress)
    recs = {k: (read_run(out_dir, t.key) or {}).get("result") for k, t in plan.items()}
    baseline = {g: _run_summary(recs.get((g, None)), confidence) for g in grids if (g, None) in plan}
    rows = []
    for d in designs:
        row: dict[str, Any] = {"epsilon": d[0], "k_t": d[1], "c_t": d[2]}
        for g in grids:
            if (g, d) not in plan:
                row[g] = None
                continue
            row[g] = {**_run_summary(recs.get((g, d)), confidence),
                      "improvements": full_improvements(recs.get((g, None)), recs.get((g, d)), confidence=confidence)}
        if row["refined"] is not None:
            row["agreement"] = {k: grid_agreement(row["default"]["improvements"].get(k),
                                                  row["refined"]["improvements"].get(k), min_effect=min_effect)
                                for k in THREE_WAY_GROUPS}
            row["verdict"] = {k: a["verdict"] for k, a in row["agreement"].items()}
        else:
            row["agreement"] = None
            row["verdict"] = {k: "not resolved on this grid (the refined grid was not run)" for k in THREE_WAY_GROUPS}
        rows.append(row)
    settings = {"cycles": int(cycles), "eval_cycles": int(eval_cycles), "refine": refine,
                "grids": {g: ([int(sets[g].lube.n_circ), int(sets[g].lube.n_axial)] if g in sets else
                              [REFINE_FACTOR * int(params.lube.n_circ), REFINE_FACTOR * int(params.lube.n_axial)])
                          for g in grids},
                "rule": GRID_RULE.format(tol=min_effect), "min_effect": float(min_effect),
                "confidence": float(confidence), "liner_film_m": float(params.lube.liner_film),
                "rtol": float(sets["default"].solver.rtol), "atol": float(sets["default"].solver.atol)}
    return {"model": {"overrides": fm.overrides, "left_out": fm.left_out, "note": fm.note}, "settings": settings,
            "baseline": baseline, "rows": rows, "n_computed": n_computed, "n_cached": n_cached}
