"""Axis and table labels of the per-cycle metrics, with their units (docs/model.md s.5).

Plots and the report name a metric by what it is and its unit, never by its code name
alone: ``METRIC_LABELS["et_acc_max"]`` is ``"max d²e_t/dt² (m/s²)"``.
"""
from __future__ import annotations

#: unit of each per-cycle metric (``cycle_metrics`` variables)
METRIC_UNITS = {
    "et_acc_max": "m/s²", "et_acc_min": "m/s²", "eb_acc_max": "m/s²", "eb_acc_min": "m/s²",
    "noi_top": "impacts per cycle", "noi_bottom": "impacts per cycle",
    "et_ts": "J per cycle", "et_ats": "J per cycle", "et_ts_loading": "J per cycle", "et_ats_loading": "J per cycle",
    "power_loss_mean": "W", "max_penetration": "m",
    "gamma_amplitude": "rad", "spring_torque_max": "N m", "damper_torque_max": "N m",
}

#: what each metric is, in words
METRIC_NAMES = {
    "et_acc_max": "max d²e_t/dt² (top, TS impacts)", "et_acc_min": "min d²e_t/dt² (top, ATS impacts)",
    "eb_acc_max": "max d²e_b/dt² (bottom, TS impacts)", "eb_acc_min": "min d²e_b/dt² (bottom, ATS impacts)",
    "noi_top": "number of impacts, top of skirt", "noi_bottom": "number of impacts, bottom of skirt",
    "et_ts": "energy transferred to the liner, thrust side", "et_ats": "energy transferred to the liner, anti-thrust side",
    "et_ts_loading": "energy transferred while loading, TS", "et_ats_loading": "energy transferred while loading, ATS",
    "power_loss_mean": "cycle-mean friction power loss", "max_penetration": "maximum penetration into the liner",
    "gamma_amplitude": "pendulum swing max |gamma|", "spring_torque_max": "cubic spring torque max |k_t (gamma-beta)^3|",
    "damper_torque_max": "damper torque max |c_t (gamma'-beta')|",
}


def metric_label(key: str, *, short: bool = False) -> str:
    """``"<what it is> (<unit>)"``; ``short`` keeps the code name in front of the unit."""
    unit = METRIC_UNITS.get(key)
    name = key if short else METRIC_NAMES.get(key, key)
    return f"{name} ({unit})" if unit else name


METRIC_LABELS = {k: metric_label(k) for k in METRIC_UNITS}
