"""The equations of motion of the piston (2-DOF) and piston + pendulum NES (3-DOF): one kernel.

docs/model.md s.3, s.4; derivation in docs/derivation.md. Unknowns ``e_p`` (pin), ``beta``
(tilt), ``gamma`` (pendulum); ``G = g + x_pin''``; ``T = k_t (gamma-beta)^3 + c_t (gamma'-beta')``::

    (m + m_t) e_p'' + m_pis (a-b) beta'' - m_t L_t (cos g + sin g tan phi) gamma''
        = sum F + [F_G + (m + m_t) G + m_t L_t cos(g) gamma'^2] tan phi - m_t L_t sin(g) gamma'^2
    m_pis (a-b) e_p'' + I_pis beta''              = M_contact + m_pis (a-b) G beta + T
    -m_t L_t cos(g) e_p''         + m_t L_t^2 gamma'' = -T - m_t L_t G sin(g)

The 3x3 system has two structural zeros, so it is solved by hand-written block elimination
(no general LU per call, :func:`solve_pin_frame`; the NNM piston system solves with it too).
The 2-DOF model is the same code with the third row dropped.
:func:`evaluate` is compiled with numba and reads a packed parameter vector
(:func:`pack_params`, indices ``I_*``); the direct ODE (:mod:`pistones.analysis.backends.ode`)
integrates it. The force laws (:mod:`.laws`), the skirt geometry (:mod:`.skirt`), the
kinematics (:mod:`.kinematics`) and the pressure table (:mod:`.pressure`) are the same code the
Exudyn components use.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from pistones.models.film.skirt import (OUT_F_FRIC, OUT_F_LAT, OUT_H_MIN_ATS, OUT_H_MIN_TS, OUT_M_ATS, OUT_M_FRIC,
                                       OUT_M_PIN, OUT_M_TS, OUT_POWER, OUT_W_ATS, OUT_W_TS, OUT_WA_ATS, OUT_WA_TS,
                                       skirt_film_loads)
from pistones.models.kinematics import slider_crank
from pistones.models.hardware import pivot_reaction_sc
from pistones.models.laws import PIVOT_SLIP_RATE, hertz_force, pivot_friction_torque, torsion_torque
from pistones.models.linkage import pin_offset_moment, side_force
from pistones.models.params import Params
from pistones.models.pressure import hermite_scalar
from pistones.models.skirt import contact_resultants, corner_from_pin

_hertz = numba.njit(cache=True, inline="always")(hertz_force)
_torsion = numba.njit(cache=True, inline="always")(torsion_torque)
_crank = numba.njit(cache=True, inline="always")(slider_crank)
_hermite = numba.njit(cache=True, inline="always")(hermite_scalar)

_resultants = numba.njit(cache=True, inline="always")(contact_resultants)
_corner = numba.njit(cache=True, inline="always")(corner_from_pin)
_side_force = numba.njit(cache=True, inline="always")(side_force)
_pin_offset_moment = numba.njit(cache=True, inline="always")(pin_offset_moment)
_reaction = numba.njit(cache=True, inline="always")(pivot_reaction_sc)
_pivot = numba.njit(cache=True, inline="always")(pivot_friction_torque)

RAD2DEG = 180.0 / math.pi

# ---- packed parameter vector (indices) -------------------------------------------------
(I_OMEGA, I_R, I_L, I_G, I_AP, I_PREF, I_MPIS, I_MPIN, I_IPIS, I_LS, I_A, I_B, I_C, I_KH,
 I_CH0, I_MT, I_LT, I_KT, I_CT, I_NES, I_GAS,
 # reciprocals, precomputed so that a right-hand side needs at most one division
 I_INV_LS, I_INV_I, I_INV_LT, I_INV_MTLT2, I_INV_DEN2,
 # issue 21 item 5: kinematic offset d = crank_offset - pin_offset, and the pin offset (m)
 I_D, I_PIN_OFF,
 # the rotor absorber (nes.absorber = "rotor", :func:`rotor_rows`): flag, 1/I_r, 1/(m + m_t - (m_pis (a-b))^2/I_pis)
 I_ROTOR, I_INV_IR, I_INV_DEN_ROT,
 # the pivot's Coulomb friction (nes.pivot_friction > 0, :func:`absorber_accelerations`): mu r (m)
 I_PIVOT_MU_R) = range(32)
N_PARAM = 32
#: fixed-point passes of the pivot friction torque through the reaction (module docstring of
#: :func:`absorber_accelerations`): the map contracts by ~mu r / L_t (1e-2), so 4 passes leave
#: ~1e-8 of T_f; a fixed count keeps the right-hand side smooth
PIVOT_ITERATIONS = 4

def pack_params(params: Params, nes: bool, *, engine_stopped: bool = False) -> np.ndarray:
    """The numeric parameter vector the compiled code reads (see the ``I_*`` indices).

    Parameters
    ----------
    params : Params
        The parameter set; SI values, the crank speed as ``engine.omega`` (rad/s).
    nes : bool
        3-DOF model with the pendulum NES (else its mass and torsion constants are zero).
    engine_stopped : bool, default False
        Set the crank speed and the gas force to zero (conservation tests).

    Returns
    -------
    ndarray, shape (N_PARAM,)
    """
    p = np.zeros(N_PARAM)
    e, pis, con = params.engine, params.piston, params.contact
    p[I_OMEGA] = 0.0 if engine_stopped else e.omega
    p[I_R], p[I_L], p[I_G] = e.crank_radius, e.conrod, e.gravity
    p[I_AP], p[I_PREF] = e.piston_area, params.gas.p_ref
    p[I_MPIS], p[I_MPIN], p[I_IPIS] = pis.m_pis, pis.m_pin, pis.i_pis
    p[I_LS], p[I_A], p[I_B] = pis.skirt_length, pis.a, pis.b
    p[I_C], p[I_KH], p[I_CH0] = con.clearance, params.k_hertz, params.c_hertz0
    p[I_MT] = params.m_t if nes else 0.0
    p[I_LT] = params.nes.length
    p[I_KT] = params.nes.k_t if nes else 0.0
    p[I_CT] = params.nes.c_t if nes else 0.0
    p[I_NES] = 1.0 if nes else 0.0
    p[I_GAS] = 0.0 if engine_stopped else 1.0
    mab = pis.m_pis * (pis.a - pis.b)
    p[I_INV_LS], p[I_INV_I], p[I_INV_LT] = 1.0 / pis.skirt_length, 1.0 / pis.i_pis, 1.0 / params.nes.length
    p[I_INV_MTLT2] = 1.0 / (p[I_MT] * params.nes.length**2) if nes else 0.0
    p[I_INV_DEN2] = 1.0 / (pis.mass - mab * mab / pis.i_pis)     # 2-DOF Schur complement
    p[I_D] = e.crank_offset - pis.pin_offset
    p[I_PIN_OFF] = pis.pin_offset
    if nes and params.nes.absorber == "rotor":
        p[I_ROTOR] = 1.0
        p[I_INV_IR] = 1.0 / (p[I_MT] * params.nes.rotor_gyration**2)
        p[I_INV_DEN_ROT] = 1.0 / (pis.mass + p[I_MT] - mab * mab / pis.i_pis)
    if nes:
        p[I_PIVOT_MU_R] = params.nes.pivot_friction * params.nes.pivot_radius
    return p


@numba.njit(cache=True, inline="always")
def rotor_rows(sum_f, m_contact, f_rod, G, beta, torque, tphi, P):
    """Accelerations ``(e_p'', beta'', gamma'')`` with the centroidal rotor absorber (docs/model.md s.4).

    The rotor (mass ``m_t``, inertia ``I_r`` about its own centre, which is on the pin) adds
    ``m_t`` to what the pin carries and has no ``e_p''``/``x_pin''`` coupling: the 3-DOF rows of
    the module docstring with ``a13 = a31 = 0`` and ``a33 = I_r``::

        (m + m_t) e_p'' + m_pis (a-b) beta'' = sum F + [F_G + (m + m_t) G] tan phi
        m_pis (a-b) e_p'' + I_pis beta''     = M_contact + m_pis (a-b) G beta + T
        I_r gamma''                          = -T

    Arguments as :func:`pin_frame_rhs` (``torque`` the coupling torque on the piston, N m).
    """
    m = P[I_MPIS] + P[I_MPIN]
    mab = P[I_MPIS] * (P[I_A] - P[I_B])
    inv_i = P[I_INV_I]
    b1 = sum_f + (f_rod + (m + P[I_MT]) * G) * tphi
    b2 = m_contact + mab * G * beta + torque
    epdd = (b1 - mab * b2 * inv_i) * P[I_INV_DEN_ROT]
    betadd = (b2 - mab * epdd) * inv_i
    return epdd, betadd, -torque * P[I_INV_IR]


@numba.njit(cache=True, inline="always")
def solve_pin_frame(b1, b2, b3, cg, sg, tphi, P):
    """Accelerations ``(e_p'', beta'', gamma'')`` of the 3-DOF equations for the right-hand sides ``b1, b2, b3``.

    The 3x3 system of the module docstring, ``[a11 a12 a13; a21 a22 0; a31 0 a33]`` with
    ``a11 = m + m_t``, ``a12 = a21 = m_pis (a-b)``, ``a22 = I_pis``,
    ``a13 = -m_t L_t (cos g + sin g tan phi)``, ``a31 = -m_t L_t cos g``, ``a33 = m_t L_t^2``
    (``cg``, ``sg``: cos and sin of gamma; ``tphi``: tan of the conrod angle), solved by
    eliminating ``beta''`` and ``gamma''`` into the first row. Linear in ``b``, so the NNM
    piston system (engine stopped, ``tphi = 0``) also solves its Jacobians' columns with it.
    Units: ``b1`` in N, ``b2`` and ``b3`` in N m; results in m/s^2, rad/s^2, rad/s^2.
    """
    return solve_pin_frame_coupled(b1, b2, b3, cg, sg, tphi, P[I_MPIS] * (P[I_A] - P[I_B]), P)


@numba.njit(cache=True, inline="always")
def solve_pin_frame_coupled(b1, b2, b3, cg, sg, tphi, mab, P):
    """:func:`solve_pin_frame` with the coupling ``a12 = a21 = mab`` (kg m) given.

    A pin offset ``d_p`` makes it ``m_pis ((a-b) + d_p beta)`` (docs/derivation.md, "Pin and
    crank offset"); :func:`solve_pin_frame` passes the centred ``m_pis (a-b)``.
    """
    m = P[I_MPIS] + P[I_MPIN]
    inv_i = P[I_INV_I]
    mt, lt = P[I_MT], P[I_LT]
    k13 = -(cg + sg * tphi) * P[I_INV_LT]         # a13 / a33
    epdd = (b1 - mab * b2 * inv_i - k13 * b3) / (m + mt - mab * mab * inv_i + k13 * mt * lt * cg)
    betadd = (b2 - mab * epdd) * inv_i
    gdd = (b3 + mt * lt * cg * epdd) * P[I_INV_MTLT2]
    return epdd, betadd, gdd


@numba.njit(cache=True, inline="always")
def pin_frame_rhs(sum_f, m_contact, f_rod, G, beta, gamma_rate, sg, cg, torque, tphi, P):
    """Right-hand sides ``(b1, b2, b3)`` of the 3-DOF rows (module docstring), for :func:`solve_pin_frame`.

    ``sum_f`` (N) and ``m_contact`` (N m) are the skirt's lateral load and moment about the
    pin, ``f_rod`` the rod's axial force less the inertia terms (N: ``F_G`` less the film's
    axial friction), ``G = g + x_pin''`` (m/s^2), ``beta`` (rad), ``gamma_rate`` (rad/s),
    ``sg``/``cg`` the pendulum angle's sine and cosine, ``torque`` the torsion torque on the
    piston (N m), ``tphi`` the rod angle's tangent. Written once: the direct ODE's kernel and
    the NNM piston system (engine stopped, ``tphi = 0``, ``G = g``) assemble their rows with it.
    """
    m = P[I_MPIS] + P[I_MPIN]
    mab = P[I_MPIS] * (P[I_A] - P[I_B])
    mt, lt = P[I_MT], P[I_LT]
    vg = gamma_rate
    b1 = sum_f + (f_rod + (m + mt) * G + mt * lt * cg * vg * vg) * tphi - mt * lt * sg * vg * vg
    b2 = m_contact + mab * G * beta + torque
    b3 = -torque - mt * lt * G * sg
    return b1, b2, b3


@numba.njit(cache=True, inline="always")
def _absorber_rows(sum_f, m_contact, f_rod, G, beta, vg, sg, cg, torque, tphi, P):
    """``(e_p'', beta'', gamma'')`` of the 3-DOF rows, pendulum or rotor (``I_ROTOR``), for a coupling torque."""
    if P[I_ROTOR] > 0.0:
        return rotor_rows(sum_f, m_contact, f_rod, G, beta, torque, tphi, P)
    b1, b2, b3 = pin_frame_rhs(sum_f, m_contact, f_rod, G, beta, vg, sg, cg, torque, tphi, P)
    return solve_pin_frame(b1, b2, b3, cg, sg, tphi, P)


@numba.njit(cache=True, inline="always")
def absorber_accelerations(sum_f, m_contact, f_rod, G, beta, betad, vg, sg, cg, lt, torque, tphi, P):
    """``(e_p'', beta'', gamma'')`` of the 3-DOF rows with the pivot's Coulomb friction (docs/model.md s.4).

    The friction torque ``T_f = mu r |R| tanh((gamma' - beta')/w)`` (:func:`~.laws.pivot_friction_torque`)
    adds to the coupling torque ``T``; the pivot reaction ``R`` (:func:`~.hardware.pivot_reaction_sc`,
    ``lt = 0`` for the rotor) depends on the accelerations it changes, so ``T_f`` is found by
    :data:`PIVOT_ITERATIONS` fixed-point passes from ``T_f = 0``. Without friction
    (``P[I_PIVOT_MU_R] = 0``) this is one solve of the rows, unchanged.
    """
    epdd, betadd, gdd = _absorber_rows(sum_f, m_contact, f_rod, G, beta, vg, sg, cg, torque, tphi, P)
    mu_r = P[I_PIVOT_MU_R]
    if mu_r > 0.0:
        rate = vg - betad
        for _ in range(PIVOT_ITERATIONS):
            rz, rx = _reaction(P[I_MT], lt, G, epdd, sg, cg, vg, gdd)
            tf = _pivot(rate, math.sqrt(rz * rz + rx * rx), mu_r, PIVOT_SLIP_RATE)
            epdd, betadd, gdd = _absorber_rows(sum_f, m_contact, f_rod, G, beta, vg, sg, cg, torque + tf, tphi, P)
    return epdd, betadd, gdd


@numba.njit(cache=True, inline="always")
def _drive(t, P, th0, step, ptab, dptab, offset_deg):
    """Crank kinematics and gas force at ``t``: ``x_pin'``, ``x_pin''``, ``tan phi``, pressure, ``F_G``."""
    omega = P[I_OMEGA]
    theta = omega * t
    x, xd, xdd, tphi = _crank(theta, omega, P[I_R], P[I_L], P[I_D])
    p = _hermite(theta * RAD2DEG - offset_deg, th0, step, ptab, dptab)
    FG = (p - P[I_PREF]) * P[I_AP] * P[I_GAS]
    return xd, xdd, tphi, p, FG


