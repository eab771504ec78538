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

import numba
import numpy as np


def pivot_reaction(m_t, L_t, g, e_p_ddot, x_pin_ddot, gamma, gamma_dot, gamma_ddot):
    """Pivot reaction components ``(R_z, R_x)`` (N) the pin exerts on the pendulum (module docstring).

    ``L_t = 0`` gives the centroidal rotor's reaction (``nes.absorber = "rotor"``)."""
    return pivot_reaction_sc(m_t, L_t, g + x_pin_ddot, e_p_ddot, np.sin(gamma), np.cos(gamma), gamma_dot,
                             gamma_ddot)


def pivot_reaction_sc(m_t, L_t, G, e_p_ddot, sin_gamma, cos_gamma, gamma_dot, gamma_ddot):
    """:func:`pivot_reaction` from ``G = g + x_pin''`` and the angle's sine and cosine: plain
    arithmetic, so that the direct ODE compiles the same formula (the pivot friction, docs/model.md s.4)."""
    zmdd = e_p_ddot - L_t * cos_gamma * gamma_ddot + L_t * sin_gamma * gamma_dot * gamma_dot
    xmdd = L_t * (sin_gamma * gamma_ddot + cos_gamma * gamma_dot * gamma_dot)
    return m_t * zmdd, m_t * (G + xmdd)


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


@numba.njit(cache=True)
def cycle_costs(starts, ends, m_t, L_t, m, g, lam, e_t, e_b, et_dd, eb_dd, gamma, gamma_dot, gamma_ddot,
                x_pin_ddot, tan_phi, F_G, friction, nes):
    """Per block ``[starts[i], ends[i])`` of samples: the largest and the mean pivot reaction ``abs(R)``,
    the largest ``abs(z_m)``, the largest ``abs(rod force)`` with and without the pendulum terms
    (the formulas of :func:`pivot_reaction`, :func:`bob_lateral` and :func:`rod_force`, fused into one
    pass; ``lam = a / L_s`` places the pin, ``nes`` False leaves the pendulum out)."""
    nb = starts.size
    out = np.full((nb, 5), np.nan)
    for b in range(nb):
        pk = 0.0
        sm = 0.0
        sw = 0.0
        rp = 0.0
        r0 = 0.0
        for k in range(starts[b], ends[b]):
            sec = np.sqrt(1.0 + tan_phi[k] * tan_phi[k])
            base = F_G[k] - friction[k] + m * (g + x_pin_ddot[k])
            px = 0.0
            if nes:
                s = np.sin(gamma[k])
                c = np.cos(gamma[k])
                epdd = (1.0 - lam) * et_dd[k] + lam * eb_dd[k]
                rz = m_t * (epdd - L_t * c * gamma_ddot[k] + L_t * s * gamma_dot[k] ** 2)
                px = m_t * (g + x_pin_ddot[k] + L_t * (s * gamma_ddot[k] + c * gamma_dot[k] ** 2))
                r = np.sqrt(rz * rz + px * px)
                pk = max(pk, r)
                sm += r
                zm = abs((1.0 - lam) * e_t[k] + lam * e_b[k] - L_t * s)
                sw = max(sw, zm)
            rp = max(rp, abs((base + px) * sec))
            r0 = max(r0, abs(base * sec))
        n = ends[b] - starts[b]
        out[b, 0] = pk
        out[b, 1] = sm / n if n > 0 else np.nan
        out[b, 2] = sw
        out[b, 3] = rp
        out[b, 4] = r0
    return out
