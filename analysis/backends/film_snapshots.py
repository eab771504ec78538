"""The skirt's oil film at chosen crank angles of a wet run: the full pressure and film fields.

A wet run (``contact.model = "reynolds"``) stores the film's integrated loads per output point
(``h_min_TS``, ``W_TS``, ...), not the fields. :func:`film_snapshots` re-solves the film at
chosen crank angles of the run's last cycle from the stored skirt state (eccentricities, their
rates) and the pin speed of the slider-crank (docs/model.md s.1), with the same kernel the run
used (:func:`pistones.models.film.skirt_film`), so the maps show the state the run was in.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from pistones.models.kinematics import slider_crank

__all__ = ["default_film_angles", "film_snapshots"]


def default_film_angles(history) -> list[float]:
    """Cycle angles (deg) worth a look in the last cycle: the thinnest TS film, the thinnest ATS film, and
    15 deg after firing TDC (the peak gas load)."""
    last = history.where(history["cycle"] == int(history["cycle"].max()), drop=True)
    ang = last["cycle_angle_deg"].values
    out = [float(ang[int(np.nanargmin(last["h_min_TS"].values))]),
           float(ang[int(np.nanargmin(last["h_min_ATS"].values))]), 15.0]
    return list(dict.fromkeys(round(a, 6) for a in out))


def film_snapshots(result, angles_deg: Sequence[float] | None = None):
    """The film fields at cycle angles of the run's last cycle.

    Parameters
    ----------
    result : SimulationResult
        A wet run with a stored history (``contact.model = "reynolds"``).
    angles_deg : sequence of float, optional
        Cycle angles in [0, 720) deg (default :func:`default_film_angles`); each is taken at
        the nearest stored output point.

    Returns
    -------
    list of (str, SkirtFilmResult)
        A label (cycle and angle) and the film of each angle.

    Raises
    ------
    ValueError
        If the run is dry, has no history, or an angle lies outside [0, 720).
    """
    from pistones.models.film import skirt_film

    params = result.params
    if params.contact.model != "reynolds":
        raise ValueError("film snapshots need a wet run (contact.model = 'reynolds')")
    h = result.history
    if h is None or "h_min_TS" not in h:
        raise ValueError("film snapshots need the run's stored history with the film variables")
    angles = default_film_angles(h) if angles_deg is None else [float(a) for a in angles_deg]
    bad = [a for a in angles if not 0.0 <= a < 720.0]
    if bad:
        raise ValueError(f"film angle {bad[0]!r} deg: must lie in [0, 720)")
    last_cycle = int(h["cycle"].max())
    last = h.where(h["cycle"] == last_cycle, drop=True)
    omega = params.engine.omega
    out = []
    for a in angles:
        i = int(np.argmin(np.abs(last["cycle_angle_deg"].values - a)))
        pt = last.isel(crank_angle_deg=i)
        theta = np.radians(float(pt["crank_angle_deg"].values))
        _, xd, _, _ = slider_crank(theta, omega, params.engine.crank_radius, params.engine.conrod,
                                   params.engine.crank_offset - params.piston.pin_offset)
        res = skirt_film(params, float(pt["e_t"].values), float(pt["e_b"].values), float(pt["e_t_dot"].values),
                         float(pt["e_b_dot"].values), float(xd))
        out.append((f"cycle {last_cycle}, {float(pt['cycle_angle_deg'].values):.1f} deg", res))
    return out