@numba.njit(cache=True, inline="always")
def _motion(y, P, xdd, tphi, FG, sum_f, m_contact, f_axial, out):
    """The three rows solved for the accelerations, given the skirt's loads on the piston.

    ``sum_f`` (N, + toward TS) and ``m_contact`` (N m, about the pin) are the skirt loads;
    ``f_axial`` (N, along +x) an axial force on the piston besides the gas force (the oil
    film's friction; zero for the dry corners): the rod's axial force is then
    ``R_x = F_G + ... - f_axial`` and its side force ``R_x tan(phi)`` (docs/lubrication.md
    s.4). Fills ``out[0..2]`` (``e_t'', e_b'', gamma''``) and ``out[8]`` (side force).
    A pin offset adds the moment of the gas force and the piston's axial inertia about the
    pin (:func:`pistones.models.linkage.pin_offset_moment`) to ``m_contact``; the film's
    friction moment about the offset pin is already in the film's ``m_contact``.
    """
    et, eb, gm, vt, vb, vg = y[0], y[1], y[2], y[3], y[4], y[5]
    ls, a = P[I_LS], P[I_A]
    inv_ls = P[I_INV_LS]
    beta = (et - eb) * inv_ls
    betad = (vt - vb) * inv_ls
    m = P[I_MPIS] + P[I_MPIN]
    mab = P[I_MPIS] * (a - P[I_B])
    inv_i = P[I_INV_I]
    G = P[I_G] + xdd
    mt, lt = P[I_MT], P[I_LT]
    if P[I_PIN_OFF] != 0.0:
        _motion_offset(beta, betad, P, G, tphi, FG, FG - f_axial, sum_f, m_contact, f_axial, y, out)
        return
    # the rod's axial force less the inertia terms (f_axial = 0.0 leaves F_G's bits unchanged)
    FR = FG - f_axial
    # the accelerations: the side force with the pendulum at rest relative to the pin, plus the
    # swing's gamma'^2 part (its gamma'' part is the a13 entry); models/linkage.py has it whole
    # rows: [a11 a12 a13; a21 a22 0; a31 0 a33] [e_p'' beta'' gamma''] = [b1 b2 b3],
    # a12 = a21 = m_pis (a-b), a22 = I_pis; eliminate beta'' and gamma'' into the first row
    if P[I_NES] > 0.0:
        torque = _torsion(gm - beta, vg - betad, P[I_KT], P[I_CT])
        if P[I_ROTOR] > 0.0:
            # the centroidal rotor: no swing terms (lt = 0 in the side force and the pivot reaction)
            sg, cg, lt = 0.0, 1.0, 0.0
        else:
            sg = math.sin(gm)
            cg = math.cos(gm)
        epdd, betadd, gdd = absorber_accelerations(sum_f, m_contact, FR, G, beta, betad, vg, sg, cg, lt, torque,
                                                   tphi, P)
    else:
        sg = 0.0
        cg = 1.0
        b1 = sum_f + (FR + m * G) * tphi
        b2 = m_contact + mab * G * beta
        epdd = (b1 - mab * b2 * inv_i) * P[I_INV_DEN2]
        betadd = (b2 - mab * epdd) * inv_i
        gdd = 0.0
    out[0], out[1] = _corner(epdd, betadd, ls, a)
    out[2] = gdd
    out[8] = _side_force(FG, f_axial, m + mt, G, mt, lt, sg, cg, vg, gdd, tphi)


