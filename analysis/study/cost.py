"""What an NES design costs beside its impact improvements (docs/model.md s.5, s.12).

Three numbers a designer needs before trusting an optimum:

- the **swing amplitude** ``gamma_amplitude``: ``max |gamma|`` over each evaluated cycle (rad).
  The pendulum must have room in the bore, and a large swing means the pendulum is
  parametrically excited (below);
- the **largest Floquet multiplier** ``max_multiplier`` of the linearised pendulum at the run's
  engine speed (docs/model.md s.12): above 1 the pendulum's rest position is unstable in the
  reciprocating field and it starts to swing whatever ``k_t`` is;
- the **friction-power change** (%), ``100 (mean P_L,3dof / mean P_L,2dof - 1)`` over the
  evaluated cycles, with the Welch/delta-method interval of
  :func:`pistones.analysis.metrics.improvements.group_improvement` (the increase is minus the
  improvement of ``power_loss_mean``).

The Floquet multipliers are the model's (:mod:`pistones.models.floquet`; the stability study
over a grid is :mod:`pistones.analysis.stability`); this module reaches them through the one
adapter :func:`_max_multiplier`.

The swing needs per-cycle values: both backends record ``gamma_amplitude`` among their cycle
metrics, so a run stores it like any other metric (``pistones.analysis.study.cache.METRICS``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from pistones.models import Params

from pistones.analysis.metrics.improvements import group_improvement
from pistones.analysis.study.cache import Task, needs_run

#: the per-cycle swing metric (rad)
SWING = "gamma_amplitude"


# --------------------------------------------------------------------------- parametric stability

def _max_multiplier(params: Params, epsilon: float, c_t: float, rpm: float) -> float:
    """Largest |Floquet multiplier| (-) of the linearised pendulum over one crank revolution.

    The one adapter to the Floquet analysis of :mod:`pistones.analysis.stability`
    (docs/stability.md): mass ratio ``epsilon`` (%), damping ``c_t`` (Nms/rad), speed ``rpm``;
    > 1 means parametrically unstable.
    """
    from pistones.models.floquet import max_multiplier as floquet_max_multiplier

    return float(floquet_max_multiplier(epsilon, c_t, rpm, params))


def max_multiplier(params: Params, epsilon: float, c_t: float, rpm: float) -> float:
    """The largest Floquet multiplier of the linearised pendulum (public name of :func:`_max_multiplier`)."""
    return _max_multiplier(params, epsilon, c_t, rpm)


def max_multiplier_grid(params: Params, epsilon: Sequence[float], c_t: Sequence[float], rpm: float) -> np.ndarray:
    """:func:`_max_multiplier` over ``epsilon x c_t`` (array of shape (len(epsilon), len(c_t)))."""
    return np.array([[_max_multiplier(params, float(e), float(c), rpm) for c in c_t] for e in epsilon])


# --------------------------------------------------------------------------- cached runs

def run_cached(out_dir: str | Path, tasks, inputs: dict, runner, *, workers=None, scheduler=None,
               progress: bool = True) -> tuple[int, int]:
    """Run the ``tasks`` without a usable stored record and store each record.

    Returns ``(computed, cached)``: how many distinct tasks ran now and how many came from the cache.

    ``inputs`` maps task key to its hashed input description; records go to ``out_dir/runs``
    through the sweep's cache, so a killed rerun resumes where it stopped.
    """
    from pistones.analysis.study.cache import write_run
    from pistones.analysis.study.executor import run_tasks

    out_dir = Path(out_dir)
    unique = {t.key: t for t in tasks}
    todo = [t for t in unique.values() if needs_run(out_dir, t)]

    def done(task: Task, rec: dict) -> None:
        write_run(out_dir, task, inputs[task.key], rec)

    run_tasks(todo, runner, done, workers=workers, scheduler=scheduler, progress=progress)
    return len(todo), len(unique) - len(todo)


# --------------------------------------------------------------------------- statistics of run records

def record_cycles(rec: dict, members: Sequence[str]) -> np.ndarray:
    """(cycles, members) array of a run record's metrics; NaN where a value or metric is missing."""
    m = rec.get("metrics", {}) if rec else {}
    n = len(rec.get("cycles", [])) if rec else 0
    cols = []
    for name in members:
        vals = m.get(name)
        if vals is None or len(vals) != n:
            return np.full((max(n, 1), len(members)), np.nan)
        cols.append([np.nan if v is None else float(v) for v in vals])
    return np.array(cols, dtype=float).T if n else np.full((1, len(members)), np.nan)


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def interval(base, design, *, confidence: float = 0.95, increase: bool = False) -> dict[str, Any]:
    """Multi-cycle improvement of ``design`` over ``base`` (cycles x members arrays) with its interval.

    ``increase=True`` reports the change ``-I_bar`` instead (the power-loss increase, %), its
    interval flipped accordingly.

    Returns
    -------
    dict
        ``mean``, ``ci_low``, ``ci_high`` (%, None when undefined) and ``significance``
        (+1 interval above zero, -1 below, 0 otherwise).
    """
    st = group_improvement(base, design, confidence=confidence)
    mean, low, high = float(st.mean), float(st.low), float(st.high)
    if increase:
        mean, low, high = -mean + 0.0, -high + 0.0, -low + 0.0
    sig = 1 if low > 0 else (-1 if high < 0 else 0)
    return {"mean": _num(mean), "ci_low": _num(low), "ci_high": _num(high), "significance": sig}


