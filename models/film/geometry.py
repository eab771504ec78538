"""Oil-film thickness between the rigid barrelled skirt and the liner.

One formula for both skirt sides, with ``psi`` the circumferential angle from the thrust
axis (thrust side TS around ``psi = 0``, anti-thrust side ATS around ``psi = pi``) and
``y`` the axial position from the skirt top (``y = 0``) down to its bottom (``y = L_s``)::

    h(psi, y)  = c - e(y) cos(psi) + s(y)                        film thickness (m)
    e(y)       = e_t + (e_b - e_t) y / L_s                       lateral skirt offset (m)
    s(y)       = (y - y_c)^2 / (2 R_f)                           barrel profile (m)
    dh/dt      = -(e_t' + (e_b' - e_t') y / L_s) cos(psi)         squeeze rate (m/s)
    dh/dy      = -(e_b - e_t) cos(psi) / L_s + (y - y_c) / R_f    axial slope (-)

``c`` the radial clearance, ``e_t``, ``e_b`` the skirt top and bottom eccentricities
(positive toward TS, as in the dry model), ``R_f`` the axial barrel radius
(``friction.radius``) and ``y_c`` the crown position (``lube.crown``); see docs/model.md
(lubricated skirt) and docs/lubrication.md. The skirt is rigid; its small tilt is in ``e(y)``.

All functions accept floats or numpy arrays (broadcast) and are compiled with numba
(``cache=True``) so that the film kernel calls them without Python overhead.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["film_thickness", "film_squeeze_rate", "film_slope", "min_film_thickness"]


@numba.njit(cache=True)
def film_thickness(psi, y, e_t, e_b, c, skirt_length, r_f, y_c):
    """Film thickness ``h(psi, y)`` (m); negative where skirt and liner nominally overlap.

    Parameters
    ----------
    psi : float or ndarray
        Circumferential angle from the thrust axis (rad).
    y : float or ndarray
        Axial position from the skirt top, 0..L_s (m).
    e_t, e_b : float
        Top and bottom eccentricity, positive toward TS (m).
    c : float
        Radial clearance (m).
    skirt_length : float
        L_s (m).
    r_f : float
        Axial barrel radius R_f (m).
    y_c : float
        Crown position from the skirt top (m).
    """
    e = e_t + (e_b - e_t) * y / skirt_length
    d = y - y_c
    return c - e * np.cos(psi) + d * d / (2.0 * r_f)


@numba.njit(cache=True)
def film_squeeze_rate(psi, y, e_t_dot, e_b_dot, skirt_length):
    """``dh/dt`` (m/s) from the eccentricity rates ``e_t'``, ``e_b'`` (m/s)."""
    return -(e_t_dot + (e_b_dot - e_t_dot) * y / skirt_length) * np.cos(psi)


@numba.njit(cache=True)
def film_slope(psi, y, e_t, e_b, skirt_length, r_f, y_c):
    """Axial slope ``dh/dy`` (-)."""
    return -(e_b - e_t) * np.cos(psi) / skirt_length + (y - y_c) / r_f


@numba.njit(cache=True)
def _quad_min(k0, k1, k2, y_hi):
    # min of k0 + k1 y + k2 y^2 (k2 > 0) over [0, y_hi]
    y = -k1 / (2.0 * k2)
    if y < 0.0:
        y = 0.0
    elif y > y_hi:
        y = y_hi
    return k0 + k1 * y + k2 * y * y


@numba.njit(cache=True)
def min_film_thickness(psi_center, half_arc, e_t, e_b, c, skirt_length, r_f, y_c):
    """Exact minimum of ``h`` over one skirt side (m).

    ``h`` is linear in ``cos(psi)``, so for each ``y`` its minimum over the side lies on
    the side's axis or on its edges; along each of these lines ``h`` is a quadratic in
    ``y`` minimised in closed form on ``[0, L_s]``.

    Parameters
    ----------
    psi_center : float
        The side's axis: 0 (TS) or pi (ATS) (rad).
    half_arc : float
        Half the side's angular span (rad).
    e_t, e_b, c, skirt_length, r_f, y_c : float
        As in :func:`film_thickness` (m).
    """
    best = math.inf
    for cp in (math.cos(psi_center), math.cos(psi_center + half_arc)):
        # h = c - (e_t + k y) cp + (y - y_c)^2 / (2 R_f)
        k = (e_b - e_t) / skirt_length
        k0 = c - e_t * cp + y_c * y_c / (2.0 * r_f)
        k1 = -k * cp - y_c / r_f
        k2 = 1.0 / (2.0 * r_f)
        v = _quad_min(k0, k1, k2, skirt_length)
        if v < best:
            best = v
    return best
