"""Force laws shared by every backend (docs/model.md s.3, s.4).

Each law is a plain function of floats written with two primitives, ``sqrt`` and
``fmax``, looked up as module globals. The direct ODE compiles them with numba as they
are; the Exudyn components rebind the same code to ``exudyn.symbolic`` primitives
(:func:`rebind`) so that the law runs inside Exudyn's C++ symbolic user functions.
There is therefore exactly one copy of each law.

Hertz skirt contact (paper eq. 3 with the docs/model.md damping law), for penetration ``d`` and its
rate ``d_rate``::

    f = max(0, k_H d^1.5 + c_H(d) d_rate)  for d > 0,  else 0
    c_H(d) = 2 zeta sqrt(1.5 k_H sqrt(d) (m_pis + m_pin)) = c_h0 d^0.25

Torsion coupling between pendulum and piston (relative angle ``phi = gamma - beta``)::

    T = k_t phi^3 + c_t phi_dot     (torque on the piston; minus it on the pendulum)

Coulomb friction of the absorber's pivot (``mu`` = ``nes.pivot_friction``, ``r`` =
``nes.pivot_radius``, ``|R|`` the pivot reaction, :mod:`.hardware`), regularised with
:data:`PIVOT_SLIP_RATE`::

    T_f = mu r |R| tanh((gamma' - beta') / PIVOT_SLIP_RATE)   (added to T)

Where a solver needs Jacobians (the NNM shooting), ``*_derivatives`` return the value with
its partial derivatives, and ``*_energy`` the potentials the conservative model stores.
"""
from __future__ import annotations

import math
import types

sqrt = math.sqrt
fmax = max
tanh = math.tanh

#: regularisation rate (rad/s) of the pivot's Coulomb law: the torque reaches tanh(1) = 76 % of
#: its sliding value at this relative rate; well below the absorber's swing rates (1-100 rad/s
#: in the default runs), well above the rates where the law's slope mu r |R| / rate would make
#: the equations stiff (docs/model.md s.4)
PIVOT_SLIP_RATE = 0.1


def hertz_force(d, d_rate, k_h, c_h0):
    """Compressive contact force magnitude (N) for penetration ``d`` (m), rate (m/s).

    Parameters
    ----------
    d : float
        Penetration (m); ``d <= 0`` is no contact and gives 0.
    d_rate : float
        Penetration rate (m/s), positive while loading.
    k_h : float
        Hertz stiffness ``k_H = 4/3 E sqrt(R)`` (N/m^1.5), :attr:`Params.k_hertz`.
    c_h0 : float
        Damping coefficient ``c_H(d) = c_h0 d^0.25`` (N s/m^1.25), :attr:`Params.c_hertz0`.

    Returns
    -------
    float
        ``max(0, k_H d^1.5 + c_h0 d^0.25 d_rate)`` (N): the contact never pulls.
    """
    dp = fmax(d, 0.0)
    root = sqrt(dp)
    f = k_h * dp * root + c_h0 * sqrt(root) * d_rate
    return fmax(f, 0.0)


def torsion_torque(phi, phi_rate, k_t, c_t):
    """Cubic spring plus linear damper torque (N m) for relative angle ``phi`` (rad).

    Parameters
    ----------
    phi : float
        Relative angle ``gamma - beta`` of pendulum and piston (rad).
    phi_rate : float
        Its rate (rad/s).
    k_t : float
        Cubic stiffness (Nm/rad^3).
    c_t : float
        Linear damping (Nms/rad).

    Returns
    -------
    float
        ``k_t phi^3 + c_t phi_rate`` (N m), the torque on the piston; the pendulum gets minus it.
    """
    return k_t * phi * phi * phi + c_t * phi_rate


def pivot_friction_torque(rate, reaction, mu_r, slip_rate=PIVOT_SLIP_RATE):
    """Regularised Coulomb friction torque (N m) of the absorber's pivot bearing.

    Parameters
    ----------
    rate : float
        Rotation rate of the absorber relative to the piston, ``gamma' - beta'`` (rad/s).
    reaction : float
        Magnitude ``|R|`` of the pivot reaction force (N).
    mu_r : float
        Friction coefficient times pin radius, ``mu r`` (m): ``nes.pivot_friction * nes.pivot_radius``.
    slip_rate : float, default :data:`PIVOT_SLIP_RATE`
        Regularisation rate (rad/s).

    Returns
    -------
    float
        ``mu r |R| tanh(rate / slip_rate)`` (N m), like the torsion torque: on the piston, minus
        it on the absorber, so its power ``-T_f rate <= 0`` is always dissipated.
    """
    return mu_r * reaction * tanh(rate / slip_rate)


def pivot_friction_torque_derivatives(rate, reaction, mu_r, slip_rate=PIVOT_SLIP_RATE):
    """``(T_f, dT_f/drate, dT_f/dreaction)`` of :func:`pivot_friction_torque` (N m, N m s/rad, m)."""
    th = tanh(rate / slip_rate)
    return mu_r * reaction * th, mu_r * reaction * (1.0 - th * th) / slip_rate, mu_r * th


def hertz_energy(d, k_h):
    """Elastic energy (J) stored at penetration ``d >= 0`` (m, float or array): ``2/5 k_H d^2.5``."""
    return 0.4 * k_h * d ** 2.5


def hertz_force_derivatives(d, d_rate, k_h, c_h0):
    """``(f, df/dd, df/dd_rate)`` of :func:`hertz_force` where the contact is active (``f > 0``); zeros elsewhere.

    Units: N, N/m, N s/m; arguments as :func:`hertz_force`.
    """
    f = hertz_force(d, d_rate, k_h, c_h0)
    if f <= 0.0 or d <= 0.0:
        return 0.0, 0.0, 0.0
    root = sqrt(d)
    quarter = sqrt(root)
    return f, 1.5 * k_h * root + 0.25 * c_h0 * d_rate / (quarter * quarter * quarter), c_h0 * quarter


def torsion_torque_derivatives(phi, phi_rate, k_t, c_t):
    """``(T, dT/dphi, dT/dphi_rate)`` of :func:`torsion_torque` (N m, N m/rad, N m s/rad)."""
    return torsion_torque(phi, phi_rate, k_t, c_t), 3.0 * k_t * phi * phi, c_t


def torsion_energy(phi, k_t):
    """Energy (J) of the cubic torsion spring at relative angle ``phi`` (rad): ``k_t phi^4 / 4``."""
    return 0.25 * k_t * phi * phi * phi * phi


def rebind(law, **primitives):
    """The same law with other primitives, e.g. ``rebind(hertz_force, sqrt=esym.sqrt, fmax=esym.max)``."""
    env = dict(law.__globals__)
    env.update(primitives)
    return types.FunctionType(law.__code__, env, law.__name__, law.__defaults__, law.__closure__)
