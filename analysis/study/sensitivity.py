"""Sensitivity of a design's claims to the estimated data (docs/sensitivity.md).

The engine data behind the default set are estimates (docs/model.md s.8): contact
stiffness, Hertz radius, clearance, contact damping, piston inertia and geometry. This study
varies one of them at a time (:data:`VARIATIONS`), reruns the 2-DOF baseline and the design
with it, and reports for every variation the design's improvements with their intervals
(:func:`.cost.interval`, the Welch/delta-method interval of
:mod:`pistones.analysis.metrics.improvements`), its friction-power change, the largest skirt
penetration and the swing amplitude. A *claim* of the nominal study survives when it holds in
every variation:

- ``severity``, ``noi``, ``et``: the improvement is above zero, judged by the interval
  (``ci_low > 0``, as the hold-out check of :mod:`.holdout`);
- ``power_loss_change``: the friction-power change keeps its nominal verdict (significantly
  up, significantly down, or not distinguishable from zero).

Every run is a task of the sweep's run cache (:mod:`.sweep`), stored under ``DIR/runs/`` and
run by :func:`.sweep.run_tasks` (parallel, resumable, with a progress bar); an unchanged
variation is computed once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from pistones.models import ParameterError, Params

from pistones.analysis.metrics.improvements import GROUPS, MIN_EFFECT, is_deterministic, members
from pistones.analysis.study.cost import run_cached, SWING, interval, max_multiplier, record_cycles, swing_stats
from pistones.analysis.provenance import code_version
from pistones.analysis.study.cache import Task, pressure_id, read_run, task_inputs, task_key
from pistones.analysis.study.executor import run_task

#: the claims checked (group improvements > 0 and the friction-power verdict)
CLAIMS = ("severity", "noi", "et", "power_loss_change")


@dataclass(frozen=True)
class Variation:
    """One estimated parameter changed.

    Attributes
    ----------
    key : str
        Parameter (``group.name``).
    kind : str
        ``"factor"`` (multiply the nominal value) or ``"delta"`` (add to it).
    amount : float
    """

    key: str
    kind: str
    amount: float
    #: values set before the variation, e.g. ``(("contact.model", "reynolds"),)`` for the lubricated model
    fixed: tuple = ()

    @property
    def wet(self) -> bool:
        """A variation of the lubricated skirt's model (``contact.model = "reynolds"``)."""
        return ("contact.model", "reynolds") in self.fixed

    @property
    def label(self) -> str:
        """The variation as shown in tables and the tornado plot (parameter, factor, offset or value)."""
        return ("wet: " if self.wet else "") + self._label()

    def _label(self) -> str:
        if self.kind == "value":
            return f"{self.key} = {self.amount:g}"
        if self.kind == "factor" and self.amount == 1.0:
            return "nominal estimates"
        if self.kind == "factor":
            pct = 100.0 * (self.amount - 1.0)
            if self.amount in (0.5, 2.0, 0.3, 3.0) or abs(pct) >= 100:
                return f"{self.key} x{self.amount:g}"
            return f"{self.key} {pct:+g} %"
        return f"{self.key} {self.amount:+g}"

    def value(self, params: Params) -> float:
        """The varied parameter's value (in its unit) for a base parameter set."""
        if self.kind == "value":
            return float(self.amount)
        v = float(params.get(self.key))
        return v * self.amount if self.kind == "factor" else v + self.amount

    def apply(self, params: Params) -> Params:
        """The base parameter set with ``fixed`` and this one value changed (validated)."""
        return params.with_values({**dict(self.fixed), self.key: self.value(params)}, source=f"sensitivity: {self.label}")


