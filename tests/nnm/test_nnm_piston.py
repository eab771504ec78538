"""The conservative piston + pendulum system: energy, Jacobians, linear limit, grounded pendulum."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pistones.models import default_params
from pistones.models.energy import model_energy
from pistones.nnm.backbone import compute_branch
from pistones.nnm.shooting import integrate_orbit
from pistones.nnm.systems import GroundedPendulum, PistonNES, make_system

Q = np.array([3e-6, -2e-6, 0.4])
V = np.array([0.01, -0.02, 3.0])


@pytest.fixture(scope="module")
def piston():
    return make_system("piston", {})


def test_kinetic_energy_is_model_energy(piston):
    p = default_params()
    ke = model_energy(*Q, *V, p, nes=True, gravity=True)[0]
    assert 0.5 * V @ piston.mass(Q) @ V == pytest.approx(float(ke), rel=1e-13)


def test_potential_adds_the_linear_liner(piston):
    p = default_params().with_values({"contact.clearance": 1.0}, bounds=False)
    pe = float(model_energy(*Q, 0, 0, 0, p)[1])
    assert piston.potential(Q) == pytest.approx(pe + 0.5 * piston.liner_stiffness * (Q[0] ** 2 + Q[1] ** 2), rel=1e-13)


def test_jacobians_match_finite_differences(piston):
    f, k = piston.internal_force(Q)
    a, da_dq, da_dv = piston.acceleration(Q, V)
    for j in range(3):
        hq = 1e-9 if j < 2 else 1e-6
        e = np.zeros(3)
        e[j] = hq
        fd_k = (piston.internal_force(Q + e)[0] - piston.internal_force(Q - e)[0]) / (2 * hq)
        assert np.allclose(k[:, j], fd_k, rtol=1e-6, atol=1e-6 * np.abs(k).max())
        fd_pot = (piston.potential(Q + e) - piston.potential(Q - e)) / (2 * hq)
        assert f[j] == pytest.approx(fd_pot, rel=1e-5, abs=1e-9 * np.abs(f).max())
        fd_aq = (piston.acceleration(Q + e, V)[0] - piston.acceleration(Q - e, V)[0]) / (2 * hq)
        assert np.allclose(da_dq[:, j], fd_aq, rtol=1e-5, atol=1e-6 * np.abs(da_dq[:, j]).max())
        hv = 1e-2  # a is quadratic in v: central differences are exact up to round-off
        e = np.zeros(3)
        e[j] = hv
        fd_av = (piston.acceleration(Q, V + e)[0] - piston.acceleration(Q, V - e)[0]) / (2 * hv)
        assert np.allclose(da_dv[:, j], fd_av, rtol=1e-6, atol=1e-9 * max(1.0, np.abs(da_dv).max()))


def test_free_motion_conserves_model_energy(piston):
    _, z = integrate_orbit(piston, Q, V, 0.01, n_points=40)  # ~30 periods of the liner modes
    e = np.array([piston.energy(z[:3, i], z[3:, i]) for i in range(z.shape[1])])
    assert np.ptp(e) <= 1e-9 * e[0]


def test_linear_limit(piston):
    p = default_params()
    w, phi = piston.linear_modes()
    # the pendulum mode: a stiff liner holds the piston nearly still, so sqrt(g/L_t) to 1e-3
    assert w[0] == pytest.approx(math.sqrt(p.engine.gravity / p.nes.length), rel=1e-3)
    assert abs(phi[2, 0]) > 1e3 * max(abs(phi[0, 0]), abs(phi[1, 0]))
    # piston modes: of order sqrt(k_L / m) (translation) and above (tilt)
    assert w[1] > 0.3 * math.sqrt(2 * piston.liner_stiffness / (p.piston.mass + p.m_t))


def test_liner_stiffness_override_and_default():
    assert make_system("piston", {"liner_stiffness": "2e8"}).liner_stiffness == 2e8
    assert 1e7 < make_system("piston", {}).liner_stiffness < 1e9


def test_grounded_pendulum_linear_limit_and_kt0_separatrix():
    p = default_params()
    gp = GroundedPendulum(p.with_values({"nes.k_t": 0.0}))
    assert gp.linear_modes()[0][0] == pytest.approx(math.sqrt(p.engine.gravity / p.nes.length), rel=1e-12)
    assert gp.separatrix_energy == pytest.approx(2 * p.m_t * p.engine.gravity * p.nes.length)
    # k_t = 0 is the plain pendulum: exact period from the elliptic integral
    b = compute_branch(gp, energy_min=1e-6, energy_max=0.5 * gp.separatrix_energy)
    from scipy.special import ellipk
    exact = 4 * ellipk(np.sin(np.abs(b.q0[:, 0]) / 2) ** 2) / math.sqrt(p.engine.gravity / p.nes.length)
    assert np.max(np.abs(b.period / exact - 1)) <= 1e-8


def test_compiled_acceleration_equals_the_lagrange_equations(piston):
    from pistones.nnm.system import MechanicalSystem

    generic = MechanicalSystem.acceleration(piston, Q, V)  # from mass, internal_force, inertial_force
    for a, b in zip(piston.acceleration(Q, V), generic):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-13 * np.abs(b).max())


@pytest.fixture(scope="module")
def piston_branch():
    """Short pendulum-mode branch of the piston with k_t = 0 (so the O(E) frequency shift is the pendulum's)."""
    from dataclasses import replace

    from pistones.nnm.backbone import DEFAULT_STEP

    sysm = make_system("piston", {"nes.k_t": "0"})
    return sysm, compute_branch(sysm, mode=1, energy_min=1e-7, energy_max=1e-6,
                                step=replace(DEFAULT_STEP, max_steps=2))


def test_piston_branch_linear_limit_is_the_eigenfrequency(piston_branch):
    import scipy.linalg

    sysm, b = piston_branch
    assert b.success and b.n_points == 3
    q0 = np.zeros(3)
    lam = scipy.linalg.eig(np.linalg.solve(sysm.mass(q0), sysm.internal_force(q0)[1]))[0]
    w_lin = np.sqrt(np.sort(lam.real))[0]
    # omega(E) = omega_0 + c E + O(E^2): extrapolate the first two points to E = 0
    w = 2 * np.pi / b.period
    w0 = w[0] - b.energy[0] * (w[1] - w[0]) / (b.energy[1] - b.energy[0])
    assert w0 == pytest.approx(w_lin, rel=1e-6)
    # the raw shift at 1e-7 J (pendulum softening, ~5.6e-7) is removed by the extrapolation
    assert abs(w0 / w_lin - 1) <= 0.05 * abs(w[0] / w_lin - 1)


def test_piston_branch_points_are_periodic_and_conservative(piston_branch):
    sysm, b = piston_branch
    for i in (0, b.n_points - 1):
        w = 2 * np.pi / b.period[i]
        atol = 1e-13 * np.concatenate([np.abs(b.q0[i]), w * np.abs(b.q0[i])])  # the piston moves ~1e-11 m
        _, z = integrate_orbit(sysm, b.q0[i], b.v0[i], b.period[i], n_points=60, atol=atol)
        z0 = np.concatenate([b.q0[i], b.v0[i]])
        size = np.maximum(np.abs(z).max(axis=1), 1e-300)  # per-coordinate amplitude over the orbit
        assert np.max(np.abs(z[:, -1] - z0) / size) <= 1e-6
        e = np.array([sysm.energy(z[:3, k], z[3:, k]) for k in range(z.shape[1])])
        assert np.ptp(e) <= 1e-8 * b.energy[i]
        assert e[0] == pytest.approx(b.energy[i], rel=1e-12)


def test_piston_branch_floquet_multipliers_are_reciprocal_pairs(piston_branch):
    _, b = piston_branch
    for mu in b.multipliers:
        near_one = mu[np.argsort(np.abs(mu - 1))][:2]
        assert np.all(np.abs(near_one - 1) <= 1e-3)
        # symplectic monodromy: the multipliers are closed under mu -> 1/mu (and det = 1)
        inv = 1 / mu
        assert max(np.min(np.abs(mu - m)) for m in inv) <= 1e-5
        assert abs(np.prod(mu) - 1) <= 1e-6
    assert np.all(b.stable)
