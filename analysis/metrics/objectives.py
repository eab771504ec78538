"""Objective functions from time histories (docs/model.md s.5, paper eqs. 8-9).

- Impact severity: ``max`` and ``min`` of ``e_t''`` and ``e_b''`` over a cycle.
- Number of impacts: contact onsets (``d <= 0`` then ``d > 0``); top = A + B, bottom = C + D.
- Energy transfer (eq. 8): ``ET_TS = int (f_A d_A' + f_C d_C') dt`` over ``d > 0`` (the force
  is zero elsewhere), ``ET_ATS`` with B and D; the loading-only work integrates over
  ``d' > 0`` only.
- Improvement (eq. 9 with the sign its text uses): ``100 (|V_2dof| - |V_3dof|)/|V_2dof|``.

These functions work on sampled signals (any backend's history). The direct ODE also
computes the same metrics inside its compiled loop, exactly for its trajectory (onsets
located on the dense output, work as quadrature states); the two agree to the sampling
error (tests/analysis/metrics/test_objectives.py).
"""
from __future__ import annotations

import math

import numpy as np
import xarray as xr
from scipy import stats as _stats


def onset_count(d) -> int:
    """Number of transitions ``d <= 0`` -> ``d > 0`` in a sampled penetration signal."""
    d = np.asarray(d, dtype=float)
    inside = d > 0.0
    return int(np.count_nonzero(~inside[:-1] & inside[1:]))


def contact_work(force, d_rate, t) -> tuple[float, float]:
    """Work ``int f d' dt`` and its loading-only part ``int f max(d', 0) dt`` (J), trapezoidal.

    Parameters
    ----------
    force : array_like, shape (n,)
        Compressive contact force magnitude ``f`` (N), zero outside contact.
    d_rate : array_like, shape (n,)
        Penetration rate ``d'`` (m/s) of the same corner.
    t : array_like, shape (n,)
        Sample times (s), increasing.

    Returns
    -------
    work, loading_work : float
        The energy transfer of docs/model.md s.5 eq. 8 (J) and its loading-only part (J).
    """
    force = np.asarray(force, float)
    d_rate = np.asarray(d_rate, float)
    t = np.asarray(t, float)
    return (float(np.trapezoid(force * d_rate, t)), float(np.trapezoid(force * np.maximum(d_rate, 0.0), t)))


def severities(e_t_ddot, e_b_ddot) -> dict[str, float]:
    """The four impact severities of one cycle (m/s^2)."""
    return {"et_acc_max": float(np.max(e_t_ddot)), "et_acc_min": float(np.min(e_t_ddot)),
            "eb_acc_max": float(np.max(e_b_ddot)), "eb_acc_min": float(np.min(e_b_ddot))}


def cycle_metrics_from_samples(t, e_t, e_b, e_t_dot, e_b_dot, e_t_ddot, e_b_ddot, f_A, f_B, f_C, f_D,
                               clearance) -> dict[str, float]:
    """All docs/model.md s.5 metrics of one cycle from sampled signals (one 720-deg cycle).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times (s).
    e_t, e_b : ndarray, shape (n,)
        Skirt top and bottom lateral displacements (m, positive towards TS).
    e_t_dot, e_b_dot : ndarray, shape (n,)
        Their velocities (m/s).
    e_t_ddot, e_b_ddot : ndarray, shape (n,)
        Their accelerations (m/s^2), from the equations of motion.
    f_A, f_B, f_C, f_D : ndarray, shape (n,)
        Corner contact force magnitudes (N): A top-TS, B top-ATS, C bottom-TS, D bottom-ATS.
    clearance : float
        Radial clearance ``c`` (m).

    Returns
    -------
    dict of str to float
        The four severities (m/s^2), ``noi_top``, ``noi_bottom`` (counts), ``et_ts``,
        ``et_ats`` and their ``*_loading`` parts (J), ``max_penetration`` (m).
    """
    m = severities(e_t_ddot, e_b_ddot)
    dA, dB, dC, dD = e_t - clearance, -e_t - clearance, e_b - clearance, -e_b - clearance
    m["noi_top"] = float(onset_count(dA) + onset_count(dB))
    m["noi_bottom"] = float(onset_count(dC) + onset_count(dD))
    wA, lA = contact_work(f_A, e_t_dot, t)
    wC, lC = contact_work(f_C, e_b_dot, t)
    wB, lB = contact_work(f_B, -np.asarray(e_t_dot), t)
    wD, lD = contact_work(f_D, -np.asarray(e_b_dot), t)
    m["et_ts"], m["et_ats"] = wA + wC, wB + wD
    m["et_ts_loading"], m["et_ats_loading"] = lA + lC, lB + lD
    m["max_penetration"] = float(np.max(np.maximum(np.abs(e_t), np.abs(e_b))) - clearance)
    return m