#: the default variations (issue 11, item 5): each estimate down and up
VARIATIONS = (
    Variation("contact.e_mod", "factor", 0.5), Variation("contact.e_mod", "factor", 2.0),
    Variation("contact.radius", "factor", 0.5), Variation("contact.radius", "factor", 2.0),
    Variation("contact.clearance", "factor", 0.75), Variation("contact.clearance", "factor", 1.25),
    Variation("contact.zeta", "factor", 0.3), Variation("contact.zeta", "factor", 3.0),
    # the contact damping over the range the literature's coefficients of restitution span (issue 22)
    Variation("contact.zeta", "value", 0.03), Variation("contact.zeta", "value", 0.1),
    Variation("contact.zeta", "value", 0.3),
    Variation("piston.i_pis", "factor", 0.7), Variation("piston.i_pis", "factor", 1.3),
    Variation("piston.a", "factor", 0.8), Variation("piston.a", "factor", 1.2),
    Variation("piston.b", "factor", 0.8), Variation("piston.b", "factor", 1.2),
    Variation("engine.rpm", "delta", -500.0), Variation("engine.rpm", "delta", 500.0),
    # the lubricated skirt (docs/lubrication.md) at its nominal estimates and with each estimate varied
    *(Variation(k, "factor", f, fixed=(("contact.model", "reynolds"),)) for k, f in (
        ("lube.arc_deg", 1.0), ("lube.arc_deg", 0.7), ("lube.arc_deg", 1.3), ("friction.sigma", 0.5),
        ("friction.sigma", 2.0), ("friction.eta0", 0.5), ("friction.eta0", 2.0))),
)


def variations_for(keys: Sequence[str] | None) -> tuple[Variation, ...]:
    """The default variations of the named parameters (all when ``keys`` is empty or None)."""
    if not keys:
        return VARIATIONS
    known = sorted({v.key for v in VARIATIONS} | {"contact.model"})
    bad = [k for k in keys if k not in known]
    if bad:
        raise ParameterError(f"--vary {bad[0]!r}: not a varied parameter (use one of {', '.join(known)}; "
                             "contact.model: every variation of the lubricated skirt)")
    return tuple(v for v in VARIATIONS if v.key in keys or ("contact.model" in keys and v.wet))


@dataclass(frozen=True)
class SensitivityResult:
    """Outcome of :func:`run_sensitivity`.

    Attributes
    ----------
    design : tuple (epsilon %, k_t Nm/rad^3, c_t Nms/rad)
    nominal : dict
        The row of the unvaried parameter set (:func:`row`).
    rows : list of dict
        One per variation, in the order given.
    claims : dict
        :func:`claims`.
    settings : dict
        Cycles, evaluated cycles, confidence, rpm, code version.
    n_computed, n_cached : int
    """

    design: tuple
    nominal: dict
    rows: list
    claims: dict
    settings: dict
    n_computed: int
    n_cached: int


def _task(params: Params, nes: bool, design, *, code: str, pid: str, pressure, inputs: dict) -> Task:
    if nes:
        params = params.with_values({"nes.mass_ratio": design[0], "nes.k_t": design[1], "nes.c_t": design[2]},
                                    source="sensitivity design")
    inp = task_inputs(params, nes=nes, backend="ode", code=code, pressure=pid, model_sha=None)
    key = task_key(inp)
    inputs[key] = inp
    return Task(key=key, params=params, nes=nes, design=design if nes else None, pressure=pressure)


