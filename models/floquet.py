r"""Floquet multipliers of the linearised pendulum in the reciprocating field.

With the piston held (``e_p = beta = 0``) and the pendulum row of the 3-DOF model
(docs/model.md) linearised about ``gamma = 0`` -- the cubic spring has no linear part, so
``k_t`` drops out -- the pendulum angle obeys a damped Hill (Mathieu-type) equation

.. math::

    m_t L_t^2 \ddot\gamma + c_t \dot\gamma + m_t L_t G(\theta)\,\gamma = 0, \qquad
    G = g + \ddot x_{pin}(\theta), \quad \theta = \omega t,

whose coefficient has the period of one crank revolution, ``T = 2 pi / omega``. The
monodromy matrix ``M`` maps ``(gamma, gamma_dot)`` at ``t`` to its value at ``t + T``; its
eigenvalues, the Floquet multipliers ``mu_1, mu_2``, decide whether a small swing grows
(``max |mu| > 1``: parametrically unstable) or decays. Liouville's formula gives the
determinant exactly, ``mu_1 mu_2 = det M = exp(-c_t T / (m_t L_t^2))``, which the code uses
as a built-in check of the integration.

The rotor absorber (``nes.absorber = "rotor"``: a centroidal rotor of inertia
``I_r = m_t rho^2`` on the pin) has no field term: ``I_r gamma'' + c_t gamma' = 0`` has
constant coefficients, and its multipliers are exactly ``1`` (the free rotation) and
``exp(-c_t T / I_r)``, whatever the speed: it cannot be parametrically excited. The same code
computes them with ``kappa = 0`` and ``L_t -> rho`` (docs/stability.md).

In crank angle, dividing by ``m_t L_t^2 omega^2``,

.. math::

    \gamma'' + \delta\,\gamma' + \kappa(\theta)\,\gamma = 0, \qquad
    \delta = \frac{c_t}{m_t L_t^2 \omega}, \quad \kappa = \frac{g + \ddot x_{pin}}{L_t \omega^2},

so the multipliers depend on ``c_t / m_t`` and the engine speed only: the critical damping
is proportional to the mass ratio.

The pin acceleration is the exact slider-crank one (:func:`pistones.models.slider_crank`,
evaluated at the integration nodes). The integrator is the classical fourth-order
Runge-Kutta method on the 2x2 fundamental matrix with a fixed step over one revolution
(the coefficient is smooth, so the global error falls as ``h^4``); :func:`monodromy`
compares ``n`` with ``n/2`` steps and doubles ``n`` until the two agree to ``15 rtol``
(Richardson estimate), which makes the largest ``|mu|`` good to about 1e-10 relative at the
default tolerance. The coefficient at the nodes is evaluated once per speed (vectorised,
cached) and the compiled kernel does the rest, so a case costs tens of microseconds.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from pistones.models import Params, slider_crank

#: RK4 steps per revolution of the first pass, checked against half as many (doubled until converged)
DEFAULT_STEPS = 2048
#: relative agreement of two successive step doublings that counts as converged
DEFAULT_RTOL = 1e-10
#: most doublings before giving up (2048 * 2**6 = 131072 steps)
MAX_DOUBLINGS = 6


@dataclass(frozen=True)
class FloquetResult:
    """Monodromy and multipliers of the linearised pendulum over one crank revolution.

    Attributes
    ----------
    monodromy : ndarray, shape (2, 2)
        ``M`` with columns the states ``(gamma, gamma_dot)`` (rad, rad/s) at ``t = T`` that
        start from ``(1, 0)`` and ``(0, 1)`` at ``t = 0``.
    multipliers : ndarray, shape (2,), complex
        Eigenvalues of ``M``, largest modulus first.
    max_multiplier : float
        ``max |mu|`` (-); above 1 the pendulum is parametrically unstable.
    det_exact : float
        Liouville's ``exp(-c_t T / (m_t L_t^2))``.
    det_error : float
        ``|det M - det_exact| / (|M_00 M_11| + |M_01 M_10|)`` (-), a check of the integration
        relative to the size of the products that form the determinant (equal to the
        relative error of ``det M`` when the damping is light).
    error_estimate : float
        Relative change of ``max |mu|`` between the last two step doublings, divided by 15
        (the RK4 Richardson factor).
    steps : int
        RK4 steps per revolution of the returned result.
    delta, kappa_mean : float
        Dimensionless damping ``c_t / (m_t L_t^2 omega)`` and the revolution mean of
        ``kappa = G / (L_t omega^2)`` (equal to ``g / (L_t omega^2)``).
    """

    monodromy: np.ndarray
    multipliers: np.ndarray
    max_multiplier: float
    det_exact: float
    det_error: float
    error_estimate: float
    steps: int
    delta: float
    kappa_mean: float


# --------------------------------------------------------------------------- compiled kernel

@functools.lru_cache(maxsize=64)
def _kappa_nodes(omega: float, r: float, l: float, g: float, length: float, n_steps: int,
                 d: float = 0.0) -> np.ndarray:
    """kappa(theta) = (g + x_pin'') / (L_t omega^2) at the 2 n_steps + 1 RK4 nodes of one revolution.

    The nodes are ``theta_j = j pi / n_steps`` (whole and half steps). The coefficient is
    the same for every mass ratio and damping at one speed, so it is computed once per
    speed and step count (and cached).
    """
    theta = np.arange(2 * n_steps + 1) * (math.pi / n_steps)
    _, _, xdd, _ = slider_crank(theta, omega, r, l, d)      # d: kinematic offset (docs/model.md s.2)
    kap = (g + xdd) / (length * omega * omega)
    kap.setflags(write=False)
    return kap


@numba.njit(cache=True)
def _rk4_fundamental(delta, kap, stride):
    """Fundamental matrix after one revolution in crank angle, ``gamma'' + delta gamma' + kappa gamma = 0``.

    Classical RK4 with ``n = (len(kap) - 1) // (2 stride)`` fixed steps of ``2 pi / n``;
    ``kap`` holds kappa at the half-step nodes of the finest grid, of which every
    ``stride``-th is used. Returns the 2x2 matrix whose columns start from (1, 0) and (0, 1).
    """
    n = (kap.shape[0] - 1) // (2 * stride)
    h = 2.0 * math.pi / n
    out = np.empty((2, 2))
    for col in range(2):
        y0 = 1.0 if col == 0 else 0.0
        y1 = 0.0 if col == 0 else 1.0
        for i in range(n):
            ka = kap[2 * stride * i]
            kb = kap[2 * stride * i + stride]
            kc = kap[2 * stride * (i + 1)]
            a0 = y1
            a1 = -delta * y1 - ka * y0
            b0 = y1 + 0.5 * h * a1
            b1 = -delta * b0 - kb * (y0 + 0.5 * h * a0)
            c0 = y1 + 0.5 * h * b1
            c1 = -delta * c0 - kb * (y0 + 0.5 * h * b0)
            d0 = y1 + h * c1
            d1 = -delta * d0 - kc * (y0 + h * c0)
            y0 = y0 + h / 6.0 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
            y1 = y1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        out[0, col] = y0
        out[1, col] = y1
    return out


def _eig2(m: np.ndarray) -> tuple[complex, complex]:
    """Eigenvalues of a real 2x2 matrix, largest modulus first.

    Closed form from trace and determinant; the smaller real root is ``det / larger`` so
    that strong damping (det ~ 1e-10) loses no digits to cancellation.
    """
    a, b, c, d = (float(x) for x in m.ravel())
    half_tr = 0.5 * (a + d)
    det = a * d - b * c
    disc = 0.25 * (a - d) ** 2 + b * c                 # = half_tr^2 - det, without cancellation
    if disc >= 0.0:
        big = half_tr + math.copysign(math.sqrt(disc), half_tr)
        small = det / big if big != 0.0 else 0.0
        return complex(big), complex(small)
    im = math.sqrt(-disc)
    return complex(half_tr, im), complex(half_tr, -im)


# --------------------------------------------------------------------------- public functions

def _system(epsilon: float, c_t: float, rpm: float, params: Params):
    """(delta, omega, r, l, g, L_t, m_t) of one case; ValueError for unusable numbers."""
    for name, v in (("epsilon", epsilon), ("c_t", c_t), ("rpm", rpm)):
        if not math.isfinite(v):
            raise ValueError(f"{name} = {v!r}: must be finite")
    if epsilon <= 0:
        raise ValueError(f"epsilon = {epsilon!r}: the mass ratio must be > 0 (%)")
    if c_t < 0:
        raise ValueError(f"c_t = {c_t!r}: must be >= 0 (N m s/rad)")
    if rpm <= 0:
        raise ValueError(f"rpm = {rpm!r}: must be > 0")
    eng = params.engine
    omega = rpm * 2.0 * math.pi / 60.0
    # the rotor absorber: I_r = m_t rho^2 in place of m_t L_t^2 (its field term is zero, see monodromy)
    length = params.nes.rotor_gyration if params.nes.absorber == "rotor" else params.nes.length
    m_t = epsilon / 100.0 * params.piston.mass          # as Params.m_t, for this epsilon
    delta = c_t / (m_t * length * length * omega)
    return delta, omega, eng.crank_radius, eng.conrod, eng.gravity, length, m_t


def monodromy(epsilon: float, c_t: float, rpm: float, params: Params, *, rtol: float = DEFAULT_RTOL,
              steps: int = DEFAULT_STEPS) -> FloquetResult:
    """The monodromy matrix and Floquet multipliers over one crank revolution.

    Parameters
    ----------
    epsilon : float
        Mass ratio ``100 m_t / (m_pis + m_pin)`` (%).
    c_t : float
        Torsion damping (N m s/rad), >= 0.
    rpm : float
        Engine speed (rpm); the period is ``T = 60 / rpm`` s.
    params : Params
        Supplies the crank radius, rod length, gravity, ``m_pis + m_pin`` and ``L_t``
        (``nes.mass_ratio``, ``nes.c_t``, ``nes.k_t`` and ``engine.rpm`` are not used).
    rtol : float, default 1e-10
        Relative agreement of ``max |mu|`` between two step doublings.
    steps : int, default 2048
        RK4 steps per revolution of the first pass (compared with half as many).

    Returns
    -------
    FloquetResult

    Raises
    ------
    ValueError
        Non-finite or out-of-range inputs.
    RuntimeError
        No convergence within ``MAX_DOUBLINGS`` doublings, or a determinant that misses
        Liouville's value by more than ``1e3 rtol`` (see ``FloquetResult.det_error``).
    """
    delta, omega, r, l, g, length, m_t = _system(epsilon, c_t, rpm, params)
    rotor = params.nes.absorber == "rotor"
    n = max(int(steps), 2)
    for _ in range(MAX_DOUBLINGS + 1):
        kap = _kappa_nodes(omega, r, l, g, length, n, params.engine.crank_offset - params.piston.pin_offset)
        if rotor:
            kap = kap * 0.0                            # a centroidal rotor feels no field: constant coefficients
        m_theta = _rk4_fundamental(delta, kap, 1)
        coarse = _rk4_fundamental(delta, kap, 2)       # n/2 steps on the same nodes
        mu = _eig2(m_theta)
        top = max(abs(mu[0]), abs(mu[1]))
        prev = max(abs(z) for z in _eig2(coarse))
        # RK4: the error of the fine result is about |fine - coarse| / 15
        if abs(top - prev) <= 15.0 * rtol * max(top, 1e-300):
            if not rotor:
                break
            # the rotor's top multiplier is exactly 1 at any step: converge its decaying one too
            low, low_prev = min(abs(z) for z in mu), min(abs(z) for z in _eig2(coarse))
            if abs(low - low_prev) <= 15.0 * rtol * max(low, 1e-300):
                break
        n *= 2
    else:
        raise RuntimeError(f"Floquet multipliers at epsilon {epsilon:g} %, c_t {c_t:g}, {rpm:g} rpm did not "
                           f"converge in {n // 2} RK4 steps")
    # crank angle -> time: gamma_dot = omega gamma'; the eigenvalues do not change
    scale = np.array([[1.0, 1.0 / omega], [omega, 1.0]])
    m_time = m_theta * scale
    mu = np.array(mu)
    det_exact = math.exp(-2.0 * math.pi * delta)        # = exp(-c_t T / (m_t L_t^2))
    # scaled by the size of the two products, not by det itself: with strong damping det M
    # is tiny (1e-10) while the entries are O(1), and rounding alone makes det M / det_exact - 1 large
    a, b, c, d = m_theta.ravel()
    det_error = float(abs(a * d - b * c - det_exact) / (abs(a * d) + abs(b * c)))
    if det_error > 1e3 * rtol:
        raise RuntimeError(f"monodromy at epsilon {epsilon:g} %, c_t {c_t:g}, {rpm:g} rpm: det M misses "
                           f"Liouville's exp(-c_t T/(m_t L_t^2)) by {det_error:.1e} (relative)")
    return FloquetResult(monodromy=m_time, multipliers=mu, max_multiplier=top, det_exact=det_exact,
                         det_error=det_error, error_estimate=abs(top - prev) / 15.0 / top, steps=n,
                         delta=delta, kappa_mean=0.0 if rotor else g / (length * omega * omega))


def multipliers(epsilon: float, c_t: float, rpm: float, params: Params, **kw) -> np.ndarray:
    """The two Floquet multipliers (complex, largest modulus first); see :func:`monodromy`."""
    return monodromy(epsilon, c_t, rpm, params, **kw).multipliers


def max_multiplier(epsilon: float, c_t: float, rpm: float, params: Params, **kw) -> float:
    """Largest Floquet multiplier modulus ``max |mu|`` (-) over one crank revolution.

    Above 1 a small pendulum swing grows from revolution to revolution (parametric
    instability); see :func:`monodromy` for the parameters.
    """
    return monodromy(epsilon, c_t, rpm, params, **kw).max_multiplier