def power_loss_change(base_cycles, design_cycles, *, confidence: float = 0.95) -> dict[str, Any]:
    """Friction-power change (%) of a design against the baseline, from per-cycle ``power_loss_mean`` (W)."""
    return interval(np.asarray(base_cycles, float).reshape(-1, 1), np.asarray(design_cycles, float).reshape(-1, 1),
                    confidence=confidence, increase=True)


def swing_stats(values, confidence: float = 0.95) -> dict[str, Any] | None:
    """Mean, spread, interval and maximum of per-cycle swing amplitudes (rad); None without values."""
    from pistones.analysis.metrics.objectives import cycle_statistics

    v = np.asarray([np.nan if x is None else x for x in values], dtype=float)
    if not np.isfinite(v).any():
        return None
    st = cycle_statistics(v, confidence)
    return {**{k: (_num(x) if k != "n" else int(x)) for k, x in st.items()}, "max": float(np.nanmax(v)),
            "max_deg": math.degrees(float(np.nanmax(v)))}


# --------------------------------------------------------------------------- costs of the selected optima

def sweep_params(ds) -> Params:
    """The base parameter set a sweep dataset was computed with (from its ``params`` attribute)."""
    import json

    from pistones.models import default_params

    flat = json.loads(ds.attrs["params"])
    return default_params().with_values(flat, source="sweep")


def _eval_slice(ds, eval_cycles: int | None):
    n_have = ds.sizes["cycle"]
    n = n_have if eval_cycles is None else int(eval_cycles)
    return ds.isel(cycle=slice(n_have - n, n_have))


