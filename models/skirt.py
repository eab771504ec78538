"""Skirt geometry: pin and tilt from the skirt coordinates, corner penetrations, contact resultants.

docs/model.md s.1, s.3. Skirt top and bottom eccentricities ``e_t``, ``e_b`` (m, positive
towards TS); skirt length ``L_s``; the pin ``a`` below the skirt top::

    e_p = (1 - a/L_s) e_t + (a/L_s) e_b,     beta = (e_t - e_b)/L_s
    e_t = e_p + a beta,                      e_b = e_p - (L_s - a) beta
    d_A = e_t - c,  d_B = -e_t - c,  d_C = e_b - c,  d_D = -e_b - c      (corner penetrations)

Contact forces on the piston ``F_A = -f_A``, ``F_B = +f_B``, ``F_C = -f_C``, ``F_D = +f_D`` for
compressive magnitudes ``f``; their lateral sum and moment about the pin::

    sum F = -f_A + f_B - f_C + f_D,     M_c = (F_A + F_B) a - (F_C + F_D)(L_s - a)

Plain arithmetic on floats or numpy arrays, so the same functions serve the numba kernel
(:mod:`.equations`), the energy (:mod:`.energy`) and vectorised post-processing. The same
relations hold for rates and accelerations (they are linear).
"""
from __future__ import annotations


def pin_and_tilt(e_t, e_b, skirt_length, a):
    """Pin displacement ``e_p`` (m) and tilt ``beta`` (rad) from the skirt coordinates (m)."""
    return (1.0 - a / skirt_length) * e_t + (a / skirt_length) * e_b, (e_t - e_b) / skirt_length


def corner_from_pin(e_p, beta, skirt_length, a):
    """Skirt top and bottom ``(e_t, e_b)`` (m) from the pin displacement (m) and tilt (rad)."""
    return e_p + a * beta, e_p - (skirt_length - a) * beta


def corner_penetrations(e_t, e_b, clearance):
    """Corner penetrations ``d_A, d_B, d_C, d_D`` (m); positive means contact."""
    return e_t - clearance, -e_t - clearance, e_b - clearance, -e_b - clearance


def contact_resultants(f_a, f_b, f_c, f_d, skirt_length, a):
    """Lateral force (N, positive towards TS) and moment about the pin (N m) of the corner forces.

    ``f_*`` are the compressive magnitudes (N) at A (top-TS), B (top-ATS), C (bottom-TS), D (bottom-ATS).
    """
    return -f_a + f_b - f_c + f_d, (-f_a + f_b) * a - (-f_c + f_d) * (skirt_length - a)


def corner_motion(e_p, e_p_rate, e_p_acc, sin_beta, cos_beta, beta_rate, beta_acc, h):
    """Exact motion of a skirt point at height ``h`` above the pin of a rigid, tilted piston.

    The point moves laterally by ``e_p + h sin(beta)``; the rate and acceleration follow
    exactly (no small-angle step), as the Exudyn rigid body and minimal-coordinate models
    read their corners::

        e   = e_p + h sin(beta)
        e'  = e_p' + h cos(beta) beta'
        e'' = e_p'' + h (cos(beta) beta'' - sin(beta) beta'^2)

    ``sin_beta``, ``cos_beta`` are given (not the angle) so that the same arithmetic runs on
    floats, numpy arrays and ``exudyn.symbolic`` expressions without primitives. Units: m, m/s,
    m/s^2 (or per crank radian), rad/s, rad/s^2; ``h`` in m (``a`` for the top corner,
    ``a - L_s`` for the bottom one). :func:`corner_from_pin` is its small-angle form.
    """
    e = e_p + h * sin_beta
    e_rate = e_p_rate + h * cos_beta * beta_rate
    e_acc = e_p_acc + h * (cos_beta * beta_acc - sin_beta * beta_rate * beta_rate)
    return e, e_rate, e_acc
