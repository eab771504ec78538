"""Conservative mechanical systems for NNM computation (docs/model.md s.7).

A system is described, apart from any solver, by its kinetic and potential energy::

    T(q, v) = 1/2 v^T M(q) v,        V(q),        f(q) = dV/dq

and the equations of motion that follow from Lagrange's equations::

    M(q) q'' + h(q, v) + f(q) = 0,   h_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) v_j v_k

For a constant mass matrix ``h = 0`` (Duffing, Kerschen 2-DOF, grounded pendulum); the piston
+ pendulum system has ``M(q)`` through ``cos(gamma)`` and so a centripetal ``h``. The solvers
(:mod:`.shooting`) use only :meth:`MechanicalSystem.acceleration` with its Jacobians and
:meth:`MechanicalSystem.energy`.

Subclasses implement, numbered as in scipy's ``OdeSolver`` contract:

1. ``dof_names`` (tuple of str, one per coordinate) and ``units`` (tuple, unit of each coordinate),
2. :meth:`internal_force` ``(q) -> (f, df_dq)`` and :meth:`potential` ``(q) -> V``,
3. for a configuration-dependent mass matrix: :meth:`mass`, :meth:`mass_derivative` and
   :meth:`inertial_force` (defaults: constant :attr:`mass_matrix`, no ``h``).
"""
from __future__ import annotations

import abc

import numpy as np


class MechanicalSystem(abc.ABC):
    """Interface of an undamped, unforced system ``M(q) q'' + h(q, q') + f(q) = 0``."""

    #: short name used by the CLI
    name: str = "system"
    #: one name and one unit per generalised coordinate
    dof_names: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    #: constant mass matrix (systems with ``M(q)`` override :meth:`mass` instead)
    mass_matrix: np.ndarray | None = None

    @property
    def n_dof(self) -> int:
        """Number of generalised coordinates."""
        return len(self.dof_names)

    # -- mechanics ---------------------------------------------------------------------
    def mass(self, q) -> np.ndarray:
        """Mass matrix ``M(q)``, shape (n, n)."""
        return np.asarray(self.mass_matrix, float)

    def mass_derivative(self, q) -> np.ndarray:
        """``dM/dq``, shape (n, n, n) with ``[:, :, k] = dM/dq_k`` (zero for constant ``M``)."""
        n = self.n_dof
        return np.zeros((n, n, n))

    def inertial_force(self, q, v):
        """Velocity-quadratic term ``h(q, v)`` and its Jacobians ``dh/dq``, ``dh/dv`` (zero by default)."""
        n = self.n_dof
        return np.zeros(n), np.zeros((n, n)), np.zeros((n, n))

    @abc.abstractmethod
    def internal_force(self, q):
        """Restoring force ``f = dV/dq`` and its Jacobian (the tangent stiffness), shapes (n,), (n, n)."""

    @abc.abstractmethod
    def potential(self, q) -> float:
        """Potential energy ``V(q)`` (J), with ``V(0) = 0`` at the equilibrium."""

    def kinetic(self, q, v) -> float:
        """Kinetic energy ``T = v^T M(q) v / 2`` (J)."""
        v = np.asarray(v, float)
        return 0.5 * v @ self.mass(q) @ v

    def energy(self, q, v) -> float:
        """Total mechanical energy ``T + V`` (J)."""
        return self.kinetic(q, v) + self.potential(q)

    def acceleration(self, q, v):
        """``a = -M^-1 (h + f)`` and its Jacobians ``da/dq``, ``da/dv``, shapes (n,), (n, n), (n, n).

        ``da/dq_k = -M^-1 (dM/dq_k a + dh/dq_k + df/dq_k)`` (product rule on ``M a = -(h + f)``).
        """
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        m = self.mass(q)
        f, df = self.internal_force(q)
        h, dh_dq, dh_dv = self.inertial_force(q, v)
        a = -np.linalg.solve(m, h + f)
        dm = self.mass_derivative(q)
        rhs_q = np.einsum("ijk,j->ik", dm, a) + dh_dq + df
        da_dq = -np.linalg.solve(m, rhs_q)
        da_dv = -np.linalg.solve(m, dh_dv)
        return a, da_dq, da_dv

    # -- linear limit --------------------------------------------------------------------
    def linear_modes(self):
        """Linear normal modes about ``q = 0``.

        Returns
        -------
        omega : ndarray, shape (n,)
            Natural angular frequencies (rad/s), ascending.
        shapes : ndarray, shape (n, n)
            Mass-normalised mode shapes as columns, each with its largest entry positive.
        """
        from scipy.linalg import eigh

        q0 = np.zeros(self.n_dof)
        k = self.internal_force(q0)[1]
        lam, phi = eigh(0.5 * (k + k.T), self.mass(q0))
        if np.any(lam <= 0):
            raise ValueError(f"{self.name}: the equilibrium q = 0 is not stable (eigenvalues {lam})")
        for j in range(phi.shape[1]):
            if phi[np.argmax(np.abs(phi[:, j])), j] < 0:
                phi[:, j] = -phi[:, j]
        return np.sqrt(lam), phi

    def parameters(self) -> dict:
        """The system's own parameters (for reports)."""
        return {}

    def describe(self) -> str:
        """One-line description for logs and reports (by default the system's name)."""
        return self.name