def candidate_mask(ds, params: Params, *, stable_only: bool = False, max_swing_deg: float | None = None,
                   eval_cycles: int | None = None) -> tuple[np.ndarray | None, dict[str, Any]]:
    """Designs of a sweep allowed by ``--stable-only`` and ``--max-swing`` (bool over epsilon, k_t, c_t).

    ``stable_only``: the linearised pendulum is parametrically stable at the sweep's speed,
    ``max_multiplier <= 1`` (:func:`_max_multiplier`; one value per ``epsilon, c_t``).
    ``max_swing_deg``: the largest ``gamma_amplitude`` over the evaluated cycles is at most
    that many degrees (needs the sweep's per-cycle ``gamma_amplitude``; designs without it
    are excluded).

    Returns
    -------
    mask : ndarray of bool or None
        None when nothing is restricted.
    info : dict
        The restrictions and how many designs they leave (JSON-ready).

    Raises
    ------
    ParameterError
        ``max_swing_deg`` given but the sweep has no ``gamma_amplitude``, or not in (0, 180].
    """
    from pistones.models import ParameterError

    info: dict[str, Any] = {"stable_only": bool(stable_only), "max_swing_deg": max_swing_deg}
    if not stable_only and max_swing_deg is None:
        return None, dict(info, n_allowed=None)
    shape = tuple(ds.sizes[d] for d in ("epsilon", "k_t", "c_t"))
    mask = np.ones(shape, dtype=bool)
    rpm = float(ds.attrs.get("rpm", params.engine.rpm))
    if stable_only:
        mm = max_multiplier_grid(params, ds["epsilon"].values, ds["c_t"].values, rpm)
        mask &= (mm <= 1.0)[:, None, :]
        info["rpm"] = rpm
    if max_swing_deg is not None:
        if not (math.isfinite(max_swing_deg) and 0.0 < max_swing_deg <= 180.0):
            raise ParameterError(f"--max-swing {max_swing_deg!r}: must lie in (0, 180] deg")
        if SWING not in ds:
            raise ParameterError(f"--max-swing {max_swing_deg:g}: the sweep's runs do not record {SWING} (the backend "
                                 "does not provide it yet); use --stable-only, or rerun the sweep with a backend "
                                 "that records the swing")
        amp = _eval_slice(ds, eval_cycles)[SWING].transpose("epsilon", "k_t", "c_t", "cycle").values
        with np.errstate(invalid="ignore"):
            peak = np.where(np.isfinite(amp).all(axis=-1), np.max(amp, axis=-1), np.nan)
            mask &= np.isfinite(peak) & (peak <= math.radians(max_swing_deg))
    info["n_allowed"] = {float(e): int(mask[i].sum()) for i, e in enumerate(ds["epsilon"].values)}
    return mask, info


def optimum_costs(ds, params: Params, eps: float, kt: float, ct: float, *, eval_cycles: int | None = None,
                  confidence: float = 0.95, holdout: dict | None = None) -> dict[str, Any]:
    """Swing, parametric stability, friction-power change and penetration of one design of a sweep.

    Parameters
    ----------
    ds : xarray.Dataset
        The sweep dataset.
    params : Params
        Its base set (:func:`sweep_params`).
    eps, kt, ct : float
        The design.
    eval_cycles : int, optional
        Evaluated cycles used (default all stored).
    holdout : dict, optional
        The design's hold-out record (:func:`.holdout.design_record`): its swing stands in
        when the sweep has none.

    Returns
    -------
    dict
        ``gamma_amplitude`` (:func:`swing_stats` plus ``source`` ``"sweep"``/``"holdout"``, or
        None), ``max_multiplier``, ``stable`` (``max_multiplier <= 1``), ``rpm``,
        ``power_loss_change`` (%, with interval) and ``power_loss_w`` (design mean, W),
        ``max_penetration`` (m, largest over the evaluated cycles) and ``clearance`` (m).
    """
    sub = _eval_slice(ds, eval_cycles)
    point = sub.sel(epsilon=eps, k_t=kt, c_t=ct)
    rpm = float(ds.attrs.get("rpm", params.engine.rpm))
    mm = _max_multiplier(params, eps, ct, rpm)
    doc: dict[str, Any] = {"max_multiplier": mm, "stable": bool(mm <= 1.0), "rpm": rpm}
    swing = None
    if SWING in sub:
        swing = swing_stats(point[SWING].values, confidence)
        if swing is not None:
            swing["source"] = "sweep"
            swing["cycles"] = [int(c) for c in sub["cycle"].values]
    if swing is None and holdout and holdout.get("gamma_amplitude"):
        swing = dict(holdout["gamma_amplitude"], source="holdout", cycles=holdout.get("cycles"))
    doc[SWING] = swing
    if "power_loss_mean" in sub and "baseline_power_loss_mean" in sub:
        doc["power_loss_change"] = power_loss_change(sub["baseline_power_loss_mean"].values,
                                                     point["power_loss_mean"].values, confidence=confidence)
        pl = point["power_loss_mean"].values
        doc["power_loss_w"] = float(np.mean(pl)) if np.isfinite(pl).all() else None
    else:
        doc["power_loss_change"] = None
        doc["power_loss_w"] = None
    pen = point["max_penetration"].values if "max_penetration" in sub else np.array([np.nan])
    doc["max_penetration"] = float(np.nanmax(pen)) if np.isfinite(pen).any() else None
    doc["clearance"] = float(params.contact.clearance)
    doc["nvh"] = nvh_costs(sub, point, confidence=confidence)
    doc["hardware"] = hardware_costs(sub, point, params)
    return doc


