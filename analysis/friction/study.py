"""Friction power loss of whole runs: the 2-DOF baseline against NES designs (paper Figs 17-19).

Each run is simulated with the direct ODE, its contact forces turned into friction and
power loss (:mod:`pistones.models.friction`, docs/model.md s.6); the increase of the
cycle-mean loss over the baseline carries the design study's delta-method interval.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pistones.analysis.io import json_safe
from pistones.analysis.study.designs import Design


@dataclass(frozen=True)
class RunLoss:
    """Friction outcome of one simulation.

    Attributes
    ----------
    design : Design or None
        None for the 2-DOF baseline.
    cycle_power : ndarray
        Cycle-mean power loss of each evaluated cycle (W), in cycle order.
    last : FrictionResult or None
        Friction over the stored (last three) cycles, for plots.
    last_cycle : FrictionResult or None
        Friction over the last cycle alone (its regime fractions and parts are reported).
    success : bool
    message : str
    """

    design: "Design | None"
    cycle_power: np.ndarray
    last: object
    last_cycle: object
    success: bool
    message: str

    @property
    def label(self) -> str:
        """``"2dof"`` for the baseline, else the design's :attr:`Design.label`."""
        return "2dof" if self.design is None else self.design.label

    def stats(self) -> dict:
        """Mean, spread and 95 % interval of the cycle-mean power loss (W) over the evaluated cycles."""
        from pistones.analysis.metrics.objectives import cycle_statistics

        return cycle_statistics(self.cycle_power)

    def summary(self) -> dict:
        """JSON-ready summary of the run: power loss of the last cycle and its multi-cycle statistics (W)."""
        s = {"label": self.label, "success": self.success, "message": self.message,
             "power_loss_mean": float(self.cycle_power[-1]) if self.cycle_power.size else None,
             "power_loss_stats": json_safe(self.stats())}
        if self.design is not None:
            s.update(mass_ratio=self.design.mass_ratio, k_t=self.design.k_t, c_t=self.design.c_t,
                     source=self.design.source)
        if self.last_cycle is not None:
            s["last_cycle"] = json_safe(self.last_cycle.summary())
        return s


def run_loss(params, design: Design | None, pressure=None) -> RunLoss:
    """Simulate one run (baseline if ``design`` is None) and evaluate its friction.

    ``pressure`` is an optional measured :class:`~pistones.models.pressure.PressureTable`."""
    from pistones.models.friction import friction_from_history
    from pistones.analysis.backends.ode.run import simulate

    p = params if design is None else design.apply(params)
    res = simulate(p, nes=design is not None, store="last", evaluate="stats", pressure=pressure)
    power = res.cycle_values("power_loss_mean") if "power_loss_mean" in res.cycle_metrics else np.array([])
    last = last_cycle = None
    if res.history is not None:
        last = friction_from_history(res.history, p)
        final = res.history.where(res.history["cycle"] == res.history["cycle"].max(), drop=True)
        last_cycle = friction_from_history(final, p)
    return RunLoss(design, np.asarray(power, float), last, last_cycle, res.success, res.message)


def increase(base: RunLoss, nes: RunLoss) -> dict:
    """% increase of the cycle-mean loss over the baseline.

    ``increase_pct`` compares the means over the evaluated (last) cycles, with the
    delta-method standard error and 95 % interval of
    :func:`pistones.analysis.metrics.improvements.group_improvement` (the design study's estimator,
    sign flipped: positive = more loss with the NES); ``increase_pct_last`` compares the
    last cycles alone (the paper's basis).
    """
    from pistones.analysis.metrics.improvements import group_improvement

    out = {"increase_pct": None, "increase_pct_se": None, "increase_pct_low": None,
           "increase_pct_high": None, "increase_pct_last": None}
    b, n = base.cycle_power, nes.cycle_power
    if b.size and n.size and b.mean() > 0:
        s = group_improvement(b, n)
        out.update(increase_pct=-float(s.mean), increase_pct_se=float(s.se),
                   increase_pct_low=-float(s.high), increase_pct_high=-float(s.low))
        if b[-1] > 0:
            out["increase_pct_last"] = 100.0 * (n[-1] / b[-1] - 1.0)
    return out


def history_dataset(runs: list[RunLoss]):
    """Instantaneous friction of the stored cycles, dims (run, side, crank_angle_deg)."""
    import xarray as xr

    from pistones.models.friction import SIDES

    runs = [r for r in runs if r.last is not None]
    if not runs:
        return None
    theta = runs[0].last.crank_angle_deg
    same = [r for r in runs if r.last.crank_angle_deg.shape == theta.shape]
    stack = lambda name: np.stack([getattr(r.last, name) for r in same])  # noqa: E731
    return xr.Dataset(
        {"power": (("run", "crank_angle_deg"), stack("power"), {"units": "W", "long_name": "instantaneous power loss P_L"}),
         "power_viscous": (("run", "crank_angle_deg"), stack("power_viscous"), {"units": "W"}),
         "power_boundary": (("run", "crank_angle_deg"), stack("power_boundary"), {"units": "W"}),
         "lam": (("run", "side", "crank_angle_deg"), stack("lam"), {"units": "1", "long_name": "film ratio h/sigma"}),
         "h": (("run", "side", "crank_angle_deg"), stack("h"), {"units": "m"}),
         "regime": (("run", "side", "crank_angle_deg"), stack("regime"),
                    {"units": "1", "flag_values": "0 1", "flag_meanings": "hydrodynamic mixed"}),
         "f_friction": (("run", "side", "crank_angle_deg"), stack("f_friction"), {"units": "N"}),
         "load": (("run", "side", "crank_angle_deg"), stack("load"), {"units": "N"})},
        coords={"run": [r.label for r in same], "side": list(SIDES),
                "crank_angle_deg": ("crank_angle_deg", theta, {"units": "deg"})})
