"""The compiled loops' record packaged as a :class:`~pistones.analysis.backends.result.SimulationResult`.

The dry loop (:func:`.integrator.integrate`) and the wet one (:func:`.wet.integrate_wet`)
return the same record: the history rows of every kept cycle (``grid_per_cycle`` rows each,
column 0 the time, then the loop's channels) and one row of per-cycle fields per cycle.
:func:`package_loop` turns it into the history and the cycle metrics and hands them to
:func:`pistones.analysis.backends.result.package_result`, the packaging of every runner.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from pistones.models.equations import RAD2DEG
from pistones.models.params import Params

from pistones.analysis.backends.result import SimulationResult, history_dataset, loop_cycle_metrics, package_result


def blank_incomplete(hist, cyc, keep_mask, grid_per_cycle, grid_dt, fields):
    """A failed run: NaN for every cycle it did not finish (its counters would read 0 and
    its history rows hold what it wrote before it stopped), so they are reported as missing, never as zero.

    A cycle is finished when its ``et_ts`` field (closed at each cycle's end) is finite;
    ``fields`` names ``cyc``'s columns.
    """
    done = np.isfinite(cyc[:, list(fields).index("et_ts")])
    cyc = cyc.copy()
    cyc[~done, :] = np.nan
    hist = hist.copy()
    for row, c in enumerate(np.flatnonzero(keep_mask)):
        if not done[c]:
            sl = slice(row * grid_per_cycle, (row + 1) * grid_per_cycle)
            hist[sl, :] = np.nan
            hist[sl, 0] = (c * grid_per_cycle + np.arange(grid_per_cycle)) * grid_dt   # the grid's times
    return hist, cyc


def loop_history(hist, keep_mask, schedule, params: Params, channels, long_names=None) -> xr.Dataset | None:
    """The history Dataset of the kept cycles from the loop's rows (``channels`` names the columns)."""
    if hist.shape[0] == 0:
        return None
    cycles = np.repeat(np.flatnonzero(keep_mask) + 1, schedule.grid_per_cycle)
    theta = hist[:, 0] * params.engine.omega * RAD2DEG
    return history_dataset({name: hist[:, i] for i, name in enumerate(channels)}, theta, cycles,
                           long_names=long_names, angle_long_name="crank angle from the first firing TDC")


def package_loop(params: Params, *, nes: bool, hist, cyc, status: int, message: str, schedule, store_mask,
                 eval_mask, channels, fields, extra=(), long_names=None, solve_s: float, stats: dict,
                 pressure_source: str, record: dict) -> SimulationResult:
    """The result of a direct-ODE run from its loop's record.

    ``status`` is the loop's (0: success), ``message`` its text; ``channels`` / ``fields``
    name the history's and the per-cycle table's columns; ``extra`` the per-cycle fields passed
    through as metrics (with ``power_loss_mean`` among them the post-processed loss is not
    added); ``long_names`` labels history variables; ``record`` describes the model for the
    history's attributes.
    """
    keep_mask = store_mask | eval_mask            # evaluated cycles also feed friction
    if status != 0:
        hist, cyc = blank_incomplete(hist, cyc, keep_mask, schedule.grid_per_cycle, schedule.grid_dt, fields)
    history = loop_history(hist, keep_mask, schedule, params, channels, long_names)
    cycle_metrics = loop_cycle_metrics(cyc, fields, eval_mask, nes, extra)
    return package_result(params, nes=nes, backend="ode", history=history, cycle_metrics=cycle_metrics,
                          store_mask=store_mask, eval_mask=eval_mask, grid_per_cycle=schedule.grid_per_cycle,
                          success=status == 0, message=message, solve_s=solve_s, stats=stats,
                          pressure_source=pressure_source, record=record,
                          power_loss="power_loss_mean" not in extra)
