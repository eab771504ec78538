"""Textbook conservative systems with known NNMs (for verification and examples).

Duffing oscillator (unit mass)::

    x'' + k x + k3 x^3 = 0,   V = k x^2/2 + k3 x^4/4
    T = 4 K(m) / sqrt(k + k3 A^2),  m = k3 A^2 / (2 (k + k3 A^2))   (amplitude A, K = ellipk)

Plane pendulum (unit m L^2, ``omega0^2 = g/L``)::

    theta'' + omega0^2 sin(theta) = 0,   V = omega0^2 (1 - cos theta)
    T = 4 K(sin^2(theta_max/2)) / omega0

Kerschen et al. (2009) 2-DOF benchmark: unit masses, unit springs ground-1, 1-2, 2-ground,
cubic spring ``k3`` from mass 1 to ground::

    x1'' + (2 x1 - x2) + k3 x1^3 = 0
    x2'' + (2 x2 - x1)           = 0
    linear modes: omega = 1 (in phase), sqrt(3) (out of phase) rad/s

Reference: G. Kerschen, M. Peeters, J.C. Golinval, A.F. Vakakis, "Nonlinear normal modes,
Part I: A useful framework for the structural dynamicist", Mech. Syst. Signal Process. 23
(2009) 170-194.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ellipk

from pistones.nnm.system import MechanicalSystem


@dataclass(frozen=True)
class Duffing(MechanicalSystem):
    """Unit-mass Duffing oscillator; ``k`` (N/m), ``k3`` (N/m^3)."""

    k: float = 1.0
    k3: float = 0.5

    name = "duffing"
    dof_names = ("x",)
    units = ("m",)

    def __post_init__(self):
        if not self.k > 0 or not self.k3 >= 0:
            raise ValueError(f"duffing needs k > 0 and k3 >= 0, got k = {self.k!r}, k3 = {self.k3!r}")

    @property
    def mass_matrix(self):
        """Unit mass, shape (1, 1)."""
        return np.eye(1)

    def internal_force(self, q):
        """Restoring force ``k x + k3 x^3`` (N) and its tangent stiffness ``k + 3 k3 x^2`` (N/m)."""
        x = q[0]
        return np.array([self.k * x + self.k3 * x**3]), np.array([[self.k + 3 * self.k3 * x**2]])

    def potential(self, q):
        """Potential energy ``k x^2/2 + k3 x^4/4`` (J)."""
        x = q[0]
        return 0.5 * self.k * x**2 + 0.25 * self.k3 * x**4

    def parameters(self):
        """``{"k": k, "k3": k3}``."""
        return {"k": self.k, "k3": self.k3}

    def exact_period(self, amplitude):
        """Exact period (s) for amplitude ``A`` (elliptic integral, module docstring)."""
        a2 = np.asarray(amplitude, float) ** 2
        w2 = self.k + self.k3 * a2
        return 4.0 * ellipk(self.k3 * a2 / (2.0 * w2)) / np.sqrt(w2)


@dataclass(frozen=True)
class Pendulum(MechanicalSystem):
    """Plane pendulum with ``m L^2 = 1``; ``omega0_sq = g/L`` (1/s^2)."""

    omega0_sq: float = 1.0

    name = "pendulum"
    dof_names = ("theta",)
    units = ("rad",)

    def __post_init__(self):
        if not self.omega0_sq > 0:
            raise ValueError(f"pendulum needs omega0_sq > 0, got {self.omega0_sq!r}")

    @property
    def mass_matrix(self):
        """Unit inertia ``m L^2 = 1``, shape (1, 1)."""
        return np.eye(1)

    @property
    def separatrix_energy(self) -> float:
        """``2 omega0^2`` (J per unit inertia): above it the pendulum rotates and the branch ends."""
        return 2.0 * self.omega0_sq

    def internal_force(self, q):
        """Restoring torque ``omega0^2 sin(theta)`` and its derivative ``omega0^2 cos(theta)`` (per unit inertia)."""
        th = q[0]
        return np.array([self.omega0_sq * np.sin(th)]), np.array([[self.omega0_sq * np.cos(th)]])

    def potential(self, q):
        """Potential energy ``omega0^2 (1 - cos theta)`` (per unit inertia)."""
        return self.omega0_sq * (1.0 - np.cos(q[0]))

    def parameters(self):
        """``{"omega0_sq": omega0_sq}``."""
        return {"omega0_sq": self.omega0_sq}

    def exact_period(self, amplitude):
        """Exact period (s) for maximum angle ``theta_max`` (rad)."""
        return 4.0 * ellipk(np.sin(0.5 * np.asarray(amplitude, float)) ** 2) / np.sqrt(self.omega0_sq)


@dataclass(frozen=True)
class Kerschen2DOF(MechanicalSystem):
    """The Kerschen et al. (2009) 2-DOF benchmark (module docstring); ``k3`` (N/m^3)."""

    k3: float = 0.5

    name = "kerschen2dof"
    dof_names = ("x1", "x2")
    units = ("m", "m")

    def __post_init__(self):
        if not self.k3 >= 0:
            raise ValueError(f"kerschen2dof needs k3 >= 0, got {self.k3!r}")

    @property
    def mass_matrix(self):
        """Unit masses, shape (2, 2)."""
        return np.eye(2)

    def internal_force(self, q):
        """Spring forces ``(2 x1 - x2 + k3 x1^3, 2 x2 - x1)`` (N) and the tangent stiffness (N/m)."""
        x1, x2 = q
        f = np.array([2 * x1 - x2 + self.k3 * x1**3, 2 * x2 - x1])
        k = np.array([[2 + 3 * self.k3 * x1**2, -1.0], [-1.0, 2.0]])
        return f, k

    def potential(self, q):
        """Potential energy of the three linear springs and the cubic one (J)."""
        x1, x2 = q
        return 0.5 * (x1**2 + (x2 - x1) ** 2 + x2**2) + 0.25 * self.k3 * x1**4

    def parameters(self):
        """``{"k3": k3}``."""
        return {"k3": self.k3}
