"""Read-out of the lubricated skirt (``SkirtFilm``) on the Exudyn backend: history variables and metrics.

As for the dry corners, the backend records only the piston's motion and evaluates the film
afterwards from it with the component's own kernel (``SkirtFilm.loads_from_motion``, the
same compiled :func:`~pistones.models.film.skirt.skirt_film_loads` the solver called). Names
and definitions follow the direct ODE's wet run (:mod:`pistones.analysis.backends.ode.wet`,
docs/lubrication.md s.7):

- history ``h_min_TS``, ``h_min_ATS`` (m), ``W_TS``, ``W_ATS`` (N), ``F_fric`` (N, along +x);
  ``f_A..f_D`` are the film loads' statically equivalent corner loads
  (:func:`pistones.models.equations.equivalent_corner_loads`), so the dry work integrals apply;
- per cycle ``min_film_thickness``, ``min_film_ts``, ``min_film_ats`` (m), ``max_penetration``
  (m, the largest nominal overlap of the skirt with the liner, ``-min h``: negative while a
  film remains), ``power_loss_mean``
  (W, the cycle mean of ``-F_fric x_pin'``), and ``noi_top``, ``noi_bottom`` counting onsets
  of asperity contact (a side's minimum film falling below ``4 sigma``), at the top corner
  if the skirt top is the nearer end to that side, else at the bottom;
- per cycle of the mass-conserving film (rigid or dynamic elastic) ``asperity_share``: the cycle
  integral of both sides' asperity load ``|Wa_TS| + |Wa_ATS|`` over that of their whole normal load
  ``|W_TS| + |W_ATS|``, the direct ODE's definition (:func:`pistones.analysis.backends.ode.wet._fill_step`),
  here by the rectangle rule on the cycle's output samples (on the uniform grid the trapezoid
  but for half the difference of the cycle's end values); NaN for a cycle the run did not complete.

The direct ODE evaluates minima and onsets at its step ends, this read-out on the output
grid; at the default GA step (= the 0.1-deg output step) these are the same instants.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from pistones.models.equations import equivalent_corner_loads
from pistones.models.film.asperity import LAMBDA_FIT_MAX

#: modified-Newton contractivity of a film run: Exudyn updates the Jacobian when an iteration
#: reduces the residual by less than this factor (its default 0.5). The squeeze damping
#: changes as 1/h^3, so a stale Jacobian converges slowly long before it diverges; measured
#: (2-DOF, one cycle, 0.1-deg step; film calls per step, each Jacobian counting 3): 0.5 -> 4.99
#: (21 Jacobians), 0.2 -> 4.15, 0.1 -> 3.86, 0.05 -> 3.65 (94), 0.02 -> 3.52 (109); a
#: Jacobian every step -> 2.08 calls plus 7200 Jacobians, dearer (docs/exudyn.md, "SkirtFilm")
NEWTON_CONTRACTIVITY = 0.05
#: the film variables of the history (as the direct ODE's wet run)
FILM_VARIABLES = ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric")


def film_history_values(film, t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot, theta=None) -> tuple[dict, np.ndarray]:
    """The film's history variables along the recorded motion, and its part of the side force.

    Parameters
    ----------
    film : SkirtFilm
    t, e_t, e_b, e_t_dot, e_b_dot : ndarray
        Times (s), skirt top and bottom (m) and their rates (m/s) on the output grid.
    x_pin_dot : ndarray
        Axial pin speed (m/s).
    theta : ndarray, shape (len(t), n_fill), optional
        The mass-conserving film's fill fractions on the grid (the fill node's sensor).

    Returns
    -------
    values : dict of ndarray
        ``FILM_VARIABLES`` and the equivalent corner loads ``f_A..f_D`` (N).
    side : ndarray
        ``-F_fric tan(phi)`` (N): add to the crank's side force (reduced linkage; zero else).
    """
    loads = film.loads_from_motion(t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot, theta)
    values = {k: loads[k] for k in FILM_VARIABLES}
    # both sides' asperity and whole normal load per sample, for the asperity share (not history channels)
    film.side_loads = (np.abs(loads["Wa_TS"]) + np.abs(loads["Wa_ATS"]), np.abs(loads["W_TS"]) + np.abs(loads["W_ATS"]))
    f = equivalent_corner_loads(loads["W_TS"], loads["W_ATS"], loads["M_TS"], loads["M_ATS"], film.skirt_length,
                                film.a)
    values.update(zip(("f_A", "f_B", "f_C", "f_D"), f))
    return values, loads["side"]


def film_cycle_metrics(cycle_metrics: xr.Dataset, history, sigma: float, fill_min=None, side_loads=None,
                       samples_per_cycle: int = 0) -> xr.Dataset:
    """The film metrics of each cycle in ``cycle_metrics`` (NaN where not stored); see the module docstring.

    ``fill_min`` (mass-conserving film only): the smallest fill fraction of any node at each
    history sample; its cycle minimum is ``min_fill_fraction`` (the direct ODE takes it at its
    step ends, this read-out on the output grid). ``side_loads`` (mass-conserving film only):
    ``(asperity, whole)`` normal loads of both sides per sample (N, :func:`film_history_values`'
    ``film.side_loads``), whose cycle integrals give ``asperity_share`` for each cycle with all its
    ``samples_per_cycle`` samples.

    ``sigma`` is the composite roughness (m, ``friction.sigma``). Each stored cycle is one
    contiguous block of the uniform output grid, so the cycle mean of the power is the mean
    of its samples; an onset is counted where a sample falls below ``4 sigma`` after one at or
    above it (the first sample of the run has no predecessor).
    """
    n = cycle_metrics.sizes["cycle"]
    out = {k: np.full(n, np.nan) for k in ("min_film_thickness", "min_film_ts", "min_film_ats", "max_penetration",
                                          "power_loss_mean", "noi_top", "noi_bottom")}
    if fill_min is not None:
        out["min_fill_fraction"] = np.full(n, np.nan)
    if side_loads is not None:
        out["asperity_share"] = np.full(n, np.nan)
    if history is not None and "h_min_TS" in history:
        cyc = history["cycle"].values
        h_ts, h_ats = history["h_min_TS"].values, history["h_min_ATS"].values
        e_t, e_b = history["e_t"].values, history["e_b"].values
        power = -history["F_fric"].values * history["x_pin_dot"].values
        h_asp = LAMBDA_FIT_MAX * sigma
        on_ts = np.zeros(cyc.size, dtype=bool)
        on_ats = np.zeros(cyc.size, dtype=bool)
        on_ts[1:] = (h_ts[:-1] >= h_asp) & (h_ts[1:] < h_asp)
        on_ats[1:] = (h_ats[:-1] >= h_asp) & (h_ats[1:] < h_asp)
        top_ts, top_ats = e_t >= e_b, e_t <= e_b          # the skirt end nearer each side
        for i, c in enumerate(cycle_metrics["cycle"].values):
            idx = np.flatnonzero(cyc == c)
            if not idx.size or not np.isfinite(h_ts[idx]).all():
                continue
            out["min_film_ts"][i], out["min_film_ats"][i] = h_ts[idx].min(), h_ats[idx].min()
            out["min_film_thickness"][i] = min(out["min_film_ts"][i], out["min_film_ats"][i])
            out["max_penetration"][i] = -out["min_film_thickness"][i]
            out["power_loss_mean"][i] = power[idx].mean()
            ts, ats = on_ts[idx], on_ats[idx]
            out["noi_top"][i] = np.sum(ts & top_ts[idx]) + np.sum(ats & top_ats[idx])
            out["noi_bottom"][i] = np.sum(ts & ~top_ts[idx]) + np.sum(ats & ~top_ats[idx])
            if fill_min is not None:
                out["min_fill_fraction"][i] = fill_min[idx].min()
            if side_loads is not None and idx.size == samples_per_cycle:
                wa, w = side_loads[0][idx].sum(), side_loads[1][idx].sum()
                # no side load at all: no asperity share; a non-finite load: not known (NaN)
                out["asperity_share"][i] = (wa / w if w > 0.0 else 0.0) if np.isfinite(wa) and np.isfinite(w) \
                    else np.nan
    return cycle_metrics.assign({k: ("cycle", v) for k, v in out.items()})


_BALANCE_FIELDS = ("oil_balance_rel_residual", "mass_balance_rel_residual", "liner_oil_volume", "liner_film_min",
                   "liner_film_mean", "oil_side_leakage")


def _balances(cycle_metrics, boundaries, oil, supply):
    """Per evaluated cycle ``c`` the direct ODE's :func:`~pistones.analysis.backends.ode.content_run._oil_close` on the
    boundaries ``c - 1`` and ``c`` (``oil(record) -> (V, Q, E, liner oil, liner)``); NaN where a boundary is missing.
    Without the supply only ``oil_balance_rel_residual``."""
    from pistones.analysis.backends.ode.content_run import _oil_close
    from pistones.analysis.backends.ode.wet import (_F_LEAK, _F_LINER_MEAN, _F_LINER_MIN, _F_LINER_V, _F_MASS,
                                                    _F_OIL, N_CYC)

    cols = dict(zip(_BALANCE_FIELDS, (_F_OIL, _F_MASS, _F_LINER_V, _F_LINER_MIN, _F_LINER_MEAN, _F_LEAK)))
    if not supply:
        cols = {"oil_balance_rel_residual": _F_OIL}
    n = cycle_metrics.sizes["cycle"]
    out = {k: np.full(n, np.nan) for k in cols}
    row = np.zeros((1, N_CYC))
    for i, c in enumerate(cycle_metrics["cycle"].values):
        if int(c) - 1 not in boundaries or int(c) not in boundaries:
            continue
        v0, q0, e0, l0, _ = oil(boundaries[int(c) - 1])
        v1, q1, e1, l1, liner = oil(boundaries[int(c)])
        _oil_close(row, 0, v0, v1, q0, q1, e0, e1, l0, l1, np.zeros(0) if liner is None else liner, np.zeros(7))
        for k, f in cols.items():
            out[k][i] = row[0, f]
    return cycle_metrics.assign({k: ("cycle", v) for k, v in out.items()})


def fill_supply_metrics(cycle_metrics: xr.Dataset, fill) -> xr.Dataset:
    """The rigid mass-conserving film's oil balances per evaluated cycle, from the oil that
    :class:`~pistones.models.components.skirt_film.FillStates` recorded at the cycle boundaries (its fill there,
    the trapezoids of the kernel's inflow and end fluxes, the liner after its exchange): the film's oil
    ``sum theta h dA`` (:func:`~pistones.models.film.skirt.film_oil_volume`, the direct ODE's) against the
    inflow, ``oil_balance_rel_residual``, and with the liner film the ``SUPPLY_METRICS``, by the direct ODE's
    formulas. Unlike the content film's, this balance is not an identity of the time integration: Exudyn's fill
    update is Heun's explicit rule, the inflow's trapezoid the same rule's."""
    from pistones.models.film.skirt import film_oil_volume

    def oil(rec):
        et, eb, theta, q, e, lv, liner = rec
        return film_oil_volume(fill.P, et, eb, theta), q, e, lv, liner

    return _balances(cycle_metrics, fill.boundaries, oil, fill.liner is not None)


def content_supply_metrics(cycle_metrics: xr.Dataset, content) -> xr.Dataset:
    """The dynamic elastic skirt's oil balances with the liner-film supply, per evaluated cycle: the direct ODE's
    formulas (:func:`pistones.analysis.backends.ode.content_run._oil_close`, the same function) on the oil that
    :class:`~pistones.models.components.skirt_film.ContentStates` recorded at the cycle boundaries (the film's
    ``sum A c``, the integrated inflow and end fluxes, the liner after its exchange there):
    ``oil_balance_rel_residual`` and the ``SUPPLY_METRICS``. NaN for a cycle whose end the run did not reach."""
    return _balances(cycle_metrics, content.boundaries, lambda rec: rec, True)