def run_sensitivity(params: Params, design: tuple[float, float, float], out_dir: str | Path, *,
                    variations: Sequence[Variation] = VARIATIONS, confidence: float = 0.95, pressure=None,
                    workers: int | None = None, scheduler: str | None = None, progress: bool = True,
                    runner: Callable[[Task], dict] = run_task, min_effect: float = MIN_EFFECT) -> SensitivityResult:
    """Run the baseline and ``design`` for the nominal set and every variation (cached in ``out_dir/runs``).

    Parameters
    ----------
    params : Params
        The nominal set: ``run.cycles``, ``run.stat_cycles`` (the evaluated cycles), speed.
    design : (epsilon %, k_t Nm/rad^3, c_t Nms/rad)
    out_dir : path
        The run cache.
    variations : sequence of Variation
    confidence : float
        Level of the intervals.
    pressure : PressureTable, optional
    workers, scheduler, progress
        See :func:`.sweep.run_tasks`.
    runner : callable
        ``Task -> record``.
    min_effect : float
        Smallest mean improvement (%) that counts (:func:`claims`).

    Raises
    ------
    ParameterError
        A variation gives an invalid parameter set (e.g. a pin off the skirt).
    """
    out_dir = Path(out_dir)
    from pistones.analysis.io import make_dirs

    make_dirs(out_dir, "runs", "histories")       # inside --out, under its lock
    design = tuple(float(x) for x in design)
    code, pid = code_version("ode"), pressure_id(pressure)
    inputs: dict[str, dict] = {}
    sets = [("nominal", None, params)] + [(v.label, v, v.apply(params)) for v in variations]
    pairs = [(label, v, p, _task(p, False, design, code=code, pid=pid, pressure=pressure, inputs=inputs),
              _task(p, True, design, code=code, pid=pid, pressure=pressure, inputs=inputs)) for label, v, p in sets]
    n_computed, n_cached = run_cached(out_dir, [t for *_, b, d in pairs for t in (b, d)], inputs, runner, workers=workers, scheduler=scheduler,
               progress=progress)
    rows = []
    for label, v, p, bt, dt in pairs:
        b = (read_run(out_dir, bt.key) or {}).get("result")
        d = (read_run(out_dir, dt.key) or {}).get("result")
        rows.append(row(label, v, p, design, b, d, confidence=confidence))
    nominal, varied = rows[0], rows[1:]
    settings = {"cycles": int(params.run.cycles), "eval_cycles": int(params.run.stat_cycles),
                "confidence": float(confidence), "rpm": float(params.engine.rpm), "code_version": code,
                "pressure": pid, "parameter_set": params.name, "min_effect": float(min_effect),
                "nominal_values": {v.key: float(params.get(v.key)) for v in variations}}
    dry = [r for r, v in zip(varied, variations) if not v.wet]
    wet = [r for r, v in zip(varied, variations) if v.wet]
    cl = claims(nominal, dry, min_effect=min_effect)
    if wet:
        # the lubricated model's own claims: its nominal-estimate row and its varied estimates
        cl["wet"] = claims(wet[0], wet[1:], min_effect=min_effect)
    return SensitivityResult(design=design, nominal=nominal, rows=varied, claims=cl,
                             settings=settings, n_computed=n_computed, n_cached=n_cached)


def row(label: str, variation: Variation | None, params: Params, design, base_rec: dict | None,
        rec: dict | None, *, confidence: float = 0.95) -> dict[str, Any]:
    """One variation's results (JSON-ready).

    Keys: ``label``, ``parameter``, ``value`` (the varied value, its unit), ``status``,
    ``message``; per group ``<g>`` (``severity``, ``noi``, ``et``) ``{mean, ci_low, ci_high,
    significance}`` (%); ``power_loss_change`` (%, same form); ``max_penetration`` and
    ``max_penetration_baseline`` (m, the largest over the evaluated cycles), ``clearance`` (m);
    ``gamma_amplitude`` (:func:`.cost.swing_stats`, rad, or None); ``max_multiplier``.
    """
    ok = bool(base_rec) and bool(rec) and base_rec.get("status") == "ok" and rec.get("status") == "ok"
    out: dict[str, Any] = {
        "label": label, "parameter": None if variation is None else variation.key,
        "value": None if variation is None else float(params.get(variation.key)),
        "status": "ok" if ok else "failed",
        "message": "; ".join(f"{n}: {r.get('message')}" for n, r in (("2-DOF", base_rec or {}), ("NES", rec or {}))
                             if (r or {}).get("status") != "ok") or "ok",
    }
    nan = {"mean": None, "ci_low": None, "ci_high": None, "significance": 0}
    for g in GROUPS:
        mem = members(g)
        out[g] = interval(record_cycles(base_rec, mem), record_cycles(rec, mem), confidence=confidence) if ok else nan
    out["power_loss_change"] = (interval(record_cycles(base_rec, ("power_loss_mean",)),
                                         record_cycles(rec, ("power_loss_mean",)), confidence=confidence,
                                         increase=True) if ok else nan)
    for name, r in (("max_penetration", rec), ("max_penetration_baseline", base_rec)):
        pen = record_cycles(r, ("max_penetration",))[:, 0] if r else np.array([np.nan])
        out[name] = float(np.nanmax(pen)) if np.isfinite(pen).any() else None
    out["clearance"] = float(params.contact.clearance)
    sw = ((rec or {}).get("metrics") or {}).get(SWING)
    out[SWING] = swing_stats(sw, confidence) if (ok and sw is not None) else None
    out["max_multiplier"] = max_multiplier(params, design[0], design[2], params.engine.rpm)
    return out


