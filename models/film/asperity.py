"""Greenwood-Tripp asperity contact: the statistical integrals and the asperity pressure.

For a film ratio ``Lambda = h / sigma`` (film thickness over composite roughness)::

    F_n(Lambda) = (2 pi)^-1/2 int_Lambda^inf (s - Lambda)^n exp(-s^2/2) ds
    p_a = (8 sqrt2 / 15) pi (n b s)^2 sqrt(s/b) E' F_5/2(Lambda)       asperity pressure (Pa)
    A_a / A = pi^2 (n b s)^2 F_2(Lambda)                              real-contact fraction

with the roughness group ``n b s`` (``friction.roughness_group``), the slope ratio ``s/b``
(``friction.slope_ratio``) and the reduced modulus ``E'`` (docs/model.md, friction and
lubricated skirt). ``F_2`` and ``F_5/2`` default to the paper's polynomial fits (its
eqs. 18-19), clipped at zero (they turn negative near their upper end) and zero for
``Lambda >= 4``; :func:`gt_integral` gives the exact integrals through the parabolic
cylinder function.

This module holds the one copy of the fits: the post-processed friction
(``pistones.analysis.friction``) and the Reynolds film (``pistones.models.film``) both
import them. :func:`gt_f52_scalar` and :func:`gt_f2_scalar` are the same fits for one
float, compiled with numba for the film kernel; below ``Lambda = 0`` (a nominal overlap of
skirt and liner, outside the fits' range) they continue the polynomials, which grow
monotonically and act as a stiff penalty.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["LAMBDA_FIT_MAX", "F2_FIT", "F52_FIT", "gt_integral", "gt_f2", "gt_f52",
           "gt_f2_scalar", "gt_f52_scalar", "asperity_pressure_coefficient", "reduced_modulus"]

#: Lambda from which the Greenwood-Tripp fits are zero (docs/model.md)
LAMBDA_FIT_MAX = 4.0

# Polynomial fits of the paper (eqs. 18-19), highest power first, for np.polyval.
F2_FIT = (-0.0018, 0.0281, -0.1728, 0.525, -0.8043, 0.5003)
F52_FIT = (-0.0046, 0.0574, -0.295, 0.7844, -1.0776, 0.6167)


def gt_integral(n, lam):
    """Exact Greenwood-Tripp integral ``F_n(Lambda)`` (dimensionless).

    Uses ``F_n(L) = Gamma(n+1) / sqrt(2 pi) exp(-L^2/4) D_{-n-1}(L)`` with the parabolic
    cylinder function ``D`` (scipy.special.pbdv), which follows from substituting
    ``s = L + t`` in the defining integral.

    Parameters
    ----------
    n : float
        Order (2 or 2.5 here).
    lam : array_like
        Film ratio Lambda >= 0.
    """
    from scipy.special import gamma, pbdv

    lam = np.asarray(lam, dtype=float)
    d, _ = pbdv(-n - 1.0, lam)
    return gamma(n + 1.0) / math.sqrt(2.0 * math.pi) * np.exp(-0.25 * lam * lam) * d


def _gt_fit(coeffs, lam):
    lam = np.asarray(lam, dtype=float)
    f = np.polyval(coeffs, lam)
    # The fits are for 0 <= Lambda < 4 and overshoot below zero near their upper end;
    # a negative asperity area or load has no meaning.
    return np.where(lam < LAMBDA_FIT_MAX, np.maximum(f, 0.0), 0.0)


def gt_f2(lam, asperity="paper"):
    """``F_2(Lambda)``: paper's fit eq. 18 (clipped at 0, zero for Lambda >= 4) or exact."""
    return gt_integral(2.0, lam) if asperity == "exact" else _gt_fit(F2_FIT, lam)


def gt_f52(lam, asperity="paper"):
    """``F_5/2(Lambda)``: paper's fit eq. 19 (clipped at 0, zero for Lambda >= 4) or exact."""
    return gt_integral(2.5, lam) if asperity == "exact" else _gt_fit(F52_FIT, lam)


_C2 = np.array(F2_FIT)
_C52 = np.array(F52_FIT)


@numba.njit(cache=True, inline="always")
def _horner_clipped(c, lam):
    if lam >= LAMBDA_FIT_MAX:
        return 0.0
    f = c[0]
    for k in range(1, c.shape[0]):
        f = f * lam + c[k]
    return f if f > 0.0 else 0.0


@numba.njit(cache=True)
def gt_f2_scalar(lam):
    """Compiled :func:`gt_f2` (paper's fit) for one float ``Lambda``."""
    return _horner_clipped(_C2, lam)


@numba.njit(cache=True)
def gt_f52_scalar(lam):
    """Compiled :func:`gt_f52` (paper's fit) for one float ``Lambda``."""
    return _horner_clipped(_C52, lam)


def reduced_modulus(e_mod, poisson):
    """``E' = E / (1 - nu^2)`` (Pa) for skirt and liner of the same material."""
    return e_mod / (1.0 - poisson * poisson)


def asperity_pressure_coefficient(roughness_group, slope_ratio, e_reduced):
    """``K = (8 sqrt2 / 15) pi (n b s)^2 sqrt(s/b) E'`` (Pa), so that ``p_a = K F_5/2(Lambda)``."""
    return (8.0 * math.sqrt(2.0) / 15.0) * math.pi * roughness_group**2 * math.sqrt(slope_ratio) * e_reduced