@numba.njit(cache=True)
def _motion_offset(beta, betad, P, G, tphi, FG, FR, sum_f, m_contact, f_axial, y, out):
    """:func:`_motion` with a pin offset ``d_p`` (docs/model.md s.3, docs/derivation.md).

    The gas force's and the piston's axial inertia's moment about the pin
    (:func:`pistones.models.linkage.pin_offset_moment`, ``cos(beta) = 1``), the coupling
    ``m_pis ((a-b) + d_p beta)`` and the CG's centripetal term ``-m_pis d_p beta'^2`` of the
    exact rigid body, to first order in ``beta``. Kept apart so that the centred pin's code
    (and bits) are untouched.
    """
    dp = P[I_PIN_OFF]
    m = P[I_MPIS] + P[I_MPIN]
    mab = P[I_MPIS] * (P[I_A] - P[I_B] + dp * beta)
    inv_i = P[I_INV_I]
    mt, lt = P[I_MT], P[I_LT]
    gm, vg = y[2], y[5]
    m_c = m_contact + _pin_offset_moment(dp, FG, P[I_MPIS], G, math.cos(beta))
    centripetal = -P[I_MPIS] * dp * betad * betad
    if P[I_NES] > 0.0:
        torque = _torsion(gm - beta, vg - betad, P[I_KT], P[I_CT])
        sg = math.sin(gm)
        cg = math.cos(gm)
        b1, b2, b3 = pin_frame_rhs(sum_f, m_c, FR, G, beta, vg, sg, cg, torque, tphi, P)
        epdd, betadd, gdd = solve_pin_frame_coupled(b1 + centripetal, b2, b3, cg, sg, tphi, mab, P)
    else:
        sg = 0.0
        cg = 1.0
        b1 = sum_f + (FR + m * G) * tphi + centripetal
        b2 = m_c + P[I_MPIS] * (P[I_A] - P[I_B]) * G * beta
        epdd = (b1 - mab * b2 * inv_i) / (m - mab * mab * inv_i)
        betadd = (b2 - mab * epdd) * inv_i
        gdd = 0.0
    out[0], out[1] = _corner(epdd, betadd, P[I_LS], P[I_A])
    out[2] = gdd
    out[8] = _side_force(FG, f_axial, m + mt, G, mt, lt, sg, cg, vg, gdd, tphi)


