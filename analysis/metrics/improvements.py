"""Improvements of a design against the 2-DOF baseline, with multi-cycle statistics (docs/model.md s.5).

Single-cycle improvement of a criterion ``V`` (positive = better; the sign of the paper's
text, docs/model.md s.9)::

    I = 100 (|V_2dof| - |V_3dof|) / |V_2dof|                                   (%)

Multi-cycle improvement over the last ``n`` evaluated cycles: the same ratio on the cycle
means of ``|V|``::

    I_bar = 100 (1 - mean|V_3dof| / mean|V_2dof|)

and for a *group* of ``k`` criteria (the mean severity, NoI or ET improvement of Table 2) the
mean of the ``k`` member improvements, ``100 (1 - (1/k) sum_i m3_i / m2_i)``.

Why this interval. The baseline and the design are two separate runs of a non-periodic
(chaotic-looking) impact oscillator, so the cycles of one run are treated as draws from
its stationary response and the two runs as independent samples. The estimator is a
smooth function of the two vectors of cycle means, so its standard error follows from the
delta method with the sample covariance of the per-cycle metric vectors of each run
(``g' S g / n``, which keeps the correlation between, e.g., the four accelerations of one
cycle); the interval is a Student-t interval with the Welch-Satterthwaite degrees of
freedom of the two variance components -- Welch's unequal-variance t-interval applied to
the ratio of means. It is deterministic (no resampling), vectorised over the whole grid,
and the tests check it against a bootstrap over cycles and against Monte-Carlo coverage.
Caveats (docs/design_study.md): consecutive cycles are assumed uncorrelated (a positive
lag-1 correlation would make the interval too narrow); one baseline serves every design,
so the baseline's part of the error is shared by all designs of a sweep.

An improvement is *significant* when its interval excludes zero: ``+1`` significantly
better, ``-1`` significantly worse, ``0`` not distinguishable from the baseline.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from pistones.analysis.metrics.objectives import improvement  # noqa: F401  (the single-cycle formula, re-exported)

#: the four impact severities (m/s^2): max and min of the top and bottom skirt accelerations
SEVERITY = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min")
#: number of impacts, top (corners A + B) and bottom (C + D)
NOI = ("noi_top", "noi_bottom")
#: energy transfer on the thrust and anti-thrust side (J)
ET = ("et_ts", "et_ats")
#: the eight criteria of the selection procedure, in the paper's order
CRITERIA = SEVERITY + NOI + ET
#: reported beside the eight but not used by the selection: loading-only contact work (J)
EXTRA = ("et_ts_loading", "et_ats_loading")
#: the noise at the liner (docs/nvh.md): RMS and peak of a_liner, slap kinetic energy; reported and
#: usable as the ranking criterion of selection step 3 (``pistones select --objective``), not in step 1
NVH = ("a_liner_rms", "a_liner_peak", "slap_energy")
#: the documented minimum effect (%): an improvement counts in a verdict only when its mean reaches it
#: and its interval lies above zero (issue 22; ``--min-effect`` of reproduce and scripts/write_results.py)
MIN_EFFECT = 5.0


def is_deterministic(st: dict) -> bool:
    """A zero-width interval: the same value cycle after cycle (a periodic response, e.g. the
    lubricated skirt's). Such a result is deterministic, never "significant"."""
    lo, hi, m = st.get("ci_low"), st.get("ci_high"), st.get("mean")
    if m is None or lo is None or hi is None:
        return False
    return abs(hi - lo) <= 1e-9 * max(1.0, abs(m))


def holds(st: dict | None, min_effect: float = MIN_EFFECT) -> str | None:
    """``"significant"``, ``"deterministic"`` or None: whether an improvement (``mean``, ``ci_low``,
    ``ci_high`` in %) counts in a verdict (analysis/report/verdicts.py): a mean of at least ``min_effect``
    and an interval above zero, or a deterministic (zero-width) interval and the mean alone."""
    if not st or st.get("mean") is None or st["mean"] < min_effect:
        return None
    if is_deterministic(st):
        return "deterministic"
    lo = st.get("ci_low")
    return "significant" if lo is not None and lo > 0 else None


#: the group means of Table 2
GROUPS = {"severity": SEVERITY, "noi": NOI, "et": ET}
#: every criterion and group the improvement dataset carries (its ``criterion`` coordinate)
ALL = CRITERIA + EXTRA + NVH + tuple(GROUPS)

LABELS = {
    "et_acc_max": r"$\ddot e_{t,\max}$", "et_acc_min": r"$\ddot e_{t,\min}$",
    "eb_acc_max": r"$\ddot e_{b,\max}$", "eb_acc_min": r"$\ddot e_{b,\min}$",
    "noi_top": r"NoI($e_t$)", "noi_bottom": r"NoI($e_b$)",
    "et_ts": r"ET$_{TS}$", "et_ats": r"ET$_{ATS}$",
    "et_ts_loading": r"ET$_{TS}$ loading", "et_ats_loading": r"ET$_{ATS}$ loading",
    "severity": "mean severity", "noi": "mean NoI", "et": "mean ET",
}


@dataclass(frozen=True)
class ImprovementStats:
    """Multi-cycle improvement with its interval; arrays broadcast over the design grid.

    Attributes
    ----------
    mean : ndarray
        Point estimate ``I_bar`` (%).
    low, high : ndarray
        Confidence interval (%), ``confidence`` two-sided.
    se : ndarray
        Delta-method standard error (%).
    df : ndarray
        Welch-Satterthwaite degrees of freedom (``inf`` when both runs have zero spread).
    confidence : float
    """

    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    se: np.ndarray
    df: np.ndarray
    confidence: float

    @property
    def significance(self) -> np.ndarray:
        """+1 interval above zero, -1 below zero, 0 otherwise (int8; 0 where NaN)."""
        s = np.zeros(np.shape(self.mean), dtype=np.int8)
        s[np.asarray(self.low) > 0] = 1
        s[np.asarray(self.high) < 0] = -1
        return s


def _cov(x: np.ndarray) -> np.ndarray:
    """Sample covariance (ddof=1) over axis -2 of ``x`` (..., n, k) -> (..., k, k)."""
    d = x - x.mean(axis=-2, keepdims=True)
    n = x.shape[-2]
    return np.einsum("...ni,...nj->...ij", d, d) / max(n - 1, 1)


def group_improvement(base_cycles, design_cycles, *, confidence: float = 0.95) -> ImprovementStats:
    """Multi-cycle (group-mean) improvement with a Welch/delta-method interval.

    Parameters
    ----------
    base_cycles : array_like, shape (n2, k) or (n2,)
        The baseline's criterion values, one row per evaluated cycle, one column per
        member of the group (``k = 1``: a single criterion; 1-D input means ``k = 1``).
    design_cycles : array_like, shape (..., n3, k) or (..., n3) matching ``base_cycles``
        The design(s), leading axes over the grid.
    confidence : float
        Two-sided level of the interval, in (0, 1).

    Returns
    -------
    ImprovementStats
        Shapes are the leading shape of ``design_cycles``. NaN where any cycle of the
        design or the baseline is not finite or a baseline mean is zero (unless that member
        is zero on every cycle of the design too: no change, 0 %).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence = {confidence!r}: must lie in (0, 1)")
    x2 = np.abs(np.asarray(base_cycles, dtype=float))
    x3 = np.abs(np.asarray(design_cycles, dtype=float))
    if x2.ndim == 1:
        x2, x3 = x2[:, None], x3[..., None]
    if x2.ndim != 2 or x3.shape[-1] != x2.shape[-1]:
        raise ValueError(f"shapes {x2.shape} and {x3.shape} do not match (cycles, members)")
    n2, k = x2.shape
    n3 = x3.shape[-2]
    m2 = x2.mean(axis=0)                                   # (k,)
    m3 = x3.mean(axis=-2)                                  # (..., k)
    # a member that is zero on every cycle of both (a wet skirt without impacts) is no change:
    # ratio 1, no variance (the single-cycle rule of objectives.improvement)
    both_zero = (m2 == 0.0) & (x3 == 0.0).all(axis=-2)     # (..., k)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(both_zero, 1.0, m3 / m2)
        mean = 100.0 * (1.0 - ratio.mean(axis=-1))
        # gradients of mean w.r.t. the design and baseline cycle means
        g3 = np.where(both_zero, 0.0, np.broadcast_to(-100.0 / (k * m2), m3.shape))
        g2 = np.where(both_zero, 0.0, 100.0 * m3 / (k * m2 * m2))
        v3 = np.einsum("...i,...ij,...j->...", g3, _cov(x3), g3) / n3 if n3 > 1 else np.full(mean.shape, np.nan)
        v2 = np.einsum("...i,ij,...j->...", g2, _cov(x2), g2) / n2 if n2 > 1 else np.full(mean.shape, np.nan)
        var = v2 + v3
        denom = v2 * v2 / max(n2 - 1, 1) + v3 * v3 / max(n3 - 1, 1)
        df = np.where(denom > 0, var * var / np.where(denom > 0, denom, 1.0), np.inf)
    se = np.sqrt(var)
    tq = stats.t.ppf(0.5 + 0.5 * confidence, df)
    bad = ~(np.isfinite(x3).all(axis=(-2, -1)) & np.isfinite(x2).all() & ((m2 > 0) | both_zero).all(axis=-1))
    mean = np.where(bad, np.nan, mean)
    half = np.where(se > 0, tq * se, 0.0)
    low = np.where(bad, np.nan, mean - half)
    high = np.where(bad, np.nan, mean + half)
    return ImprovementStats(mean=mean, low=low, high=high, se=np.where(bad, np.nan, se),
                            df=np.where(bad, np.nan, df), confidence=confidence)


def cycle_scores(base_cycles, design_cycles) -> np.ndarray:
    """Per-cycle group score ``100 (1 - (1/k) sum_i |V3_c,i| / mean|V2_i|)`` (%).

    The design's cycles normalised by the baseline's means: the quantity whose mean is
    :func:`group_improvement`'s point estimate. Two designs of one sweep share the
    baseline, so comparing their scores with Welch's t-test (:func:`compare_designs`)
    tests the difference of their improvements free of the baseline's own spread.

    Shapes as :func:`group_improvement`; returns shape (..., n3).
    """
    x2 = np.abs(np.asarray(base_cycles, dtype=float))
    x3 = np.abs(np.asarray(design_cycles, dtype=float))
    if x2.ndim == 1:
        x2, x3 = x2[:, None], x3[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (1.0 - (x3 / x2.mean(axis=0)).mean(axis=-1))


def compare_designs(scores_a, scores_b) -> tuple[float, float]:
    """Welch's two-sided t-test of two designs' per-cycle scores.

    Returns
    -------
    diff, p_value : float
        ``mean(a) - mean(b)`` (percentage points) and the p-value (1.0 when both samples
        are constant and equal, 0.0 when constant and different; NaN if either has NaN).
    """
    a = np.asarray(scores_a, dtype=float)
    b = np.asarray(scores_b, dtype=float)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return float("nan"), float("nan")
    diff = float(a.mean() - b.mean())
    if a.std() == 0 and b.std() == 0:
        return diff, 1.0 if diff == 0 else 0.0
    return diff, float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def members(name: str) -> tuple[str, ...]:
    """The criteria a criterion or group name stands for."""
    return GROUPS.get(name, (name,))


def improvements_dataset(ds, *, confidence: float = 0.95, eval_cycles: int | None = None):
    """Every improvement of a sweep dataset, last cycle and multi-cycle with intervals.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep dataset (:func:`pistones.analysis.study.sweep.gather`): variables ``<metric>``
        with dims ``(epsilon, k_t, c_t, cycle)`` and ``baseline_<metric>`` with dim
        ``cycle`` (the evaluated cycles, ascending; the last one is the run's last cycle).
    confidence : float
        Level of the intervals (two-sided).
    eval_cycles : int, optional
        Use only the last ``eval_cycles`` of the stored cycles (default: all stored).

    Returns
    -------
    xarray.Dataset
        dims ``(criterion, epsilon, k_t, c_t)``, ``criterion`` = :data:`ALL` (those present):
        ``improvement_last`` (%, the paper's single-cycle value; for a group the mean of its
        members), ``improvement_mean``, ``improvement_low``, ``improvement_high`` (%),
        ``significance`` (int8, +1/0/-1); ``feasible_last`` and ``feasible_mean`` (bool,
        ``(epsilon, k_t, c_t)``: all eight criteria >= 0 on that basis, docs/model.md s.5 step 1).
    """
    import xarray as xr

    n_have = ds.sizes["cycle"]
    n = n_have if eval_cycles is None else int(eval_cycles)
    if not 1 <= n <= n_have:
        raise ValueError(f"eval_cycles = {eval_cycles!r}: the dataset holds {n_have} evaluated cycles")
    sub = ds.isel(cycle=slice(n_have - n, n_have))
    names = [c for c in ALL if all(m in ds and f"baseline_{m}" in ds for m in members(c))]
    grid = ("epsilon", "k_t", "c_t")
    shape = tuple(ds.sizes[d] for d in grid)
    out = {v: np.full((len(names),) + shape, np.nan) for v in
           ("improvement_last", "improvement_mean", "improvement_low", "improvement_high")}
    sig = np.zeros((len(names),) + shape, dtype=np.int8)
    for i, name in enumerate(names):
        mem = members(name)
        design = np.stack([sub[m].transpose(*grid, "cycle").values for m in mem], axis=-1)
        base = np.stack([sub[f"baseline_{m}"].values for m in mem], axis=-1)
        last = improvement(base[-1], design[..., -1, :]).mean(axis=-1)
        st = group_improvement(base, design, confidence=confidence)
        out["improvement_last"][i] = last
        out["improvement_mean"][i] = st.mean
        out["improvement_low"][i] = st.low
        out["improvement_high"][i] = st.high
        sig[i] = st.significance
    coords = {"criterion": list(names), **{d: ds[d].values for d in grid}}
    res = xr.Dataset({k: (("criterion",) + grid, v) for k, v in out.items()}, coords=coords)
    res["significance"] = (("criterion",) + grid, sig)
    crit = [c for c in CRITERIA if c in names]
    for basis in ("last", "mean"):
        v = res[f"improvement_{basis}"].sel(criterion=crit)
        res[f"feasible_{basis}"] = (v >= 0).all("criterion") & v.notnull().all("criterion") & (len(crit) == len(CRITERIA))
    res.attrs.update(confidence=float(confidence), eval_cycles=int(n),
                     cycles_used=" ".join(str(int(c)) for c in sub["cycle"].values))
    for v, unit in (("improvement_last", "%"), ("improvement_mean", "%"), ("improvement_low", "%"),
                    ("improvement_high", "%")):
        res[v].attrs["units"] = unit
    return res


def run_improvements(base, design, *, confidence: float = 0.95) -> dict:
    """The design run's multi-cycle improvements over the baseline run, with intervals.

    Parameters
    ----------
    base, design : SimulationResult
        The 2-DOF baseline and the design; the last ``run.stat_cycles`` evaluated cycles of
        each (those of ``metrics_stats``).
    confidence : float

    Returns
    -------
    dict
        ``{group: {"mean", "ci_low", "ci_high", "se", "significance"}}`` (%, positive =
        better) for the groups ``severity``, ``noi``, ``et`` of :data:`GROUPS`, and
        ``"cycles"``: the cycle numbers they cover. Empty when fewer than two cycles were
        evaluated in either run (no interval).
    """
    n = design.params.run.stat_cycles
    bt, dt = base.cycle_metrics.isel(cycle=slice(-n, None)), design.cycle_metrics.isel(cycle=slice(-n, None))
    cycles = [int(c) for c in dt["cycle"].values]
    if min(bt.sizes.get("cycle", 0), dt.sizes.get("cycle", 0)) < 2:
        return {}
    out = {}
    for group, mem in GROUPS.items():
        b = np.column_stack([bt[m].values for m in mem])
        d = np.column_stack([dt[m].values for m in mem])
        st = group_improvement(b, d, confidence=confidence)
        out[group] = {"mean": float(st.mean), "ci_low": float(st.low), "ci_high": float(st.high),
                      "se": float(st.se), "significance": int(st.significance)}
    out["cycles"] = cycles
    out["confidence"] = confidence
    return out


def format_improvements(imp: dict) -> str:
    """One line for a terminal: ``severity 23.1 % [15.2, 31.0], NoI ..., ET ... (95 % intervals, cycles 21-60)``."""
    if not imp:
        return "no interval: fewer than 2 evaluated cycles"
    names = {"severity": "severity", "noi": "NoI", "et": "ET"}
    parts = [f"{names[g]} {imp[g]['mean']:+.1f} % [{imp[g]['ci_low']:+.1f}, {imp[g]['ci_high']:+.1f}]"
             for g in GROUPS if g in imp]
    c = imp["cycles"]
    return (", ".join(parts) + f" ({100 * imp['confidence']:g} % intervals over cycles {c[0]}-{c[-1]}, n = {len(c)}; "
            "positive = better than the 2-DOF baseline)")

