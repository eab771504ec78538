"""Greenwood-Tripp asperity contact: the statistical integrals and the asperity pressure.

For a film ratio ``Lambda = h / sigma`` (film thickness over composite roughness)::

    F_n(Lambda) = (2 pi)^-1/2 int_Lambda^inf (s - Lambda)^n exp(-s^2/2) ds
    p_a = (8 sqrt2 / 15) pi (n b s)^2 sqrt(s/b) E' F_5/2(Lambda)       asperity pressure (Pa)
    A_a / A = pi^2 (n b s)^2 F_2(Lambda)                              real-contact fraction

with the roughness group ``n b s`` (``friction.roughness_group``), the slope ratio ``s/b``
(``friction.slope_ratio``) and the reduced modulus ``E'`` (docs/model.md, friction and
lubricated skirt). ``F_2`` and ``F_5/2`` default to the paper's polynomial fits (its
eqs. 18-19) on ``Lambda <= 1.5`` (``LAMBDA_FIT_JOIN``, where both follow the exact integrals
to about 10 %) and, from there to ``Lambda = 4`` (``LAMBDA_FIT_MAX``), continue as the shape
of the exact integral, scaled to the fit at the join and shifted to vanish at 4::

    F_n(Lambda) = F_n,fit(1.5) (E_n(Lambda) - E_n(4)) / (E_n(1.5) - E_n(4)),  1.5 <= Lambda < 4

with ``E_n`` the exact integral; zero for ``Lambda >= 4``. So both functions are positive on
the same range ``Lambda < 4`` and vanish together (issue 22: the raw polynomials cross zero
at ``Lambda`` 2.06 (``F_2``) and 3.58 (``F_5/2``), which gave asperity load with zero
asperity area in between, and ``F_5/2`` rose again past 2.5). The join is continuous in
value. :func:`gt_integral` gives the exact integrals through the parabolic cylinder function.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["LAMBDA_FIT_MAX", "LAMBDA_FIT_JOIN", "F2_FIT", "F52_FIT", "gt_integral", "gt_f2", "gt_f52",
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


#: Lambda up to which the paper's polynomials are used as they are (both fits follow the exact
#: integrals to about 10 % there); beyond it both continue as the exact integral's shape
LAMBDA_FIT_JOIN = 1.5
_TAIL_N = 2501


def _tail_table(n):
    # g(L) = (F_n(L) - F_n(4)) / (F_n(L_j) - F_n(4)) on [L_j, 4]: 1 at the join, 0 at 4, decreasing
    lam = np.linspace(LAMBDA_FIT_JOIN, LAMBDA_FIT_MAX, _TAIL_N)
    e = gt_integral(n, lam)
    return (e - e[-1]) / (e[0] - e[-1])


_C2 = np.array(F2_FIT)
_C52 = np.array(F52_FIT)
_T2 = _tail_table(2.0)
_T52 = _tail_table(2.5)


@numba.njit(cache=True, inline="always")
def _fit_tail(c, tab, lam):
    if lam >= LAMBDA_FIT_MAX:
        return 0.0
    x = lam if lam < LAMBDA_FIT_JOIN else LAMBDA_FIT_JOIN
    f = c[0]
    for k in range(1, c.shape[0]):
        f = f * x + c[k]
    if lam <= LAMBDA_FIT_JOIN:
        return f
    # the exact integral's shape, scaled to the fit at the join (linear in a fine table)
    s = (lam - LAMBDA_FIT_JOIN) / (LAMBDA_FIT_MAX - LAMBDA_FIT_JOIN) * (tab.shape[0] - 1)
    i = int(s)
    if i >= tab.shape[0] - 1:
        return 0.0
    w = s - i
    return f * ((1.0 - w) * tab[i] + w * tab[i + 1])


@numba.njit(cache=True)
def _fit_array(c, tab, lam, out):
    for k in range(lam.shape[0]):
        out[k] = _fit_tail(c, tab, lam[k])


def _gt_fit(c, tab, lam):
    lam = np.asarray(lam, dtype=float)
    flat = np.ascontiguousarray(lam.ravel())
    out = np.empty(flat.shape)
    _fit_array(c, tab, flat, out)
    return out.reshape(lam.shape) if lam.ndim else float(out[0])


def gt_f2(lam, asperity="paper"):
    """``F_2(Lambda)``: the paper's fit eq. 18 on the common range (see the module) or exact."""
    return gt_integral(2.0, lam) if asperity == "exact" else _gt_fit(_C2, _T2, lam)


def gt_f52(lam, asperity="paper"):
    """``F_5/2(Lambda)``: the paper's fit eq. 19 on the common range (see the module) or exact."""
    return gt_integral(2.5, lam) if asperity == "exact" else _gt_fit(_C52, _T52, lam)


@numba.njit(cache=True)
def gt_f2_scalar(lam):
    """Compiled :func:`gt_f2` (paper's fit, common range) for one float ``Lambda``."""
    return _fit_tail(_C2, _T2, lam)


@numba.njit(cache=True)
def gt_f52_scalar(lam):
    """Compiled :func:`gt_f52` (paper's fit, common range) for one float ``Lambda``."""
    return _fit_tail(_C52, _T52, lam)


def reduced_modulus(e_mod, poisson):
    """``E' = E / (1 - nu^2)`` (Pa) for skirt and liner of the same material."""
    return e_mod / (1.0 - poisson * poisson)


def asperity_pressure_coefficient(roughness_group, slope_ratio, e_reduced):
    """``K = (8 sqrt2 / 15) pi (n b s)^2 sqrt(s/b) E'`` (Pa), so that ``p_a = K F_5/2(Lambda)``."""
    return (8.0 * math.sqrt(2.0) / 15.0) * math.pi * roughness_group**2 * math.sqrt(slope_ratio) * e_reduced
