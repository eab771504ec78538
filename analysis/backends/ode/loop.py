"""The bookkeeping the dry and the wet step loops share, compiled: what a loop records, and where.

The dry loop (:func:`.integrator.integrate`, Dormand-Prince with contact events) and the wet one
(:func:`.wet.integrate_wet`, Rosenbrock-W with the film) step differently but record the same
way, with the pieces of this module:

- the layout: the history's first channels (:data:`CHANNELS`, the wet loop appends its own),
  the per-cycle fields (:data:`CYCLE_FIELDS`, likewise) with their first columns ``C_*``, the
  statistics array's first entries (:data:`STATS`, ``S_*``);
- the :class:`Recorder` record: the output arrays (history, per-cycle table, the quadratures
  at each cycle's start, the statistics) and what to record (the evaluated / stored cycles, the
  output grid), built by :func:`new_recorder` and passed whole to the loops' grid pieces;
- the step loop's guard (:func:`next_step`, :func:`reject_nonfinite`), the walk over the output
  grid (:func:`grid_stop`, :func:`grid_fraction`, :func:`store_point`) and the cycles'
  bookkeeping (:func:`new_cycle_metrics`, :func:`accumulate_motion`, :func:`open_cycle`,
  :func:`ends_cycle`, :func:`close_cycle`).

A change to one of these changes both models: check both stay bit-identical
(``scripts/check_unchanged.py``).
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from pistones.models.equations import I_CT, I_INV_LS, I_KT

N_MECH = 6            # e_t, e_b, gamma, e_t', e_b', gamma': the error-controlled states of both loops

# ---- observation channels on the output grid (the wet loop appends the film's) -----------------
CHANNELS = ("time", "e_t", "e_b", "gamma", "e_t_dot", "e_b_dot", "gamma_dot",
            "e_t_ddot", "e_b_ddot", "gamma_ddot", "f_A", "f_B", "f_C", "f_D", "F_G", "F_side",
            "x_pin_dot", "pressure")
N_CH = len(CHANNELS)

# ---- per-cycle metrics computed in the loop (the wet loop appends the film's) ------------------
CYCLE_FIELDS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "max_penetration",
                "onsets_A", "onsets_B", "onsets_C", "onsets_D",
                "et_ts", "et_ats", "et_ts_loading", "et_ats_loading",
                # the pendulum's swing and torque budget (zero for the 2-DOF model): max |gamma|,
                # max |k_t (gamma-beta)^3| and max |c_t (gamma'-beta')| over the cycle's grid points
                "gamma_amplitude", "spring_torque_max", "damper_torque_max")
N_CYC = len(CYCLE_FIELDS)

# first columns of groups in CYCLE_FIELDS
C_ET_MAX, C_ET_MIN, C_EB_MAX, C_EB_MIN, C_PEN = range(5)
C_ONSETS = CYCLE_FIELDS.index("onsets_A")          # four corners A..D
C_WORK = CYCLE_FIELDS.index("et_ts")               # four work integrals, states 6..9
C_SWING = CYCLE_FIELDS.index("gamma_amplitude")    # swing, spring and damper torque

#: entries of the dry loop's statistics array (the wet loop keeps the first three, then its own)
STATS = ("status", "accepted", "rejected", "fev", "switch_steps", "switch_fallbacks")
S_STATUS, S_ACCEPTED, S_REJECTED, S_FEV, S_SWITCH, S_FALLBACK = range(len(STATS))


class Recorder(NamedTuple):
    """What a loop records and where (:func:`new_recorder`); numba-compatible, passed whole.

    Attributes
    ----------
    hist : float array, shape (n_stored_points, n_ch)
        The history rows of the stored cycles (``grid_per_cycle`` each, in the loop's channel order).
    store_row : int array, shape (n_cycles,)
        Each cycle's first row in ``hist`` (-1: not stored).
    cyc : float array, shape (n_cycles, n_fields)
        The per-cycle fields (NaN for cycles not evaluated).
    w_start : float array, shape (n_quad,)
        The quadrature states ``y[6:6 + n_quad]`` at the current cycle's start.
    stats : int array
        The loop's statistics (:data:`STATS` and what a loop adds).
    eval_mask, store_mask : bool arrays, shape (n_cycles,)
        Cycles whose grid is evaluated (per-cycle metrics) / stored in the history.
    grid_dt : float
        Output spacing (s); grid point ``j`` sits at ``j * grid_dt`` in cycle ``j // grid_per_cycle``.
    grid_per_cycle : int
    """

    hist: np.ndarray
    store_row: np.ndarray
    cyc: np.ndarray
    w_start: np.ndarray
    stats: np.ndarray
    eval_mask: np.ndarray
    store_mask: np.ndarray
    grid_dt: float
    grid_per_cycle: int


@numba.njit(cache=True)
def new_recorder(schedule, options, cyc, n_ch, n_quad, n_stats):
    """A :class:`Recorder` for a run over ``schedule`` with ``options`` (:class:`.integrator.Schedule`,
    :class:`.integrator.Options`): ``n_ch`` history channels, the per-cycle table ``cyc``
    (:func:`new_cycle_metrics`), ``n_quad`` quadratures closed per cycle and ``n_stats`` statistics."""
    hist, store_row = history_rows(schedule.n_cycles, schedule.grid_per_cycle, options.store_mask, n_ch)
    return Recorder(hist, store_row, cyc, np.zeros(n_quad), np.zeros(n_stats, dtype=np.int64), options.eval_mask,
                    options.store_mask, schedule.grid_dt, schedule.grid_per_cycle)


# ---- per-cycle metrics ------------------------------------------------------------------------

@numba.njit(cache=True)
def new_cycle_metrics(n_cycles, eval_mask, n_fields=N_CYC):
    """Per-cycle accumulators: onset counts 0; extrema +-inf and swing 0 on evaluated cycles; NaN else.

    ``n_fields`` >= ``N_CYC``: a model with more fields (the wet integrator) gets them NaN,
    to initialise itself.
    """
    cyc = np.full((n_cycles, n_fields), np.nan)
    for c in range(n_cycles):
        for f in range(C_ONSETS, C_ONSETS + 4):
            cyc[c, f] = 0.0
        if eval_mask[c]:
            cyc[c, C_ET_MAX] = -np.inf
            cyc[c, C_ET_MIN] = np.inf
            cyc[c, C_EB_MAX] = -np.inf
            cyc[c, C_EB_MIN] = np.inf
            cyc[c, C_PEN] = -np.inf
            for f in range(C_SWING, C_SWING + 3):
                cyc[c, f] = 0.0
    return cyc


@numba.njit(cache=True, inline="always")
def accumulate_motion(cyc, c, yg, work, P):
    """Fold a grid point's skirt accelerations (``work[0:2]``) and pendulum swing into cycle c's extrema.

    Shared by the dry and the wet model (whose kernel outputs have the same first slots).
    The pendulum's swing max|gamma| and torque budget max|k_t (gamma-beta)^3|,
    max|c_t (gamma'-beta')| are zero for the 2-DOF model (k_t = c_t = 0, gamma = 0).
    """
    cyc[c, C_ET_MAX] = max(cyc[c, C_ET_MAX], work[0])
    cyc[c, C_ET_MIN] = min(cyc[c, C_ET_MIN], work[0])
    cyc[c, C_EB_MAX] = max(cyc[c, C_EB_MAX], work[1])
    cyc[c, C_EB_MIN] = min(cyc[c, C_EB_MIN], work[1])
    rel = yg[2] - (yg[0] - yg[1]) * P[I_INV_LS]
    rel_rate = yg[5] - (yg[3] - yg[4]) * P[I_INV_LS]
    cyc[c, C_SWING] = max(cyc[c, C_SWING], abs(yg[2]))
    cyc[c, C_SWING + 1] = max(cyc[c, C_SWING + 1], abs(P[I_KT] * rel * rel * rel))
    cyc[c, C_SWING + 2] = max(cyc[c, C_SWING + 2], abs(P[I_CT] * rel_rate))


@numba.njit(cache=True, inline="always")
def open_cycle(w_start, y):
    """Remember the quadrature states (``y[6:]``, as many as ``w_start`` holds) at a cycle's start."""
    for q in range(w_start.shape[0]):
        w_start[q] = y[6 + q]


@numba.njit(cache=True, inline="always")
def ends_cycle(seg_cycle, sgi):
    """Whether segment ``sgi`` is its cycle's last (the run's last, or the next is a new cycle)."""
    return sgi == seg_cycle.shape[0] - 1 or seg_cycle[sgi + 1] != seg_cycle[sgi]


@numba.njit(cache=True, inline="always")
def close_cycle(cyc, c, y, w_start):
    """Cycle c's contact work: the work integrals' growth since the cycle began (J)."""
    for q in range(4):
        cyc[c, C_WORK + q] = y[6 + q] - w_start[q]


# ---- storage on the output grid -----------------------------------------------------------------

@numba.njit(cache=True)
def history_rows(n_cycles, grid_per_cycle, store_mask, n_ch=N_CH):
    """The history array (stored cycles' grid points x ``n_ch`` channels) and each cycle's first row (-1: none)."""
    store_row = np.full(n_cycles, -1, dtype=np.int64)
    r = 0
    for c in range(n_cycles):
        if store_mask[c]:
            store_row[c] = r
            r += grid_per_cycle
    return np.full((r, n_ch), np.nan), store_row     # NaN where a run never writes (a failed or stopped run)


@numba.njit(cache=True, inline="always")
def store_point(hist, row, tg, yg, work):
    """Write one grid point into ``hist`` in the order of :data:`CHANNELS`."""
    hist[row, 0] = tg
    for i in range(6):
        hist[row, 1 + i] = yg[i]
    hist[row, 7] = work[0]
    hist[row, 8] = work[1]
    hist[row, 9] = work[2]
    for i in range(8):
        hist[row, 10 + i] = work[3 + i]


@numba.njit(cache=True, inline="always")
def grid_stop(jg, j_end, t_new, last, grid_dt):
    """End (exclusive) of the grid points from ``jg`` that the accepted step ending at ``t_new`` covers.

    Points up to ``j_end`` (exclusive) belong to the segment; the segment's last step takes
    all that are left (a point on the segment end never waits for the next segment).
    """
    if last:
        return j_end
    j = jg
    while j < j_end and j * grid_dt <= t_new:
        j += 1
    return j


@numba.njit(cache=True, inline="always")
def grid_fraction(tg, t, h):
    """Fraction of the step [t, t + h] at time ``tg``, clipped to [0, 1] (the last step may end past ``tg``)."""
    th = (tg - t) / h if h > 0.0 else 0.0
    if th < 0.0:
        th = 0.0
    if th > 1.0:
        th = 1.0
    return th


# ---- the step loop's guard ----------------------------------------------------------------------

@numba.njit(cache=True, inline="always")
def next_step(t, t_end, h, max_step, max_steps, stats):
    """Size of the next step attempt from ``t`` and whether it ends the segment: ``(h, last, status)``.

    ``h`` is capped at ``max_step`` and lands on the segment end rather than leave a sliver
    of a step before it. ``status`` is 0, or -1 (``max_steps`` attempts made) / -2 (step
    size underflow): the run must stop.
    """
    if stats[S_ACCEPTED] + stats[S_REJECTED] >= max_steps:
        return h, False, -1
    h = min(h, max_step)
    last = False
    if t + h >= t_end or t_end - (t + h) < 1e-8 * h:
        h = t_end - t
        last = True
    if h <= 1e-15 * max(abs(t), 1e-3):
        return h, last, -2
    return h, last, 0


@numba.njit(cache=True, inline="always")
def reject_nonfinite(h, stats):
    """A step whose error estimate is not finite: rejected, retried at a fifth of its size; ``(h, stop)``.

    ``stop`` (status -3 set in ``stats``) once the step is below 1e-14 s: the state itself
    has gone non-finite, no smaller step will help.
    """
    if h < 1e-14:
        stats[S_STATUS] = -3
        return h, True
    stats[S_REJECTED] += 1
    return h * 0.2, False