def holds(st: dict, min_effect: float = MIN_EFFECT) -> bool:
    """An improvement that counts: interval above zero (or a deterministic, zero-width one) and a mean of
    at least ``min_effect`` % (docs/sensitivity.md)."""
    return (st.get("mean") is not None and st["mean"] >= min_effect
            and (st.get("significance") == 1 or is_deterministic(st)))


def claims(nominal: dict, rows: Sequence[dict], *, min_effect: float = MIN_EFFECT) -> dict[str, Any]:
    """Which claims of the nominal study survive every variation.

    An improvement claim holds in a row when :func:`holds`: its interval lies above zero and its
    mean is at least ``min_effect`` % (the documented minimum effect, default 5 %); a periodic
    response's zero-width interval is deterministic and holds on its mean alone.

    Returns
    -------
    dict
        Per claim: ``claim`` (text), ``nominal`` (the nominal value's interval), ``survives``
        (bool: holds nominally and in every variation), ``fails_under`` (labels of the
        variations where it does not hold), ``range`` ([min, max] of the point estimates over
        the nominal set and the variations, %).
    """
    out = {}
    every = [nominal, *rows]
    names = {"severity": "mean severity improvement", "noi": "mean NoI improvement",
             "et": "mean ET improvement"}
    for g in ("severity", "noi", "et"):
        ok = [r["status"] == "ok" and holds(r[g], min_effect) for r in every]
        out[g] = {"claim": f"{names[g]} >= {min_effect:g} % (interval above zero)", "nominal": nominal[g],
                  "survives": all(ok), "fails_under": [r["label"] for r, h in zip(every, ok) if not h],
                  "range": _range(every, g)}
    s0 = nominal["power_loss_change"]["significance"] if nominal["status"] == "ok" else None
    text = {1: "friction power rises (interval above zero)", -1: "friction power falls (interval below zero)",
            0: "friction-power change not distinguishable from zero", None: "nominal run failed"}[s0]
    same = [s0 is not None and r["status"] == "ok" and r["power_loss_change"]["significance"] == s0 for r in every]
    out["power_loss_change"] = {"claim": text, "nominal": nominal["power_loss_change"], "survives": all(same),
                                "fails_under": [r["label"] for r, h in zip(every, same) if not h],
                                "range": _range(every, "power_loss_change")}
    return out


def _range(rows, key) -> list | None:
    v = [r[key]["mean"] for r in rows if r["status"] == "ok" and r[key]["mean"] is not None]
    return [min(v), max(v)] if v else None


# --------------------------------------------------------------------------- outputs

CSV_COLUMNS = ("label", "parameter", "value")


def sensitivity_csv(result: SensitivityResult) -> str:
    """``sensitivity.csv``: the nominal row and one row per variation.

    Columns: ``label``, ``parameter``, ``value`` (SI, the parameter's unit), per group
    ``<g>_mean``, ``<g>_ci_low``, ``<g>_ci_high`` (%), ``power_loss_change`` and its interval
    (%), ``max_penetration``, ``max_penetration_baseline``, ``clearance`` (m),
    ``gamma_amplitude`` (rad, largest over the evaluated cycles), ``gamma_amplitude_mean``
    (rad), ``max_multiplier``, ``status``.
    """
    head = list(CSV_COLUMNS)
    for g in (*GROUPS, "power_loss_change"):
        head += [f"{g}_mean" if g != "power_loss_change" else g, f"{g}_ci_low", f"{g}_ci_high"]
    head += ["max_penetration", "max_penetration_baseline", "clearance", "gamma_amplitude", "gamma_amplitude_mean",
             "max_multiplier", "status"]

    def cell(v) -> str:
        if v is None:
            return ""
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ""
        s = str(v)
        return f'"{s}"' if "," in s else s

    lines = [",".join(head)]
    for r in [result.nominal, *result.rows]:
        vals = [r["label"], r["parameter"], r["value"]]
        for g in (*GROUPS, "power_loss_change"):
            vals += [r[g]["mean"], r[g]["ci_low"], r[g]["ci_high"]]
        sw = r[SWING] or {}
        vals += [r["max_penetration"], r["max_penetration_baseline"], r["clearance"], sw.get("max"), sw.get("mean"),
                 r["max_multiplier"], r["status"]]
        lines.append(",".join(cell(v) for v in vals))
    return "\n".join(lines) + "\n"


