"""NNM systems built from the piston parameter set (docs/model.md s.4, s.7).

Grounded pendulum (the NES with the piston held fixed, ``beta = 0``)::

    m_t L_t^2 gamma'' + m_t g L_t sin(gamma) + k_t gamma^3 = 0
    V = m_t g L_t (1 - cos gamma) + k_t gamma^4 / 4

Conservative piston + pendulum (engine stopped, all damping off), coordinates
``q = (e_t, e_b, gamma)``. With ``e_p = (1 - a/L_s) e_t + (a/L_s) e_b``, ``beta = (e_t - e_b)/L_s``
and ``J = d(e_p, beta, gamma)/dq`` the kinetic energy is docs/model.md s.7's exact one,
``T = 1/2 p'^T M_p(gamma) p'`` in ``p = (e_p, beta, gamma)``::

    M_p = [[m + m_t,          m_pis (a-b),  -m_t L_t cos(gamma)],
           [m_pis (a-b),      I_pis,         0                 ],
           [-m_t L_t cos(gamma), 0,          m_t L_t^2         ]]
    M(q) = J^T M_p J,    h = J^T (m_t L_t sin(gamma) gamma'^2, 0, 0)   (Lagrange)

which reproduces docs/model.md s.4's lateral, tilt and pendulum equations with the crank stopped.
Liner: the Hertz corners with clearance have no stiffness inside the clearance (the free
piston has no linear modes), so the liner is replaced by one linear spring ``k_L`` at the
skirt top and one at the bottom, ``V_liner = k_L (e_t^2 + e_b^2)/2``: the tangent stiffness of
the Hertz law ``k_L = 3/2 k_H sqrt(d_ref)`` at the penetration ``d_ref`` that the peak
firing side force, shared by the two thrust-side corners, produces statically:
``F = k_H d_ref^1.5 = F_G(p_max) tan(phi(theta_pmax)) / 2``. Gravity and torsion terms as docs/model.md s.7::

    V = V_liner + k_t (gamma - beta)^4/4 + g [m_t L_t (1 - cos gamma) - 1/2 m_pis (a-b) beta^2]

Energies other than ``V_liner`` come from :func:`pistones.models.energy.model_energy`
(with the contact switched off by an unreachable clearance), so there is one copy of them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from pistones.models.energy import model_energy
from pistones.models.equations import (I_A, I_B, I_G, I_INV_LS, I_IPIS, I_KT, I_LS, I_LT, I_MPIN, I_MPIS, I_MT,
                                       N_PARAM, pack_params, pin_frame_rhs, solve_pin_frame)
from pistones.models.laws import rebind, torsion_torque, torsion_torque_derivatives
from pistones.models.params import ParameterError, Params
from pistones.models.skirt import contact_resultants, corner_from_pin

from pistones.nnm.system import MechanicalSystem

# -- Lagrange form (mass matrix, potential forces, centripetal term): the system's ``mass``,
# ``internal_force`` and ``inertial_force`` for its linear modes and energy; the accelerations
# of the shooting come from the equations-of-motion kernel (``_piston_acceleration`` below) -----

@njit(cache=True)
def _mm(a, b):
    n, k, m = a.shape[0], a.shape[1], b.shape[1]
    out = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            for l in range(k):
                s += a[i, l] * b[l, j]
            out[i, j] = s
    return out

# the shared law, compiled; its call of torsion_torque is rebound to the compiled law
_torsion_d = njit(cache=True, inline="always")(
    rebind(torsion_torque_derivatives, torsion_torque=njit(cache=True, inline="always")(torsion_torque)))
# the skirt geometry the kernel uses, compiled the same way
_resultants = njit(cache=True, inline="always")(contact_resultants)
_corner = njit(cache=True, inline="always")(corner_from_pin)


#: index of the liner stiffness k_L, appended to the kernel's packed parameters in ``PistonNES.constants``
I_KL = N_PARAM


@njit(cache=True)
def _jacobian(c):
    """``J = d(e_p, beta, gamma)/d(e_t, e_b, gamma)`` (docs/model.md s.1)."""
    ls, a_ = c[I_LS], c[I_A]
    J = np.zeros((3, 3)); J[0, 0] = 1.0 - a_/ls; J[0, 1] = a_/ls; J[1, 0] = 1/ls; J[1, 1] = -1/ls; J[2, 2] = 1.0
    return J


@njit(cache=True)
def _mass(q, c):
    """``M(q) = J^T M_p(gamma) J`` (kg, kg m, kg m^2) of the module docstring."""
    m, mt, lt, ip = c[I_MPIS] + c[I_MPIN], c[I_MT], c[I_LT], c[I_IPIS]
    cp = c[I_MPIS] * (c[I_A] - c[I_B])
    J = _jacobian(c)
    cg = math.cos(q[2])
    mp = np.zeros((3, 3)); mp[0, 0] = m+mt; mp[0, 1] = cp; mp[1, 0] = cp; mp[0, 2] = -mt*lt*cg; mp[2, 0] = -mt*lt*cg
    mp[1, 1] = ip; mp[2, 2] = mt*lt*lt
    return _mm(J.T, _mm(mp, J))


@njit(cache=True)
def _internal(q, c):
    """Internal force ``f = dV/dq`` and stiffness ``df/dq`` (liner springs, torsion, gravity)."""
    ls, mt, lt, kt, grav, kl = c[I_LS], c[I_MT], c[I_LT], c[I_KT], c[I_G], c[I_KL]
    cp = c[I_MPIS] * (c[I_A] - c[I_B])
    beta = (q[0]-q[1])/ls
    torque, dtorque, _ = _torsion_d(q[2] - beta, 0.0, kt, 0.0)    # the spring's torque on the piston
    mgl = mt*grav*lt
    sg, cg = math.sin(q[2]), math.cos(q[2])
    gb = -torque - grav*cp*beta          # dV/dbeta without the liner
    gb_b = dtorque - grav*cp             # d(gb)/dbeta
    gb_g = -dtorque                      # d(gb)/dgamma
    f = np.empty(3)
    f[0] = kl*q[0] + gb/ls
    f[1] = kl*q[1] - gb/ls
    f[2] = torque + mgl*sg
    k = np.empty((3, 3))
    k[0, 0] = kl + gb_b/ls**2; k[0, 1] = -gb_b/ls**2; k[0, 2] = gb_g/ls
    k[1, 0] = -gb_b/ls**2; k[1, 1] = kl + gb_b/ls**2; k[1, 2] = -gb_g/ls
    k[2, 0] = gb_g/ls; k[2, 1] = -gb_g/ls; k[2, 2] = dtorque + mgl*cg
    return f, k


@njit(cache=True)
def _inertial(q, v, c):
    """Centripetal force ``h = J^T (m_t L_t sin(gamma) gamma'^2, 0, 0)`` with ``dh/dq``, ``dh/dv``."""
    mt, lt = c[I_MT], c[I_LT]
    J = _jacobian(c)
    sg, cg = math.sin(q[2]), math.cos(q[2])
    gd = v[2]
    h = np.zeros(3); dh_dq = np.zeros((3, 3)); dh_dv = np.zeros((3, 3))
    for i in range(3):
        h[i] = J[0, i]*mt*lt*sg*gd*gd
        dh_dq[i, 2] = J[0, i]*mt*lt*cg*gd*gd
        dh_dv[i, 2] = J[0, i]*2.0*mt*lt*sg*gd
    return h, dh_dq, dh_dv


@njit(cache=True)
def _piston_acceleration(q, v, c):
    """Accelerations ``a`` and Jacobians ``da/dq``, ``da/dv`` of :class:`PistonNES`; ``c`` from ``PistonNES.constants``.

    The equations of motion are the kernel's (:mod:`pistones.models.equations`, docs/model.md
    s.4) with the engine stopped (``tan phi = 0``, no gas force, ``G = g``), no damping and the
    two liner springs acting where the Hertz corners would: the right-hand sides ``b`` are
    assembled like :func:`~pistones.models.equations.evaluate`'s and solved by the kernel's
    :func:`~pistones.models.equations.solve_pin_frame`. The Jacobians follow from
    ``M_p(gamma) p'' = b(q, v)``: ``M_p dp''/dq_k = db/dq_k - (dM_p/dq_k) p''``, each column
    solved with the same (linear) elimination. Compiled (numba) for the shooting's right-hand side.
    """
    ls, a_, kl = c[I_LS], c[I_A], c[I_KL]
    mtl, grav = c[I_MT] * c[I_LT], c[I_G]
    mab = c[I_MPIS] * (a_ - c[I_B])
    inv_ls = c[I_INV_LS]
    et, eb, gm, vg = q[0], q[1], q[2], v[2]
    beta = (et - eb) * inv_ls
    torque, dtorque, _ = _torsion_d(gm - beta, 0.0, c[I_KT], 0.0)    # the spring's torque on the piston
    sg, cg = math.sin(gm), math.cos(gm)
    # the liner springs as the corner forces of the top (A) and bottom (C) contacts
    sum_f, m_liner = _resultants(kl * et, 0.0, kl * eb, 0.0, ls, a_)
    # the kernel's rows with the engine stopped: no rod force, tan(phi) = 0, G = g
    b1, b2, b3 = pin_frame_rhs(sum_f, m_liner, 0.0, grav, beta, vg, sg, cg, torque, 0.0, c)
    epdd, betadd, gdd = solve_pin_frame(b1, b2, b3, cg, sg, 0.0, c)
    acc = np.empty(3)
    acc[0], acc[1] = _corner(epdd, betadd, ls, a_)
    acc[2] = gdd
    # db/dq: rows b1..b3, columns e_t, e_b, gamma (beta = (e_t - e_b)/L_s)
    f_t, m_t = _resultants(kl, 0.0, 0.0, 0.0, ls, a_)       # d(sum_f, m_liner)/de_t
    f_b, m_b = _resultants(0.0, 0.0, kl, 0.0, ls, a_)       # d(sum_f, m_liner)/de_b
    b2_beta = mab * grav - dtorque                          # d(b2)/d(beta) without the liner
    db = np.empty((3, 3))
    db[0, 0] = f_t
    db[0, 1] = f_b
    db[0, 2] = -mtl * cg * vg * vg
    db[1, 0] = m_t + b2_beta * inv_ls
    db[1, 1] = m_b - b2_beta * inv_ls
    db[1, 2] = dtorque
    db[2, 0] = dtorque * inv_ls
    db[2, 1] = -dtorque * inv_ls
    db[2, 2] = -dtorque - mtl * grav * cg
    # minus (dM_p/dgamma) p'': a13 = a31 = -m_t L_t cos(gamma) are the entries that depend on q
    db[0, 2] -= mtl * sg * gdd
    db[2, 2] -= mtl * sg * epdd
    da_dq = np.empty((3, 3))
    for k in range(3):
        pe, pb, pg = solve_pin_frame(db[0, k], db[1, k], db[2, k], cg, sg, 0.0, c)
        da_dq[0, k], da_dq[1, k] = _corner(pe, pb, ls, a_)
        da_dq[2, k] = pg
    # only the centripetal term of b1 depends on v (on gamma')
    da_dv = np.zeros((3, 3))
    pe, pb, pg = solve_pin_frame(-2.0 * mtl * sg * vg, 0.0, 0.0, cg, sg, 0.0, c)
    da_dv[0, 2], da_dv[1, 2] = _corner(pe, pb, ls, a_)
    da_dv[2, 2] = pg
    return acc, da_dq, da_dv


@dataclass(frozen=True)
class GroundedPendulum(MechanicalSystem):
    """The NES pendulum on a fixed piston; ``m_t``, ``L_t``, ``k_t``, ``g`` from ``params``."""

    params: Params = field(repr=False)

    name = "grounded-pendulum"
    dof_names = ("gamma",)
    units = ("rad",)

    @property
    def inertia(self) -> float:
        """m_t L_t^2 (kg m^2)."""
        return self.params.m_t * self.params.nes.length ** 2

    @property
    def mass_matrix(self):
        """Pendulum inertia ``m_t L_t^2`` (kg m^2), shape (1, 1)."""
        return np.array([[self.inertia]])

    def _mgl(self):
        return self.params.m_t * self.params.engine.gravity * self.params.nes.length

    def internal_force(self, q):
        """Restoring torque ``m_t g L_t sin(gamma) + k_t gamma^3`` (N m) and its derivative (N m/rad)."""
        g, kt = q[0], self.params.nes.k_t
        return (np.array([self._mgl() * math.sin(g) + kt * g**3]),
                np.array([[self._mgl() * math.cos(g) + 3.0 * kt * g**2]]))

    def potential(self, q):
        """Potential energy ``m_t g L_t (1 - cos gamma) + k_t gamma^4 / 4`` (J)."""
        g = q[0]
        return self._mgl() * (1.0 - np.cos(g)) + 0.25 * self.params.nes.k_t * g**4

    @property
    def separatrix_energy(self) -> float:
        """``2 m_t g L_t`` (J) for ``k_t = 0`` (above it the pendulum rotates), else infinity."""
        return 2.0 * self._mgl() if self.params.nes.k_t == 0 else math.inf

    def parameters(self):
        """The parameter-set values the system depends on, by ``group.key`` (and ``m_t``, kg)."""
        p = self.params
        return {"nes.mass_ratio": p.nes.mass_ratio, "nes.k_t": p.nes.k_t, "nes.length": p.nes.length,
                "engine.gravity": p.engine.gravity, "m_t": p.m_t}


def hertz_linear_stiffness(params: Params) -> float:
    """Tangent Hertz stiffness ``3/2 k_H sqrt(d_ref)`` (N/m) at the peak-firing side-force penetration."""
    from pistones.models.pressure import gas_force, wiebe_pressure
    from pistones.models.kinematics import slider_crank

    eng = params.engine
    p_max, theta_deg = wiebe_pressure(eng, params.gas).peak()
    tan_phi = slider_crank(math.radians(theta_deg), eng.omega, eng.crank_radius, eng.conrod,
                           eng.crank_offset - params.piston.pin_offset)[3]
    side = abs(gas_force(p_max, eng, params.gas) * tan_phi)
    d_ref = (0.5 * side / params.k_hertz) ** (2.0 / 3.0)
    return 1.5 * params.k_hertz * math.sqrt(d_ref)


@dataclass(frozen=True)
class PistonNES(MechanicalSystem):
    """Conservative piston + pendulum with a linearised liner (module docstring).

    Parameters
    ----------
    params : Params
    liner_stiffness : float, optional
        ``k_L`` (N/m) of each of the two liner springs; default :func:`hertz_linear_stiffness`.
    """

    params: Params = field(repr=False)
    liner_stiffness: float | None = None

    name = "piston"
    dof_names = ("e_t", "e_b", "gamma")
    units = ("m", "m", "rad")

    def __post_init__(self):
        if self.params.piston.pin_offset != 0.0:
            # the weight's moment -d_p m_pis g moves the equilibrium off beta = 0 (docs/derivation.md)
            raise ParameterError(f"piston.pin_offset = {self.params.piston.pin_offset!r}: the NNM piston system "
                                 "continues modes about beta = 0, which is no equilibrium with a pin offset; use 0")
        if self.liner_stiffness is None:
            object.__setattr__(self, "liner_stiffness", hertz_linear_stiffness(self.params))
        if not self.liner_stiffness > 0:
            raise ValueError(f"liner_stiffness = {self.liner_stiffness!r}: must be > 0")
        p = self.params
        ls, a = p.piston.skirt_length, p.piston.a
        jac = np.array([[1 - a / ls, a / ls, 0.0], [1 / ls, -1 / ls, 0.0], [0.0, 0.0, 1.0]])
        object.__setattr__(self, "_jac", jac)
        # contact switched off (clearance far beyond any NNM amplitude): model_energy then
        # gives exactly the kinetic, torsion and gravity energy of the free model
        object.__setattr__(self, "_free", p.with_values({"contact.clearance": 1.0}, source="nnm: contact off",
                                                           bounds=False))

    # -- mass, inertial and internal forces: the compiled functions of the right-hand side -----
    def mass(self, q):
        """Configuration-dependent mass matrix ``M(q)`` in ``(e_t, e_b, gamma)``, shape (3, 3) (kg, kg m, kg m^2)."""
        return _mass(np.asarray(q, float), self.constants)

    def mass_derivative(self, q):
        """``dM/dq``, shape (3, 3, 3) with ``[:, :, k] = dM/dq_k``; only ``gamma`` enters ``M``."""
        p = self.params
        d = np.zeros((3, 3))
        d[0, 2] = d[2, 0] = p.m_t * p.nes.length * math.sin(q[2])
        out = np.zeros((3, 3, 3))
        out[:, :, 2] = self._jac.T @ d @ self._jac
        return out

    def inertial_force(self, q, v):
        """Velocity-quadratic pendulum term ``h(q, v)`` and its Jacobians ``dh/dq``, ``dh/dv``."""
        return _inertial(np.asarray(q, float), np.asarray(v, float), self.constants)

    def internal_force(self, q):
        """Liner, torsion-spring and gravity forces ``f = dV/dq`` and the tangent stiffness, shapes (3,), (3, 3)."""
        return _internal(np.asarray(q, float), self.constants)

    def potential(self, q):
        """Potential energy (J): :func:`pistones.models.energy.model_energy` with contact off, plus the two liner springs."""
        et, eb, gam = q
        pe = model_energy(et, eb, gam, 0.0, 0.0, 0.0, self._free, nes=True, gravity=True)[1]
        return float(pe) + 0.5 * self.liner_stiffness * (et * et + eb * eb)

    def kinetic(self, q, v):
        """Exact kinetic energy (J) of docs/model.md s.7, from :func:`pistones.models.energy.model_energy`."""
        return float(model_energy(q[0], q[1], q[2], v[0], v[1], v[2], self._free, nes=True, gravity=True)[0])

    # -- compiled right-hand side ----------------------------------------------------------
    @property
    def constants(self) -> np.ndarray:
        """The one packed parameter vector of every compiled function here: the kernel's
        (:func:`pistones.models.equations.pack_params`, 3-DOF, engine stopped; ``I_*``) with
        ``k_L`` appended at ``I_KL``."""
        return np.append(pack_params(self.params, True, engine_stopped=True), self.liner_stiffness)

    @property
    def compiled_acceleration(self):
        """``(kernel, constants)``: ``kernel(q, v, constants) -> (a, da_dq, da_dv)`` compiled with numba.

        :mod:`..shooting` builds a compiled state + variational right-hand side from it: the
        pendulum-like mode has ~1900 periods of the kHz liner modes per period, ~6e5
        right-hand-side calls per shot, so the per-call cost decides the run time.
        """
        return _piston_acceleration, self.constants

    def acceleration(self, q, v):
        """``a = -M^-1 (h + f)`` and its Jacobians ``da/dq``, ``da/dv`` from the compiled kernel."""
        a, da_dq, da_dv = _piston_acceleration(np.asarray(q, float), np.asarray(v, float), self.constants)
        return a, da_dq, da_dv

    def parameters(self):
        """The parameter-set values the system depends on, by ``group.key``, and the liner stiffness (N/m)."""
        p = self.params
        return {"nes.mass_ratio": p.nes.mass_ratio, "nes.k_t": p.nes.k_t, "nes.length": p.nes.length,
                "liner_stiffness": self.liner_stiffness, "piston.m_pis": p.piston.m_pis,
                "piston.m_pin": p.piston.m_pin, "piston.i_pis": p.piston.i_pis}