@numba.njit(cache=True)
def evaluate(t, y, P, th0, step, ptab, dptab, offset_deg, out):
    """Equations of motion at ``(t, y)``.

    Fills ``out`` (length 16): accelerations ``e_t'', e_b'', gamma''``, contact forces
    ``f_A..f_D``, ``F_G``, side force ``R_x tan(phi)``, ``x_pin'``, pressure and the four
    work integrands (TS, ATS, TS loading, ATS loading). ``offset_deg`` maps the absolute
    crank angle into the pressure table's domain.
    """
    xd, xdd, tphi, p, FG = _drive(t, P, th0, step, ptab, dptab, offset_deg)
    et, eb, vt, vb = y[0], y[1], y[3], y[4]
    c, kh, ch0 = P[I_C], P[I_KH], P[I_CH0]
    # the law is zero without penetration; skipping it there saves its square roots
    fA = _hertz(et - c, vt, kh, ch0) if et > c else 0.0
    fB = _hertz(-et - c, -vt, kh, ch0) if -et > c else 0.0
    fC = _hertz(eb - c, vb, kh, ch0) if eb > c else 0.0
    fD = _hertz(-eb - c, -vb, kh, ch0) if -eb > c else 0.0
    sum_f, m_contact = _resultants(fA, fB, fC, fD, P[I_LS], P[I_A])
    _motion(y, P, xdd, tphi, FG, sum_f, m_contact, 0.0, out)
    _fill_common(out, fA, fB, fC, fD, FG, xd, p, vt, vb)


