"""The stability study: Floquet multipliers over an epsilon x c_t x rpm grid, critical damping.

:func:`stability_study` evaluates the grid and returns a :class:`StabilityStudy` holding
two plain tables (dicts of equal-length 1-D arrays, one per column):

- ``stability``: ``epsilon`` (%), ``c_t`` (N m s/rad), ``rpm``, ``max_multiplier`` (-),
  ``stable`` (1 when ``max |mu| <= 1``, else 0);
- ``critical``: ``epsilon`` (%), ``rpm``, ``c_t_critical`` (N m s/rad).

:func:`table_csv` writes either as CSV; :func:`summary` condenses the study into the
``stability.json`` document.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from pistones.models import ParameterError, Params

from pistones.analysis.io import json_safe

from pistones.models.critical_damping import STABLE_TOL, critical_damping, is_stable
from pistones.models.floquet import monodromy

#: column order of stability.csv and critical_damping.csv (a contract)
STABILITY_COLUMNS = ("epsilon", "c_t", "rpm", "max_multiplier", "stable")
CRITICAL_COLUMNS = ("epsilon", "rpm", "c_t_critical")
#: speeds added to the parameter set's engine.rpm by default (rpm)
EXTRA_RPMS = tuple(float(v) for v in range(1500, 6001, 500))


def default_rpms(params: Params) -> tuple[float, ...]:
    """``engine.rpm`` plus 1500, 2000, ..., 6000 rpm, sorted, without duplicates."""
    return tuple(sorted({float(params.engine.rpm), *EXTRA_RPMS}))


def default_grid(params: Params) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """The paper's epsilon and c_t grid (``paper_grid``) and :func:`default_rpms`."""
    from pistones.analysis.study.grid import paper_grid

    g = paper_grid()
    return g.epsilon, g.c_t, default_rpms(params)


@dataclass(frozen=True)
class StabilityStudy:
    """Result of :func:`stability_study`.

    Attributes
    ----------
    epsilon, c_t, rpm : tuple of float
        The grid (%, N m s/rad, rpm), sorted.
    stability : dict of str to ndarray
        :data:`STABILITY_COLUMNS`, ``len(epsilon) * len(c_t) * len(rpm)`` rows ordered by
        rpm, then epsilon, then c_t.
    critical : dict of str to ndarray
        :data:`CRITICAL_COLUMNS`, one row per (rpm, epsilon).
    det_error_max : float
        Largest relative miss of Liouville's determinant over the grid (-).
    error_estimate_max : float
        Largest Richardson estimate of the relative error of ``max |mu|`` (-).
    params : Params
        The parameter set used.
    """

    epsilon: tuple[float, ...]
    c_t: tuple[float, ...]
    rpm: tuple[float, ...]
    stability: dict[str, np.ndarray]
    critical: dict[str, np.ndarray]
    det_error_max: float
    error_estimate_max: float
    params: Params = field(repr=False)

    def max_multiplier_grid(self, rpm: float) -> np.ndarray:
        """``max |mu|`` at one speed as an array of shape ``(len(epsilon), len(c_t))``."""
        return grid_at(self.stability, "max_multiplier", rpm, self.epsilon, self.c_t)

    def critical_at(self, rpm: float) -> np.ndarray:
        """``c_t,crit`` over ``epsilon`` at one speed, shape ``(len(epsilon),)``."""
        return critical_curve(self.critical, rpm)[1]


def _check_grid(name: str, vals: Sequence[float], *, allow_zero: bool) -> tuple[float, ...]:
    out = tuple(sorted({float(v) for v in vals}))
    if not out:
        raise ParameterError(f"{name}: no values")
    for v in out:
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise ParameterError(f"{name} = {v!r}: must be finite and {'>= 0' if allow_zero else '> 0'}")
    return out