def sensitivity_doc(result: SensitivityResult) -> dict[str, Any]:
    """``sensitivity.json``: settings, design, the claims and whether they survive, every row."""
    return {"schema": "pistones.sensitivity/1",
            "design": dict(zip(("epsilon", "k_t", "c_t"), result.design)),
            "settings": result.settings, "claims": result.claims,
            "surviving": [c for c in CLAIMS if result.claims[c]["survives"]],
            "surviving_wet": ([c for c in CLAIMS if result.claims["wet"][c]["survives"]]
                              if "wet" in result.claims else None),
            "nominal": result.nominal, "variations": result.rows,
            "n_computed": result.n_computed, "n_cached": result.n_cached}


def sensitivity_markdown(result: SensitivityResult) -> str:
    """A short Markdown report: the claims and a table of the rows."""
    e, k, c = result.design
    s = result.settings
    lines = [f"# Sensitivity of the design {e:g} % / k_t {k:g} / c_t {c:g} to the estimated data", "",
             f"{s['rpm']:g} rpm nominal, {s['cycles']} cycles, statistics over the last {s['eval_cycles']} "
             f"({100 * s['confidence']:g} % intervals); one parameter varied at a time.", "",
             "| claim | survives every variation | fails under | range of the estimate (%) |", "|---|---|---|---|"]
    for name in CLAIMS:
        cl = result.claims[name]
        rg = cl["range"]
        lines.append(f"| {name}: {cl['claim']} | {'yes' if cl['survives'] else 'no'} | "
                     f"{', '.join(cl['fails_under']) or '-'} | "
                     f"{'-' if rg is None else f'{rg[0]:+.1f} .. {rg[1]:+.1f}'} |")
    if "wet" in result.claims:
        lines += ["", "The lubricated skirt (contact.model = reynolds), its nominal estimates and each varied:", "",
                  "| claim (wet) | survives every wet variation | fails under |", "|---|---|---|"]
        for name in CLAIMS:
            cl = result.claims["wet"][name]
            lines.append(f"| {name}: {cl['claim']} | {'yes' if cl['survives'] else 'no'} | "
                         f"{', '.join(cl['fails_under']) or '-'} |")
    lines += ["", "| variation | severity % | NoI % | ET % | power-loss change % | max penetration (um) | "
              "swing max (deg) | max_multiplier |", "|---|---|---|---|---|---|---|---|"]

    def iv(st):
        if st["mean"] is None:
            return "-"
        lo, hi = st["ci_low"], st["ci_high"]
        return f"{st['mean']:+.1f} [{'-' if lo is None else f'{lo:.1f}'}, {'-' if hi is None else f'{hi:.1f}'}]"

    for r in [result.nominal, *result.rows]:
        sw = r[SWING]
        pen = r["max_penetration"]
        swing = "-" if not sw else f"{math.degrees(sw['max']):.1f}"
        lines.append(f"| {r['label']} | {iv(r['severity'])} | {iv(r['noi'])} | {iv(r['et'])} | "
                     f"{iv(r['power_loss_change'])} | {'-' if pen is None else f'{1e6 * pen:.1f}'} | "
                     f"{swing} | {r['max_multiplier']:.3f} |")
    return "\n".join(lines) + "\n"
