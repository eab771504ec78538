"""Critical damping: the smallest c_t that keeps the linearised pendulum parametrically stable.

``c_t,crit(epsilon, rpm)`` is the smallest ``c_t >= 0`` with ``max |mu| <= 1``
(:func:`~pistones.models.floquet.max_multiplier`). Because the multipliers
depend on ``c_t / m_t`` only (docs/stability.md), ``c_t,crit`` is proportional to the mass
ratio at a given speed; the root is nevertheless found for each case, so that the
proportionality is a result and not an assumption.
"""
from __future__ import annotations

import math

from scipy.optimize import brentq

from pistones.models import Params

from .floquet import _system, max_multiplier

#: ``max |mu| <= 1 + STABLE_TOL`` counts as stable: an undamped pendulum whose multipliers
#: lie on the unit circle has ``|mu| = 1`` up to the integration error (about 1e-12)
STABLE_TOL = 1e-9
#: scan step in the dimensionless damping ``delta = c_t / (m_t L_t^2 omega)``
SCAN_STEP = 0.02
#: largest ``delta`` scanned before the case is reported as not stabilisable (NaN)
SCAN_MAX = 20.0


def is_stable(max_mu: float) -> bool:
    """``max |mu| <= 1`` within :data:`STABLE_TOL`."""
    return bool(max_mu <= 1.0 + STABLE_TOL)


def critical_damping(epsilon: float, rpm: float, params: Params, *, xtol: float = 1e-14,
                     scan_step: float = SCAN_STEP, scan_max: float = SCAN_MAX) -> float:
    """Smallest ``c_t`` (N m s/rad) with ``max |mu| <= 1`` at mass ratio ``epsilon`` (%) and ``rpm``.

    Method: if the undamped pendulum is already stable (``max |mu| <= 1 + STABLE_TOL`` at
    ``c_t = 0``, multipliers on the unit circle) the answer is 0. Otherwise ``c_t`` is
    scanned upwards in steps of ``scan_step`` in the dimensionless damping
    ``delta = c_t / (m_t L_t^2 omega)`` until the first stable value, and the crossing of
    ``max |mu| = 1`` inside that last step is found with Brent's method (:func:`scipy.optimize.brentq`,
    absolute tolerance ``xtol`` in N m s/rad). A stable window narrower than one scan step
    below the boundary would be missed; none is seen with the default parameters.

    Parameters
    ----------
    epsilon : float
        Mass ratio (%), > 0.
    rpm : float
        Engine speed (rpm), > 0.
    params : Params
        Engine geometry, gravity, piston mass and ``nes.length`` (see :func:`~.floquet.monodromy`).
    xtol : float, default 1e-14
        Absolute tolerance on ``c_t`` (N m s/rad).
    scan_step, scan_max : float
        Scan step and limit in ``delta`` (-).

    Returns
    -------
    float
        ``c_t,crit`` (N m s/rad); ``0.0`` when the undamped system is stable; NaN when no
        ``c_t`` up to ``delta = scan_max`` stabilises it.
    """
    _, omega, _, _, _, length, m_t = _system(epsilon, 0.0, rpm, params)
    c_scale = m_t * length * length * omega           # c_t of delta = 1 (N m s/rad)

    def excess(c):
        return max_multiplier(epsilon, c, rpm, params) - 1.0

    lo = 0.0
    if excess(lo) <= STABLE_TOL:
        return 0.0
    n = int(math.ceil(scan_max / scan_step))
    for i in range(1, n + 1):
        hi = i * scan_step * c_scale
        if excess(hi) <= 0.0:
            return float(brentq(excess, lo, hi, xtol=xtol, maxiter=200))
        lo = hi
    return math.nan