def cycle_metrics_from_history(history: xr.Dataset, clearance: float) -> xr.Dataset:
    """Per-cycle metrics of every complete cycle stored in a history (dim ``cycle``).

    Parameters
    ----------
    history : xarray.Dataset
        A run's history with a ``cycle`` coordinate and the variables ``time``, ``e_t``,
        ``e_b`` and their rates and accelerations, ``f_A`` .. ``f_D`` (docs/model.md s.11).
    clearance : float
        Radial clearance ``c`` (m).

    Returns
    -------
    xarray.Dataset
        One variable per metric of :func:`cycle_metrics_from_samples`, over dim ``cycle``.
    """
    rows, cycles = [], []
    for c, part in history.groupby("cycle"):
        v = {k: part[k].values for k in ("time", "e_t", "e_b", "e_t_dot", "e_b_dot", "e_t_ddot", "e_b_ddot",
                                          "f_A", "f_B", "f_C", "f_D")}
        rows.append(cycle_metrics_from_samples(v["time"], v["e_t"], v["e_b"], v["e_t_dot"], v["e_b_dot"],
                                               v["e_t_ddot"], v["e_b_ddot"], v["f_A"], v["f_B"], v["f_C"], v["f_D"],
                                               clearance))
        cycles.append(int(c))
    keys = list(rows[0]) if rows else []
    return xr.Dataset({k: ("cycle", np.array([r[k] for r in rows])) for k in keys},
                      coords={"cycle": np.array(cycles, dtype=np.int64)})


def pendulum_metrics_from_history(history: xr.Dataset, params) -> xr.Dataset:
    """The pendulum's swing and torque budget per stored cycle (dim ``cycle``), from a history with ``gamma``.

    ``gamma_amplitude`` = max |gamma| (rad), ``spring_torque_max`` = max |k_t (gamma-beta)^3| and
    ``damper_torque_max`` = max |c_t (gamma'-beta')| (N m), over each cycle's samples.
    """
    inv_ls = 1.0 / params.piston.skirt_length
    rows, cycles = [], []
    for c, part in history.groupby("cycle"):
        g, gd = part["gamma"].values, part["gamma_dot"].values
        rel = g - (part["e_t"].values - part["e_b"].values) * inv_ls
        rel_rate = gd - (part["e_t_dot"].values - part["e_b_dot"].values) * inv_ls
        rows.append((np.max(np.abs(g)), np.max(np.abs(params.nes.k_t * rel ** 3)),
                     np.max(np.abs(params.nes.c_t * rel_rate))))
        cycles.append(int(c))
    arr = np.array(rows).reshape(-1, 3)
    return xr.Dataset({k: ("cycle", arr[:, i]) for i, k in
                       enumerate(("gamma_amplitude", "spring_torque_max", "damper_torque_max"))},
                      coords={"cycle": np.array(cycles, dtype=np.int64)})


def improvement(v_2dof, v_3dof):
    """Improvement in percent, positive = better: ``100 (|V_2dof| - |V_3dof|)/|V_2dof|``.

    A criterion that is zero for both (a lubricated skirt with no impact in either run,
    docs/model.md s.5) is no change, 0 %; a zero baseline with a non-zero design is
    infinitely worse (-inf).
    """
    v2 = np.abs(np.asarray(v_2dof, float))
    v3 = np.abs(np.asarray(v_3dof, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where((v2 == 0.0) & (v3 == 0.0), 0.0, 100.0 * (v2 - v3) / v2)
    return out if out.ndim else float(out)


def cycle_statistics(values, confidence: float = 0.95) -> dict[str, float]:
    """Mean, sample standard deviation and a Student-t confidence interval of the mean.

    Cycles of this impact oscillator scatter without settling, so a metric is reported as
    the mean over cycles with its interval, not as one cycle's value. NaNs are ignored.

    Parameters
    ----------
    values : array_like
        One metric over cycles (any unit; the results share it).
    confidence : float, default 0.95
        Two-sided confidence level of the interval.

    Returns
    -------
    dict
        ``mean``, ``std`` (ddof 1), ``n`` (finite values used), ``ci_low``, ``ci_high``; NaN
        where ``n`` is too small.
    """
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    n = v.size
    if n == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0, "ci_low": math.nan, "ci_high": math.nan}
    mean = float(v.mean())
    if n == 1:
        return {"mean": mean, "std": math.nan, "n": 1, "ci_low": math.nan, "ci_high": math.nan}
    std = float(v.std(ddof=1))
    half = float(_stats.t.ppf(0.5 + confidence / 2.0, n - 1) * std / math.sqrt(n))
    return {"mean": mean, "std": std, "n": int(n), "ci_low": mean - half, "ci_high": mean + half}
