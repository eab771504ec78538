"""A constructed sweep dataset with known optima, swings and stability (tests of issue 11, items 3-4).

Grid: epsilon 10, 12.5 %; k_t 40, 80; c_t 0.005, 0.02 (at 3000 rpm the linearised pendulum is
unstable at c_t 0.005 and stable at 0.02 for both mass ratios: c_t,crit ~ 0.0011 epsilon,
docs/model.md s.12). Every design is the baseline scaled cycle by cycle, so its improvements
are exact: severity / NoI improvement (%) and swing (rad) per (k_t, c_t)::

    (40, 0.005): 20 / 30, swing 0.8      (80, 0.005): 20 / 25, swing 0.8
    (40, 0.02):  15 / 20, swing 0.3      (80, 0.02):  15 / 15, swing 0.01

ET improvement 10 % everywhere; power loss +20 % at c_t 0.005, +5 % at 0.02. The selection
(threshold 0.5) picks (40, 0.005); with --stable-only (40, 0.02); with --max-swing 10 deg
(80, 0.02); with --max-swing 30 deg (40, 0.02).
"""
from __future__ import annotations

import json

import numpy as np
import xarray as xr

from pistones.models import default_params
from pistones.analysis.study.cache import METRICS

DESIGNS = {(40.0, 0.005): (20.0, 30.0, 0.8, 20.0), (80.0, 0.005): (20.0, 25.0, 0.8, 20.0),
           (40.0, 0.02): (15.0, 20.0, 0.3, 5.0), (80.0, 0.02): (15.0, 15.0, 0.01, 5.0)}
SEVERITY = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min")
NOI = ("noi_top", "noi_bottom")
ET = ("et_ts", "et_ats")


def params(cycles=4, stat=2):
    return default_params().with_values({"run.cycles": cycles, "run.stat_cycles": stat})


def dataset(*, swing=True, cycles=4, stat=2, seed=3):
    p = params(cycles, stat)
    rng = np.random.default_rng(seed)
    eps, kts, cts = [10.0, 12.5], [40.0, 80.0], [0.005, 0.02]
    cyc = np.arange(cycles - stat + 1, cycles + 1)
    base = {m: 100.0 * (1 + 0.1 * rng.standard_normal(stat)) for m in METRICS}
    base["power_loss_mean"] = 120.0 * (1 + 0.01 * rng.standard_normal(stat))
    base["gamma_amplitude"] = np.full(stat, np.nan)
    shape = (len(eps), len(kts), len(cts), stat)
    data = {m: np.zeros(shape) for m in METRICS}
    for i, _ in enumerate(eps):
        for j, k in enumerate(kts):
            for l, c in enumerate(cts):
                sev, noi, sw, pl = DESIGNS[(k, c)]
                for m in METRICS:
                    f = 1.0
                    if m in SEVERITY:
                        f = 1 - sev / 100
                    elif m in NOI:
                        f = 1 - noi / 100
                    elif m in ET:
                        f = 0.9
                    elif m == "power_loss_mean":
                        f = 1 + pl / 100
                    data[m][i, j, l] = base[m] * f
                data["gamma_amplitude"][i, j, l] = sw * (1 + 0.01 * np.arange(stat))
    ds = xr.Dataset(coords={"epsilon": eps, "k_t": kts, "c_t": cts, "cycle": cyc})
    for m in METRICS:
        if m == "gamma_amplitude" and not swing:
            continue
        ds[m] = (("epsilon", "k_t", "c_t", "cycle"), data[m])
        if m != "gamma_amplitude":
            ds[f"baseline_{m}"] = (("cycle",), base[m])
    ds["status"] = (("epsilon", "k_t", "c_t"), np.ones(shape[:3], dtype=np.int8))
    ds["message"] = (("epsilon", "k_t", "c_t"), np.full(shape[:3], "success"))
    ds.attrs.update({"title": "pistones NES design sweep", "backend": "ode", "model_script": "", "rpm": 3000.0, "cycles": cycles, "eval_cycles": stat,
                     "pressure": "wiebe", "code_version": "constructed", "parameter_set": p.name,
                     "params": json.dumps(p.flat(), sort_keys=True), "baseline_status": "ok",
                     "baseline_message": "success"})
    return ds


def write(dirpath, **kw):
    dirpath.mkdir(parents=True, exist_ok=True)
    ds = dataset(**kw)
    ds.to_netcdf(dirpath / "sweep.nc", engine="h5netcdf")
    return ds