def _vals(da) -> np.ndarray:
    v = np.asarray(da.values, float)
    return v[np.isfinite(v)]


def nvh_costs(sub, point, *, confidence: float = 0.95) -> dict[str, Any] | None:
    """The noise at the liner of a design against the baseline (docs/nvh.md); None when the sweep lacks it.

    ``a_liner_rms``, ``a_liner_peak``, ``slap_energy``: improvement (%, positive = quieter) with
    its interval; ``a_liner_level``, ``a_liner_level_a``: the mean level change (dB, negative =
    quieter) and both means.
    """
    if "a_liner_rms" not in sub or "baseline_a_liner_rms" not in sub:
        return None
    out: dict[str, Any] = {}
    for m in ("a_liner_rms", "a_liner_peak", "slap_energy"):
        if m in sub and f"baseline_{m}" in sub:
            out[m] = interval(sub[f"baseline_{m}"].values.reshape(-1, 1), point[m].values.reshape(-1, 1),
                              confidence=confidence)
    for m in ("a_liner_level", "a_liner_level_a"):
        if m in sub and f"baseline_{m}" in sub:
            b, d = _vals(sub[f"baseline_{m}"]), _vals(point[m])
            out[m] = ({"baseline_db": float(b.mean()), "design_db": float(d.mean()),
                       "change_db": float(d.mean() - b.mean())} if b.size and d.size else None)
    return out


def hardware_costs(sub, point, params: Params) -> dict[str, Any] | None:
    """What the design costs in hardware (docs/nvh.md s.4); None when the sweep lacks it.

    ``pivot_force_peak`` (N, largest over the evaluated cycles), ``pivot_force_mean`` (N, mean),
    ``swing_envelope`` (m, the bob's largest distance from the cylinder axis), ``bore_radius`` (m)
    and ``fits_bore``, ``rod_force_peak_change`` (N, mean over the cycles; positive = a larger peak
    rod load) and that change in % of the baseline's peak rod load.
    """
    if "pivot_force_peak" not in sub:
        return None
    pk, pm, sw = _vals(point["pivot_force_peak"]), _vals(point["pivot_force_mean"]), _vals(point["swing_envelope"])
    rc = _vals(point["rod_force_peak_change"]) if "rod_force_peak_change" in sub else np.array([])
    base_rod = _vals(sub["baseline_rod_force_peak"]) if "baseline_rod_force_peak" in sub else np.array([])
    r = 0.5 * params.engine.bore
    doc = {"pivot_force_peak": float(pk.max()) if pk.size else None,
           "pivot_force_mean": float(pm.mean()) if pm.size else None,
           "swing_envelope": float(sw.max()) if sw.size else None, "bore_radius": r,
           "fits_bore": bool(sw.max() < r) if sw.size else None,
           "rod_force_peak_change": float(rc.mean()) if rc.size else None}
    doc["rod_force_peak_change_percent"] = (100.0 * doc["rod_force_peak_change"] / float(base_rod.mean())
                                            if rc.size and base_rod.size else None)
    return doc
