"""Exact slider-crank kinematics of the piston pin (docs/model.md s.2).


Kinematics (no offsets), crank angle ``theta`` (rad, 0 = firing TDC), crank radius
``r = stroke/2``, rod length ``l``::

    x_pin = r cos(theta) + w,   w = sqrt(l^2 - r^2 sin^2(theta))
    sin(phi) = (r/l) sin(theta),  tan(phi) = r sin(theta) / w

with the exact first and second derivatives (no series truncation).
"""
from __future__ import annotations

import numpy as np

def slider_crank(theta, omega, r, l):
    """Exact pin kinematics.

    Parameters
    ----------
    theta : float or ndarray
        Crank angle (rad), 0 at firing TDC.
    omega : float
        Crank speed (rad/s), constant.
    r, l : float
        Crank radius and rod length (m).

    Returns
    -------
    x, xd, xdd, tan_phi : float or ndarray
        Pin height above the crank centre (m), its velocity (m/s) and acceleration
        (m/s^2), and the tangent of the rod angle (positive towards TS in the power stroke).
    """
    s = np.sin(theta)
    c = np.cos(theta)
    w = np.sqrt(l * l - r * r * s * s)
    dw = -r * r * s * c / w                       # dw/dtheta
    rsc = r * r * s * c
    d2w = -r * r * (c * c - s * s) / w - rsc * rsc / (w * w * w)
    x = r * c + w
    xd = omega * (-r * s + dw)
    xdd = omega * omega * (-r * c + d2w)
    tan_phi = r * s / w
    return x, xd, xdd, tan_phi


