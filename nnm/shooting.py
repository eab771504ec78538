"""Shooting residual for the periodic orbits (NNMs) of a conservative system.

First-order form ``z = (q, v)``, ``z' = F(z) = (v, a(q, v))`` with ``a`` from
:meth:`MechanicalSystem.acceleration`. A periodic orbit of period ``T`` through ``z0`` solves
(Peeters et al. 2009, Eqs. 8-10)::

    H(z0, T) = z(T; z0) - z0 = 0                       (2n equations)
    dH/dz0 = Phi(T) - I,   dH/dT = F(z(T))              (Phi: monodromy matrix)
    Phi' = DF(z) Phi,  Phi(0) = I                       (variational equations)

and a phase condition ``v0_j = 0`` (the orbit starts at a turning point of coordinate ``j``)
removes the time-shift freedom. Energy conservation makes one row of ``H`` redundant, so the
2n+1 equations in 2n+1 unknowns have rank 2n and their solutions form the one-parameter
family (the branch) that :mod:`.continuation` follows.

The unknowns are scaled so that all are of order one near the starting point: coordinates by
a per-DOF length ``s`` (the linear mode shape at the starting amplitude), velocities by
``s * omega_ref`` and the period by ``2 pi / omega_ref``::

    x = (q0 / s, v0 / (s omega_ref), T omega_ref / (2 pi))

The monodromy matrix and its Floquet multipliers (its eigenvalues) are invariant under this
diagonal scaling, up to a similarity transform.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from pistones.nnm.system import MechanicalSystem


@dataclass(frozen=True)
class ShootingOptions:
    """Integration settings of the shooting residual.

    Attributes
    ----------
    rtol : float
        Relative tolerance of ``solve_ivp`` (DOP853) on the state and the monodromy matrix.
    atol_rel : float
        Absolute tolerance relative to the current amplitude ``max|x[:2n]|`` (scaled state).
    method : str
        scipy integrator; DOP853 (8th order) for the tight tolerances periods need. An
        implicit method ("Radau", "BDF") gets the Jacobian ``blockdiag(DF, DF (x) I)`` of the
        state + variational system (the term from ``d DF/dz`` is left out: it only slows the
        simplified Newton iteration, the error control is unaffected). For the piston (kHz
        liner modes under the 2 Hz pendulum mode) the implicit methods are slower: the liner
        modes are oscillatory, not decaying, and the error control resolves them anyway.
    compiled : bool
        If the system offers ``compiled_acceleration`` (a numba kernel, e.g. the piston) and
        ``method`` is DOP853: state + variational equations as one numba function, integrated
        by scipy's DOP853 (``scipy.integrate.ode("dop853")``, Hairer & Wanner's code, the
        method that ``solve_ivp``'s DOP853 ports to Python). Same method and tolerances;
        ``solve_ivp``'s per-step Python overhead (~120 us a step, 6e5 calls a piston shot)
        would otherwise cost 3.5 x the time. The absolute tolerance is then one number,
        ``atol_rel * max|y0|``, for state and monodromy alike.
    """

    rtol: float = 1e-11
    atol_rel: float = 1e-12
    method: str = "DOP853"
    compiled: bool = True
    #: ``stop() -> bool``, asked after every accepted step of a compiled shot: true ends the
    #: shot with KeyboardInterrupt. A Ctrl-C inside the Fortran integrator's Python callback
    #: is otherwise held back until the whole shot ends (minutes for the piston); the command
    #: line passes its interrupt flag (``pistones.analysis.interrupt.interrupted``).
    stop: object = field(default=None, compare=False)

    def __post_init__(self):
        if not 0 < self.rtol < 1:
            raise ValueError(f"rtol = {self.rtol!r}: must lie in (0, 1)")
        if not self.atol_rel > 0:
            raise ValueError(f"atol_rel = {self.atol_rel!r}: must be > 0")


@dataclass(frozen=True)
class ShotResult:
    """One integration over a trial period.

    Attributes
    ----------
    z_end : ndarray, shape (2n,)
        Scaled state after one trial period.
    monodromy : ndarray, shape (2n, 2n)
        ``d z_end / d z0`` in scaled variables.
    rate_end : ndarray, shape (2n,)
        Scaled vector field at ``z_end`` (per unit scaled time).
    nfev : int
    """

    z_end: np.ndarray
    monodromy: np.ndarray
    rate_end: np.ndarray
    nfev: int


@dataclass
class ShootingProblem:
    """Shooting residual of one system in scaled unknowns (see the module docstring).

    Parameters
    ----------
    system : MechanicalSystem
    scale : ndarray, shape (n,)
        Characteristic displacement of each coordinate (its unit), > 0.
    omega_ref : float
        Reference angular frequency (rad/s), usually the linear mode's.
    phase_dof : int
        Coordinate whose velocity is zero at ``t = 0``.
    options : ShootingOptions
    """

    system: MechanicalSystem
    scale: np.ndarray
    omega_ref: float
    phase_dof: int
    options: ShootingOptions = field(default_factory=ShootingOptions)
    nfev: int = 0
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.scale = np.asarray(self.scale, float)
        n = self.system.n_dof
        if self.scale.shape != (n,) or np.any(self.scale <= 0):
            raise ValueError(f"scale must be {n} positive numbers, got {self.scale}")
        if not (0 <= self.phase_dof < n):
            raise ValueError(f"phase_dof = {self.phase_dof}: must lie in [0, {n})")
        m0 = self.system.mass_matrix
        # a constant mass matrix is inverted once: the RHS is then a matrix product
        self._minv = None if m0 is None else np.linalg.inv(np.asarray(m0, float))

    # -- unit conversion -----------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of degrees of freedom of the system."""
        return self.system.n_dof

    def to_physical(self, x):
        """``(q0, v0, T)`` in the system's units and seconds from scaled unknowns ``x``."""
        x = np.asarray(x, float)
        n = self.n
        q0 = x[:n] * self.scale
        v0 = x[n:2 * n] * self.scale * self.omega_ref
        period = 2.0 * math.pi * x[2 * n] / self.omega_ref
        return q0, v0, period

    def to_scaled(self, q0, v0, period):
        """Scaled unknowns ``x`` from ``(q0, v0, T)`` in the system's units and seconds (inverse of :meth:`to_physical`)."""
        return np.concatenate([np.asarray(q0, float) / self.scale,
                               np.asarray(v0, float) / (self.scale * self.omega_ref),
                               [period * self.omega_ref / (2.0 * math.pi)]])

    # -- vector field in scaled time s = omega_ref t -----------------------------------------
    def _accel(self, q, v):
        if self._minv is not None:
            f, df = self.system.internal_force(q)
            return -self._minv @ f, -self._minv @ df, np.zeros((self.n, self.n))
        return self.system.acceleration(q, v)

    def _field(self, y, with_jac):
        n, s, w = self.n, self.scale, self.omega_ref
        q = y[:n] * s
        v = y[n:2 * n] * s * w
        a, da_dq, da_dv = self._accel(q, v)
        rate = np.concatenate([y[n:2 * n], a / (s * w * w)])
        if not with_jac:
            return rate, None
        jac = np.zeros((2 * n, 2 * n))
        jac[:n, n:] = np.eye(n)
        jac[n:, :n] = (da_dq * s[None, :]) / (s[:, None] * w * w)
        jac[n:, n:] = (da_dv * s[None, :]) / (s[:, None] * w)
        return rate, jac

    def shoot(self, y0, tau) -> ShotResult:
        """Integrate state and variational equations over scaled time ``2 pi tau``."""
        n2 = 2 * self.n
        key = (np.asarray(y0, float).tobytes(), float(tau))
        if key in self._cache:
            return self._cache[key]
        if self._use_compiled():
            return self._shoot_compiled(y0, tau, key)

        def rhs(_t, w):
            rate, jac = self._field(w[:n2], True)
            return np.concatenate([rate, (jac @ w[n2:].reshape(n2, n2)).ravel()])

        kw = {}
        if self.options.method in ("Radau", "BDF", "LSODA"):
            def jac_fun(_t, w):
                dfz = self._field(w[:n2], True)[1]
                jac = np.zeros((n2 + n2 * n2, n2 + n2 * n2))
                jac[:n2, :n2] = dfz
                jac[n2:, n2:] = np.kron(dfz, np.eye(n2))  # vec(DF Phi), row-major
                return jac
            kw["jac"] = jac_fun

        amp = max(float(np.max(np.abs(y0))), 1e-300)
        atol = np.concatenate([np.full(n2, self.options.atol_rel * amp),
                               np.full(n2 * n2, self.options.atol_rel)])
        w0 = np.concatenate([np.asarray(y0, float), np.eye(n2).ravel()])
        sol = solve_ivp(rhs, (0.0, 2.0 * math.pi * tau), w0, method=self.options.method,
                        rtol=self.options.rtol, atol=atol, **kw)
        if not sol.success:
            raise FloatingPointError(f"shooting integration failed: {sol.message}")
        w_end = sol.y[:, -1]
        z_end = w_end[:n2]
        shot = ShotResult(z_end, w_end[n2:].reshape(n2, n2), self._field(z_end, False)[0], sol.nfev)
        self.nfev += sol.nfev
        self._cache.clear()  # keep only the latest shot (continuation asks for it twice)
        self._cache[key] = shot
        return shot

    def _use_compiled(self) -> bool:
        return (self.options.compiled and self.options.method == "DOP853"
                and getattr(self.system, "compiled_acceleration", None) is not None)

    def _shoot_compiled(self, y0, tau, key) -> ShotResult:
        from scipy.integrate import ode

        n2 = 2 * self.n
        kernel, consts = self.system.compiled_acceleration
        field_fn = _compiled_field(kernel)
        s, w = self.scale.copy(), float(self.omega_ref)
        count = [0]

        def rhs(_t, z):
            count[0] += 1
            return field_fn(z, s, w, consts)

        y0 = np.asarray(y0, float)
        amp = max(float(np.max(np.abs(y0))), 1e-300)
        solver = ode(rhs).set_integrator("dop853", rtol=self.options.rtol, atol=self.options.atol_rel * amp,
                                         nsteps=10**8)
        stop, stopped = self.options.stop, [False]
        if stop is not None:
            def solout(_t, _z):                     # after every accepted step: -1 ends the integration
                if stop():
                    stopped[0] = True
                    return -1
                return 0

            solver.set_solout(solout)
        solver.set_initial_value(np.concatenate([y0, np.eye(n2).ravel()]), 0.0)
        w_end = solver.integrate(2.0 * math.pi * tau)
        if stopped[0]:
            raise KeyboardInterrupt
        if not solver.successful():
            raise FloatingPointError(f"shooting integration failed (dop853 status {solver.get_return_code()})")
        z_end = w_end[:n2]
        rate_end = field_fn(z_end, s, w, consts)
        shot = ShotResult(z_end, w_end[n2:].reshape(n2, n2), rate_end, count[0])
        self.nfev += count[0]
        self._cache.clear()
        self._cache[key] = shot
        return shot

    # -- residuals -----------------------------------------------------------------------
    def residual(self, x):
        """Periodicity + phase residual and its Jacobian, shapes (2n+1,), (2n+1, 2n+1)."""
        n2 = 2 * self.n
        x = np.asarray(x, float)
        y0, tau = x[:n2], x[n2]
        shot = self.shoot(y0, tau)
        r = np.empty(n2 + 1)
        r[:n2] = shot.z_end - y0
        r[n2] = y0[self.n + self.phase_dof]
        jac = np.zeros((n2 + 1, n2 + 1))
        jac[:n2, :n2] = shot.monodromy - np.eye(n2)
        jac[:n2, n2] = 2.0 * math.pi * shot.rate_end
        jac[n2, self.n + self.phase_dof] = 1.0
        return r, jac

    def energy(self, x) -> float:
        """Total mechanical energy (J) of the initial state that the scaled unknowns ``x`` describe."""
        q0, v0, _ = self.to_physical(x)
        return float(self.system.energy(q0, v0))

    def energy_gradient(self, x) -> np.ndarray:
        """``dE/dx`` (J per scaled unknown), shape (2n+1,)."""
        q0, v0, _ = self.to_physical(x)
        m = self.system.mass(q0)
        f, _ = self.system.internal_force(q0)
        dm = self.system.mass_derivative(q0)
        de_dq = f + 0.5 * np.einsum("ijk,i,j->k", dm, v0, v0)
        de_dv = m @ v0
        g = np.zeros(2 * self.n + 1)
        g[:self.n] = de_dq * self.scale
        g[self.n:2 * self.n] = de_dv * self.scale * self.omega_ref
        return g

    def energy_residual(self, target: float):
        """Residual with ``(E - target)/target = 0`` appended: fixes one point of the branch."""

        def fun(x):
            r, jac = self.residual(x)
            re = (self.energy(x) - target) / target
            return np.append(r, re), np.vstack([jac, self.energy_gradient(x) / target])

        return fun

    # -- results -------------------------------------------------------------------------
    def floquet(self, x) -> np.ndarray:
        """Floquet multipliers (eigenvalues of the monodromy matrix), sorted by modulus."""
        n2 = 2 * self.n
        shot = self.shoot(np.asarray(x, float)[:n2], float(x[n2]))
        mu = np.linalg.eigvals(shot.monodromy)
        return mu[np.argsort(np.abs(mu))]


