"""Reference forced / parametrically excited oscillators for :mod:`pistones.nnm.forced` (checks, docs).

Each offers the one-period flow with its exact variational equations (``flow_jac``) for
:class:`~pistones.nnm.forced.ForcedOrbitProblem`, integrated by scipy's DOP853:

- :class:`ForcedDuffing`: ``x'' + c x' + k x + alpha x^3 = F cos(omega t)``, parameter ``omega``
  (period ``2 pi / omega``); its first-order harmonic balance :meth:`ForcedDuffing.hb_omega` and
  fold points :meth:`ForcedDuffing.hb_folds`.
- :class:`DampedMathieu`: ``x'' + c x' + (delta + eps cos t) x + alpha x^3 = 0``, parameter
  ``delta`` (period ``2 pi``); with ``alpha != 0`` a period-2 (4 pi) orbit bifurcates from the
  trivial one at each transition curve of the first tongue, and ``F(z) = -z`` on it (the
  equation is odd in ``x``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp


def _flow_jac(rhs_jac, z0, t_end, rtol, n_params=1):
    """Integrate ``z' = f(t, z)`` with ``Phi' = A Phi`` and ``s' = A s + df/dp`` over ``[0, t_end]``."""
    n = len(z0)

    def rhs(t, w):
        f, a, fp = rhs_jac(t, w[:n])
        phi = w[n:n + n * n].reshape(n, n)
        s = w[n + n * n:]
        return np.concatenate([f, (a @ phi).ravel(), a @ s + fp])

    w0 = np.concatenate([z0, np.eye(n).ravel(), np.zeros(n)])
    sol = solve_ivp(rhs, (0.0, t_end), w0, method="DOP853", rtol=rtol, atol=rtol * 1e-3)
    if not sol.success:
        raise FloatingPointError(sol.message)
    w = sol.y[:, -1]
    return w[:n], w[n:n + n * n].reshape(n, n), w[n + n * n:]


@dataclass(frozen=True)
class ForcedDuffing:
    """``x'' + c x' + k x + alpha x^3 = F cos(omega t)``; the flow is over one forcing period ``2 pi / omega``."""

    c: float = 0.05
    k: float = 1.0
    alpha: float = 0.05
    force: float = 0.1
    rtol: float = 1e-12

    def _rhs_jac(self, omega, t, z, with_period: bool):
        x, v = z
        tau = 2.0 * math.pi / omega
        f = np.array([v, self.force * math.cos(omega * t) - self.c * v - self.k * x - self.alpha * x ** 3])
        a = np.array([[0.0, 1.0], [-self.k - 3.0 * self.alpha * x * x, -self.c]])
        fp = np.array([0.0, -self.force * t * math.sin(omega * t)])
        return f, a, fp, tau

    def flow(self, z0, omega: float) -> np.ndarray:
        """State after one forcing period from ``z0 = (x, x')`` at forcing frequency ``omega``."""
        return self.flow_jac(z0, omega)[0]

    def flow_jac(self, z0, omega: float):
        """``(z(T), dz(T)/dz0, dz(T)/domega)``; ``T = 2 pi / omega`` moves with ``omega`` (in ``dz/domega``)."""
        tau = 2.0 * math.pi / omega

        def rj(t, z):
            f, a, fp, _ = self._rhs_jac(omega, t, z, False)
            return f, a, fp

        z, phi, s = _flow_jac(rj, np.asarray(z0, float), tau, self.rtol)
        f_end = self._rhs_jac(omega, tau, z, False)[0]
        return z, phi, s + f_end * (-tau / omega)          # d(end time)/domega = -T/omega

    def samples(self, z0, omega: float, n: int = 256) -> np.ndarray:
        """``x`` at ``n`` evenly spaced times over one period from ``z0``."""
        tau = 2.0 * math.pi / omega

        def f(t, z):
            return self._rhs_jac(omega, t, z, False)[0]

        t = np.linspace(0.0, tau, n, endpoint=False)
        return solve_ivp(f, (0.0, tau), np.asarray(z0, float), method="DOP853", rtol=self.rtol,
                         atol=self.rtol * 1e-3, t_eval=t).y[0]

    def hb_omega(self, amplitude: float) -> tuple[float, float]:
        """First-order harmonic balance: the two forcing frequencies of response amplitude ``A``
        (``[(k - w^2 + 3/4 alpha A^2)^2 + (c w)^2] A^2 = F^2``); NaN where there is none."""
        a = amplitude
        kk = self.k + 0.75 * self.alpha * a * a
        # w^4 + (c^2 - 2 kk) w^2 + kk^2 - F^2/A^2 = 0
        b = self.c ** 2 - 2.0 * kk
        cc = kk * kk - (self.force / a) ** 2
        disc = b * b - 4.0 * cc
        if disc < 0:
            return math.nan, math.nan
        roots = [(-b - math.sqrt(disc)) / 2.0, (-b + math.sqrt(disc)) / 2.0]
        return tuple(math.sqrt(r) if r > 0 else math.nan for r in roots)

    def hb_folds(self) -> np.ndarray:
        """Forcing frequencies of the harmonic-balance response curve's folds (turning points in omega), ascending."""
        from scipy.optimize import brentq

        amps = np.linspace(1e-3, 20.0, 40001)
        w_hi = np.array([self.hb_omega(a)[1] for a in amps])
        ok = np.isfinite(w_hi)
        a, w = amps[ok], w_hi[ok]
        d = np.diff(w)
        idx = np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1])) + 1
        folds = []
        for i in idx:
            g = lambda aa: (self.hb_omega(aa + 1e-7)[1] - self.hb_omega(aa - 1e-7)[1])   # noqa: E731
            try:
                root = brentq(g, a[i - 1], a[i + 1], xtol=1e-12)
            except ValueError:
                root = a[i]
            folds.append(self.hb_omega(root)[1])
        return np.sort(np.array(folds))


@dataclass(frozen=True)
class DampedMathieu:
    """``x'' + c x' + (delta + eps cos t) x + alpha x^3 = 0``; the flow is over one period ``2 pi``, parameter ``delta``."""

    c: float = 0.02
    eps: float = 0.2
    rtol: float = 1e-12
    alpha: float = 0.0

    def flow(self, z0, delta: float) -> np.ndarray:
        """State after ``2 pi`` from ``z0`` at ``delta``."""
        return self.flow_jac(z0, delta)[0]

    def flow_jac(self, z0, delta: float):
        """``(z(2 pi), monodromy, dz/ddelta)``."""
        def rj(t, z):
            k = delta + self.eps * math.cos(t)
            x = z[0]
            return (np.array([z[1], -self.c * z[1] - k * x - self.alpha * x ** 3]),
                    np.array([[0.0, 1.0], [-k - 3.0 * self.alpha * x * x, -self.c]]), np.array([0.0, -x]))

        return _flow_jac(rj, np.asarray(z0, float), 2.0 * math.pi, self.rtol)


__all__ = ["ForcedDuffing", "DampedMathieu"]