@numba.njit(cache=True, inline="always")
def _fill_common(out, fA, fB, fC, fD, FG, xd, p, vt, vb):
    out[3] = fA
    out[4] = fB
    out[5] = fC
    out[6] = fD
    out[7] = FG
    out[9] = xd
    out[10] = p
    out[11] = fA * vt + fC * vb
    out[12] = -fB * vt - fD * vb
    out[13] = fA * max(vt, 0.0) + fC * max(vb, 0.0)
    out[14] = fB * max(-vt, 0.0) + fD * max(-vb, 0.0)


N_OUT = 16




# ---- the lubricated skirt (contact.model = "reynolds"; docs/lubrication.md s.4) --------------
#: extra channels of :func:`evaluate_film` after the :data:`N_OUT` of :func:`evaluate`
FILM_CHANNELS = ("h_min_TS", "h_min_ATS", "W_TS", "W_ATS", "F_fric", "M_fric", "power", "Wa_TS", "Wa_ATS")
(O_H_MIN_TS, O_H_MIN_ATS, O_W_TS, O_W_ATS, O_F_FRIC, O_M_FRIC, O_POWER, O_WA_TS,
 O_WA_ATS) = range(N_OUT, N_OUT + len(FILM_CHANNELS))
N_OUT_FILM = N_OUT + len(FILM_CHANNELS)