_COMPILED_FIELDS: dict = {}


def _compiled_field(kernel):
    """numba field ``(z, scale, omega_ref, constants) -> z'`` of the scaled state (+ variational equations).

    ``z`` holds the scaled state ``y`` (2n) and, if longer, the row-major monodromy ``Phi``
    (2n x 2n); the same scaling as :meth:`ShootingProblem._field`. One compilation per kernel.
    """
    if kernel in _COMPILED_FIELDS:
        return _COMPILED_FIELDS[kernel]
    from numba import njit

    @njit(cache=False)
    def field(z, s, om, c):
        n = s.size
        n2 = 2 * n
        q = z[:n] * s
        v = z[n:n2] * s * om
        a, dq, dv = kernel(q, v, c)
        out = np.empty(z.size)
        jac = np.zeros((n2, n2))
        for i in range(n):
            out[i] = z[n + i]
            out[n + i] = a[i] / (s[i] * om * om)
            jac[i, n + i] = 1.0
            for j in range(n):
                jac[n + i, j] = dq[i, j] * s[j] / (s[i] * om * om)
                jac[n + i, n + j] = dv[i, j] * s[j] / (s[i] * om)
        if z.size > n2:  # Phi' = DF Phi
            for i in range(n2):
                for b in range(n2):
                    acc = 0.0
                    for k in range(n2):
                        acc += jac[i, k] * z[n2 + k * n2 + b]
                    out[n2 + i * n2 + b] = acc
        return out[:z.size] if z.size > n2 else out[:n2]

    _COMPILED_FIELDS[kernel] = field
    return field


