"""What the pendulum NES costs in hardware (docs/nvh.md s.4): pivot load, swing room, rod load.

From a run's history (either backend), with the frames of docs/model.md s.1 and s.4:

- Pivot reaction. The pendulum is a point mass ``m_t`` on a massless arm ``L_t``; its torsion
  spring and damper carry only torque, so the pin pushes on it with ``R = m_t (a_m - g)``,
  ``a_m`` the bob's acceleration: ``R_z = m_t z_m''``, ``R_x = m_t (g + x_m'')`` with
  ``z_m'' = e_p'' - L_t cos(gamma) gamma'' + L_t sin(gamma) gamma'^2`` and
  ``x_m'' = x_pin'' + L_t (sin(gamma) gamma'' + cos(gamma) gamma'^2)``. Its magnitude is the pivot
  bearing's load; peak and cycle mean are reported.
- Swing envelope. The bob's lateral position ``z_m = e_p - L_t sin(gamma)`` from the cylinder
  axis; its largest ``|z_m|`` against the bore radius ``B/2`` (a bob of zero size: a real bob
  needs its own radius less).
- Rod force. The rod's axial load ``R_x / cos(phi)`` with ``R_x = F_G + m (g + x_pin'') +
  m_t (g + x_m'')`` (docs/model.md s.4; the lubricated skirt's friction ``-F_f`` too where the
  history has it); the change of its peak from the added reciprocating mass is this peak minus
  the peak of the same history's rod load without the pendulum terms.
"""
from __future__ import annotations

import numpy as np


def pivot_reaction(m_t, L_t, g, e_p_ddot, x_pin_ddot, gamma, gamma_dot, gamma_ddot):
    """Pivot reaction components ``(R_z, R_x)`` (N) the pin exerts on the pendulum (module docstring)."""
    s, c = np.sin(gamma), np.cos(gamma)
    zmdd = e_p_ddot - L_t * c * gamma_ddot + L_t * s * gamma_dot ** 2
    xmdd = x_pin_ddot + L_t * (s * gamma_ddot + c * gamma_dot ** 2)
    return m_t * zmdd, m_t * (g + xmdd)


def bob_lateral(e_p, L_t, gamma):
    """The bob's lateral position ``z_m = e_p - L_t sin(gamma)`` (m) from the cylinder axis."""
    return e_p - L_t * np.sin(gamma)


def rod_force(F_G, m, g, x_pin_ddot, tan_phi, pendulum_x=0.0, friction=0.0):
    """Axial rod load ``(F_G - F_f + m (g + x_pin'') + pendulum_x) / cos(phi)`` (N).

    ``pendulum_x`` is the pendulum's ``m_t (g + x_m'')`` (the pivot reaction's axial part), 0 for
    the 2-DOF piston; ``friction`` the skirt friction force ``F_f`` along ``+x`` (lubricated skirt).
    """
    rx = F_G - friction + m * (g + x_pin_ddot) + pendulum_x
    return rx * np.sqrt(1.0 + tan_phi ** 2)