def stability_study(epsilon: Sequence[float], c_t: Sequence[float], rpm: Sequence[float], params: Params, *,
                    progress: bool = False) -> StabilityStudy:
    """Floquet multipliers on the grid and the critical damping per (epsilon, rpm).

    Parameters
    ----------
    epsilon : sequence of float
        Mass ratios (%), > 0.
    c_t : sequence of float
        Torsion damping values (N m s/rad), >= 0.
    rpm : sequence of float
        Engine speeds (rpm), > 0.
    params : Params
        Engine geometry, gravity, piston mass and pendulum length.
    progress : bool
        Show a tqdm bar (on stderr).

    Raises
    ------
    ParameterError
        An empty grid or a value out of range.
    """
    eps = _check_grid("epsilon", epsilon, allow_zero=False)
    cts = _check_grid("c_t", c_t, allow_zero=True)
    rpms = _check_grid("rpm", rpm, allow_zero=False)
    n_rows = len(rpms) * len(eps) * len(cts)
    cols: dict[str, list] = {k: [] for k in STABILITY_COLUMNS}
    crit: dict[str, list] = {k: [] for k in CRITICAL_COLUMNS}
    det_err = err = 0.0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_rows + len(rpms) * len(eps), desc="stability", unit="case", leave=False)
    try:
        for n in rpms:
            for e in eps:
                for c in cts:
                    res = monodromy(e, c, n, params)
                    det_err = max(det_err, res.det_error)
                    err = max(err, res.error_estimate)
                    for k, v in zip(STABILITY_COLUMNS, (e, c, n, res.max_multiplier, int(is_stable(res.max_multiplier)))):
                        cols[k].append(v)
                    if bar is not None:
                        bar.update()
                for k, v in zip(CRITICAL_COLUMNS, (e, n, critical_damping(e, n, params))):
                    crit[k].append(v)
                if bar is not None:
                    bar.update()
    finally:
        if bar is not None:
            bar.close()
    stab = {k: np.asarray(v, dtype=int if k == "stable" else float) for k, v in cols.items()}
    return StabilityStudy(epsilon=eps, c_t=cts, rpm=rpms, stability=stab,
                          critical={k: np.asarray(v, dtype=float) for k, v in crit.items()},
                          det_error_max=det_err, error_estimate_max=err, params=params)


# --------------------------------------------------------------------------- table helpers

def grid_at(table: dict[str, np.ndarray], column: str, rpm: float, epsilon: Sequence[float],
            c_t: Sequence[float]) -> np.ndarray:
    """One column of a stability table at one speed, shape ``(len(epsilon), len(c_t))`` (NaN where absent)."""
    out = np.full((len(epsilon), len(c_t)), np.nan)
    ei = {float(v): i for i, v in enumerate(epsilon)}
    ci = {float(v): j for j, v in enumerate(c_t)}
    for e, c, n, v in zip(table["epsilon"], table["c_t"], table["rpm"], table[column]):
        if float(n) == float(rpm) and float(e) in ei and float(c) in ci:
            out[ei[float(e)], ci[float(c)]] = v
    return out


def critical_curve(critical: dict[str, np.ndarray], rpm: float) -> tuple[np.ndarray, np.ndarray]:
    """``(epsilon, c_t_critical)`` at one speed, sorted by epsilon."""
    sel = np.asarray(critical["rpm"], dtype=float) == float(rpm)
    e = np.asarray(critical["epsilon"], dtype=float)[sel]
    c = np.asarray(critical["c_t_critical"], dtype=float)[sel]
    o = np.argsort(e)
    return e[o], c[o]


def critical_slope(epsilon: np.ndarray, c_crit: np.ndarray) -> tuple[float, float]:
    """Least-squares slope of ``c_t,crit = s epsilon`` through the origin and the largest relative residual.

    Returns ``(s, max |c - s e| / c)`` in (N m s/rad per %, -); NaN when no finite positive value.
    """
    e = np.asarray(epsilon, dtype=float)
    c = np.asarray(c_crit, dtype=float)
    ok = np.isfinite(c) & (c > 0)
    if not ok.any():
        return math.nan, math.nan
    s = float(np.sum(e[ok] * c[ok]) / np.sum(e[ok] ** 2))
    return s, float(np.max(np.abs(c[ok] - s * e[ok]) / c[ok]))