@numba.njit(cache=True, inline="always")
def equivalent_corner_loads(w_ts, w_ats, m_ts, m_ats, skirt_length, a):
    """Compressive loads at the four corners statically equivalent to each film side's load.

    Side TS carries ``W_TS`` (N, pushing the piston toward ATS) with the moment ``M_TS`` about
    the pin (N m), side ATS ``W_ATS`` and ``M_ATS``; the corner loads ``f_A + f_C = W_TS``,
    ``f_B + f_D = W_ATS`` have the same resultants as :func:`pistones.models.skirt.contact_resultants`
    reads them, so the dry model's work integrals and plots apply to the film unchanged
    (docs/lubrication.md s.7). Non-negative while the side's centre of pressure lies on the skirt.
    """
    f_c = (m_ts + a * w_ts) / skirt_length
    f_d = (a * w_ats - m_ats) / skirt_length
    return w_ts - f_c, w_ats - f_d, f_c, f_d


@numba.njit(cache=True)
def evaluate_film(t, y, P, th0, step, ptab, dptab, offset_deg, FP, fwork, fout, out):
    """Equations of motion at ``(t, y)`` with the oil film on the skirt instead of the corners.

    The same rows as :func:`evaluate`; the skirt loads are the film's (``FP``, ``fwork``:
    :func:`pistones.models.film.skirt.pack_film_params`, :func:`~pistones.models.film.skirt.film_work`;
    ``fout`` receives the film's channels, damping derivatives included), and its friction
    force enters the rod's axial force. ``out`` (length ``N_OUT_FILM``): the
    :func:`evaluate` channels, with ``f_A..f_D`` the equivalent corner loads
    (:func:`equivalent_corner_loads`), then ``FILM_CHANNELS`` (m, N, N m, W).
    """
    xd, xdd, tphi, p, FG = _drive(t, P, th0, step, ptab, dptab, offset_deg)
    skirt_film_loads(y[0], y[1], y[3], y[4], xd, FP, fwork, fout)
    _motion(y, P, xdd, tphi, FG, fout[OUT_F_LAT], fout[OUT_M_PIN], fout[OUT_F_FRIC], out)
    pack_film_outputs(out, fout, FG, xd, p, y[3], y[4], P)


