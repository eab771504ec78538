"""Read-out of the lubricated skirt (``SkirtFilm``) on the Exudyn backend: history variables and metrics.

As for the dry corners, the backend records only the piston's motion and evaluates the film
afterwards from it with the component's own kernel (``SkirtFilm.loads_from_motion``, the
same compiled :func:`~pistones.models.film.skirt.skirt_film_loads` the solver called).
Names follow the direct ODE (docs/lubrication.md): history ``h_min_TS``, ``h_min_ATS`` (m),
``W_TS``, ``W_ATS`` (N), ``F_fric`` (N, along +x), ``M_fric`` (N m), ``power`` (W),
``Wa_TS``, ``Wa_ATS`` (N); per-cycle metrics ``min_film_thickness`` (m, the thinnest film of
either side over the cycle) and ``power_loss_mean`` (W, the cycle mean of the coupled
film's ``-F_fric x_pin'``).
"""
from __future__ import annotations

import numpy as np
import xarray as xr

#: modified-Newton contractivity of a film run: Exudyn updates the Jacobian when an iteration
#: reduces the residual by less than this factor (its default 0.5). The squeeze damping
#: changes as 1/h^3, so a stale Jacobian converges slowly long before it diverges; measured
#: (2-DOF, one cycle, 0.1-deg step; film calls per step, each Jacobian counting 3): 0.5 -> 4.99
#: (21 Jacobians), 0.2 -> 4.15, 0.1 -> 3.86, 0.05 -> 3.65 (94), 0.02 -> 3.52 (109); a
#: Jacobian every step -> 2.08 calls plus 7200 Jacobians, dearer (docs/exudyn.md, "SkirtFilm")
NEWTON_CONTRACTIVITY = 0.05
#: history variables of a film run and their units
FILM_VARIABLE_UNITS = {"h_min_TS": "m", "h_min_ATS": "m", "W_TS": "N", "W_ATS": "N", "F_fric": "N",
                       "M_fric": "N m", "power": "W", "Wa_TS": "N", "Wa_ATS": "N"}
#: per-cycle metrics of a film run and their units
FILM_METRIC_UNITS = {"min_film_thickness": "m", "power_loss_mean": "W"}


def film_history_values(film, t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot=None) -> tuple[dict, np.ndarray]:
    """The film's history variables along the recorded motion, and its part of the side force.

    Parameters
    ----------
    film : SkirtFilm
    t, e_t, e_b, e_t_dot, e_b_dot : ndarray
        Times (s), skirt top and bottom (m) and their rates (m/s) on the output grid.
    x_pin_dot : ndarray, optional
        Axial pin speed (m/s); default the slider-crank's.

    Returns
    -------
    values : dict of ndarray
        ``FILM_VARIABLE_UNITS`` variables.
    side : ndarray
        ``-F_fric tan(phi)`` (N): add to the crank's side force (reduced linkage; zero else).
    """
    loads = film.loads_from_motion(t, e_t, e_b, e_t_dot, e_b_dot, x_pin_dot)
    return {k: loads[k] for k in FILM_VARIABLE_UNITS}, loads["side"]


def film_cycle_metrics(cycle_metrics: xr.Dataset, history) -> xr.Dataset:
    """``min_film_thickness`` and ``power_loss_mean`` of each cycle in ``cycle_metrics`` (NaN if not stored).

    Each stored cycle is one contiguous block of the uniform output grid, so the cycle mean
    of the power is the mean of its samples.
    """
    n = cycle_metrics.sizes["cycle"]
    h_min, power = np.full(n, np.nan), np.full(n, np.nan)
    if history is not None and "h_min_TS" in history:
        cyc = history["cycle"].values
        h = np.minimum(history["h_min_TS"].values, history["h_min_ATS"].values)
        pw = history["power"].values
        for i, c in enumerate(cycle_metrics["cycle"].values):
            idx = np.flatnonzero(cyc == c)
            if idx.size:
                h_min[i] = h[idx].min()
                power[i] = pw[idx].mean()
    return cycle_metrics.assign(min_film_thickness=("cycle", h_min), power_loss_mean=("cycle", power))
