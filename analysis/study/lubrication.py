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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pistones.models.params import Params

from pistones.analysis.metrics.improvements import improvements_dataset
from pistones.analysis.study.cost import power_loss_change

__all__ = ["CONTACTS", "GROUPS", "ContactComparison", "run_contact_comparison", "compare_contact_models",
           "with_stability"]

#: the two contact models compared, by label
CONTACTS = {"dry": "hertz", "wet": "reynolds"}
#: the criterion groups compared
GROUPS = ("severity", "noi", "et")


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
    """

    rows: list[dict[str, Any]]
    baselines: dict[str, Any]
    summary: dict[str, Any]
    settings: dict[str, Any] = field(default_factory=dict)


def run_contact_comparison(params: Params, grid, out_dir: str | Path, *, workers: int | None = None,
                           progress: bool = True, confidence: float = 0.95, pressure=None) -> ContactComparison:
    """Run (or resume) the dry and the wet sweep of ``grid`` into ``out_dir/dry`` and ``out_dir/wet``.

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
                                            "grid": {"epsilon": list(map(float, grid.epsilon)),
                                                     "k_t": list(map(float, grid.k_t)),
                                                     "c_t": list(map(float, grid.c_t))}})
    return with_stability(comp, params)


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
    return ContactComparison(rows=rows, baselines=comp.baselines, summary=comp.summary, settings=comp.settings)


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
                    row[lab] = rec
                rows.append(row)
    baselines = {}
    for lab, ds in sets.items():
        pl = ds["baseline_power_loss_mean"].values if "baseline_power_loss_mean" in ds else np.array([np.nan])
        baselines[lab] = {"power_loss_mean_W": float(np.nanmean(pl)) if np.isfinite(pl).any() else None,
                          "cycles": [int(x) for x in ds["cycle"].values]}
    return ContactComparison(rows=rows, baselines=baselines, summary=_summary(rows), settings=dict(settings or {}))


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
