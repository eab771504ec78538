"""The NES against the classic cures of piston slap and a rotor absorber (issue 22 item 2, docs/alternatives.md).

Each *alternative* is the baseline parameter set with one change (:data:`ALTERNATIVES`):

- ``baseline``: the 2-DOF piston as given;
- ``nes``: the NES design (the best parametrically stable optimum of a selection, or the design
  given, or the set's ``nes.*`` values: the paper's 12.5 % optimum), 3-DOF;
- ``pin_offset_m1.0mm`` .. ``pin_offset_p1.0mm``: ``piston.pin_offset`` -1, -0.5, +0.5, +1 mm
  (+ toward the thrust side);
- ``crank_offset``: ``engine.crank_offset`` = :data:`CRANK_OFFSET` (+ toward the thrust side);
- ``clearance_m5um``, ``clearance_p5um``: ``contact.clearance`` -5 and +5 um;
- ``skirt_profile``: ``lube.profile_file`` = :data:`PROFILE_FILE` (the shipped example profile:
  the barrel's crown moved 2.5 mm down the skirt). The dry Hertz-corner model has no skirt
  surface, so on the dry model this row is ``n/a``;
- ``rotor``: the same design as ``nes`` with ``nes.absorber = "rotor"`` (a centroidal rotor).

Every alternative runs on the dry model (``contact.model = "hertz"``) and on the lubricated one
(``"reynolds"``), each against the baseline of its own contact model. A run is a task of the
sweep's run cache (:mod:`.cache`), run by :func:`.cost.run_cached` (the sweep's executor: parallel,
progress bar, Ctrl-C keeps the finished runs, a rerun resumes); its record adds the liner's band
levels (:func:`record_runner`). A run that fails is a row with ``status = "failed"`` and its reason;
a parameter set the model refuses (a pin offset with the rotor or with pivot friction) is
``"skipped"`` with the refusal as its reason; the study goes on.

Statistics: each run's metrics over its evaluated cycles (mean and Student-t interval,
:func:`pistones.analysis.metrics.objectives.cycle_statistics`), and the improvement of each
alternative over its baseline with the Welch/delta-method interval (:func:`.cost.interval`):
severity, NoI, ET (docs/model.md s.5), the liner's RMS acceleration and the slap energy
(docs/nvh.md), and the friction-power change. Whether an improvement *counts* is the verdict
rule of :func:`pistones.analysis.metrics.improvements.holds`: a mean of at least ``min_effect`` % and
an interval above zero, or a zero-width (deterministic, periodic) interval.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from pistones.models import ParameterError, Params

from pistones.analysis.metrics.improvements import MIN_EFFECT, holds, members
from pistones.analysis.study.cache import METRICS, Task, pressure_id, read_run, task_inputs, task_key

#: engine.crank_offset of the ``crank_offset`` alternative (m): 3 mm toward the thrust side, about 5 % of
#: the 62 mm stroke (the order of production offsets; the estimate is stated in docs/alternatives.md)
CRANK_OFFSET = 3.0e-3
#: the shipped example skirt profile (models/data/skirt_profile_low_crown.csv)
PROFILE_FILE = str(Path(__file__).resolve().parents[2] / "models" / "data" / "skirt_profile_low_crown.csv")
# (the package's own file: pyproject ships models/data/*.csv)
#: the contact models, by label
CONTACTS = {"dry": "hertz", "wet": "reynolds"}
#: the improvements compared (name -> the metrics of its group)
IMPROVEMENTS = {"severity": members("severity"), "noi": members("noi"), "et": members("et"),
                "a_liner_rms": ("a_liner_rms",), "slap_energy": ("slap_energy",)}
#: a rotor's top Floquet multiplier is exactly 1 (free rotation): stable up to round-off
STABLE_TOL = 1e-9
#: a run is periodic when every metric of :data:`IMPROVEMENTS` varies from cycle to cycle by less than
#: this fraction of its mean (sample std / abs(mean)); the wet runs' impact metrics repeat to ~1e-4,
#: the integrator's tolerance, the dry runs' scatter by 10-50 %
PERIODIC_RTOL = 1e-3
#: what the run record keeps of the ``nvh`` block (band levels, dB re 1e-6 m/s^2)
NVH_KEYS = ("band_nominal_hz", "band_levels_db", "band_levels_dba", "level_db", "level_dba")


@dataclass(frozen=True)
class Alternative:
    """One cure: a name, a label, the values it sets and whether it carries the absorber.

    Attributes
    ----------
    name : str
        Row key (``alternatives.csv`` column ``alternative``).
    label : str
        As shown in the table and the figure.
    values : dict
        Parameters set on the baseline (the NES's design is added for ``nes`` rows).
    nes : bool
        A 3-DOF run with the absorber.
    dry_na : str or None
        Why the row means nothing on the dry model (it is then not run there).
    """

    name: str
    label: str
    values: dict = field(default_factory=dict)
    nes: bool = False
    dry_na: str | None = None


def _mm(x: float) -> str:
    return f"{'m' if x < 0 else 'p'}{abs(x):.1f}mm"


def default_alternatives(params: Params, *, crank_offset: float = CRANK_OFFSET,
                         profile_file: str = PROFILE_FILE) -> tuple[Alternative, ...]:
    """The alternatives of issue 22 item 2 for the base set ``params`` (module docstring)."""
    c = float(params.contact.clearance)
    pins = [Alternative(f"pin_offset_{_mm(d)}", f"pin offset {d:+g} mm", {"piston.pin_offset": d * 1e-3})
            for d in (-1.0, -0.5, 0.5, 1.0)]
    return (
        Alternative("baseline", "baseline (2-DOF)"),
        Alternative("nes", "NES (pendulum)", nes=True),
        *pins,
        Alternative("crank_offset", f"crank offset {1e3 * crank_offset:+g} mm", {"engine.crank_offset": crank_offset}),
        Alternative("clearance_m5um", f"clearance {1e6 * c - 5:g} um (-5)", {"contact.clearance": c - 5e-6}),
        Alternative("clearance_p5um", f"clearance {1e6 * c + 5:g} um (+5)", {"contact.clearance": c + 5e-6}),
        Alternative("skirt_profile", "skirt profile (crown 2.5 mm lower)", {"lube.profile_file": profile_file},
                    dry_na="the dry Hertz-corner model has no skirt surface (only the lubricated film reads "
                           "lube.profile_file)"),
        Alternative("rotor", "rotor absorber", {"nes.absorber": "rotor"}, nes=True),
    )


def alternative_names(params: Params) -> list[str]:
    """The names of :func:`default_alternatives` (what ``--only`` accepts)."""
    return [a.name for a in default_alternatives(params)]


# --------------------------------------------------------------------------- the runner

def record_runner(task: Task) -> dict[str, Any]:
    """:func:`.executor.run_task`'s record plus the ``nvh`` block's band levels (:data:`NVH_KEYS`).

    The run records the cycle before its first evaluated one too (``store="warm"``), so that the
    liner's modes are already running when the evaluated cycles begin: integrated from rest at the
    first evaluated cycle they ring there (on the lubricated model, whose film load is never zero at
    a cycle boundary, 3 x the periodic RMS; docs/alternatives.md s.2).
    """
    from pistones.analysis.study.executor import run_task

    return run_task(task, keep_nvh=NVH_KEYS, store="warm")


# --------------------------------------------------------------------------- the study

@dataclass(frozen=True)
class AlternativesResult:
    """Outcome of :func:`run_alternatives`.

    Attributes
    ----------
    rows : list of dict
        One per alternative and contact model (:func:`row`), in :data:`ALTERNATIVES` order, dry first.
    design : dict
        The NES design: ``epsilon``, ``k_t``, ``c_t``, ``source`` (how it was chosen), ``max_multiplier``,
        ``stable``.
    settings : dict
        Cycles and evaluated cycles per contact model, confidence, minimum effect, rpm, code version.
    verdicts : dict
        Per contact model: :func:`verdicts`.
    n_computed, n_cached : int
    """

    rows: list
    design: dict
    settings: dict
    verdicts: dict
    n_computed: int
    n_cached: int


def contact_params(params: Params, contact: str, cycles: int, eval_cycles: int) -> Params:
    """The base set on one contact model with its run length."""
    return params.with_values({"contact.model": CONTACTS[contact], "run.cycles": int(cycles),
                               "run.stat_cycles": int(eval_cycles)}, source=f"alternatives ({contact})")


def run_alternatives(params: Params, design: dict, out_dir: str | Path, *, wet_cycles: int, wet_eval_cycles: int,
                     alternatives: Sequence[Alternative] | None = None, contacts: Sequence[str] = ("dry", "wet"),
                     confidence: float = 0.95, min_effect: float = MIN_EFFECT, pressure=None,
                     workers: int | None = None, scheduler: str | None = None, progress: bool = True,
                     runner: Callable[[Task], dict] = record_runner) -> AlternativesResult:
    """Run (or resume) every alternative on each contact model into ``out_dir/runs`` and compare.

    Parameters
    ----------
    params : Params
        The base set; ``run.cycles`` and ``run.stat_cycles`` are the dry model's.
    design : dict
        ``epsilon`` (%), ``k_t``, ``c_t`` and ``source`` of the NES (:func:`pistones.analysis.cli.alternatives.pick_design`).
    wet_cycles, wet_eval_cycles : int
        Run length and evaluated cycles on the lubricated model.
    alternatives : sequence of Alternative, optional
        Default :func:`default_alternatives`; ``baseline`` is always run.
    contacts : sequence of ``"dry"``, ``"wet"``
    runner : callable
        ``Task -> record`` (tests pass a failing one).
    """
    from pistones.analysis.io import make_dirs
    from pistones.analysis.provenance import code_version
    from pistones.analysis.study.cost import max_multiplier, run_cached

    out_dir = Path(out_dir)
    make_dirs(out_dir, "runs", "histories")
    alts = list(alternatives if alternatives is not None else default_alternatives(params))
    if not any(a.name == "baseline" for a in alts):
        alts.insert(0, default_alternatives(params)[0])
    code, pid = code_version("ode"), pressure_id(pressure)
    inputs: dict[str, dict] = {}
    dvals = {"nes.mass_ratio": design["epsilon"], "nes.k_t": design["k_t"], "nes.c_t": design["c_t"]}
    lengths = {"dry": (int(params.run.cycles), int(params.run.stat_cycles)),
               "wet": (int(wet_cycles), int(wet_eval_cycles))}
    plan = []                           # (contact, alternative, task or None, status, reason, params or None)
    for contact in contacts:
        base = contact_params(params, contact, *lengths[contact])
        for a in alts:
            if contact == "dry" and a.dry_na:
                plan.append((contact, a, None, "n/a", a.dry_na, None))
                continue
            try:
                p = base.with_values({**(dvals if a.nes else {}), **a.values}, source=f"alternative {a.name}")
            except ParameterError as exc:
                plan.append((contact, a, None, "skipped", f"refused: {exc}", None))
                continue
            # the record carries band levels: hashed apart from a sweep's record of the same run
            inp = dict(task_inputs(p, nes=a.nes, backend="ode", code=code, pressure=pid, model_sha=None),
                       record="alternatives/1: nvh band levels; liner warmed up one cycle")
            if p.lube.profile_file:                 # the profile's content, not only its path, names the run
                import hashlib

                inp["profile_sha256"] = hashlib.sha256(Path(p.lube.profile_file).read_bytes()).hexdigest()
            key = task_key(inp)
            inputs[key] = inp
            t = Task(key=key, params=p, nes=a.nes, pressure=pressure,
                     design=(design["epsilon"], design["k_t"], design["c_t"]) if a.nes else None)
            plan.append((contact, a, t, None, None, p))
    tasks = [t for _, _, t, *_ in plan if t is not None]
    n_computed, n_cached = run_cached(out_dir, tasks, inputs, runner, workers=workers, scheduler=scheduler,
                                      progress=progress)
    recs = {t.key: (read_run(out_dir, t.key) or {}).get("result") for t in tasks}
    rpm = float(params.engine.rpm)
    mm = {}
    for ab in ("pendulum", "rotor"):
        p = params.with_values({**dvals, "nes.absorber": ab}, source="alternatives design")
        mm[ab] = float(max_multiplier(p, design["epsilon"], design["c_t"], rpm))
    rows = []
    for contact in contacts:
        base_task = next(t for c, a, t, *_ in plan if c == contact and a.name == "baseline")
        base_rec = recs.get(base_task.key) if base_task is not None else None
        for c, a, t, status, reason, p in plan:
            if c != contact:
                continue
            rec = recs.get(t.key) if t is not None else None
            mult = (mm["rotor" if a.values.get("nes.absorber") == "rotor" else "pendulum"] if a.nes else None)
            rows.append(row(a, contact, rec, base_rec, status=status, reason=reason, params=p,
                            max_multiplier=mult, confidence=confidence))
    settings = {"cycles": {"dry": lengths["dry"][0], "wet": lengths["wet"][0]},
                "eval_cycles": {"dry": lengths["dry"][1], "wet": lengths["wet"][1]}, "contacts": list(contacts),
                "confidence": float(confidence), "min_effect": float(min_effect), "rpm": rpm,
                "code_version": code_version("ode"), "parameter_set": params.name,
                "crank_offset": next((a.values["engine.crank_offset"] for a in alts if a.name == "crank_offset"), None),
                "profile_file": next((a.values["lube.profile_file"] for a in alts if a.name == "skirt_profile"), None)}
    design = {**design, "max_multiplier": mm["pendulum"], "stable": bool(mm["pendulum"] <= 1.0 + STABLE_TOL),
              "rotor_max_multiplier": mm["rotor"]}
    return AlternativesResult(rows=rows, design=design, settings=settings,
                              verdicts={c: verdicts([r for r in rows if r["contact"] == c], min_effect=min_effect)
                                        for c in contacts},
                              n_computed=n_computed, n_cached=n_cached)


def _num(x) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def row(alt: Alternative, contact: str, rec: dict | None, base_rec: dict | None, *, status: str | None,
        reason: str | None, params: Params | None, max_multiplier: float | None,
        confidence: float = 0.95) -> dict[str, Any]:
    """One alternative on one contact model (JSON-ready).

    Keys: ``alternative``, ``label``, ``contact`` (``dry``/``wet``), ``contact_model``, ``nes``,
    ``changed`` (the parameters set, as text), ``status`` (``ok``, ``failed``, ``skipped``, ``n/a``),
    ``reason``; ``metrics`` (per metric of the run: ``mean``, ``ci_low``, ``ci_high``, its unit);
    ``improvements`` (per :data:`IMPROVEMENTS` name and ``power_loss_change``: ``mean``, ``ci_low``,
    ``ci_high``, ``significance``, %; the baseline row's are zero by definition and left None);
    ``nvh`` (band levels of the run, dB); ``level_change_db`` (the run's 250 Hz-10 kHz level minus
    the baseline's); ``max_multiplier`` and ``stable`` (absorber rows).
    """
    from pistones.analysis.metrics.objectives import cycle_statistics
    from pistones.analysis.study.cost import interval, record_cycles

    out: dict[str, Any] = {"alternative": alt.name, "label": alt.label, "contact": contact,
                           "contact_model": CONTACTS[contact], "nes": alt.nes,
                           "changed": "; ".join(f"{k} = {v}" for k, v in alt.values.items()) or "-",
                           "status": status, "reason": reason, "metrics": {}, "improvements": {}, "nvh": None,
                           "level_change_db": None, "max_multiplier": max_multiplier,
                           "stable": None if max_multiplier is None else bool(max_multiplier <= 1.0 + STABLE_TOL)}
    if status is None:
        if not rec:
            out["status"], out["reason"] = "failed", "no run record"
        elif rec.get("status") != "ok":
            out["status"], out["reason"] = "failed", rec.get("message") or "failed"
        else:
            out["status"], out["reason"] = "ok", None
    if out["status"] != "ok":
        return out
    for m in METRICS:
        if m in rec.get("metrics", {}):
            st = cycle_statistics(record_cycles(rec, (m,))[:, 0], confidence)
            out["metrics"][m] = {k: _num(st[k]) for k in ("mean", "ci_low", "ci_high")}
    out["nvh"] = rec.get("nvh")
    if alt.name == "baseline" or not base_rec or base_rec.get("status") != "ok":
        if alt.name != "baseline":
            out["reason"] = "the baseline of this contact model failed: no improvements"
        return out
    for name, mem in (*IMPROVEMENTS.items(), ("power_loss_change", ("power_loss_mean",))):
        b, d = record_cycles(base_rec, mem), record_cycles(rec, mem)
        st = interval(b, d, confidence=confidence, increase=name == "power_loss_change")
        st["periodic"] = bool(periodic(b) and periodic(d))
        out["improvements"][name] = st
    b, d = (base_rec.get("nvh") or {}).get("level_db"), (rec.get("nvh") or {}).get("level_db")
    out["level_change_db"] = None if b is None or d is None else float(d - b)
    return out


def periodic(cycles: np.ndarray) -> bool:
    """Whether every column of a (cycles x metrics) array repeats from cycle to cycle (:data:`PERIODIC_RTOL`)."""
    v = np.asarray(cycles, float)
    if v.shape[0] < 2 or not np.isfinite(v).all():
        return False
    spread = v.std(axis=0, ddof=1)
    scale = np.abs(v.mean(axis=0))
    return bool(np.all((spread == 0.0) | (spread <= PERIODIC_RTOL * scale)))


def as_judged(st: dict | None) -> dict | None:
    """An improvement as the verdict rule sees it: a periodic one's interval is its mean (deterministic)."""
    if not st or not st.get("periodic") or st.get("mean") is None:
        return st
    return {**st, "ci_low": st["mean"], "ci_high": st["mean"]}


# --------------------------------------------------------------------------- verdicts

#: the improvements a verdict names, with their words
VERDICT_GROUPS = {"severity": "severity", "noi": "NoI", "et": "ET", "a_liner_rms": "liner RMS acceleration"}


def counts(r: dict, min_effect: float = MIN_EFFECT) -> dict[str, str | None]:
    """Per :data:`VERDICT_GROUPS` name: ``"significant"``, ``"deterministic"`` or None
    (:func:`pistones.analysis.metrics.improvements.holds`, the report's verdict rule). An absorber that is parametrically unstable
    never counts (issue 22 item 5)."""
    if r["status"] != "ok" or r["alternative"] == "baseline" or (r["nes"] and r["stable"] is False):
        return {g: None for g in VERDICT_GROUPS}
    return {g: holds(as_judged(r["improvements"].get(g)), min_effect) for g in VERDICT_GROUPS}


def verdicts(rows: Sequence[dict], *, min_effect: float = MIN_EFFECT) -> dict[str, Any]:
    """What the runs of one contact model show: which alternatives improve what, and the best on severity.

    Returns ``helps`` (per group: the labels whose improvement counts, with ``(deterministic)`` where
    it is a periodic response), ``best`` (the alternative with the largest mean severity improvement
    among those whose severity improvement counts, or None), ``text`` (one paragraph claiming no more
    than that) and ``not_run`` (labels failed, skipped or n/a, with the reason).
    """
    helps: dict[str, list[str]] = {g: [] for g in VERDICT_GROUPS}
    unstable = []
    for r in rows:
        if r["nes"] and r["stable"] is False and r["status"] == "ok":
            unstable.append(r["label"])
        for g, h in counts(r, min_effect).items():
            if h:
                helps[g].append(r["label"] + (" (deterministic)" if h == "deterministic" else ""))
    sev = [r for r in rows if counts(r, min_effect)["severity"]]
    best = max(sev, key=lambda r: r["improvements"]["severity"]["mean"]) if sev else None
    not_run = [f"{r['label']}: {r['status']} ({r['reason']})" for r in rows if r["status"] != "ok"]
    parts = []
    for g, word in VERDICT_GROUPS.items():
        parts.append(f"{word} improved by >= {min_effect:g} % (interval above zero or deterministic) by "
                     + (", ".join(helps[g]) if helps[g] else "none"))
    text = "; ".join(parts) + "."
    if best is not None:
        st = best["improvements"]["severity"]
        iv = ("(deterministic)" if st.get("periodic") else f"[{st['ci_low']:+.1f}, {st['ci_high']:+.1f}]")
        text = f"Largest severity improvement that counts: {best['label']}, {st['mean']:+.1f} % {iv}. " + text
    else:
        text = "No alternative improves severity by the minimum effect with its interval above zero. " + text
    if unstable:
        text += f" Not counted (parametrically unstable absorber, max abs(mu) > 1): {', '.join(unstable)}."
    return {"helps": helps, "best": None if best is None else best["alternative"], "text": text,
            "not_run": not_run, "unstable": unstable}


# --------------------------------------------------------------------------- outputs

def _iv(st: dict | None) -> str:
    from pistones.analysis.metrics.improvements import is_deterministic

    if not st or st.get("mean") is None:
        return "-"
    if st.get("periodic") or is_deterministic(st):
        return f"{st['mean']:+.1f} (det.)"
    lo, hi = st.get("ci_low"), st.get("ci_high")
    return f"{st['mean']:+.1f} [{'-' if lo is None else f'{lo:+.1f}'}, {'-' if hi is None else f'{hi:+.1f}'}]"


def csv_columns(rows: Sequence[dict]) -> list[str]:
    """The columns of ``alternatives.csv`` (documented in docs/alternatives.md s.3)."""
    head = ["alternative", "label", "contact", "contact_model", "nes", "changed", "status", "reason",
            "max_multiplier", "stable"]
    for g in (*IMPROVEMENTS, "power_loss_change"):
        head += [f"{g}_improvement" if g != "power_loss_change" else g, f"{g}_ci_low", f"{g}_ci_high",
                 f"{g}_deterministic", f"{g}_counts"]
    head += ["level_db", "level_dba", "level_change_db"]
    bands = next((r["nvh"]["band_nominal_hz"] for r in rows if r.get("nvh") and r["nvh"].get("band_nominal_hz")),
                 None)
    head += [f"band_{b:g}hz_db" for b in (bands or [])]
    present = [m for m in METRICS if any(m in r["metrics"] for r in rows)]
    for m in present:
        head += [f"{m}_mean", f"{m}_ci_low", f"{m}_ci_high"]
    return head


def alternatives_csv(result: AlternativesResult) -> str:
    """``alternatives.csv``: one row per alternative and contact model (:func:`csv_columns`)."""
    head = csv_columns(result.rows)
    mins = result.settings["min_effect"]

    def cell(v) -> str:
        if v is None:
            return ""
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ""
        s = str(v)
        return '"' + s.replace('"', '""') + '"' if any(ch in s for ch in ',"\n') else s

    lines = [",".join(head)]
    for r in result.rows:
        vals: dict[str, Any] = {k: r.get(k) for k in ("alternative", "label", "contact", "contact_model", "nes",
                                                     "changed", "status", "reason", "max_multiplier", "stable")}
        cnt = counts(r, mins)
        for g in (*IMPROVEMENTS, "power_loss_change"):
            st = r["improvements"].get(g) or {}
            vals[f"{g}_improvement" if g != "power_loss_change" else g] = st.get("mean")
            vals[f"{g}_ci_low"], vals[f"{g}_ci_high"] = st.get("ci_low"), st.get("ci_high")
            vals[f"{g}_deterministic"] = st.get("periodic")
            vals[f"{g}_counts"] = cnt.get(g) or ("" if g not in cnt or not st else "no")
        nvh = r.get("nvh") or {}
        vals["level_db"], vals["level_dba"] = nvh.get("level_db"), nvh.get("level_dba")
        vals["level_change_db"] = r.get("level_change_db")
        for b, lv in zip(nvh.get("band_nominal_hz") or [], nvh.get("band_levels_db") or []):
            vals[f"band_{b:g}hz_db"] = lv
        for m, st in r["metrics"].items():
            vals[f"{m}_mean"], vals[f"{m}_ci_low"], vals[f"{m}_ci_high"] = st["mean"], st["ci_low"], st["ci_high"]
        lines.append(",".join(cell(vals.get(h)) for h in head))
    return "\n".join(lines) + "\n"


def alternatives_doc(result: AlternativesResult) -> dict[str, Any]:
    """``alternatives.json``: design, settings, verdicts and every row."""
    return {"schema": "pistones.alternatives/1", "design": result.design, "settings": result.settings,
            "verdicts": result.verdicts, "rows": result.rows, "n_computed": result.n_computed,
            "n_cached": result.n_cached}


def alternatives_markdown(result: AlternativesResult, *, heading: bool = True) -> str:
    """The table and the verdicts as Markdown (``alternatives.md``, the docs block, the report)."""
    d, s = result.design, result.settings
    lines = ([f"# The NES against the classic cures", ""] if heading else [])
    lines += [f"NES design {d['epsilon']:g} % / k_t {d['k_t']:g} Nm/rad^3 / c_t {d['c_t']:g} Nms/rad ({d['source']}; "
              f"max abs(mu) {d['max_multiplier']:.3f}, {'stable' if d['stable'] else 'parametrically UNSTABLE'}; "
              f"the rotor's {d['rotor_max_multiplier']:.3f}). {s['rpm']:g} rpm; dry: {s['cycles']['dry']} cycles, "
              f"the last {s['eval_cycles']['dry']} evaluated; wet: {s['cycles']['wet']} cycles, the last "
              f"{s['eval_cycles']['wet']} evaluated; {100 * s['confidence']:g} % intervals; an improvement counts "
              f"from {s['min_effect']:g} % with its interval above zero (det. = deterministic: both runs repeat from "
              f"cycle to cycle, a periodic response; it counts on its mean).", "",
              "| alternative | contact | severity % | NoI % | ET % | liner RMS % | slap energy % | friction power "
              "change % | level dB | level change dB | status |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result.rows:
        im = r["improvements"]
        nvh = r.get("nvh") or {}
        lvl = nvh.get("level_db")
        ch = r.get("level_change_db")
        st = r["status"] if r["status"] == "ok" else f"{r['status']}: {r['reason']}"
        lines.append(f"| {r['label']} | {r['contact']} | {_iv(im.get('severity'))} | {_iv(im.get('noi'))} | "
                     f"{_iv(im.get('et'))} | {_iv(im.get('a_liner_rms'))} | {_iv(im.get('slap_energy'))} | "
                     f"{_iv(im.get('power_loss_change'))} | {'-' if lvl is None else f'{lvl:.1f}'} | "
                     f"{'-' if ch is None else f'{ch:+.2f}'} | {st.replace('|', '/')} |")
    lines.append("")
    for c, v in result.verdicts.items():
        lines.append(f"- **{'Dry (Hertz corners)' if c == 'dry' else 'Wet (oil film)'}.** {v['text']}")
    return "\n".join(lines) + "\n"
