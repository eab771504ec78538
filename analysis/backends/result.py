"""What a simulation returns: a frozen :class:`SimulationResult` (docs/model.md s.11).

``history`` is an xarray Dataset over the coordinate ``crank_angle_deg`` (absolute crank
angle, monotonic across the stored cycles; ``cycle_angle_deg`` and ``cycle`` say where in
which cycle a sample sits). ``cycle_metrics`` is a Dataset over ``cycle`` (1-based) with
one value per metric and cycle (NaN where a cycle was not evaluated).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from pistones.models.params import Params

from pistones.analysis.io import json_safe

#: docs/model.md s.11 metric keys of ``summary.json`` (last cycle), plus the loading-only work;
#: ``gamma_amplitude`` (NES runs) appears where the backend records it
METRIC_KEYS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom",
               "et_ts", "et_ats", "et_ts_loading", "et_ats_loading", "max_penetration", "power_loss_mean",
               "gamma_amplitude")

METRIC_UNITS = {"et_acc_max": "m/s^2", "et_acc_min": "m/s^2", "eb_acc_max": "m/s^2", "eb_acc_min": "m/s^2",
                "noi_top": "1", "noi_bottom": "1", "et_ts": "J", "et_ats": "J", "et_ts_loading": "J",
                "et_ats_loading": "J", "max_penetration": "m", "power_loss_mean": "W", "gamma_amplitude": "rad"}

VARIABLE_UNITS = {"time": "s", "e_t": "m", "e_b": "m", "gamma": "rad", "e_t_dot": "m/s", "e_b_dot": "m/s",
                  "gamma_dot": "rad/s", "e_t_ddot": "m/s^2", "e_b_ddot": "m/s^2", "gamma_ddot": "rad/s^2",
                  "f_A": "N", "f_B": "N", "f_C": "N", "f_D": "N", "F_G": "N", "F_side": "N",
                  "x_pin_dot": "m/s", "pressure": "Pa"}


@dataclass(frozen=True)
class SimulationResult:
    """One run of a backend.

    Attributes
    ----------
    params : Params
        The complete parameter set (engine speed and cycles included).
    nes : bool
        3-DOF model with the pendulum NES (else the 2-DOF baseline).
    backend : str
        ``"ode"`` or ``"exudyn"``.
    history : xarray.Dataset or None
        Stored cycles on the output grid (see module docstring).
    cycle_metrics : xarray.Dataset
        Per-cycle metrics over dim ``cycle``.
    success : bool
    message : str
    solve_s : float
        Wall time of the integration alone (s).
    stats : dict
        Solver counters (steps, rejected, function evaluations, contact events).
    pressure_source : str
        ``"wiebe"`` or the CSV file the pressure came from.
    """

    params: Params
    nes: bool
    backend: str
    history: xr.Dataset | None
    cycle_metrics: xr.Dataset
    success: bool
    message: str
    solve_s: float
    stats: dict = field(default_factory=dict)
    pressure_source: str = "wiebe"

    @property
    def cycles(self) -> int:
        return self.params.run.cycles

    @property
    def rpm(self) -> float:
        return self.params.engine.rpm

    def cycle_values(self, key: str) -> np.ndarray:
        """One metric over all evaluated cycles (NaN-free, in cycle order)."""
        v = self.cycle_metrics[key].values
        return v[np.isfinite(v)]

    @property
    def metrics(self) -> dict[str, float]:
        """docs/model.md s.11 metrics of the evaluated (last) cycle."""
        last = self.cycle_metrics.isel(cycle=-1)
        return {k: float(last[k]) for k in METRIC_KEYS if k in self.cycle_metrics}

    def metrics_stats(self, n: int | None = None, confidence: float = 0.95) -> dict[str, Any]:
        """Multi-cycle statistics of the metrics (the ``metrics_stats`` block of ``summary.json``).

        Over the last ``n`` evaluated cycles (default ``run.stat_cycles``, docs/model.md s.5;
        all evaluated cycles when fewer were run).

        Returns
        -------
        dict
            ``cycles``: the evaluated cycle numbers used (1-based); per metric key a dict
            ``mean``, ``std``, ``n``, ``ci_low``, ``ci_high`` (Student-t interval of the mean
            at ``confidence``, the metric's unit).
        """
        from pistones.analysis.metrics.objectives import cycle_statistics

        n = self.params.run.stat_cycles if n is None else n
        tail = self.cycle_metrics.isel(cycle=slice(-n, None))
        out: dict[str, Any] = {"cycles": [int(c) for c in tail["cycle"].values]}
        out.update({k: cycle_statistics(tail[k].values, confidence) for k in METRIC_KEYS if k in tail})
        return out

    def metrics_last(self, n: int | None = None) -> dict[str, dict[str, float]]:
        """The per-metric part of :meth:`metrics_stats` (kept for earlier callers)."""
        return {k: v for k, v in self.metrics_stats(n).items() if k != "cycles"}

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` document (docs/model.md s.11)."""
        return {
            "params": self.params.to_dict(),
            "parameter_set": self.params.name,
            "backend": self.backend,
            "model": "3dof-nes" if self.nes else "2dof",
            "rpm": self.rpm,
            "cycles": self.cycles,
            "success": self.success,
            "message": self.message,
            "pressure_source": self.pressure_source,
            "evaluated_cycle": int(self.cycle_metrics["cycle"].values[-1]),
            "metrics": json_safe(self.metrics),
            "metrics_stats": json_safe(self.metrics_stats()),
            "metric_units": {k: METRIC_UNITS[k] for k in self.metrics},
            "timing": {"solve_s": self.solve_s},
            "solver": {"rtol": self.params.solver.rtol, "atol": self.params.solver.atol, **self.stats},
        }
