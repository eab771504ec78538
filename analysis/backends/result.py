"""What a simulation returns: a frozen :class:`SimulationResult` (docs/model.md s.11), and the
one path by which every runner packages it (:func:`package_result`).

``history`` is an xarray Dataset over the coordinate ``crank_angle_deg`` (absolute crank
angle, monotonic across the stored cycles; ``cycle_angle_deg`` and ``cycle`` say where in
which cycle a sample sits). ``cycle_metrics`` is a Dataset over ``cycle`` (1-based) with
one value per metric and cycle (NaN where a cycle was not evaluated).

Packaging, shared by the dry and the wet direct ODE (:mod:`.ode.record`) and Exudyn
(:mod:`.exudyn.run`): :func:`cycle_masks` picks the stored and evaluated cycles,
:func:`history_dataset` makes the history from the output grid, :func:`loop_cycle_metrics`
(a compiled loop's per-cycle table) or :func:`history_cycle_metrics` (from the history) the
cycle metrics, and :func:`package_result` adds the friction power loss
(:func:`add_power_loss`), the liner's response and hardware cost
(:func:`pistones.analysis.backends.derived.add_derived`), blanks the cycles a failed run did not
finish, keeps the stored cycles of the history, labels it and returns the result.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from pistones.models.params import Params

from pistones.analysis.io import json_safe
from pistones.analysis.provenance import history_attributes

#: docs/model.md s.11 metric keys of ``summary.json`` (last cycle), plus the loading-only work
#: the pendulum's swing amplitude max |gamma| and its torque budget (NES runs): whether the cubic
#: spring acts at all, or the damper carries the coupling (docs/stability.md)
PENDULUM_METRICS = ("gamma_amplitude", "spring_torque_max", "damper_torque_max")
#: the lubricated skirt's minimum film per cycle, overall and per side (contact.model = "reynolds")
FILM_METRICS = ("min_film_thickness", "min_film_ts", "min_film_ats")
#: the noise at the liner and the NES's hardware cost (analysis/backends/derived.py, docs/nvh.md)
NVH_METRICS = ("a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a", "slap_energy")
HARDWARE_METRICS = ("rod_force_peak", "rod_force_peak_change", "pivot_force_peak", "pivot_force_mean",
                    "swing_envelope")
#: the mass-conserving film's smallest fill fraction per cycle and its oil balance, |change of the film's oil -
#: inflow through its edges| / the film's oil at the cycle's start (lube.cavitation = "mass-conserving" only)
FILL_METRICS = ("min_fill_fraction", "oil_balance_rel_residual", "asperity_share")
#: how far below zero a fill fraction may fall before :meth:`SimulationResult.fill_check` warns (the direct ODE's
#: content film stays above -1e-6, its overshoot within the contents' atol; docs/lubrication.md s.11.3.4)
FILL_FLOOR = 1e-3
#: the liner-film supply (lube.supply = "liner-film", docs/lubrication.md s.11.2.2): the whole oil balance
#: |change of film + liner oil - side leakage| / their oil at the cycle's start, the liner's oil at the cycle's
#: end, its thinnest and mean film, and the oil that left the sides' circumferential edges over the cycle
SUPPLY_METRICS = ("mass_balance_rel_residual", "liner_oil_volume", "liner_film_min", "liner_film_mean",
                  "oil_side_leakage")
METRIC_KEYS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom",
               "et_ts", "et_ats", "et_ts_loading", "et_ats_loading", "max_penetration", "power_loss_mean",
               *PENDULUM_METRICS, *FILM_METRICS, *FILL_METRICS, *SUPPLY_METRICS, *NVH_METRICS, *HARDWARE_METRICS)

METRIC_UNITS = {"et_acc_max": "m/s^2", "et_acc_min": "m/s^2", "eb_acc_max": "m/s^2", "eb_acc_min": "m/s^2",
                "noi_top": "1", "noi_bottom": "1", "et_ts": "J", "et_ats": "J", "et_ts_loading": "J",
                "et_ats_loading": "J", "max_penetration": "m", "power_loss_mean": "W",
                "gamma_amplitude": "rad", "spring_torque_max": "N m", "damper_torque_max": "N m",
                "min_film_thickness": "m", "min_film_ts": "m", "min_film_ats": "m", "min_fill_fraction": "1",
                "oil_balance_rel_residual": "1", "asperity_share": "1", "mass_balance_rel_residual": "1",
                "liner_oil_volume": "m^3", "liner_film_min": "m", "liner_film_mean": "m", "oil_side_leakage": "m^3",
                "a_liner_rms": "m/s^2", "a_liner_peak": "m/s^2", "a_liner_level": "dB re 1e-6 m/s^2",
                "a_liner_level_a": "dB(A) re 1e-6 m/s^2", "slap_energy": "J", "rod_force_peak": "N",
                "rod_force_peak_change": "N", "pivot_force_peak": "N", "pivot_force_mean": "N",
                "swing_envelope": "m"}

VARIABLE_UNITS = {"time": "s", "e_t": "m", "e_b": "m", "gamma": "rad", "e_t_dot": "m/s", "e_b_dot": "m/s",
                  "gamma_dot": "rad/s", "e_t_ddot": "m/s^2", "e_b_ddot": "m/s^2", "gamma_ddot": "rad/s^2",
                  "f_A": "N", "f_B": "N", "f_C": "N", "f_D": "N", "F_G": "N", "F_side": "N",
                  "x_pin_dot": "m/s", "pressure": "Pa",
                  # the lubricated skirt (contact.model = "reynolds")
                  "h_min_TS": "m", "h_min_ATS": "m", "W_TS": "N", "W_ATS": "N", "F_fric": "N",
                  # the loads on the liner and its response (docs/nvh.md)
                  "F_liner_top": "N", "F_liner_bottom": "N", "F_liner": "N", "a_liner": "m/s^2"}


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
    model_record : dict
        What was simulated: for an Exudyn model script its ``script`` path, ``sha256`` and
        the ``built`` parameters read back from the assembled system (one entry per pendulum),
        its ``dof``, ``pendulums`` and ``label``; empty for the direct ODE.
    nvh : dict
        The liner's band levels and spectrum over the statistics cycles (the ``nvh`` block of
        ``summary.json``, analysis/backends/derived.py); empty without a history.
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
    model_record: dict = field(default_factory=dict)
    nvh: dict = field(default_factory=dict)
    #: the mass-conserving wet run's end (direct ODE): ``y_end`` (its state vector), ``liner`` (both sides'
    #: liner film, m, liner-film supply), ``liner_x`` (the liner cells' centres, m); empty otherwise
    film_state: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The model's name: ``"2-DOF"``, ``"3-DOF NES"``, or what an edited script built (``"4-DOF NES (2 pendulums)"``)."""
        return self.model_record.get("label") or ("3-DOF NES" if self.nes else "2-DOF")

    def __repr__(self) -> str:
        return (f"SimulationResult({self.label}, backend={self.backend!r}, "
                f"{self.rpm:g} rpm, {self.cycles} cycles, success={self.success}, solve_s={self.solve_s:.3g})")

    @property
    def cycles(self) -> int:
        """Number of engine cycles simulated (``params.run.cycles``)."""
        return self.params.run.cycles

    @property
    def rpm(self) -> float:
        """Engine speed of the run (rpm)."""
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

    def penetration_check(self) -> dict[str, Any]:
        """The largest corner penetration of the evaluated cycles against the radial clearance.

        The Hertz corners are point contacts: a penetration deeper than the clearance means
        the estimated contact (``contact.e_mod``, ``contact.radius``) is too soft for the loads,
        and conclusions should be checked against those estimates (``pistones sensitivity``).
        """
        c = self.params.contact
        if c.model == "reynolds":
            # the barrel-shaped skirt may pass the clearance at its ends: the film is the check
            h = self.cycle_values("min_film_thickness")
            sigma = self.params.friction.sigma
            worst = float(h.min()) if h.size else float("nan")
            doc = {"min_film_thickness": worst, "sigma": sigma, "lambda_min": worst / sigma,
                   "asperity_contact": bool(worst < 4.0 * sigma)}
            warn = []
            if worst < 0.0:
                warn.append(f"the skirt overlaps the liner nominally by {-worst * 1e6:.2f} um: only the "
                            f"asperity penalty carries the load there")
            fill = self.fill_check()
            if fill:
                doc.update({k: v for k, v in fill.items() if k != "warning"})
                if "warning" in fill:
                    warn.append(fill["warning"])
            if warn:
                doc["warning"] = "; ".join(warn)
            return doc
        pen = self.cycle_values("max_penetration") if "max_penetration" in self.cycle_metrics else np.array([])
        worst = float(pen.max()) if pen.size else float("nan")
        ratio = worst / c.clearance if pen.size else float("nan")
        doc = {"max_penetration": worst, "clearance": c.clearance, "ratio_to_clearance": ratio,
               "exceeds_clearance": bool(ratio > 1.0)}
        if ratio > 1.0:
            doc["warning"] = (f"the skirt corners sink {worst * 1e6:.1f} um into the liner, {ratio:.1f} x the "
                              f"{c.clearance * 1e6:g} um clearance: the estimated contact (contact.e_mod = {c.e_mod:g} Pa, "
                              f"contact.radius = {c.radius:g} m) is soft for these loads")
        return doc

    def fill_check(self) -> dict[str, Any]:
        """The mass-conserving film's smallest fill fraction over the evaluated cycles (empty without one).

        A fill fraction is the share of a node's gap that holds oil, so it lies in [0, 1]. A run whose fill falls
        below ``-FILL_FLOOR`` has let a node's oil go negative: its time step is too coarse for the starved film
        (Exudyn's fixed generalized-alpha step; docs/exudyn.md, "The fill as Exudyn coordinates"), and its
        acceleration peaks are then far off too. ``warning`` says so, with the finer step to use.
        """
        if "min_fill_fraction" not in self.cycle_metrics:
            return {}
        v = self.cycle_values("min_fill_fraction")
        ok = np.isfinite(v)
        if not ok.any():
            return {}
        i = int(np.argmin(np.where(ok, v, np.inf)))
        worst = float(v[i])
        doc = {"min_fill_fraction": worst}
        if worst < -FILL_FLOOR:
            cycle = int(self.cycle_metrics["cycle"].values[i])
            if self.backend == "exudyn":
                from pistones.analysis.backends.exudyn.run import STEP_DEG_AT_1E8, step_deg

                h = step_deg(self.params)
                rtol = 1e-8 * (0.5 * h / STEP_DEG_AT_1E8) ** 2           # step_deg's rule, solved for half the step
                how = (f"the {h:g}-deg step is too coarse for the starved film; halve it (--set solver.rtol={rtol:.3g}) "
                       f"until the fill stays >= 0")
            else:
                how = "the step is too coarse for the starved film; tighten solver.rtol until the fill stays >= 0"
            doc["warning"] = (f"the fill fraction falls to {worst:.3g} in cycle {cycle} (below 0 is no physical fill): "
                              f"{how}, and read the acceleration peaks with care")
        return doc

    def film_summary(self) -> dict[str, Any]:
        """The lubricated skirt's block of ``summary.json`` (``contact.model = "reynolds"``).

        Over the same cycles as ``metrics_stats`` (the last ``run.stat_cycles`` evaluated ones),
        so that its ``power_loss_mean`` is ``metrics_stats.power_loss_mean.mean`` and the start-up
        transient is left out: ``min_film_thickness`` (m), the smallest film of those cycles;
        ``power_loss_mean`` (W), the coupled film's friction power averaged over them
        (docs/lubrication.md s.7). ``min_film_thickness_per_cycle`` lists every evaluated
        cycle, transient included; ``plausibility`` checks the worst of all of them.
        """
        cm = self.cycle_metrics
        tail = cm.isel(cycle=slice(-self.params.run.stat_cycles, None))
        h = tail["min_film_thickness"].values
        pw = tail["power_loss_mean"].values
        ok = np.isfinite(h)
        # the mass-conserving film (and its liner-film supply): every evaluated cycle's fill, asperity share
        # and oil balances, and the liner film along the stroke at the run's end (docs/lubrication.md s.11.2.2)
        more = {f"{k}_per_cycle": {int(c): float(v) for c, v in zip(cm["cycle"].values, cm[k].values)}
                for k in (*FILL_METRICS, *SUPPLY_METRICS) if k in cm}
        if "liner" in self.film_state:
            more["liner_film_end"] = {"x": self.film_state["liner_x"].tolist(),
                                      "TS": self.film_state["liner"][0].tolist(),
                                      "ATS": self.film_state["liner"][1].tolist(),
                                      "units": "m (x: liner position above the crank axis; TS, ATS: oil film)"}
        return {**more, "min_film_thickness": float(h[ok].min()) if ok.any() else float("nan"),
                "power_loss_mean": float(np.nanmean(pw)) if np.isfinite(pw).any() else float("nan"),
                "cycles": [int(c) for c in tail["cycle"].values],
                "min_film_thickness_per_cycle": {int(c): float(v) for c, v in
                                                 zip(cm["cycle"].values, cm["min_film_thickness"].values)},
                "impacts": "onsets of asperity contact (minimum film < 4 sigma), docs/lubrication.md s.7",
                "corner_forces": "f_A..f_D are the film loads' statically equivalent corner loads"}

    def nvh_summary(self) -> dict[str, Any]:
        """The ``nvh`` block of ``summary.json``: the liner's band levels and spectrum over the
        statistics cycles, with the multi-cycle statistics of the noise and hardware metrics
        (docs/nvh.md)."""
        stats = self.metrics_stats()
        return {**self.nvh, "metrics_stats": {k: stats[k] for k in (*NVH_METRICS, *HARDWARE_METRICS) if k in stats},
                "bore_radius": 0.5 * self.params.engine.bore}

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` document (docs/model.md s.11)."""
        return {
            "params": self.params.to_dict(),
            "parameter_set": self.params.name,
            "backend": self.backend,
            "model": self.model_record.get("kind") or ("3dof-nes" if self.nes else "2dof"),
            "rpm": self.rpm,
            "cycles": self.cycles,
            "success": self.success,
            "message": self.message,
            "pressure_source": self.pressure_source,
            **({"model_script": json_safe(self.model_record)} if self.model_record else {}),
            "evaluated_cycle": int(self.cycle_metrics["cycle"].values[-1]),
            "metrics": json_safe(self.metrics),
            "metrics_stats": json_safe(self.metrics_stats()),
            "metric_units": {k: METRIC_UNITS[k] for k in self.metrics},
            "plausibility": json_safe(self.penetration_check()),
            **({"film": json_safe(self.film_summary())} if "min_film_thickness" in self.cycle_metrics else {}),
            **({"nvh": json_safe(self.nvh_summary())} if self.nvh else {}),
            "timing": {"solve_s": self.solve_s},
            "solver": {"rtol": self.params.solver.rtol, "atol": self.params.solver.atol,
                       # the dynamic elastic skirt's contents tolerance (the direct ODE's content film runs only)
                       **({"content_atol": self.params.solver.content_atol}
                          if self.backend == "ode" and self.params.contact.model == "reynolds"
                          and self.params.lube.skirt == "elastic"
                          and self.params.lube.elasticity == "dynamic" else {}), **self.stats},
        }


def with_gap_markers(history: xr.Dataset) -> xr.Dataset:
    """The history with one all-NaN sample in each gap between non-consecutive stored cycles.

    The default history keeps the first and the last three cycles; plotted over
    ``crank_angle_deg`` a line would join cycle 1 to cycle 58. The marker sits half an output
    step after the end of the earlier block, with ``cycle = 0`` (no cycle), so any plotting
    tool breaks the line there. Time histories written to files get these markers.
    """
    if "cycle" not in history.coords or history.sizes.get("crank_angle_deg", 0) < 2:
        return history
    cyc = history["cycle"].values
    theta = history["crank_angle_deg"].values
    breaks = np.flatnonzero(np.diff(cyc) > 1)
    if breaks.size == 0:
        return history
    step = float(np.median(np.diff(theta)))
    pieces, start = [], 0
    for b in breaks:
        pieces.append(history.isel(crank_angle_deg=slice(start, b + 1)))
        gap = history.isel(crank_angle_deg=[b]).copy(deep=True)
        for name in gap.data_vars:
            if np.issubdtype(gap[name].dtype, np.floating):
                gap[name][:] = np.nan
        gap = gap.assign_coords(crank_angle_deg=[theta[b] + 0.5 * step], cycle=("crank_angle_deg", [0]))
        if "cycle_angle_deg" in gap.coords:
            gap = gap.assign_coords(cycle_angle_deg=("crank_angle_deg", [np.nan]))
        pieces.append(gap)
        start = b + 1
    pieces.append(history.isel(crank_angle_deg=slice(start, None)))
    out = xr.concat(pieces, dim="crank_angle_deg", data_vars="all", coords="different", compat="equals",
                    combine_attrs="override")
    out.attrs = dict(history.attrs, gap_markers="one NaN sample (cycle 0) between non-consecutive stored cycles")
    return out


# --------------------------------------------------------------------------- packaging a run

def cycle_masks(n: int, store: str, evaluate: str, stat_cycles: int):
    """Boolean masks (store, evaluate) over ``n`` cycles for the ``store``/``evaluate`` options."""
    store_mask = np.zeros(n, dtype=np.bool_)
    if store == "all":
        store_mask[:] = True
    elif store == "default":
        store_mask[0] = True
        store_mask[-3:] = True
    elif store == "last":
        store_mask[-3:] = True
    elif store not in ("none", "warm"):
        raise ValueError(f"store={store!r}: use 'default', 'all', 'last', 'none' or 'warm'")
    eval_mask = np.zeros(n, dtype=np.bool_)
    if evaluate == "all":
        eval_mask[:] = True
    elif evaluate == "stats":
        eval_mask[-stat_cycles:] = True
    else:
        raise ValueError(f"evaluate={evaluate!r}: use 'all' or 'stats'")
    if store == "warm":
        # the evaluated cycles and the cycle before the first of them (the liner's warm-up, docs/nvh.md s.1)
        store_mask[:] = eval_mask
        store_mask[:-1] |= eval_mask[1:]
    return store_mask, eval_mask


def history_dataset(values: dict, theta: np.ndarray, cycle: np.ndarray, *, long_names: dict | None = None,
                    angle_long_name: str | None = None) -> xr.Dataset:
    """The history Dataset over ``crank_angle_deg`` from the output variables on the grid.

    ``values`` maps each variable (a key of :data:`VARIABLE_UNITS`) to its samples, ``theta``
    is the absolute crank angle (deg) and ``cycle`` the 1-based cycle of every sample;
    ``long_names`` labels variables, ``angle_long_name`` the crank angle.
    """
    data = {k: ("crank_angle_deg", v, {"units": VARIABLE_UNITS[k]}) for k, v in values.items()}
    for k, name in (long_names or {}).items():
        data[k][2]["long_name"] = name
    angle = {"units": "deg"} if angle_long_name is None else {"units": "deg", "long_name": angle_long_name}
    return xr.Dataset(data, coords={"crank_angle_deg": ("crank_angle_deg", theta, angle),
                                    "cycle": ("crank_angle_deg", cycle),
                                    "cycle_angle_deg": ("crank_angle_deg", theta - 720.0 * (cycle - 1), {"units": "deg"})})


def loop_cycle_metrics(cyc: np.ndarray, fields, eval_mask, nes: bool, extra=()) -> xr.Dataset:
    """The cycle metrics of the evaluated cycles from a compiled loop's per-cycle table.

    ``cyc`` has one row per cycle and one column per name of ``fields`` (the loop's
    ``CYCLE_FIELDS``); ``extra`` names the columns passed through as they are (the wet run's
    film metrics); the pendulum's metrics are added on NES runs.
    """
    f = {name: cyc[:, i] for i, name in enumerate(fields)}
    keys = {
        "et_acc_max": f["et_acc_max"], "et_acc_min": f["et_acc_min"],
        "eb_acc_max": f["eb_acc_max"], "eb_acc_min": f["eb_acc_min"],
        "noi_top": f["onsets_A"] + f["onsets_B"], "noi_bottom": f["onsets_C"] + f["onsets_D"],
        "et_ts": f["et_ts"], "et_ats": f["et_ats"],
        "et_ts_loading": f["et_ts_loading"], "et_ats_loading": f["et_ats_loading"],
        "max_penetration": f["max_penetration"],
        **{k: f[k] for k in extra},
    }
    if nes:
        keys.update({k: f[k] for k in PENDULUM_METRICS})
    idx = np.flatnonzero(eval_mask)
    return xr.Dataset({k: ("cycle", v[idx]) for k, v in keys.items()},
                      coords={"cycle": ("cycle", idx + 1)})


def history_cycle_metrics(history: xr.Dataset | None, eval_mask, params: Params, nes: bool) -> xr.Dataset:
    """The cycle metrics of the evaluated cycles computed from the history (a backend without a
    per-cycle table): :mod:`pistones.analysis.metrics.objectives` over each evaluated cycle the
    history holds, NaN-free rows only for those."""
    from pistones.analysis.metrics.objectives import cycle_metrics_from_history, pendulum_metrics_from_history

    keep = np.flatnonzero(eval_mask) + 1
    if history is None:
        return xr.Dataset(coords={"cycle": keep})
    keep = keep[np.isin(keep, np.unique(history["cycle"].values))]
    evaluated = history.isel(crank_angle_deg=np.isin(history["cycle"].values, keep))
    cyc = cycle_metrics_from_history(evaluated, params.contact.clearance)
    if nes and "gamma" in evaluated:
        cyc = cyc.merge(pendulum_metrics_from_history(evaluated, params))
    return cyc.reindex(cycle=keep)


def add_power_loss(cycle_metrics: xr.Dataset, history, eval_mask, params) -> xr.Dataset:
    """Cycle-mean friction power loss of each evaluated cycle (docs/model.md s.6)."""
    from pistones.models.friction import friction_losses

    values = np.full(cycle_metrics.sizes["cycle"], np.nan)
    if history is not None:
        cyc = history["cycle"].values
        cols = [history[k].values for k in ("f_A", "f_B", "f_C", "f_D", "x_pin_dot")]
        for i, c in enumerate(cycle_metrics["cycle"].values):
            # each stored cycle is one contiguous block of the history
            idx = np.flatnonzero(cyc == c)
            if idx.size and np.isfinite(cols[0][idx[0]:idx[-1] + 1]).all():   # NaN: not completed
                sl = slice(idx[0], idx[-1] + 1)
                values[i] = friction_losses(*(col[sl] for col in cols), params).mean_power
    return cycle_metrics.assign(power_loss_mean=("cycle", values))


def blank_unfinished(cycle_metrics: xr.Dataset, history: xr.Dataset | None, grid_per_cycle: int) -> xr.Dataset:
    """A failed run: NaN for every metric of a cycle with fewer than ``grid_per_cycle`` samples in
    the history (its counts would be partial), never a number."""
    if history is None or not cycle_metrics.sizes.get("cycle", 0):
        return cycle_metrics
    counts = dict(zip(*np.unique(history["cycle"].values, return_counts=True)))
    full = np.array([counts.get(int(c), 0) >= grid_per_cycle for c in cycle_metrics["cycle"].values])
    return cycle_metrics.where(xr.DataArray(full, dims="cycle", coords={"cycle": cycle_metrics["cycle"].values}))


def package_result(params: Params, *, nes: bool, backend: str, history: xr.Dataset | None,
                   cycle_metrics: xr.Dataset, store_mask, eval_mask, grid_per_cycle: int, success: bool,
                   message: str, solve_s: float, stats: dict, pressure_source: str, record: dict,
                   model_record: dict | None = None, power_loss: bool = True) -> SimulationResult:
    """The :class:`SimulationResult` of a run, the one packaging step of every runner.

    Parameters
    ----------
    history : xarray.Dataset or None
        Every kept cycle (stored or evaluated) on the output grid (:func:`history_dataset`).
    cycle_metrics : xarray.Dataset
        The evaluated cycles' metrics (:func:`loop_cycle_metrics` or :func:`history_cycle_metrics`).
    store_mask, eval_mask : numpy.ndarray of bool
        :func:`cycle_masks`.
    grid_per_cycle : int
        Output samples per cycle: a failed run's cycle with fewer is blanked (:func:`blank_unfinished`).
    record : dict
        What was simulated, for the history's attributes
        (:func:`pistones.analysis.provenance.history_attributes`).
    model_record : dict, optional
        The result's ``model_record`` (a model script's provenance; empty for the direct ODE).
    power_loss : bool, default True
        Add the post-processed friction power loss (:func:`add_power_loss`); False when the run
        computed ``power_loss_mean`` itself (the coupled film).
    """
    from pistones.analysis.backends.derived import add_derived     # loads numba: not at import

    if power_loss:
        cycle_metrics = add_power_loss(cycle_metrics, history, eval_mask, params)
    cycle_metrics, history, nvh = add_derived(cycle_metrics, history, params, nes)   # noise at the liner, hardware
    if not success:
        cycle_metrics = blank_unfinished(cycle_metrics, history, grid_per_cycle)
    if history is not None:
        stored = np.flatnonzero(store_mask) + 1
        history = history.isel(crank_angle_deg=np.isin(history["cycle"].values, stored)) if store_mask.any() else None
    if history is not None:
        history.attrs.update(history_attributes(params, backend, record))
    return SimulationResult(params=params, nes=nes, backend=backend, history=history, cycle_metrics=cycle_metrics,
                            success=success, message=message, solve_s=solve_s, stats=stats,
                            pressure_source=pressure_source, model_record=model_record or {}, nvh=nvh)