def table_csv(table: dict[str, np.ndarray], columns: Sequence[str]) -> str:
    """CSV text of a table (header line, then rows; floats with 12 significant digits)."""
    lines = [",".join(columns)]
    n = len(table[columns[0]])
    for i in range(n):
        vals = []
        for k in columns:
            v = table[k][i]
            if isinstance(v, (int, np.integer)):
                vals.append(str(int(v)))
            elif not math.isfinite(float(v)):
                vals.append("nan")
            else:
                vals.append(f"{float(v):.12g}")
        lines.append(",".join(vals))
    return "\n".join(lines) + "\n"


def read_table_csv(path) -> dict[str, np.ndarray]:
    """Read a table written by :func:`table_csv` (``stable`` as int, the rest float)."""
    from pathlib import Path

    text = Path(path).read_text(encoding="utf-8").strip().splitlines()
    header = text[0].split(",")
    rows = [line.split(",") for line in text[1:]]
    out = {}
    for j, k in enumerate(header):
        col = [r[j] for r in rows]
        out[k] = np.asarray([int(v) for v in col], dtype=int) if k == "stable" else np.asarray(col, dtype=float)
    return out


# --------------------------------------------------------------------------- summary

def design_point(epsilon: float, c_t: float, rpm: float, params: Params) -> dict[str, Any]:
    """``max |mu|``, stability and ``c_t / c_t,crit`` of one design at one speed."""
    res = monodromy(epsilon, c_t, rpm, params)
    cc = critical_damping(epsilon, rpm, params)
    return {"epsilon": float(epsilon), "c_t": float(c_t), "rpm": float(rpm), "max_multiplier": res.max_multiplier,
            "stable": is_stable(res.max_multiplier), "c_t_critical": cc,
            "damping_ratio_to_critical": (c_t / cc) if math.isfinite(cc) and cc > 0 else None}


def summary(study: StabilityStudy, *, optima: Sequence[dict] = ()) -> dict[str, Any]:
    """The ``stability.json`` document.

    Parameters
    ----------
    study : StabilityStudy
    optima : sequence of dict, optional
        Designs to evaluate at their speed, each ``{"label", "epsilon", "c_t", "rpm", ...}``
        (extra keys are kept); each gains ``max_multiplier``, ``stable``, ``c_t_critical``
        and ``damping_ratio_to_critical``.
    """
    p = study.params
    rpm0 = float(p.engine.rpm)
    # c_t_critical is None (JSON) where no damping up to the scan limit stabilises the pendulum
    design = design_point(p.nes.mass_ratio, p.nes.c_t, rpm0, p)
    slopes = {}
    for n in study.rpm:
        e, c = critical_curve(study.critical, n)
        s, dev = critical_slope(e, c)
        slopes[f"{n:g}"] = {"slope": s, "max_relative_residual": dev}
    at = {"rpm": rpm0}
    if rpm0 in study.rpm:
        e, c = critical_curve(study.critical, rpm0)
    else:
        e = np.asarray(study.epsilon)
        c = np.asarray([critical_damping(x, rpm0, p) for x in e])
    s, dev = critical_slope(e, c)
    at.update(epsilon=[float(x) for x in e], c_t_critical=[float(x) for x in c], slope=s,
              max_relative_residual=dev)
    evaluated = []
    for o in optima:
        rec = dict(o)
        rec.update(design_point(o["epsilon"], o["c_t"], o["rpm"], p))
        evaluated.append(rec)
    stable = study.stability["stable"]
    return json_safe({
        "schema": "pistones.stability/1",
        "params": p.name,
        "model": "linearised pendulum, piston held: m_t L_t^2 gamma'' + c_t gamma' + m_t L_t (g + x_pin'') gamma = 0",
        "period": "one crank revolution, 2 pi / omega",
        "stable_tol": STABLE_TOL,
        "grid": {"epsilon": list(study.epsilon), "c_t": list(study.c_t), "rpm": list(study.rpm)},
        "n_cases": int(len(stable)), "n_unstable": int(len(stable) - int(np.sum(stable))),
        "design": design,
        "critical_damping": at,
        "critical_slope_per_rpm": slopes,
        "optima": evaluated,
        "checks": {"det_error_max": study.det_error_max, "error_estimate_max": study.error_estimate_max},
    })