@numba.njit(cache=True, inline="always")
def pack_film_outputs(out, fout, FG, xd, p, vt, vb, P):
    """Fill ``out`` (length ``N_OUT_FILM``) from a film's load channels ``fout`` (:data:`.film.skirt.OUT_NAMES`),
    the rows' accelerations and side force already in ``out[0..2]``, ``out[8]``.

    The equivalent corner loads (:func:`equivalent_corner_loads`), the gas force ``FG`` (N), ``x_pin'`` ``xd``
    (m/s), the pressure ``p`` (Pa) and the work integrands at the corner speeds ``vt``, ``vb`` (m/s) as
    :func:`evaluate` fills them, then the :data:`FILM_CHANNELS`. One copy for every film: :func:`evaluate_film`
    (the rigid skirt) and the dynamic elastic skirt's right-hand side
    (:func:`pistones.analysis.backends.ode.content_run.dynamic_rhs`).
    """
    fA, fB, fC, fD = equivalent_corner_loads(fout[OUT_W_TS], fout[OUT_W_ATS], fout[OUT_M_TS], fout[OUT_M_ATS],
                                             P[I_LS], P[I_A])
    _fill_common(out, fA, fB, fC, fD, FG, xd, p, vt, vb)
    out[O_H_MIN_TS] = fout[OUT_H_MIN_TS]
    out[O_H_MIN_ATS] = fout[OUT_H_MIN_ATS]
    out[O_W_TS] = fout[OUT_W_TS]
    out[O_W_ATS] = fout[OUT_W_ATS]
    out[O_F_FRIC] = fout[OUT_F_FRIC]
    out[O_M_FRIC] = fout[OUT_M_FRIC]
    out[O_POWER] = fout[OUT_POWER]
    out[O_WA_TS] = fout[OUT_WA_TS]
    out[O_WA_ATS] = fout[OUT_WA_ATS]


@numba.njit(cache=True)
def evaluate_given_loads(t, y, P, th0, step, ptab, dptab, offset_deg, sum_f, m_contact, f_axial, out):
    """The rows of :func:`evaluate` with given skirt loads (N, N m) and axial friction (N).

    Fills ``out[0..2]`` (accelerations), ``out[7..10]`` (``F_G``, side force, ``x_pin'``,
    pressure). Cheap (no film solve): the wet integrator's Jacobian columns and its output
    grid use it with the film loads linearised or interpolated.
    """
    xd, xdd, tphi, p, FG = _drive(t, P, th0, step, ptab, dptab, offset_deg)
    _motion(y, P, xdd, tphi, FG, sum_f, m_contact, f_axial, out)
    out[7] = FG
    out[9] = xd
    out[10] = p