def linear_start(system: MechanicalSystem, mode: int, energy: float):
    """Initial state on linear mode ``mode`` (0-based) with total energy ``energy`` (J).

    Returns
    -------
    q0, v0, period, scale, omega, phase_dof
        Start state at rest at maximum displacement; ``scale`` is ``|q0|`` floored at 1e-3 of
        its largest entry (so coordinates that the mode leaves at rest keep a finite scale).
    """
    omega, phi = system.linear_modes()
    if not 0 <= mode < system.n_dof:
        raise ValueError(f"mode {mode + 1} does not exist: the system has {system.n_dof} modes")
    w = omega[mode]
    amp = math.sqrt(2.0 * energy) / w  # E = 1/2 w^2 A^2 for a mass-normalised shape
    q0 = amp * phi[:, mode]
    big = np.max(np.abs(q0))
    scale = np.maximum(np.abs(q0), 1e-3 * big)
    phase_dof = int(np.argmax(np.abs(phi[:, mode]) * np.sqrt(np.diag(system.mass(np.zeros(system.n_dof))))))
    return q0, np.zeros(system.n_dof), 2.0 * math.pi / w, scale, w, phase_dof


def integrate_orbit(system: MechanicalSystem, q0, v0, period: float, n_points: int = 201,
                    rtol: float = 1e-11, atol: float = 1e-14):
    """Direct time integration over one period (no variational equations) for checks and plots.

    Parameters
    ----------
    system : MechanicalSystem
    q0, v0 : array_like, shape (n,)
        Initial displacements and velocities, in the system's units (``system.units``) and
        those units per second.
    period : float
        Integration time (s), usually the orbit's period.
    n_points : int, default 201
        Output samples, evenly spaced over ``[0, period]``.
    rtol, atol : float, default 1e-11, 1e-14
        Tolerances of scipy's DOP853.

    Returns
    -------
    t : ndarray, shape (n_points,)
        Sample times (s).
    z : ndarray, shape (2n, n_points)
        States ``(q, v)`` at ``t``.
    """
    n = system.n_dof

    def rhs(_t, z):
        a = system.acceleration(z[:n], z[n:])[0]
        return np.concatenate([z[n:], a])

    t = np.linspace(0.0, period, n_points)
    sol = solve_ivp(rhs, (0.0, period), np.concatenate([q0, v0]), method="DOP853", rtol=rtol,
                    atol=atol, t_eval=t)
    return sol.t, sol.y
