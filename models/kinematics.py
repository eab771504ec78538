"""Exact slider-crank kinematics of the piston pin, with pin and crank offset (docs/model.md s.2).


Crank angle ``theta`` (rad, 0 with the crank parallel to the bore axis at firing top), crank
radius ``r = stroke/2``, rod length ``l``, kinematic offset ``d = crank_offset - pin_offset``
(m; the crank axis's lateral distance from the pin's line of travel, positive toward the
thrust side TS)::

    x_pin = r cos(theta) + w,   w = sqrt(l^2 - (r sin(theta) - d)^2)
    sin(phi) = (r sin(theta) - d)/l,  tan(phi) = (r sin(theta) - d) / w

with the exact first and second derivatives (no series truncation). ``d = 0`` is the centred
slider-crank, evaluated with the same floating-point operations as before the offsets
existed (the ``d`` terms are added as exact zeros), so its outputs are bit for bit those of
the centred formula.
"""
from __future__ import annotations

import numpy as np

def kinematic_offset(params) -> float:
    """The parameter set's kinematic offset ``engine.crank_offset - piston.pin_offset`` (m, + toward TS), the ``d`` of
    :func:`slider_crank`."""
    return params.engine.crank_offset - params.piston.pin_offset


def pin_motion(params, theta):
    """:func:`slider_crank` of the parameter set's engine (crank speed, radius, rod, :func:`kinematic_offset`) at the
    crank angle ``theta`` (rad): ``x, xd, xdd, tan_phi``."""
    e = params.engine
    return slider_crank(theta, e.omega, e.crank_radius, e.conrod, kinematic_offset(params))


def slider_crank(theta, omega, r, l, d=0.0):
    """Exact pin kinematics of the offset slider-crank.

    Parameters
    ----------
    theta : float or ndarray
        Crank angle (rad), 0 with the crank parallel to the bore axis at firing top (the top
        dead centre itself lies at ``sin(theta) = d/(l + r)``).
    omega : float
        Crank speed (rad/s), constant.
    r, l : float
        Crank radius and rod length (m).
    d : float, default 0
        Kinematic offset ``engine.crank_offset - piston.pin_offset`` (m, + toward TS);
        ``r + |d| < l``.

    Returns
    -------
    x, xd, xdd, tan_phi : float or ndarray
        Pin height above the crank axis (m), its velocity (m/s) and acceleration
        (m/s^2), and the tangent of the rod angle (positive towards TS in the power stroke).
    """
    s = np.sin(theta)
    c = np.cos(theta)
    # u = r s - d; w^2 = l^2 - u^2 = l^2 - r^2 s^2 + d (2 r s - d)
    w = np.sqrt(l * l - r * r * s * s + d * (2.0 * r * s - d))
    rsc = r * r * s * c - d * r * c              # u u' (u' = r c)
    dw = -rsc / w                                # dw/dtheta
    # w'' = -(u'^2 + u u'')/w - (u u')^2/w^3, u'' = -r s
    d2w = -(r * r * (c * c - s * s) + d * r * s) / w - rsc * rsc / (w * w * w)
    x = r * c + w
    xd = omega * (-r * s + dw)
    xdd = omega * omega * (-r * c + d2w)
    tan_phi = (r * s - d) / w
    return x, xd, xdd, tan_phi
