"""Loads of the lubricated skirt on the piston: both film sides, compiled for the integrators.

Each skirt side (TS around ``psi = 0``, ATS around ``psi = pi``, each spanning
``lube.arc_deg``) carries a Reynolds film (:mod:`.reynolds`, Swift-Stieber cavitation)
of thickness :func:`.geometry.film_thickness`, plus Greenwood-Tripp asperity pressure
``p_a`` where ``Lambda = h / sigma < 4`` (:mod:`.asperity`). With ``x = (B/2) psi``,
``dA = dx dy`` and ``U = dx_pin/dt`` (the liner's speed along ``+y``, down the skirt, seen
from the piston)::

    F_lat = -int (p + p_a) cos(psi) dA                        lateral force, + toward TS (N)
    M_lat = int -(p + p_a) cos(psi) (a - y) dA                its moment about the pin (N m)
    tau   = eta U / h + (h/2) dp/dy                           film shear along +y (Pa)
    F_x   = -[int tau dA + sgn(U) (tau_e A_a + C_pb W_a)]     friction along +x (up) (N)
    M_f   = int -(B/2) cos(psi) dF_x                          its moment about the pin (N m)
    A_a   = pi^2 (n b s)^2 int F_2(Lambda) dA,  W_a = int p_a dA

``F_lat`` pushes the skirt away from the thin film on either side; the moment sign is
that of the dry model's tilt row (a lateral force above the pin, ``y < a``, gives a
positive moment); ``tau`` is the shear the oil exerts on the piston, including the axial
component of the pressure on the sloped skirt surface (momentum balance across the film,
the liner being straight). ``F_x`` opposes the sliding for the Couette and boundary
parts. How ``F_x`` and ``M_f`` enter the equations of motion: docs/lubrication.md.

The film thickness that enters Reynolds is floored smoothly,
``h_eff = h_f + (h - h_f + sqrt((h - h_f)^2 + h_f^2)) / 2`` (``lube.film_floor``; ``h_eff``
tends to ``h_f`` where the skirt nominally overlaps the liner and to
``h + h_f^2 / (4 h)`` for ``h >> h_f``), so that Reynolds stays well-posed; the asperity pressure uses the
raw ``h`` and carries that load. Integrals use the trapezoidal rule on the solver's
nodes (pressure is zero on the edges, the asperity pressure is not).

Reduced model for the integrators: the default grid is coarse (``lube.n_circ`` x
``lube.n_axial`` = 8 x 16 intervals per side, solved on the symmetric half) and the
integrated loads are Richardson-extrapolated from it and the 4 x 8 grid,
``L = (4 L_h - L_2h) / 3`` (``lube.richardson = 1``), which removes the leading
second-order error; its agreement with the fine-grid solve is stated and tested in
docs/lubrication.md.

Mass-conserving mode (``lube.cavitation = "mass-conserving"``, ``P[FP_CAV] = 2``,
docs/lubrication.md s.11.2.1): the work array also holds the fill fraction of every half-grid
node of both sides and grids (:func:`n_theta` of them from :func:`theta_offset`, set by the
caller: they are states of the integrator) and the kernel writes their rates right after
them. Nodes with ``theta < 1`` are held cavitated, the Couette flux carries ``theta h`` and the
squeeze term ``theta dh/dt``; elsewhere the Swift-Stieber LCP decides, and its outflow at a
cavitated node is the rate of emptying, ``dtheta/dt = -r / (12 eta h)``.

Public compiled API (for ``numba`` callers): :func:`skirt_film_loads` writes the
``OUT_*`` channels into ``out``; :func:`pack_film_params` builds its parameter vector
(``FP_*`` indices) and :func:`film_work` its work array (warm-start pressure fields and
the last film and asperity fields, which :func:`skirt_film` returns for plots).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .asperity import asperity_pressure_coefficient, gt_f2_scalar, gt_f52_scalar, reduced_modulus
from .geometry import min_film_thickness
from .reynolds import _residual_at, _tri_solve2, coefficients_into, solve_active_set_ws

__all__ = [
    "FP_NAMES", "N_FP", "OUT_NAMES", "N_OUT", "SIDES", "pack_film_params", "film_work",
    "skirt_film_loads", "skirt_film", "SkirtFilmResult",
    "OUT_F_LAT", "OUT_M_PIN", "OUT_F_FRIC", "OUT_M_FRIC", "OUT_POWER", "OUT_H_MIN_TS",
    "OUT_H_MIN_ATS", "OUT_W_TS", "OUT_W_ATS", "OUT_WA_TS", "OUT_WA_ATS", "OUT_FF_TS",
    "OUT_FF_ATS", "OUT_ITER_TS", "OUT_ITER_ATS", "OUT_DFLAT_DET", "OUT_DFLAT_DEB", "OUT_DMPIN_DET",
    "OUT_DMPIN_DEB", "OUT_DFFRIC_DET", "OUT_DFFRIC_DEB", "OUT_M_TS", "OUT_M_ATS", "OUT_UNITS",
    "DAMPING_CHANNELS", "side_min_film", "FP_NPROF", "n_theta", "theta_offset", "inflow_slot", "film_oil_volume",
    "FP_SUPPLY", "FP_LINER_X0", "FP_LINER_DX", "FP_LINER_N", "FP_LINER_FILM", "N_END_FLUX", "n_supply_slots",
    "FP_SKIRT_COMP", "FP_KMAT", "film_min", "winkler_deflection",
]

SIDES = ("TS", "ATS")
#: the elastic solve's restarts from the Winkler pad (after the warm start and a start from zero
#: failed): the gaps h_g in clearances, tried in turn (docs/lubrication.md s.11.3.1)
PAD_GAPS = np.array([1.0, 2.0, 0.5, 4.0])
N_PAD_STARTS = 4

# ---- packed parameter vector ---------------------------------------------------------------
FP_NAMES = ("radius", "skirt_length", "pin", "clearance", "barrel_radius", "crown", "half_arc",
            "eta", "sigma", "asperity_coef", "contact_area_coef", "tau_e", "c_pb", "n_circ",
            "n_axial", "film_floor", "cavitation", "max_iter", "richardson", "derivatives", "n_profile",
            "pin_offset", "supply", "liner_x0", "liner_dx", "liner_n", "liner_film", "skirt_compliance",
            "compliance_nodes")
(FP_R, FP_LS, FP_A, FP_C, FP_RF, FP_YC, FP_HALF_ARC, FP_ETA, FP_SIGMA, FP_KASP, FP_KAA,
 FP_TAU_E, FP_CPB, FP_NC, FP_NY, FP_HF, FP_CAV, FP_MAXIT, FP_RICH, FP_DERIV, FP_NPROF,
 FP_PIN_OFF, FP_SUPPLY, FP_LINER_X0, FP_LINER_DX, FP_LINER_N, FP_LINER_FILM, FP_SKIRT_COMP,
 FP_KMAT) = range(len(FP_NAMES))
#: the fixed part of the vector; a profile table (``lube.profile_file``, ``n_profile`` stations)
#: follows it as ``y[n], drop[n], ovality[n]``
N_FP = len(FP_NAMES)

# ---- output channels ----------------------------------------------------------------------
OUT_NAMES = ("F_lat", "M_pin", "F_fric", "M_fric", "power", "h_min_TS", "h_min_ATS", "W_TS",
             "W_ATS", "Wa_TS", "Wa_ATS", "Ff_TS", "Ff_ATS", "iter_TS", "iter_ATS",
             "dF_lat_de_t_dot", "dF_lat_de_b_dot", "dM_pin_de_t_dot", "dM_pin_de_b_dot",
             "dF_fric_de_t_dot", "dF_fric_de_b_dot", "M_TS", "M_ATS")
(OUT_F_LAT, OUT_M_PIN, OUT_F_FRIC, OUT_M_FRIC, OUT_POWER, OUT_H_MIN_TS, OUT_H_MIN_ATS, OUT_W_TS,
 OUT_W_ATS, OUT_WA_TS, OUT_WA_ATS, OUT_FF_TS, OUT_FF_ATS, OUT_ITER_TS, OUT_ITER_ATS,
 OUT_DFLAT_DET, OUT_DFLAT_DEB, OUT_DMPIN_DET, OUT_DMPIN_DEB, OUT_DFFRIC_DET,
 OUT_DFFRIC_DEB, OUT_M_TS, OUT_M_ATS) = range(len(OUT_NAMES))
N_OUT = len(OUT_NAMES)
#: the squeeze-damping derivatives (exact for the current cavitated set)
DAMPING_CHANNELS = (OUT_DFLAT_DET, OUT_DFLAT_DEB, OUT_DMPIN_DET, OUT_DMPIN_DEB, OUT_DFFRIC_DET,
                    OUT_DFFRIC_DEB)
#: unit of each output channel
OUT_UNITS = {"F_lat": "N", "M_pin": "N m", "F_fric": "N", "M_fric": "N m", "power": "W",
             "h_min_TS": "m", "h_min_ATS": "m", "W_TS": "N", "W_ATS": "N", "Wa_TS": "N",
             "Wa_ATS": "N", "Ff_TS": "N", "Ff_ATS": "N", "iter_TS": "-", "iter_ATS": "-",
             "dF_lat_de_t_dot": "N s/m", "dF_lat_de_b_dot": "N s/m", "dM_pin_de_t_dot": "N s",
             "dM_pin_de_b_dot": "N s", "dF_fric_de_t_dot": "N s/m", "dF_fric_de_b_dot": "N s/m",
             "M_TS": "N m", "M_ATS": "N m"}


def pack_film_params(params, *, n_circ=None, n_axial=None, richardson=None, cavitation=True,
                     max_iter=100, derivatives=True):
    """The numeric parameter vector of :func:`skirt_film_loads` (``FP_*`` indices).

    Parameters
    ----------
    params : pistones.models.Params
        Uses ``engine.bore``, ``piston.skirt_length``, ``piston.a``, ``contact.clearance``,
        ``contact.e_mod``, ``friction.{radius, eta0, sigma, roughness_group, slope_ratio,
        tau_e, c_pb}`` and ``lube.{arc_deg, crown, poisson, n_circ, n_axial, film_floor,
        hot_clearance_change, profile_file}`` (the film's clearance is the hot one, the
        profile table replaces the barrel formula when given).
    n_circ, n_axial : int, optional
        Grid intervals around and along the side (default ``lube.n_circ``, ``lube.n_axial``).
    richardson : bool, optional
        Richardson-extrapolate the integrated loads from this grid and the one with half
        the intervals, ``(4 L_h - L_2h) / 3`` (default ``lube.richardson``); needs
        ``n_circ`` divisible by 4 and ``n_axial`` even.
    cavitation : bool
        Swift-Stieber (default) or full Sommerfeld (diagnostics only).
    max_iter : int
        Cap on active-set steps per side and call.
    derivatives : bool
        Also compute the squeeze-damping channels ``dF_lat_de_t_dot`` ... (about a third
        of the call's cost); False leaves them zero. ``P[FP_DERIV]`` may be switched
        between calls (e.g. on only when an integrator updates its Jacobian).
    """
    lube, fr = params.lube, params.friction
    prof = None
    if lube.profile_file:
        from .profile import read_profile_csv

        prof = read_profile_csv(lube.profile_file, params.piston.skirt_length)
    n_prof = 0 if prof is None else prof[0].size
    P = np.zeros(N_FP + 3 * n_prof)
    P[FP_R] = 0.5 * params.engine.bore
    P[FP_LS] = params.piston.skirt_length
    P[FP_A] = params.piston.a
    # the film sees the running (hot) clearance; contact.clearance stays the cold value
    P[FP_C] = params.contact.clearance + lube.hot_clearance_change
    P[FP_NPROF] = n_prof
    if n_prof:
        P[N_FP:N_FP + n_prof] = prof[0]
        P[N_FP + n_prof:N_FP + 2 * n_prof] = prof[1]
        P[N_FP + 2 * n_prof:] = prof[2]
    P[FP_RF] = fr.radius
    P[FP_YC] = lube.crown
    P[FP_HALF_ARC] = 0.5 * math.radians(lube.arc_deg)
    P[FP_ETA] = fr.eta0
    P[FP_SIGMA] = fr.sigma
    P[FP_KASP] = asperity_pressure_coefficient(fr.roughness_group, fr.slope_ratio,
                                               reduced_modulus(params.contact.e_mod, lube.poisson))
    P[FP_KAA] = math.pi**2 * fr.roughness_group**2
    P[FP_TAU_E] = fr.tau_e
    P[FP_CPB] = fr.c_pb
    P[FP_NC] = int(n_circ if n_circ is not None else lube.n_circ)
    P[FP_NY] = int(n_axial if n_axial is not None else lube.n_axial)
    if P[FP_NC] < 2 or P[FP_NC] % 2 or P[FP_NY] < 2:
        raise ValueError(f"film grid needs an even n_circ >= 2 and n_axial >= 2, got {int(P[FP_NC])} x {int(P[FP_NY])}")
    rich = bool(lube.richardson if richardson is None else richardson)
    if rich and (P[FP_NC] % 4 or P[FP_NY] % 2 or P[FP_NY] < 4):
        raise ValueError(f"Richardson extrapolation needs n_circ divisible by 4 and an even n_axial >= 4, "
                         f"got {int(P[FP_NC])} x {int(P[FP_NY])}")
    P[FP_RICH] = 1.0 if rich else 0.0
    P[FP_DERIV] = 1.0 if derivatives else 0.0
    P[FP_HF] = lube.film_floor
    # 1 Swift-Stieber, 2 mass-conserving (the fill field a state: docs/lubrication.md s.11), 0 none
    P[FP_CAV] = (2.0 if lube.cavitation == "mass-conserving" else 1.0) if cavitation else 0.0
    P[FP_MAXIT] = max_iter
    # issue 21 item 5: the friction moment is about the pin, piston.pin_offset off the axis
    P[FP_PIN_OFF] = params.piston.pin_offset
    # issue 21 item 2: the liner's oil film along the stroke (models/film/supply.py); zeros: flooded
    x0, dx, n_liner, film = 0.0, 0.0, 0, 0.0
    supply = lube.supply == "liner-film" and P[FP_CAV] == 2.0
    if supply:
        from .supply import liner_layout

        x0, dx, n_liner = liner_layout(params, int(P[FP_NY]))
        film = lube.liner_film
    P[FP_SUPPLY] = 1.0 if supply else 0.0
    P[FP_LINER_X0] = x0
    P[FP_LINER_DX] = dx
    P[FP_LINER_N] = n_liner
    P[FP_LINER_FILM] = film
    # issue 21 item 3: the Winkler skirt's compliance 1/k (m/Pa); 0: rigid (docs/lubrication.md s.11.3)
    if lube.skirt == "elastic":
        if lube.compliance_file:
            # the content film (lube.elasticity = "dynamic") takes the matrix on its fine half grid
            # (models/film/content_skirt.py: content_work's stiffness); the quasi-static kernel couples Winkler only
            if getattr(lube, "elasticity", "quasi-static") != "dynamic":
                raise ValueError(f"lube.compliance_file = {lube.compliance_file!r}: the quasi-static film kernel "
                                 f"couples the Winkler skirt (lube.skirt_stiffness) only")
            if (P[FP_NC], P[FP_NY]) != (lube.n_circ, lube.n_axial):
                raise ValueError(f"lube.compliance_file = {lube.compliance_file!r}: made for the "
                                 f"{lube.n_circ} x {lube.n_axial} film grid, not {int(P[FP_NC])} x {int(P[FP_NY])}")
            P[FP_KMAT] = (lube.n_circ // 2 + 1) * (lube.n_axial + 1)
        P[FP_SKIRT_COMP] = 1.0 / lube.skirt_stiffness
    return P


@numba.njit(cache=True)
def _block_size(m, ny):
    # per side p, h, p_a on the half grid, then the scratch shared by the sides
    nh = (m + 1) * (ny + 1)
    nj = ny - 1
    return 12 * nh + m * (ny + 1) + (m + 1) * ny + m * nj * (min(m, nj) + 3)


@numba.njit(cache=True)
def _extra_size(m, ny):
    # a grid's allocation-free extras in the work array's tail (see _grid_loads): the row terms both
    # sides share (10 rows of ny + 1), the column cosines (2 m + 1), the nodes' h_eff and slope
    # (2 nh), the side sums (20) and the second right-hand side of the damping solve (m (ny - 1))
    nh = (m + 1) * (ny + 1)
    return 10 * (ny + 1) + 2 * m + 1 + 2 * nh + 20 + m * (ny - 1)


@numba.njit(cache=True)
def _tail_size(P):
    """Length of the work array's scratch tail (after every slot a caller reads): the grids' extras,
    then the coarse grid's channels and end fluxes (``N_OUT + N_END_FLUX``)."""
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    n = _extra_size(m, ny)
    if P[FP_RICH] > 0.0:
        n += _extra_size(m // 2, ny // 2)
    return n + N_OUT + N_END_FLUX


def _layout(P):
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    nh = (m + 1) * (ny + 1)
    return m, ny, nh


def film_work(P):
    """Work array of :func:`skirt_film_loads` (float64, zeros).

    Holds, per side, the pressure of the last call (the warm start), the raw film
    thickness and the asperity pressure on the half grid (``psi`` from the side's edge
    to its axis), then the solver's scratch; a second such block for the half-resolution
    grid when Richardson extrapolation is on. The mass-conserving film's slots follow; the
    array ends with the kernel's scratch tail (:func:`_tail_size` floats, rewritten by every
    call, so that a call allocates nothing).
    """
    m, ny, _ = _layout(P)
    n = _block_size(m, ny)
    if P[FP_RICH] > 0.0:
        n += _block_size(m // 2, ny // 2)
    if P[FP_CAV] == 2.0:
        # the fill fractions (full: 1), their rates and the forced-cavitated flags
        nt = n_theta(P)
        w = np.zeros(n + 2 * nt + m * (ny - 1) + 1 + n_supply_slots(P) + _tail_size(P))
        w[n:n + nt] = 1.0
        if P[FP_SUPPLY] > 0.0:
            # the liner film of both sides (models/film/supply.py), uniform at the start
            o = inflow_slot(P) + 1 + N_END_FLUX
            w[o:o + 2 * int(P[FP_LINER_N])] = P[FP_LINER_FILM]
        return w
    return np.zeros(n + _tail_size(P))


@numba.njit(cache=True)
def n_theta(P):
    """Number of fill-fraction states of the mass-conserving film (0 otherwise): both sides' half
    grids, fine then coarse (Richardson), nodes row-major; edges included (held at the supply)."""
    if P[FP_CAV] != 2.0:
        return 0
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    nt = 2 * (m + 1) * (ny + 1)
    if P[FP_RICH] > 0.0:
        nt += 2 * (m // 2 + 1) * (ny // 2 + 1)
    return nt


#: per side the net oil inflow through the skirt's top and bottom ends (m^3/s): TS top, TS bottom,
#: ATS top, ATS bottom (liner-film supply; the balance's take-up from and deposit on the liner)
N_END_FLUX = 4


@numba.njit(cache=True)
def n_supply_slots(P):
    """Work slots of the liner-film supply after the inflow slot: the end fluxes and both sides' liner film."""
    if P[FP_SUPPLY] == 0.0:
        return 0
    return N_END_FLUX + 2 * int(P[FP_LINER_N])


@numba.njit(cache=True)
def inflow_slot(P):
    """Index in the work array of the fine grid's oil inflow through the edges (m^3/s), mass-conserving film."""
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    return theta_offset(P) + 2 * n_theta(P) + m * (ny - 1)


@numba.njit(cache=True)
def film_oil_volume(P, e_t, e_b, theta):
    """Oil in the fine grid's interior control volumes of both sides (m^3): ``sum theta h_eff dA``.

    ``theta`` are the fill states (:func:`n_theta`, fine grid first), taken as they are: a
    refilling node's overshoot above 1 is oil that node holds (the fluxes see it as full).
    Its rate is the kernel's edge inflow (:func:`inflow_slot`) exactly (tested).
    """
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    nh = (m + 1) * (ny + 1)
    R = P[FP_R]
    ls = P[FP_LS]
    c = P[FP_C]
    yc = P[FP_YC]
    inv2rf = 0.5 / P[FP_RF]
    half = P[FP_HALF_ARC]
    hf = P[FP_HF]
    dpsi = 2.0 * half / (2 * m)
    dx = R * dpsi
    dy = ls / ny
    k = (e_b - e_t) / ls
    v = 0.0
    for s in range(2):
        psi0 = (0.0 if s == 0 else math.pi) - half
        for i in range(1, m + 1):
            wx = 0.5 if i == m else 1.0
            cn = math.cos(psi0 + i * dpsi)
            for j in range(1, ny):
                y = j * dy
                h = c - (e_t + k * y) * cn + _surface(P, y, cn, yc, inv2rf)
                th = theta[s * nh + i * (ny + 1) + j]
                v += 2.0 * wx * dx * dy * th * _floored(h, hf)
    return v


@numba.njit(cache=True)
def theta_offset(P):
    """Where the fill fractions start in the work array (their rates follow, ``n_theta`` later)."""
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    n = _block_size(m, ny)
    if P[FP_RICH] > 0.0:
        n += _block_size(m // 2, ny // 2)
    return n


@numba.njit(cache=True, inline="always")
def _floored(h, hf):
    # h_eff = h_f + smooth max(h - h_f, 0): ~h for h >> h_f (error h_f^2 / 4h), -> h_f for h << 0
    d = h - hf
    return hf + 0.5 * (d + math.sqrt(d * d + hf * hf))


@numba.njit(cache=True, inline="always")
def _floored_slope(h, hf):
    d = h - hf
    r = math.sqrt(d * d + hf * hf)
    return 0.5 * (1.0 + d / r) if r > 0.0 else 1.0


@numba.njit(cache=True, inline="always")
def _profile_at(P, y, cn):
    """Surface drop (m) and its axial slope of the profile table at ``y``, ``cos psi = cn``."""
    n = int(P[FP_NPROF])
    o = N_FP
    j = 0
    while j < n - 2 and P[o + j + 1] < y:
        j += 1
    y0 = P[o + j]
    y1 = P[o + j + 1]
    w = (y - y0) / (y1 - y0)
    d0 = P[o + n + j]
    d1 = P[o + n + j + 1]
    v0 = P[o + 2 * n + j]
    v1 = P[o + 2 * n + j + 1]
    s2 = 1.0 - cn * cn
    drop = d0 + w * (d1 - d0) + s2 * (v0 + w * (v1 - v0))
    slope = ((d1 - d0) + s2 * (v1 - v0)) / (y1 - y0)
    return drop, slope


@numba.njit(cache=True, inline="always")
def _surface(P, y, cn, yc, inv2rf):
    # the barrel formula (the same operations as before profiles existed) or the table
    if P[FP_NPROF] > 0.0:
        return _profile_at(P, y, cn)[0]
    return (y - yc) * (y - yc) * inv2rf


@numba.njit(cache=True)
def film_min(P, e_t, e_b, side, fa, fb, s):
    """Minimum film of a side (m) for the integrators: the rigid gap's exact minimum
    (:func:`side_min_film`), or on the elastic skirt the kernel's deformed minimum
    (``OUT_H_MIN_*``) interpolated linearly between two solves' channels ``fa``, ``fb`` at ``s``."""
    if P[FP_SKIRT_COMP] > 0.0:
        return (1.0 - s) * fa[OUT_H_MIN_TS + side] + s * fb[OUT_H_MIN_TS + side]
    return side_min_film(P, 0.0 if side == 0 else math.pi, e_t, e_b)


@numba.njit(cache=True)
def side_min_film(P, psi_c, e_t, e_b):
    """Exact minimum film of one side (m): :func:`.geometry.min_film_thickness`, or with a profile table
    the smallest over its stations and the skirt ends on the side's axis and edges (``h`` is
    piecewise linear in ``y`` between stations and concave in ``cos psi``)."""
    if P[FP_NPROF] == 0.0:
        return min_film_thickness(psi_c, P[FP_HALF_ARC], e_t, e_b, P[FP_C], P[FP_LS], P[FP_RF], P[FP_YC])
    n = int(P[FP_NPROF])
    ls = P[FP_LS]
    c = P[FP_C]
    best = math.inf
    for cp in (math.cos(psi_c), math.cos(psi_c + P[FP_HALF_ARC])):
        for q in range(n + 2):
            if q < n:
                y = P[N_FP + q]
                if y < 0.0 or y > ls:
                    continue
            else:
                y = 0.0 if q == n else ls
            drop = _profile_at(P, y, cp)[0]
            h = c - (e_t + (e_b - e_t) * y / ls) * cp + drop
            if h < best:
                best = h
    return best


@numba.njit(cache=True, inline="always")
def _upwind_fills(theta, i, j, u):
    """The fill fractions (capped at 1) of node ``(i, j)`` and of its north and south faces' upwind nodes."""
    tc = theta[i, j] if theta[i, j] < 1.0 else 1.0
    if u >= 0.0:
        return tc, tc, (theta[i, j - 1] if theta[i, j - 1] < 1.0 else 1.0)
    return tc, (theta[i, j + 1] if theta[i, j + 1] < 1.0 else 1.0), tc


@numba.njit(cache=True)
def _mc_rhs(m, ny, dy, eta, u, theta, hy, ht, f, forced, si, sj):
    """Mass-conserving right-hand side: the Couette flux carries theta h (upwind theta), the squeeze
    term theta dh/dt; nodes only partly filled (theta < 1) are flagged to be held cavitated."""
    for i in range(1, m + 1):
        half_row = 0.5 if i == m else 1.0
        for j in range(1, ny):
            tc, tn, ts = _upwind_fills(theta, i, j, u)
            f[i, j] = -half_row * (6.0 * eta * u * (tn * hy[i, j] - ts * hy[i, j - 1]) / dy
                                   + 12.0 * eta * tc * ht[i, j])
            forced[(i - 1) * si + (j - 1) * sj] = 1.0 if theta[i, j] < 1.0 else 0.0


@numba.njit(cache=True, inline="always")
def _floored_curv(h, hf):
    # d^2 h_eff / dh^2 of the smooth floor
    d = h - hf
    r = math.sqrt(d * d + hf * hf)
    return 0.5 * hf * hf / (r * r * r) if r > 0.0 else 0.0


@numba.njit(cache=True)
def _asperity_slope(kasp, sig, h):
    # d p_a / dh (Pa/m) of the Greenwood-Tripp pressure, central difference in Lambda
    lam = h * sig
    if lam >= 4.0 + 1e-6:
        return 0.0
    e = 1e-6
    return kasp * (gt_f52_scalar(lam + e) - gt_f52_scalar(lam - e)) / (2.0 * e) * sig


@numba.njit(cache=True)
def winkler_deflection(p, h_rigid, comp, kasp, sig):
    """Radial deflection of a Winkler skirt node under film pressure ``p`` and its asperity pressure.

    Solves ``delta = comp (p + p_a(h_rigid + delta))`` (``comp = 1/k``, m/Pa; ``p_a`` the
    Greenwood-Tripp pressure of the deformed gap, :mod:`.asperity`) by Newton's method from
    ``delta = comp p``, where the residual is <= 0; the residual is concave and increasing, so the
    iterates rise monotonically to the one root. Returns ``(delta, d delta / d p)``.
    """
    d = comp * p
    if (h_rigid + d) * sig >= 4.0:
        return d, comp
    for _ in range(60):
        h = h_rigid + d
        g = d - comp * (p + kasp * gt_f52_scalar(h * sig))
        gp = 1.0 - comp * _asperity_slope(kasp, sig, h)
        step = g / gp
        d -= step
        if abs(step) <= 1e-14 * abs(d) + 1e-20:
            break
    return d, comp / (1.0 - comp * _asperity_slope(kasp, sig, h_rigid + d))


@numba.njit(cache=True)
def _elastic_fields(m, ny, P, p, hn, hx, hy, ht, nodes, hxr, hyr):
    """Deformed films from the pressure: ``delta`` and ``d delta/dp`` on the nodes (rows 2, 3 of
    ``nodes``), the raw deformed ``hn``, floored faces (mean deflection of their nodes) and ``ht``."""
    comp = P[FP_SKIRT_COMP]
    hf = P[FP_HF]
    sig = 1.0 / P[FP_SIGMA]
    kasp = P[FP_KASP]
    for i in range(m + 1):
        for j in range(ny + 1):
            q = i * (ny + 1) + j
            d, dd = winkler_deflection(p[i, j], nodes[0, q], comp, kasp, sig)
            nodes[2, q] = d
            nodes[3, q] = dd
            h = nodes[0, q] + d
            hn[i, j] = h
            # quasi-static elasticity: the squeeze term is the rigid motion's (docs/lubrication.md s.11.3)
            ht[i, j] = nodes[1, q] * _floored_slope(h, hf)
    for i in range(m):
        for j in range(ny + 1):
            hx[i, j] = _floored(hxr[i, j] + 0.5 * (nodes[2, i * (ny + 1) + j] + nodes[2, (i + 1) * (ny + 1) + j]), hf)
    for i in range(m + 1):
        for j in range(ny):
            hy[i, j] = _floored(hyr[i, j] + 0.5 * (nodes[2, i * (ny + 1) + j] + nodes[2, i * (ny + 1) + j + 1]), hf)


@numba.njit(cache=True)
def _band_lu(ab, n, bw):
    # in-place LU without pivoting of a band matrix, ab[k, bw + c - k] = A[k, c]; False on a bad pivot
    for kk in range(n):
        piv = ab[kk, bw]
        if not abs(piv) > 0.0:
            return False
        hi = kk + bw if kk + bw < n - 1 else n - 1
        for r in range(kk + 1, hi + 1):
            a = ab[r, bw + kk - r]
            if a == 0.0:
                continue
            lv = a / piv
            ab[r, bw + kk - r] = lv
            for c in range(kk + 1, hi + 1):
                ab[r, bw + c - r] -= lv * ab[kk, bw + c - kk]
    return True


@numba.njit(cache=True)
def _band_solve(ab, b, n, bw):
    for r in range(n):
        lo = r - bw if r > bw else 0
        s = b[r]
        for c in range(lo, r):
            s -= ab[r, bw + c - r] * b[c]
        b[r] = s
    for r in range(n - 1, -1, -1):
        hi = r + bw if r + bw < n - 1 else n - 1
        s = b[r]
        for c in range(r + 1, hi + 1):
            s -= ab[r, bw + c - r] * b[c]
        b[r] = s / ab[r, bw]


@numba.njit(cache=True)
def _band_solve_grid(rhs, q, ab, act, m, ny, si, sj, bw):
    """``J_I q = rhs`` with the factors of :func:`_elastic_solve` (``q = 0`` on the cavitated set and edges)."""
    n = m * (ny - 1)
    b = np.empty(n)
    for i in range(m):
        for j in range(ny - 1):
            kk = i * si + j * sj
            b[kk] = 0.0 if act[kk] > 0.5 else rhs[i + 1, j + 1]
    _band_solve(ab, b, n, bw)
    for i in range(m + 1):
        for j in range(ny + 1):
            q[i, j] = 0.0
    for i in range(m):
        for j in range(ny - 1):
            q[i + 1, j + 1] = b[i * si + j * sj]


@numba.njit(cache=True)
def _merit(m, ny, p, aw, ae, as_, an, f, forced, mc, si, sj, cav, dsc, refresh):
    """The complementarity residual ``phi = min(p, r / d)`` (Pa; ``r / d`` without cavitation) over the
    unknowns, ``d`` the diagonal ``a_P`` (taken now if ``refresh``, else the one of ``dsc``): its
    summed square and its largest magnitude."""
    s = 0.0
    big = 0.0
    for i in range(1, m + 1):
        for j in range(1, ny):
            kk = (i - 1) * si + (j - 1) * sj
            if refresh:
                dsc[kk] = aw[i, j] + ae[i, j] + as_[i, j] + an[i, j]
            if mc and forced[kk] > 0.5:
                v = p[i, j]
            else:
                v = _residual_at(p, aw, ae, as_, an, f, i, j) / dsc[kk]
                if cav and p[i, j] < v:
                    v = p[i, j]
            s += v * v
            if abs(v) > big:
                big = abs(v)
    return s, big


@numba.njit(cache=True)
def _elastic_eval(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc, nodes, hxr, hyr,
                  si, sj):
    """Films and coefficients at ``p``."""
    _elastic_fields(m, ny, P, p, hn, hx, hy, ht, nodes, hxr, hyr)
    coefficients_into(hx, hy, ht, dx, dy, eta, u, True, aw, ae, as_, an, f)
    if mc:
        _mc_rhs(m, ny, dy, eta, u, theta, hy, ht, f, forced, si, sj)


@numba.njit(cache=True)
def _elastic_solve(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc, nodes, hxr,
                   hyr, ab, act, si, sj, bw):
    """Film and Winkler skirt together on one side's half grid (docs/lubrication.md s.11.3).

    The residual is the rigid kernel's, ``r = K(h) p - f(h)`` (:func:`.reynolds.coefficients_into`,
    and :func:`_mc_rhs` for the mass-conserving film), on the deformed film ``h = h_rigid + delta(p)``
    of :func:`_elastic_fields`. The complementarity ``min(p, r / a_P) = 0`` (Swift-Stieber; partly
    filled nodes of the mass-conserving film, ``theta < 1``, held at ``p = 0``) is solved by
    semismooth Newton (the primal-dual active set of the rigid solve, Hintermueller, Ito & Kunisch
    2003, with the elastic Jacobian): a node with ``p <= r / a_P`` is cavitated and its step is
    ``-p``, the others solve the linearised Reynolds rows with the analytic Jacobian (the Winkler
    layer is node-local, so it keeps the five-point stencil: banded LU, the rigid solve's
    bandwidth), the step halved while ``||min(p, r / a_P)||`` does not fall (Armijo). Converged when
    ``max |min(p, r / a_P)| <= 1e-10`` of the peak pressure (+ 1e-6 Pa). On return the films,
    coefficients and ``ab`` (the Jacobian's factors, for the damping derivatives) are those of the
    returned pressure and ``act`` flags its cavitated set. Returns the Newton steps (negative: not
    settled in ``4 max_iter`` steps). Each step is also limited so that its deflection opens or closes
    no node's film by more than half.
    """
    ni = m
    nj = ny - 1
    n = ni * nj
    hf = P[FP_HF]
    cav = P[FP_CAV] > 0.0
    idx2 = 1.0 / (dx * dx)
    idy2 = 1.0 / (dy * dy)
    c6 = 6.0 * eta * u / dy
    b = np.empty(n)
    pold = np.empty((m + 1, ny + 1))
    # the strongly deformed film (an asperity-borne skirt, h ~ sigma) can take ~150 damped steps from cold
    max_iter = 4 * int(P[FP_MAXIT])
    for i in range(m + 1):
        p[i, 0] = 0.0
        p[i, ny] = 0.0
    for j in range(ny + 1):
        p[0, j] = 0.0
    if mc:
        for i in range(1, m + 1):
            for j in range(1, ny):
                if theta[i, j] < 1.0:
                    p[i, j] = 0.0
    dsc = np.empty(n)
    _elastic_eval(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc, nodes, hxr, hyr,
                  si, sj)
    for it in range(1, max_iter + 1):
        # the merit's scale d is held through the step's line search
        m0, big = _merit(m, ny, p, aw, ae, as_, an, f, forced, mc, si, sj, cav, dsc, True)
        pmax = 0.0
        for i in range(1, m + 1):
            for j in range(1, ny):
                if p[i, j] > pmax:
                    pmax = p[i, j]
        # the Jacobian: identity rows on the cavitated set (step -p), linearised Reynolds elsewhere
        for kk in range(n):
            for d in range(2 * bw + 1):
                ab[kk, d] = 0.0
        for i in range(1, m + 1):
            half = 0.5 if i == m else 1.0
            for j in range(1, ny):
                kk = (i - 1) * si + (j - 1) * sj
                r = _residual_at(p, aw, ae, as_, an, f, i, j)
                diag = aw[i, j] + ae[i, j] + as_[i, j] + an[i, j]
                if (mc and forced[kk] > 0.5) or (cav and p[i, j] <= r / dsc[kk]):
                    act[kk] = 1.0
                    ab[kk, bw] = 1.0
                    b[kk] = -p[i, j]
                    continue
                act[kk] = 0.0
                b[kk] = -r
                if mc:
                    tc, tn, ts = _upwind_fills(theta, i, j, u)
                else:
                    tc = 1.0
                    tn = 1.0
                    ts = 1.0
                q = i * (ny + 1) + j
                pij = p[i, j]
                # west face (between i - 1 and i): d r / d h_w = 3 h_w^2 (p - p_W) / dx^2
                hw = hx[i - 1, j]
                gw = 0.5 * _floored_slope(hxr[i - 1, j] + 0.5 * (nodes[2, q - (ny + 1)] + nodes[2, q]), hf)
                cw = 3.0 * hw * hw * idx2 * gw * (pij - p[i - 1, j])
                diag += cw * nodes[3, q]
                if i > 1:
                    ab[kk, bw - si] += -aw[i, j] + cw * nodes[3, q - (ny + 1)]
                if i < m:
                    he = hx[i, j]
                    ge = 0.5 * _floored_slope(hxr[i, j] + 0.5 * (nodes[2, q] + nodes[2, q + ny + 1]), hf)
                    ce = 3.0 * he * he * idx2 * ge * (pij - p[i + 1, j])
                    diag += ce * nodes[3, q]
                    ab[kk, bw + si] += -ae[i, j] + ce * nodes[3, q + ny + 1]
                # south and north faces: Poiseuille and the Couette flux (theta_up h) through them
                hs = hy[i, j - 1]
                gs = 0.5 * _floored_slope(hyr[i, j - 1] + 0.5 * (nodes[2, q - 1] + nodes[2, q]), hf)
                cs = half * (3.0 * hs * hs * idy2 * (pij - p[i, j - 1]) - c6 * ts) * gs
                diag += cs * nodes[3, q]
                if j > 1:
                    ab[kk, bw - sj] += -as_[i, j] + cs * nodes[3, q - 1]
                hnf = hy[i, j]
                gn = 0.5 * _floored_slope(hyr[i, j] + 0.5 * (nodes[2, q] + nodes[2, q + 1]), hf)
                cnn = half * (3.0 * hnf * hnf * idy2 * (pij - p[i, j + 1]) + c6 * tn) * gn
                diag += cnn * nodes[3, q]
                if j < ny - 1:
                    ab[kk, bw + sj] += -an[i, j] + cnn * nodes[3, q + 1]
                # the squeeze term's floor slope at the deformed node
                diag += half * 12.0 * eta * tc * nodes[1, q] * _floored_curv(hn[i, j], hf) * nodes[3, q]
                ab[kk, bw] = diag
        if not _band_lu(ab, n, bw):
            return -it
        if big <= 1e-10 * pmax + 1e-6:
            return it
        _band_solve(ab, b, n, bw)
        # the step, halved while ||min(p, r / a_P)|| does not fall
        for i in range(m + 1):
            for j in range(ny + 1):
                pold[i, j] = p[i, j]
        # at most half the local film opened or closed by one step's deflection (the linearisation's range)
        lam = 1.0
        for i in range(1, m + 1):
            for j in range(1, ny):
                q = i * (ny + 1) + j
                dh = abs(b[(i - 1) * si + (j - 1) * sj]) * nodes[3, q]
                if dh * lam > 0.5 * _floored(hn[i, j], hf):
                    lam = 0.5 * _floored(hn[i, j], hf) / dh
        for _ in range(20):
            for i in range(ni):
                for j in range(nj):
                    p[i + 1, j + 1] = pold[i + 1, j + 1] + lam * b[i * si + j * sj]
            _elastic_eval(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc, nodes,
                          hxr, hyr, si, sj)
            m1, _ = _merit(m, ny, p, aw, ae, as_, an, f, forced, mc, si, sj, cav, dsc, False)
            if m1 <= (1.0 - 1e-4 * lam) * m0:
                break
            lam *= 0.5
    return -max_iter


@numba.njit(cache=True)
def _grid_geometry(m, ny, e_t, e_b, P, geo):
    """The per-row terms of the film thickness that both sides share (one pass for both):
    rows of ``geo`` (each ``ny + 1`` long): 0 node ``y``, 1 ``e_t + k y``, 2 the barrel drop, 3
    unused, 4 the barrel slope ``(y - yc) / rf``, 5 ``1 - y / ls``, 6 ``y / ls``, then at the faces ``y_{j+1/2}``: 7 ``y``,
    8 ``e_t + k y``, 9 the barrel drop. Each entry is the operation the per-node loops did before
    (the same bits)."""
    ls = P[FP_LS]
    rf = P[FP_RF]
    yc = P[FP_YC]
    inv2rf = 0.5 / rf
    dy = ls / ny
    k = (e_b - e_t) / ls
    for j in range(ny + 1):
        y = j * dy
        geo[0, j] = y
        geo[1, j] = e_t + k * y
        geo[2, j] = (y - yc) * (y - yc) * inv2rf
        geo[4, j] = (y - yc) / rf
        geo[5, j] = 1.0 - y / ls
        geo[6, j] = y / ls
    for j in range(ny):
        y = (j + 0.5) * dy
        geo[7, j] = y
        geo[8, j] = e_t + k * y
        geo[9, j] = (y - yc) * (y - yc) * inv2rf


@numba.njit(cache=True)
def _side(m, ny, psi_c, e_t, e_b, e_t_dot, e_b_dot, u, P, p, hn, pa, scratch, res, theta, theta_dot, forced,
          geo, cs, hnode, z2, empty):
    """One side on its half grid: fills ``p``, ``hn`` (raw h), ``pa`` and ``res`` (16 sums).

    The film is symmetric about the side's axis (``h`` depends on ``cos psi``; sliding and
    squeeze are axial), so only ``psi_c - half_arc <= psi <= psi_c`` is solved, with a
    symmetry line at the axis. ``geo``: the rows of :func:`_grid_geometry`; ``cs``, ``hnode``:
    scratch for the column cosines (``2 m + 1``) and the nodes' ``h_eff`` and ``dh_eff/dh``
    (``(2, m + 1, ny + 1)``); ``z2`` the second damping right-hand side (``m (ny - 1)``); ``empty``: a zero-length view (the rigid skirt allocates nothing).
    """
    nh = (m + 1) * (ny + 1)
    R = P[FP_R]
    ls = P[FP_LS]
    c = P[FP_C]
    rf = P[FP_RF]
    yc = P[FP_YC]
    half = P[FP_HALF_ARC]
    eta = P[FP_ETA]
    hf = P[FP_HF]
    inv2rf = 0.5 / rf
    dpsi = 2.0 * half / (2 * m)
    dx = R * dpsi
    dy = ls / ny
    psi0 = psi_c - half
    nprof = P[FP_NPROF] > 0.0
    o = 0
    hx = scratch[o:o + m * (ny + 1)].reshape((m, ny + 1))
    o += m * (ny + 1)
    hy = scratch[o:o + (m + 1) * ny].reshape((m + 1, ny))
    o += (m + 1) * ny
    ht = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    aw = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    ae = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    as_ = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    an = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    f = scratch[o:o + nh].reshape((m + 1, ny + 1))
    o += nh
    ws = scratch[o:]
    k = (e_b - e_t) / ls
    kd = (e_b_dot - e_t_dot) / ls
    heff_n = hnode[0]
    dhe_n = hnode[1]
    # the column cosines: nodes (m + 1), then the x-faces (m)
    cn_c = cs[:m + 1]
    ch_c = cs[m + 1:2 * m + 1]
    for i in range(m + 1):
        cn_c[i] = math.cos(psi0 + i * dpsi)
    for i in range(m):
        ch_c[i] = math.cos(psi0 + (i + 0.5) * dpsi)
    # the elastic (Winkler) skirt keeps the rigid raw films and rates for its Newton solve
    elastic = P[FP_SKIRT_COMP] > 0.0
    if elastic:
        ne = (m + 1) * (ny + 1)
        el_nodes = np.empty((5, ne))
        el_hx = np.empty(m * (ny + 1))
        el_hy = np.empty((m + 1) * ny)
    else:
        el_nodes = empty.reshape((5, 0))
        el_hx = empty
        el_hy = empty
    for i in range(m):
        ch = ch_c[i]
        for j in range(ny + 1):
            if nprof:
                h = c - geo[1, j] * ch + _profile_at(P, geo[0, j], ch)[0]
            else:
                h = c - geo[1, j] * ch + geo[2, j]
            hx[i, j] = _floored(h, hf)
            if elastic:
                el_hx[i * (ny + 1) + j] = h
    for i in range(m + 1):
        cn = cn_c[i]
        for j in range(ny):
            if nprof:
                h = c - geo[8, j] * cn + _profile_at(P, geo[7, j], cn)[0]
            else:
                h = c - geo[8, j] * cn + geo[9, j]
            hy[i, j] = _floored(h, hf)
            if elastic:
                el_hy[i * ny + j] = h
        for j in range(ny + 1):
            y = geo[0, j]
            if nprof:
                h = c - geo[1, j] * cn + _profile_at(P, y, cn)[0]
            else:
                h = c - geo[1, j] * cn + geo[2, j]
            hn[i, j] = h
            # h_eff and d h_eff / dh from one root (the operations of _floored and _floored_slope)
            d = h - hf
            r = math.sqrt(d * d + hf * hf)
            heff_n[i, j] = hf + 0.5 * (d + r)
            dhe = 0.5 * (1.0 + d / r) if r > 0.0 else 1.0
            dhe_n[i, j] = dhe
            # d h_eff / dt = (dh_eff/dh) dh/dt, so the floored film evolves consistently
            ht[i, j] = -(e_t_dot + kd * y) * cn * dhe
            if elastic:
                el_nodes[0, i * (ny + 1) + j] = h
                el_nodes[1, i * (ny + 1) + j] = -(e_t_dot + kd * y) * cn
    mc = P[FP_CAV] == 2.0
    ni = m
    nj = ny - 1
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    if elastic:
        el_ab = np.empty((ni * nj, 2 * bw + 1))
        el_act = np.empty(ni * nj)
    else:
        el_ab = empty.reshape((0, 2 * bw + 1))
        el_act = empty
    n_iter = 0
    if elastic:
        n_iter = _elastic_solve(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc,
                                el_nodes, el_hx.reshape((m, ny + 1)), el_hy.reshape((m + 1, ny)), el_ab, el_act,
                                si, sj, bw)
        if n_iter < 0:
            # a warm start in the wrong basin: once more from zero pressure
            for i in range(m + 1):
                for j in range(ny + 1):
                    p[i, j] = 0.0
            n2 = _elastic_solve(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc,
                                el_nodes, el_hx.reshape((m, ny + 1)), el_hy.reshape((m + 1, ny)), el_ab, el_act,
                                si, sj, bw)
            n_iter = n2 - n_iter if n2 > 0 else n2 + n_iter
        # the warm start's branch of solutions can end (a fold: its Jacobian turns singular as the wall
        # softens or the skirt sinks, docs/lubrication.md s.11.3.1) while another branch goes on: start
        # then from the pressure that holds the deflected wall at a gap h_g over the rigid overlap,
        # p0 = k max(0, h_g - h_rigid) (the Winkler pad), for a ladder of gaps of the clearance's size
        for g in range(N_PAD_STARTS if n_iter < 0 else 0):
            hg = PAD_GAPS[g] * P[FP_C]
            kw = 1.0 / P[FP_SKIRT_COMP]
            for i in range(m + 1):
                for j in range(ny + 1):
                    v = 0.0
                    if i > 0 and 0 < j < ny:
                        v = kw * (hg - el_nodes[0, i * (ny + 1) + j])
                    p[i, j] = v if v > 0.0 else 0.0
            n3 = _elastic_solve(m, ny, dx, dy, eta, u, P, p, hn, hx, hy, ht, aw, ae, as_, an, f, theta, forced, mc,
                                el_nodes, el_hx.reshape((m, ny + 1)), el_hy.reshape((m + 1, ny)), el_ab, el_act,
                                si, sj, bw)
            if n3 > 0:
                n_iter = n3 - n_iter
                break
            n_iter += n3
        # the deformed film's h_eff and slope at the nodes, for the integrals and the derivatives
        for i in range(m + 1):
            for j in range(ny + 1):
                heff_n[i, j] = _floored(hn[i, j], hf)
                dhe_n[i, j] = _floored_slope(hn[i, j], hf)
    else:
        coefficients_into(hx, hy, ht, dx, dy, eta, u, True, aw, ae, as_, an, f)
        if mc:
            _mc_rhs(m, ny, dy, eta, u, theta, hy, ht, f, forced, si, sj)
    if mc:
        if not elastic:
            n_iter = solve_active_set_ws(aw, ae, as_, an, f, p, True, int(P[FP_MAXIT]), True, ws, forced)
        # the fill's rate where the film carries no pressure: r = K p - f = -12 eta h dtheta/dt (halved row)
        for i in range(m + 1):
            for j in range(ny + 1):
                theta_dot[i, j] = 0.0
        for i in range(1, m + 1):
            half_row = 0.5 if i == m else 1.0
            for j in range(1, ny):
                if p[i, j] <= 0.0:
                    r = _residual_at(p, aw, ae, as_, an, f, i, j)
                    theta_dot[i, j] = -r / (half_row * 12.0 * eta * heff_n[i, j])
        # the oil flowing in through the half side's edges (m^3/s): Poiseuille out at the
        # circumferential edge, Couette and Poiseuille at the skirt's top and bottom
        c12 = 1.0 / (12.0 * eta)
        q = 0.0
        for j in range(1, ny):
            hw = hx[0, j]
            q -= hw * hw * hw * c12 * p[1, j] / dx * dy
        # with the liner-film supply also split by end (the liner gives at the leading end and
        # takes at the trailing one; models/film/supply.py); the total's operation order is the
        # split's, so it is the same number either way
        q_top = 0.0
        q_bot = 0.0
        for i in range(1, m + 1):
            wx = 0.5 if i == m else 1.0
            h0 = hy[i, 0]
            h1 = hy[i, ny - 1]
            t_top = theta[i, 0] if u >= 0.0 else theta[i, 1]
            t_bot = theta[i, ny - 1] if u >= 0.0 else theta[i, ny]
            t_top = t_top if t_top < 1.0 else 1.0
            t_bot = t_bot if t_bot < 1.0 else 1.0
            top = -h0 * h0 * h0 * c12 * p[i, 1] / dy + 0.5 * u * h0 * t_top
            bot_p = -h1 * h1 * h1 * c12 * p[i, ny - 1] / dy
            bot_c = 0.5 * u * h1 * t_bot
            q += wx * dx * (top + bot_p - bot_c)
            q_top += wx * dx * top
            q_bot += wx * dx * (bot_p - bot_c)
        res[16] = q
        if P[FP_SUPPLY] > 0.0:
            res[17] = q_top
            res[18] = q_bot
    elif not elastic:
        n_iter = solve_active_set_ws(aw, ae, as_, an, f, p, P[FP_CAV] > 0.0, int(P[FP_MAXIT]), True, ws,
                                     forced[:0])
    # integrals over the whole side (trapezoid; the half grid's columns i < m count twice)
    sig = 1.0 / P[FP_SIGMA]
    kasp = P[FP_KASP]
    kaa = P[FP_KAA]
    tau_e = P[FP_TAU_E]
    cpb = P[FP_CPB]
    sgn = 1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0)
    a_pin = P[FP_A]
    dA = dx * dy
    etau = eta * u
    w_n = 0.0        # int (p + p_a) cos psi dA
    m_n = 0.0        # int (p + p_a) cos psi (a - y) dA
    wa_cos = 0.0     # int p_a cos psi dA
    wa = 0.0         # int p_a dA
    aa = 0.0         # A_a
    fy = 0.0         # friction along +y on the piston
    my = 0.0         # int cos psi dF_y
    for i in range(m + 1):
        cn = cn_c[i]
        wi = (1.0 if i == 0 else 2.0) if i < m else 1.0
        for j in range(ny + 1):
            w = wi * (0.5 if (j == 0 or j == ny) else 1.0) * dA
            y = geo[0, j]
            h = hn[i, j]
            lam = h * sig
            if lam >= 4.0:
                # beyond the Greenwood-Tripp fits' range both are exactly zero (asperity._fit_tail)
                pas = kasp * 0.0
                fa2 = 0.0
            else:
                pas = kasp * gt_f52_scalar(lam)
                fa2 = gt_f2_scalar(lam)
            pa[i, j] = pas
            heff = heff_n[i, j]
            pij = p[i, j]
            pc = w * (pij + pas) * cn
            w_n += pc
            m_n += pc * (a_pin - y)
            wa_cos += w * pas * cn
            wa += w * pas
            aa += w * kaa * fa2
            # shear: Couette eta U / h plus (h/2) dp/dy, the latter integrated by parts
            # (p = 0 on the y-edges): int (h/2) p_y dA = -int (p/2) h_y dA
            hy_slope = -k * cn + (_profile_at(P, y, cn)[1] if nprof else geo[4, j])
            couette = etau / heff
            if mc:
                # only the filled fraction of a cavitated zone is sheared
                couette *= theta[i, j] if theta[i, j] < 1.0 else 1.0
            d_fy = w * (couette - 0.5 * pij * hy_slope
                        + sgn * (tau_e * kaa * fa2 + cpb * pas))
            fy += d_fy
            my += cn * d_fy
    res[0] = w_n
    res[1] = m_n
    res[2] = wa_cos
    res[3] = wa
    res[4] = aa
    res[5] = fy
    res[6] = my
    res[7] = n_iter
    # squeeze-damping derivatives: f is linear in (e_t', e_b'), so with the cavitated set
    # held, dp/de' solves the factored system with df/de' (both right-hand sides in one pass;
    # aw..an are free scratch now)
    if P[FP_DERIV] > 0.0:
        q0 = ae
        q1 = an
        if elastic:
            for d in range(2):
                rhs = aw if d == 0 else as_
                for i in range(m + 1):
                    cn = cn_c[i]
                    hre = (0.5 if i == m else 1.0) * 12.0 * eta
                    for j in range(ny + 1):
                        # f = -12 eta ht (halved on the symmetry row), ht = -shape cos(psi) dh_eff/dh e'
                        rhs[i, j] = hre * geo[5 + d, j] * cn * dhe_n[i, j]
                # the Newton Jacobian at the solution: d/de' of the elastic film's pressure
                _band_solve_grid(rhs, q0 if d == 0 else q1, el_ab, el_act, m, ny, si, sj, bw)
        else:
            _solve_factored2_ws(m, ny, eta, geo, cn_c, dhe_n, q0, q1, ws, z2)
        dw0 = 0.0
        dm0 = 0.0
        dfy0 = 0.0
        dmy0 = 0.0
        dw1 = 0.0
        dm1 = 0.0
        dfy1 = 0.0
        dmy1 = 0.0
        # the edge column i = 0 carries q = 0: its terms (+-0) leave the sums' bits alone
        for i in range(1, m + 1):
            cn = cn_c[i]
            wi = (1.0 if i == 0 else 2.0) if i < m else 1.0
            w = wi * dA
            for j in range(1, ny):
                y = geo[0, j]
                hs = -k * cn + (_profile_at(P, y, cn)[1] if nprof else geo[4, j])
                qc = w * q0[i, j] * cn
                dw0 += qc
                dm0 += qc * (a_pin - y)
                d_fy = -w * 0.5 * q0[i, j] * hs
                dfy0 += d_fy
                dmy0 += cn * d_fy
                qc = w * q1[i, j] * cn
                dw1 += qc
                dm1 += qc * (a_pin - y)
                d_fy = -w * 0.5 * q1[i, j] * hs
                dfy1 += d_fy
                dmy1 += cn * d_fy
        res[8] = dw0
        res[10] = dm0
        res[12] = dfy0
        res[14] = dmy0
        res[9] = dw1
        res[11] = dm1
        res[13] = dfy1
        res[15] = dmy1


@numba.njit(cache=True)
def _solve_factored2_ws(m, ny, eta, geo, cn_c, dhe_n, q0, q1, scratch, z2):
    """Both squeeze-damping solves in one pass on the factor the side's solve left in ``scratch``
    (:func:`.reynolds.solve_factored_ws` for the two right-hand sides ``df/de_t'``, ``df/de_b'``,
    interleaved: each sees the same operations in the same order). ``q0``, ``q1`` receive the
    interior nodes only (their edges are not read)."""
    ni = m
    nj = ny - 1
    n = ni * nj
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    lb = scratch[:n * (bw + 1)].reshape((n, bw + 1))
    z = scratch[n * (bw + 1):n * (bw + 2)]
    act = scratch[n * (bw + 2):n * (bw + 3)]
    for i in range(ni):
        cn = cn_c[i + 1]
        hre = (0.5 if i + 1 == m else 1.0) * 12.0 * eta
        for j in range(nj):
            kk = i * si + j * sj
            if act[kk] > 0.5:
                z[kk] = 0.0
                z2[kk] = 0.0
            else:
                dhe = dhe_n[i + 1, j + 1]
                # f = -12 eta ht (halved on the symmetry row), ht = -shape cos(psi) dh_eff/dh e'
                z[kk] = hre * geo[5, j + 1] * cn * dhe
                z2[kk] = hre * geo[6, j + 1] * cn * dhe
    _tri_solve2(lb, z, z2, n, bw)
    for i in range(ni):
        for j in range(nj):
            kk = i * si + j * sj
            q0[i + 1, j + 1] = z[kk]
            q1[i + 1, j + 1] = z2[kk]


@numba.njit(cache=True)
def _grid_loads(m, ny, e_t, e_b, e_t_dot, e_b_dot, u, P, work, out, th_grid, thd_grid, forced, ends, extra):
    """Both sides on one grid (``m`` half-grid columns, ``ny`` axial intervals); ``th_grid`` /
    ``thd_grid`` the two sides' fill fractions and their rates (mass-conserving, else empty);
    ``ends`` receives the end fluxes of the liner-film supply (:data:`N_END_FLUX`, else unused)."""
    nh = (m + 1) * (ny + 1)
    scratch = work[6 * nh:]
    # this grid's allocation-free extras (_extra_size, in the work array's tail)
    e0 = 0
    geo = extra[e0:e0 + 10 * (ny + 1)].reshape((10, ny + 1))
    e0 += 10 * (ny + 1)
    cs = extra[e0:e0 + 2 * m + 1]
    e0 += 2 * m + 1
    hnode = extra[e0:e0 + 2 * nh].reshape((2, m + 1, ny + 1))
    e0 += 2 * nh
    res = extra[e0:e0 + 19]
    e0 += 20
    z2 = extra[e0:e0 + m * (ny - 1)]
    for q in range(19):
        res[q] = 0.0
    _grid_geometry(m, ny, e_t, e_b, P, geo)
    q_in = 0.0
    f_lat = 0.0
    m_lat = 0.0
    f_x = 0.0
    m_f = 0.0
    for q in DAMPING_CHANNELS:
        out[q] = 0.0
    for s in range(2):
        psi_c = 0.0 if s == 0 else math.pi
        base = 3 * nh * s
        p = work[base:base + nh].reshape((m + 1, ny + 1))
        hn = work[base + nh:base + 2 * nh].reshape((m + 1, ny + 1))
        pa = work[base + 2 * nh:base + 3 * nh].reshape((m + 1, ny + 1))
        if th_grid.shape[0] > 0:
            th = th_grid[s * nh:(s + 1) * nh].reshape((m + 1, ny + 1))
            thd = thd_grid[s * nh:(s + 1) * nh].reshape((m + 1, ny + 1))
        else:
            th = th_grid.reshape((0, 0))
            thd = thd_grid.reshape((0, 0))
        _side(m, ny, psi_c, e_t, e_b, e_t_dot, e_b_dot, u, P, p, hn, pa, scratch, res, th, thd, forced,
              geo, cs, hnode, z2, work[:0])
        q_in += 2.0 * res[16]          # the mirrored half: the whole side
        if P[FP_SUPPLY] > 0.0:
            ends[2 * s] = 2.0 * res[17]
            ends[2 * s + 1] = 2.0 * res[18]
        f_lat -= res[0]
        m_lat -= res[1]
        # along +x = -y; an axial force at z = (B/2) cos psi has the moment dM = -z dF_x
        f_x -= res[5]
        m_f += P[FP_R] * res[6]
        side_sign = 1.0 if s == 0 else -1.0
        if P[FP_SKIRT_COMP] > 0.0:
            # the elastic skirt: the deformed film's smallest node value (the asperity load's nodes)
            hmin = math.inf
            for q in range(nh):
                if hn.ravel()[q] < hmin:
                    hmin = hn.ravel()[q]
            out[OUT_H_MIN_TS + s] = hmin
        else:
            out[OUT_H_MIN_TS + s] = side_min_film(P, psi_c, e_t, e_b)
        out[OUT_W_TS + s] = side_sign * res[0]
        out[OUT_WA_TS + s] = side_sign * res[2]
        out[OUT_FF_TS + s] = -res[5]
        out[OUT_ITER_TS + s] = res[7]
        # this side's share of the pressure moment (the equivalent corner loads need it)
        out[OUT_M_TS + s] = -res[1]
        for d in range(2):
            out[OUT_DFLAT_DET + d] -= res[8 + d]
            out[OUT_DMPIN_DET + d] += -res[10 + d] + P[FP_R] * res[14 + d]
            out[OUT_DFFRIC_DET + d] -= res[12 + d]
    if P[FP_PIN_OFF] != 0.0:
        # the axial friction's arm from an offset pin is z - pin_offset: dM = -(z - d_p) dF_x
        # adds d_p F_x (skipped at 0: the centred pin's bits are unchanged)
        m_f += P[FP_PIN_OFF] * f_x
        for d in range(2):
            out[OUT_DMPIN_DET + d] += P[FP_PIN_OFF] * out[OUT_DFFRIC_DET + d]
    out[OUT_F_LAT] = f_lat
    out[OUT_M_PIN] = m_lat + m_f
    out[OUT_F_FRIC] = f_x
    out[OUT_M_FRIC] = m_f
    out[OUT_POWER] = -f_x * u
    return q_in


@numba.njit(cache=True)
def skirt_film_loads(e_t, e_b, e_t_dot, e_b_dot, u, P, work, out):
    """Film and asperity loads of both skirt sides on the piston (compiled).

    Parameters
    ----------
    e_t, e_b : float
        Skirt top and bottom eccentricity, positive toward TS (m).
    e_t_dot, e_b_dot : float
        Their rates (m/s).
    u : float
        Axial piston speed ``dx_pin/dt`` (m/s, positive up); in the piston's frame the
        liner slides along ``+y`` (down the skirt) at this speed.
    P : ndarray, shape (N_FP,)
        From :func:`pack_film_params`.
    work : ndarray
        From :func:`film_work`; holds the warm-start pressure (updated). The result does
        not depend on the warm start (the active-set solve is exact).
    out : ndarray, shape (N_OUT,)
        Filled with the ``OUT_*`` channels (units in ``OUT_UNITS``):
        ``F_lat`` lateral force on the piston, + toward TS (N); ``M_pin`` its total
        moment about the pin, lateral plus friction parts (N m); ``F_fric`` friction force
        on the piston along +x, up (N); ``M_fric`` the friction part of ``M_pin`` (N m);
        ``power`` friction power loss ``-F_fric u`` (W); per side ``h_min`` raw minimum
        film (m, negative for a nominal overlap), ``W`` normal load (N, >= 0 when it
        presses the skirt away from that side), ``Wa`` asperity part of ``W`` (N), ``Ff``
        friction force along +x (N), ``iter`` active-set factorisations (negative: not
        settled); the squeeze-damping derivatives (``DAMPING_CHANNELS``); per side ``M``
        the moment of its film and asperity pressure about the pin (N m; ``M_TS + M_ATS``
        is the lateral part of ``M_pin``).

    Returns
    -------
    out : ndarray
        The same array.
    """
    m = int(P[FP_NC]) // 2
    ny = int(P[FP_NY])
    nt = n_theta(P)
    t0 = theta_offset(P)
    nh_f = 2 * (m + 1) * (ny + 1) if nt > 0 else 0
    theta = work[t0:t0 + nt]
    theta_dot = work[t0 + nt:t0 + 2 * nt]
    forced = work[t0 + 2 * nt:t0 + 2 * nt + m * (ny - 1)] if nt > 0 else work[:0]
    q_slot = t0 + 2 * nt + m * (ny - 1)
    ends = work[q_slot + 1:q_slot + 1 + N_END_FLUX] if P[FP_SUPPLY] > 0.0 else work[:0]
    # the scratch tail (_tail_size): the grids' extras, then the coarse grid's channels and end fluxes
    x0 = work.shape[0] - _tail_size(P)
    x1 = x0 + _extra_size(m, ny)
    q_in = _grid_loads(m, ny, e_t, e_b, e_t_dot, e_b_dot, u, P, work, out, theta[:nh_f], theta_dot[:nh_f], forced,
                       ends, work[x0:x1])
    if nt > 0:
        # the fine grid's oil inflow through both sides' edges (m^3/s), for the oil balance
        work[q_slot] = q_in
    if P[FP_RICH] > 0.0:
        # second-order scheme: (4 L_h - L_2h) / 3 removes the leading error term
        # its channels and (unused) end fluxes in the tail: no allocation
        x2 = x1 + _extra_size(m // 2, ny // 2)
        e1 = work.shape[0] - N_OUT - N_END_FLUX
        coarse = work[e1:e1 + N_OUT]
        c_ends = work[e1 + N_OUT:e1 + N_OUT + N_END_FLUX]
        for q in range(N_END_FLUX):
            c_ends[q] = 0.0
        _grid_loads(m // 2, ny // 2, e_t, e_b, e_t_dot, e_b_dot, u, P, work[_block_size(m, ny):], coarse,
                    theta[nh_f:], theta_dot[nh_f:], forced,
                    c_ends if P[FP_SUPPLY] > 0.0 else work[:0], work[x1:x2])
        for q in (OUT_F_LAT, OUT_M_PIN, OUT_F_FRIC, OUT_M_FRIC, OUT_POWER, OUT_W_TS, OUT_W_ATS,
                  OUT_WA_TS, OUT_WA_ATS, OUT_FF_TS, OUT_FF_ATS, OUT_DFLAT_DET, OUT_DFLAT_DEB,
                  OUT_DMPIN_DET, OUT_DMPIN_DEB, OUT_DFFRIC_DET, OUT_DFFRIC_DEB, OUT_M_TS, OUT_M_ATS):
            out[q] = (4.0 * out[q] - coarse[q]) / 3.0
        out[OUT_ITER_TS] += coarse[OUT_ITER_TS]
        out[OUT_ITER_ATS] += coarse[OUT_ITER_ATS]
    return out


@dataclass(frozen=True, eq=False)
class SkirtFilmResult:
    """Film state of both skirt sides at one instant (for plots and checks).

    Attributes
    ----------
    psi : ndarray, shape (2, n_circ + 1)
        Node angles from the thrust axis, TS row 0 (around 0), ATS row 1 (around pi) (rad).
    y : ndarray, shape (n_axial + 1,)
        Node positions from the skirt top (m).
    pressure, asperity_pressure, h : ndarray, shape (2, n_circ + 1, n_axial + 1)
        Film pressure (Pa), Greenwood-Tripp pressure (Pa) and raw film thickness (m).
    loads : dict
        The :func:`skirt_film_loads` channels by name (units in ``OUT_UNITS``).
    """

    psi: np.ndarray
    y: np.ndarray
    pressure: np.ndarray
    asperity_pressure: np.ndarray
    h: np.ndarray
    loads: dict


def skirt_film(params, e_t, e_b, e_t_dot=0.0, e_b_dot=0.0, u=0.0, *, n_circ=None, n_axial=None,
               richardson=None, cavitation=True, theta=None) -> SkirtFilmResult:
    """Python entry: :func:`skirt_film_loads` for one state, with the fields kept.

    Parameters
    ----------
    params : pistones.models.Params
    e_t, e_b : float
        Eccentricities, + toward TS (m).
    e_t_dot, e_b_dot : float
        Their rates (m/s).
    u : float
        Axial piston speed ``dx_pin/dt`` (m/s).
    n_circ, n_axial : int, optional
        Grid (default from ``params.lube``).
    richardson : bool, optional
        Extrapolated loads (default ``lube.richardson``); the fields are the given grid's.
    cavitation : bool
        Swift-Stieber (default) or full Sommerfeld; with ``lube.cavitation = "mass-conserving"`` the
        mass-conserving film, whose fill is a state of a run:
    theta : array_like, optional
        The mass-conserving film's fill states (:func:`n_theta` of them, the run's state layout; the
        ends' fill included): the run's film at this state. Without it the film is full (``theta = 1``),
        which is not the run's film wherever it has cavitated.
    """
    P = pack_film_params(params, n_circ=n_circ, n_axial=n_axial, richardson=richardson,
                         cavitation=cavitation)
    work = film_work(P)
    if theta is not None:
        nt = n_theta(P)
        th = np.asarray(theta, dtype=float).ravel()
        if nt == 0 or th.size != nt:
            raise ValueError(f"theta: {th.size} fill states given, the film has {nt} "
                             f"(lube.cavitation = {params.lube.cavitation!r})")
        t0 = theta_offset(P)
        work[t0:t0 + nt] = th
    out = np.zeros(N_OUT)
    skirt_film_loads(float(e_t), float(e_b), float(e_t_dot), float(e_b_dot), float(u), P, work, out)
    m, ny, nh = _layout(P)
    halfgrid = work[:6 * nh].reshape(2, 3, m + 1, ny + 1)
    # mirror the half grid (edge .. axis) about the side's axis
    fields = np.concatenate([halfgrid, halfgrid[:, :, -2::-1]], axis=2)
    nc = 2 * m
    half = P[FP_HALF_ARC]
    psi = np.stack([np.linspace(-half, half, nc + 1), np.linspace(math.pi - half, math.pi + half, nc + 1)])
    y = np.linspace(0.0, P[FP_LS], ny + 1)
    for a in (psi, y, fields):
        a.setflags(write=False)
    return SkirtFilmResult(psi=psi, y=y, pressure=fields[:, 0], asperity_pressure=fields[:, 2],
                           h=fields[:, 1], loads={k: float(out[i]) for i, k in enumerate(OUT_NAMES)})
