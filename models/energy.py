"""Exact mechanical energy of the piston (+ pendulum) model with the engine stopped (docs/model.md s.7).

With ``e_p = (1 - a/L_s) e_t + (a/L_s) e_b`` and ``beta = (e_t - e_b)/L_s``::

    KE = 1/2 m e_p'^2 + m_pis (a - b) e_p' beta' + 1/2 I_pis beta'^2
         + 1/2 m_t [(e_p' - L_t cos(gamma) gamma')^2 + (L_t sin(gamma) gamma')^2]
    PE = sum_i 2/5 k_H d_i^2.5 + 1/4 k_t (gamma - beta)^4
         + g [m_t L_t (1 - cos gamma) - 1/2 m_pis (a - b) beta^2 + m_pis d_p beta]   (gravity on)

``d_p`` the pin offset (``piston.pin_offset``): the centre of gravity sits ``-d_p`` across from
the pin, so the weight's moment ``-d_p m_pis g`` has this potential (docs/model.md s.3).

With the rotor absorber (``nes.absorber = "rotor"``) the pendulum's terms are
``1/2 m_t e_p'^2 + 1/2 m_t rho^2 gamma'^2`` and ``1/4 k_t (gamma - beta)^4`` (no gravity term).

This is the energy the equations of motion conserve when the crank is stopped and all
damping is off; the paper's Appendix A kinetic energy (no coupling terms) is not.
"""
from __future__ import annotations

import numpy as np

from pistones.models.laws import hertz_energy, torsion_energy
from pistones.models.params import Params
from pistones.models.skirt import corner_penetrations, pin_and_tilt


def lateral_coordinates(e_t, e_b, params: Params):
    """Pin displacement ``e_p`` (m) and tilt ``beta`` (rad) from the skirt coordinates."""
    return pin_and_tilt(e_t, e_b, params.piston.skirt_length, params.piston.a)


def model_energy(e_t, e_b, gamma, e_t_dot, e_b_dot, gamma_dot, params: Params, *, nes: bool = True,
                 gravity: bool = True):
    """Kinetic and potential energy (J) of the engine-stopped model, numpy-vectorised.

    Parameters
    ----------
    e_t, e_b, gamma, e_t_dot, e_b_dot, gamma_dot : float or ndarray
        Skirt coordinates (m), pendulum angle (rad) and their rates.
    params : Params
    nes : bool
        Include the pendulum (``m_t`` from ``nes.mass_ratio``); False gives the 2-DOF energy.
    gravity : bool
        Include the gravity potential with ``engine.gravity``.

    Returns
    -------
    ke, pe : float or ndarray
    """
    pis = params.piston
    ep, beta = lateral_coordinates(e_t, e_b, params)
    epd, betad = lateral_coordinates(e_t_dot, e_b_dot, params)
    ab = pis.a - pis.b
    ke = 0.5 * pis.mass * epd**2 + pis.m_pis * ab * epd * betad + 0.5 * pis.i_pis * betad**2
    d = np.stack(np.broadcast_arrays(*corner_penetrations(np.asarray(e_t, float), np.asarray(e_b, float),
                                                   params.contact.clearance)))
    pe = hertz_energy(np.maximum(d, 0.0), params.k_hertz).sum(axis=0)
    g = params.engine.gravity if gravity else 0.0
    pe = pe - 0.5 * g * pis.m_pis * ab * beta**2
    if pis.pin_offset != 0.0:
        pe = pe + g * pis.m_pis * pis.pin_offset * beta
    if nes and params.nes.absorber == "rotor":
        # the centroidal rotor: its mass moves with the pin, it spins with inertia m_t rho^2
        mt, rho = params.m_t, params.nes.rotor_gyration
        ke = ke + 0.5 * mt * epd**2 + 0.5 * mt * rho**2 * gamma_dot**2
        pe = pe + torsion_energy(gamma - beta, params.nes.k_t)
    elif nes:
        mt, lt = params.m_t, params.nes.length
        ke = ke + 0.5 * mt * ((epd - lt * np.cos(gamma) * gamma_dot) ** 2 + (lt * np.sin(gamma) * gamma_dot) ** 2)
        # 1 - cos(gamma) written as 2 sin^2(gamma/2): no cancellation at small angles
        pe = pe + torsion_energy(gamma - beta, params.nes.k_t) + g * mt * lt * 2.0 * np.sin(0.5 * gamma) ** 2
    return ke, pe
