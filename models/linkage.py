"""The reduced linkage's side force on the pin (docs/model.md s.3, docs/lubrication.md s.4).

The massless rod carries the axial force ``R_x`` from the pin to the crank; its lateral
component on the pin is ``R_x tan(phi)``, ``phi`` the rod angle. ``R_x`` balances the gas
force, the oil film's axial friction and the axial inertia and weight of everything the pin
carries: piston and pin (mass ``m``) and the pendulum bob (``m_t``), whose axial motion
relative to the pin adds the swing term::

    F_side = (F_G - F_fric + (m + m_t) G + m_t L_t (sin(gamma) gamma'' + cos(gamma) gamma'^2)) tan(phi)
    G = g + x_pin''

Written once, as plain arithmetic (sines and cosines are given, not computed), so that the
same function runs compiled by numba in the direct ODE (:mod:`.equations`), on numpy arrays
in the read-outs of both backends, and on ``exudyn.symbolic`` expressions.
"""
from __future__ import annotations


def side_force(f_gas, f_axial, mass, G, m_t, l_t, sin_gamma, cos_gamma, gamma_rate, gamma_acc, tan_phi):
    """Lateral force (N, + toward TS) of the rod on the pin: ``R_x tan(phi)`` (module docstring).

    Parameters
    ----------
    f_gas : float
        Gas force on the crown ``F_G`` (N, along +x toward the crank).
    f_axial : float
        Other axial force on the piston (N, along +x): the oil film's friction; 0 for dry corners.
    mass : float
        Everything the pin carries axially, ``m + m_t`` (kg).
    G : float
        ``g + x_pin''`` (m/s^2).
    m_t, l_t : float
        Pendulum bob mass (kg, 0 without the NES) and length (m).
    sin_gamma, cos_gamma, gamma_rate, gamma_acc : float
        Pendulum angle's sine and cosine, rate (rad/s) and acceleration (rad/s^2).
    tan_phi : float
        Tangent of the rod angle (positive toward TS in the power stroke).
    """
    swing = m_t * l_t * (sin_gamma * gamma_acc + cos_gamma * gamma_rate * gamma_rate)
    return (f_gas - f_axial + mass * G + swing) * tan_phi


def pin_offset_moment(pin_offset, f_gas, m_pis, G, cos_beta):
    """Moment about an offset pin (N m, + tilting the skirt top toward TS) of the piston-axis loads.

    The pin sits ``pin_offset`` (m, + toward TS) off the piston axis; the gas force ``F_G``
    (N, down the axis) and the piston's axial weight and inertia ``m_pis G`` (N, ``G = g +
    x_pin''``, at the centre of gravity on the axis) act along the tilted piston axis at the
    lateral arm ``-pin_offset`` from the pin (docs/model.md s.3)::

        M_off = -pin_offset cos(beta) (F_G + m_pis G)

    The direct ODE and the exact rigid bodies both pass ``cos(beta)``. The oil film's axial friction acts on the
    skirt surface; its moment about the offset pin (``+pin_offset F_fric``) is the film
    kernel's (:mod:`pistones.models.film.skirt`). The pin's own mass and the pendulum hang
    at the pin: no arm.
    """
    return -pin_offset * cos_beta * (f_gas + m_pis * G)
