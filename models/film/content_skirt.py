"""The content film (:mod:`.content`) on the two skirt sides: rigid gap, content rates and the piston's loads.

The kernel of the dynamic elastic skirt (``lube.elasticity = "dynamic"``; docs/lubrication.md s.11.3.3-11.3.6)
in the direct ODE's wet run (analysis/backends/ode/content_run.py, content_rosw.py) and Exudyn's ``SkirtFilm``.
Given the piston state ``(e_t, e_b)``, the axial piston speed ``u = dx_pin/dt`` and the film parameter vector of
:func:`.skirt.pack_film_params`, :func:`content_skirt_loads`

- builds each side's rigid raw gap on its **fine half grid** (``lube.n_circ / 2`` x ``lube.n_axial``
  intervals, psi from the side's edge to its axis, a symmetry line there) exactly as
  :func:`.skirt.skirt_film_loads` does (barrel formula or the profile table, the hot clearance,
  ``P[FP_C]``); the Richardson half grid is left out (the loads are the fine grid's, so compare
  with ``lube.richardson = 0``);
- calls :func:`.content.content_rates` on each side with ``colw = cos psi``, ``arm = a - y``,
  the Winkler compliance ``1 / lube.skirt_stiffness`` (the ``comp`` argument, whatever
  ``lube.skirt`` says), the film's asperity and floor parameters and flooded edges (``theta_bc = 1``;
  :func:`content_skirt_loads_supply`: the liner film's fill); or, with a compliance matrix
  (``P[FP_KMAT]`` > 0, ``lube.compliance_file``: :func:`compliance_stiffness` folds it onto the half grid and
  :func:`content_work` carries it), :func:`.content.matrix_fields` (the wall's complementarity problem over
  the side) and :func:`.content.rates_from_fields` (the same fluxes);
- returns the content rates of the unknown nodes and the loads in the channels of
  :data:`.skirt.OUT_NAMES` with :func:`.skirt.skirt_film_loads`'s signs: ``F_lat = -sum (W + W_a)``
  (+ toward TS), ``M_pin`` = the pressure moment ``-sum M`` plus the friction moment, ``F_fric``,
  ``M_fric``, ``power``, per side ``h_min`` (the deformed gap's smallest node, as the elastic
  skirt of s.11.3.1), ``W``, ``Wa``, ``Ff``, ``M``. The damping channels are zero: the loads
  depend on ``(e, c)``, not on ``e'`` (the squeeze is in the content's dynamics).

Friction: the rigid kernel's three parts on the content kernel's fields, per node (trapezoid, the
mirrored half counted twice): Couette ``eta U theta / h_eff`` (``h_eff`` the floored deformed gap,
``theta`` the fill), the pressure term ``-(p/2) dh/dy`` with the *rigid* surface slope (as
s.11.3.1), the boundary part ``sgn(U) (tau_e A_a + C_pb p_a)`` on the deformed gap.

State layout (:func:`n_content`): side TS's unknown nodes in the row-major order of
:func:`.content.unknown_index` (sym), then side ATS's; the content is ``theta h_eff`` (m).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from . import content as C
from .asperity import gt_f2_scalar, gt_f52_scalar
from .skirt import _asperity_slope, _floored_slope
from .skirt import (FP_A, FP_C, FP_ETA, FP_HALF_ARC, FP_HF, FP_KAA, FP_KASP, FP_LS, FP_NC, FP_NPROF, FP_NY,
                    FP_KMAT, FP_PIN_OFF, FP_R, FP_RF, FP_SIGMA, FP_TAU_E, FP_CPB, FP_YC, N_OUT, OUT_F_FRIC, OUT_F_LAT,
                    OUT_FF_TS, OUT_H_MIN_TS, OUT_M_FRIC, OUT_M_PIN, OUT_M_TS, OUT_POWER, OUT_W_TS, OUT_WA_TS,
                    _floored, _profile_at)

__all__ = ["n_content", "content_work", "work_for", "compliance_stiffness", "content_skirt_loads", "content_skirt_loads_supply", "rigid_gaps",
           "initial_content", "CW_QIN", "CW_V", "CW_NFULL", "CW_THMIN", "CW_END", "CW_SIDE", "N_EXTRA", "side_fields",
           "content_block_jacobian", "load_gradient"]

#: extra scalar slots of :func:`content_skirt_loads`'s ``extra`` output: edge inflow of both whole
#: sides (m^3/s), the oil in both whole sides' unknown control volumes (m^3), full-node count
CW_QIN, CW_V, CW_NFULL = 0, 1, 2
#: further slots, written only when ``extra`` has :data:`N_EXTRA` entries (a 3-slot ``extra`` gets the three
#: above only): the smallest fill fraction of the unknown nodes; the net inflow through each end of each whole
#: side (m^3/s; TS top, TS bottom, ATS top, ATS bottom, the order of :data:`.skirt.N_END_FLUX`); the net inflow
#: through both sides' circumferential edges (m^3/s, <= 0 while the film leaks sideways). The end and side
#: fluxes are the face fluxes of :func:`.content.content_rates` on its own fields, so
#: ``ends + side = extra[CW_QIN]`` to rounding (tested).
CW_THMIN, CW_END, CW_SIDE = 3, 4, 8
N_EXTRA = 9


def _dims(P):
    return int(P[FP_NC]) // 2, int(P[FP_NY])


def n_content(P):
    """Number of content states of both sides (the fine half grids' unknown nodes)."""
    m, ny = _dims(P)
    return 2 * m * (ny - 1)


def content_work(P, stiffness=None):
    """The work array of :func:`content_skirt_loads`: per side the node fields (rigid gap, faces, c,
    p, h, theta, dc/dt, theta_bc), column weights and arms, and the kernel's ``out``; with a compliance
    matrix (``P[FP_KMAT]`` the half grid's nodes) then the half grid's stiffness ``stiffness``
    (:func:`pistones.models.film.profile.compliance_half_grid`, both sides) and the scratch of
    :func:`.content.matrix_fields`."""
    m, ny = _dims(P)
    nh = (m + 1) * (ny + 1)
    per_side = 7 * nh + m * (ny + 1) + (m + 1) * ny + (m + 1) + (ny + 1) + C.N_CONTENT_OUT
    nk = int(P[FP_KMAT])
    if nk == 0 or (stiffness is not None and np.size(stiffness) == 0):
        return np.zeros(2 * per_side)          # (an empty stiffness: the fields' part only)
    if nk != nh:
        raise ValueError(f"P[FP_KMAT] = {nk}: the half grid has {nh} nodes")
    G = np.asarray(stiffness, dtype=float) if stiffness is not None else None
    if G is None or G.shape != (nh, nh):
        raise ValueError(f"a compliance matrix run needs the half grid's {nh} x {nh} stiffness, got "
                         f"{None if G is None else G.shape}")
    wk, iwk, prev = C.matrix_scratch(nh)
    return np.concatenate([np.zeros(2 * per_side), G.ravel(), wk, iwk, prev, prev])


@numba.njit(cache=True)
def _matrix_views(w, m, ny):
    """The tail of a compliance matrix run's work array: the stiffness ``G``, :func:`.content.matrix_fields`'
    scratch ``wk``, ``iwk`` and both sides' warm starts ``prev`` (``(2, matrix_state_size)``)."""
    nh = (m + 1) * (ny + 1)
    per_side = 7 * nh + m * (ny + 1) + (m + 1) * ny + (m + 1) + (ny + 1) + C.N_CONTENT_OUT
    o = 2 * per_side
    nw = nh * nh + 7 * nh + 2
    ns = C.matrix_state_size(nh)
    if w.shape[0] < o + nh * nh + nw + 2 * nh + 2 * ns:
        # a Winkler run's work: no tail (placeholders of the same types)
        return np.zeros((1, 1)), w[:1], w[:1], np.zeros((2, 1))
    G = w[o:o + nh * nh].reshape((nh, nh))
    o += nh * nh
    wk = w[o:o + nw]
    o += nw
    iwk = w[o:o + 2 * nh]
    o += 2 * nh
    return G, wk, iwk, w[o:o + 2 * ns].reshape((2, ns))


@numba.njit(cache=True)
def _side_views(w, s, m, ny):
    nh = (m + 1) * (ny + 1)
    per_side = 7 * nh + m * (ny + 1) + (m + 1) * ny + (m + 1) + (ny + 1) + C.N_CONTENT_OUT
    o = s * per_side
    sh = (m + 1, ny + 1)
    hrn = w[o:o + nh].reshape(sh)
    o += nh
    c = w[o:o + nh].reshape(sh)
    o += nh
    p = w[o:o + nh].reshape(sh)
    o += nh
    h = w[o:o + nh].reshape(sh)
    o += nh
    th = w[o:o + nh].reshape(sh)
    o += nh
    dc = w[o:o + nh].reshape(sh)
    o += nh
    tbc = w[o:o + nh].reshape(sh)
    o += nh
    hrx = w[o:o + m * (ny + 1)].reshape((m, ny + 1))
    o += m * (ny + 1)
    hry = w[o:o + (m + 1) * ny].reshape((m + 1, ny))
    o += (m + 1) * ny
    colw = w[o:o + m + 1]
    o += m + 1
    arm = w[o:o + ny + 1]
    o += ny + 1
    out = w[o:o + C.N_CONTENT_OUT]
    return hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, out


@numba.njit(cache=True, inline="always")
def _gap(P, y, cn, et, k, nprof):
    # the rigid skirt's raw gap at axial position y (from the skirt top), cos psi = cn (as skirt._side)
    if nprof:
        drop = _profile_at(P, y, cn)[0]
    else:
        drop = (y - P[FP_YC]) * (y - P[FP_YC]) * (0.5 / P[FP_RF])
    return P[FP_C] - (et + k * y) * cn + drop


@numba.njit(cache=True)
def _side_gap(P, m, ny, psi_c, e_t, e_b, hrn, hrx, hry, colw, arm):
    ls = P[FP_LS]
    half = P[FP_HALF_ARC]
    dpsi = 2.0 * half / (2 * m)
    dy = ls / ny
    k = (e_b - e_t) / ls
    psi0 = psi_c - half
    nprof = P[FP_NPROF] > 0.0
    for i in range(m + 1):
        cn = math.cos(psi0 + i * dpsi)
        colw[i] = cn
        for j in range(ny + 1):
            hrn[i, j] = _gap(P, j * dy, cn, e_t, k, nprof)
        for j in range(ny):
            hry[i, j] = _gap(P, (j + 0.5) * dy, cn, e_t, k, nprof)
    for i in range(m):
        cn = math.cos(psi0 + (i + 0.5) * dpsi)
        for j in range(ny + 1):
            hrx[i, j] = _gap(P, j * dy, cn, e_t, k, nprof)
    for j in range(ny + 1):
        arm[j] = P[FP_A] - j * dy


@numba.njit(cache=True)
def content_skirt_loads(e_t, e_b, u, P, comp, cstate, dcdt, work, out, extra):
    """Content rates and loads of both skirt sides (compiled; module docstring), flooded edges.

    ``cstate`` (:func:`n_content`) the contents (m), ``dcdt`` receives their rates (m/s), ``work`` from
    :func:`content_work`, ``out`` (``N_OUT``) the :data:`.skirt.OUT_NAMES` channels, ``extra`` (3, or
    :data:`N_EXTRA` for the further slots) the edge inflow and the oil of both whole sides (m^3/s, m^3) and the
    number of full unknown nodes. ``comp = 1 / k`` (m/Pa).
    """
    _loads(e_t, e_b, u, P, comp, cstate, dcdt, work, out, extra, False, _NO_G)


@numba.njit(cache=True)
def content_skirt_loads_supply(e_t, e_b, u, P, comp, cstate, dcdt, work, out, extra, g_ends):
    """:func:`content_skirt_loads` with the liner-film supply on both ends of both sides.

    ``g_ends`` (4: TS top, TS bottom, ATS top, ATS bottom) the liner film just outside each end (m;
    :func:`pistones.models.film.supply.ahead_film`). Each end's edge nodes are held at supply.py's fill
    ``min(1, 2 g / H)`` with ``H`` the film at the end's first face as this kernel's Couette flux sees it
    (the floored rigid face gap plus the mean deflection of its two nodes, :func:`edge_fill`), so a starved
    leading end takes up exactly ``U g`` per width, the oil the liner brings.
    """
    _loads(e_t, e_b, u, P, comp, cstate, dcdt, work, out, extra, True, g_ends)


_NO_G = np.zeros(4)


@numba.njit(cache=True, inline="always")
def _end_fill(hry_f, d_e, d_n, hf, g):
    """The fill ``min(1, 2 g / H)`` of an end's edge node: ``H`` the film at the end's first face (its floored rigid
    gap ``hry_f`` plus the mean deflection ``d_e``, ``d_n`` of the edge node and its unknown neighbour)."""
    th = 2.0 * g / _floored(hry_f + 0.5 * (d_e + d_n), hf)
    return th if th < 1.0 else 1.0


@numba.njit(cache=True)
def _edge_fill_side(P, comp, c, hrn, hry, tbc, m, ny, g_top, g_bot):
    """Both ends' edge fill of one side's half grid from the liner film ahead (``g_top``, ``g_bot``, m)."""
    kasp, sig, hf = P[FP_KASP], 1.0 / P[FP_SIGMA], P[FP_HF]
    for i in range(m + 1):
        for end in range(2):
            je = 0 if end == 0 else ny          # the edge node
            jn = 1 if end == 0 else ny - 1      # its unknown neighbour
            jf = 0 if end == 0 else ny - 1      # the face between them
            d_e = C.dry_gap(hrn[i, je], comp, kasp, sig, hf)[0] - hrn[i, je]
            if i == 0:
                d_n = C.dry_gap(hrn[i, jn], comp, kasp, sig, hf)[0] - hrn[i, jn]
            else:
                d_n = C.node_state(c[i, jn], hrn[i, jn], comp, kasp, sig, hf)[1] - hrn[i, jn]
            tbc[i, je] = _end_fill(hry[i, jf], d_e, d_n, hf, g_top if end == 0 else g_bot)


@numba.njit(cache=True)
def _edge_fill_fields(P, h, hrn, hry, tbc, m, ny, g_top, g_bot):
    """:func:`_edge_fill_side` from the nodes' deformed gaps ``h`` (a compliance matrix's fields)."""
    hf = P[FP_HF]
    for i in range(m + 1):
        for end in range(2):
            je = 0 if end == 0 else ny
            jn = 1 if end == 0 else ny - 1
            jf = 0 if end == 0 else ny - 1
            tbc[i, je] = _end_fill(hry[i, jf], h[i, je] - hrn[i, je], h[i, jn] - hrn[i, jn], hf,
                                   g_top if end == 0 else g_bot)


@numba.njit(cache=True, inline="always")
def _prologue(P, e_t, e_b, u):
    """What :func:`_loads` and :func:`load_gradient` read first: the half grid (``m``, ``ny``, the unknowns per side
    ``nu``), ``R``, the spacings ``dx``, ``dy`` and the cell area ``dA`` (m, m^2), the film's and the friction's
    parameters (``eta``, ``kasp``, ``1/sigma``, the floor ``hf``, ``kaa``, ``tau_e``, ``cpb``), whether a profile
    table is set, the tilt ``(e_b - e_t) / L_s`` and the sign of the sliding speed ``u``."""
    m, ny = int(P[FP_NC]) // 2, int(P[FP_NY])
    ls = P[FP_LS]
    dx = P[FP_R] * 2.0 * P[FP_HALF_ARC] / (2 * m)
    dy = ls / ny
    return (m, ny, m * (ny - 1), P[FP_R], dx, dy, dx * dy, P[FP_ETA], P[FP_KASP], 1.0 / P[FP_SIGMA], P[FP_HF],
            P[FP_KAA], P[FP_TAU_E], P[FP_CPB], P[FP_NPROF] > 0.0, (e_b - e_t) / ls,
            1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0))


@numba.njit(cache=True, inline="always")
def _surface_slope(P, y, cn, kt, nprof):
    """``dh/dy`` of the rigid skirt surface at axial position ``y``, ``cos psi = cn``: the tilt's and the profile's
    (the table's or the barrel's) parts, as the friction's pressure term reads it."""
    return -kt * cn + (_profile_at(P, y, cn)[1] if nprof else (y - P[FP_YC]) / P[FP_RF])


@numba.njit(cache=True)
def _loads(e_t, e_b, u, P, comp, cstate, dcdt, work, out, extra, supply, g_ends):
    """The kernel of :func:`content_skirt_loads` and :func:`content_skirt_loads_supply`."""
    m, ny, nu, R, dx, dy, dA, eta, kasp, sig, hf, kaa, tau_e, cpb, nprof, kt, sgn = _prologue(P, e_t, e_b, u)
    for q in range(N_OUT):
        out[q] = 0.0
    extra[CW_QIN] = 0.0
    extra[CW_V] = 0.0
    extra[CW_NFULL] = 0.0
    more = extra.shape[0] >= N_EXTRA
    if more:
        extra[CW_THMIN] = np.inf
        for q in range(CW_END, N_EXTRA):
            extra[q] = 0.0
    c12 = 1.0 / (12.0 * eta)
    f_x = 0.0
    m_f = 0.0
    mat = P[FP_KMAT] > 0.0
    Gm, wk, iwk, prev = _matrix_views(work, m, ny)
    for s in range(2):
        hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = _side_views(work, s, m, ny)
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, hrn, hrx, hry, colw, arm)
        # the unknowns (row-major over i = 1..m, j = 1..ny-1: content.unknown_index with sym)
        n = s * nu
        for i in range(1, m + 1):
            for j in range(1, ny):
                c[i, j] = cstate[n]
                n += 1
        for i in range(m + 1):
            for j in range(ny + 1):
                tbc[i, j] = 1.0
        if mat:
            # the compliance matrix: the fields first (they do not depend on the edges' fill), then the supply's
            # fill from their deflections, then the fluxes
            C.matrix_fields(c, hrn, Gm, kasp, sig, hf, True, p, h, th, wk, iwk, prev[s])
            if supply:
                _edge_fill_fields(P, h, hrn, hry, tbc, m, ny, g_ends[2 * s], g_ends[2 * s + 1])
            C.rates_from_fields(c, hrn, hrx, hry, tbc, dx, dy, eta, u, kasp, sig, hf, True, 1.0, colw, arm,
                                p, h, th, dc, ko)
        else:
            if supply:
                _edge_fill_side(P, comp, c, hrn, hry, tbc, m, ny, g_ends[2 * s], g_ends[2 * s + 1])
            C.content_rates(c, hrn, hrx, hry, tbc, dx, dy, eta, u, comp, kasp, sig, hf, True, 1.0, colw, arm,
                            p, h, th, dc, ko)
        n = s * nu
        for i in range(1, m + 1):
            for j in range(1, ny):
                dcdt[n] = dc[i, j]
                n += 1
        if more:
            # the smallest fill of the unknown nodes; the flux through each end and the circumferential edge
            # (content_rates' face fluxes on its fields; the whole side is twice the half grid)
            q_top = 0.0
            q_bot = 0.0
            q_side = 0.0
            for i in range(1, m + 1):
                wl = dx * (0.5 if i == m else 1.0)
                for j in range(1, ny):
                    if th[i, j] < extra[CW_THMIN]:
                        extra[CW_THMIN] = th[i, j]
                for end in range(2):
                    ja = 0 if end == 0 else ny - 1
                    hh = _floored(hry[i, ja] + 0.5 * ((h[i, ja] - hrn[i, ja]) + (h[i, ja + 1] - hrn[i, ja + 1])), hf)
                    tup = th[i, ja] if u >= 0.0 else th[i, ja + 1]
                    if tup > 1.0:
                        tup = 1.0
                    q = wl * (c12 * hh * hh * hh * (p[i, ja] - p[i, ja + 1]) / dy + 0.5 * u * tup * hh)
                    if end == 0:
                        q_top += q
                    else:
                        q_bot -= q
            gx = c12 * dy / dx
            for j in range(1, ny):
                hh = _floored(hrx[0, j] + 0.5 * ((h[0, j] - hrn[0, j]) + (h[1, j] - hrn[1, j])), hf)
                q_side += gx * hh * hh * hh * (p[0, j] - p[1, j])
            extra[CW_END + 2 * s] = 2.0 * q_top
            extra[CW_END + 2 * s + 1] = 2.0 * q_bot
            extra[CW_SIDE] += 2.0 * q_side
        # friction on the kernel's fields (the rigid kernel's three parts; the rigid surface slope)
        fy = 0.0
        my = 0.0
        wa_cos = 0.0
        for i in range(m + 1):
            cn = colw[i]
            wi = (1.0 if i == 0 else 2.0) if i < m else 1.0
            for j in range(ny + 1):
                w = wi * (0.5 if (j == 0 or j == ny) else 1.0) * dA
                y = j * dy
                hh = h[i, j]
                lam = hh * sig
                if lam >= 4.0:
                    pas = 0.0
                    fa2 = 0.0
                else:
                    pas = kasp * gt_f52_scalar(lam)
                    fa2 = gt_f2_scalar(lam)
                wa_cos += w * pas * cn
                hy_slope = _surface_slope(P, y, cn, kt, nprof)
                tt = th[i, j] if th[i, j] < 1.0 else 1.0
                couette = eta * u / _floored(hh, hf) * tt
                d_fy = w * (couette - 0.5 * p[i, j] * hy_slope + sgn * (tau_e * kaa * fa2 + cpb * pas))
                fy += d_fy
                my += cn * d_fy
        side_sign = 1.0 if s == 0 else -1.0
        wtot = ko[C.CO_W] + ko[C.CO_WA]
        out[OUT_F_LAT] -= wtot
        out[OUT_M_PIN] -= ko[C.CO_M]
        out[OUT_M_TS + s] = -ko[C.CO_M]
        out[OUT_W_TS + s] = side_sign * wtot
        out[OUT_WA_TS + s] = side_sign * wa_cos
        out[OUT_FF_TS + s] = -fy
        out[OUT_H_MIN_TS + s] = ko[C.CO_HMIN]
        f_x -= fy
        m_f += R * my
        # the whole side: the mirrored half carries the same oil and inflow
        extra[CW_QIN] += 2.0 * ko[C.CO_QIN]
        extra[CW_V] += 2.0 * ko[C.CO_V]
        extra[CW_NFULL] += ko[C.CO_NFULL]
    if P[FP_PIN_OFF] != 0.0:
        m_f += P[FP_PIN_OFF] * f_x
    out[OUT_M_PIN] += m_f
    out[OUT_F_FRIC] = f_x
    out[OUT_M_FRIC] = m_f
    out[OUT_POWER] = -f_x * u


def work_for(params, P):
    """:func:`content_work` for a run of ``params`` packed as ``P``: with ``lube.compliance_file`` the half grid's
    stiffness (:func:`compliance_stiffness`) in it."""
    return content_work(P, stiffness=compliance_stiffness(params) if P[FP_KMAT] > 0.0 else None)


def compliance_stiffness(params):
    """The half grid's stiffness of ``lube.compliance_file`` (:func:`.profile.compliance_half_grid`; Pa/m), for
    :func:`content_work`. Raises :class:`~pistones.models.params.ParameterError` naming the file."""
    import os

    from .profile import compliance_half_grid, read_compliance_npz

    lube = params.lube
    C_file = read_compliance_npz(lube.compliance_file, lube.n_circ, lube.n_axial)
    return compliance_half_grid(C_file, lube.n_circ, lube.n_axial,
                                name=f"compliance file {os.path.basename(str(lube.compliance_file))}")


def rigid_gaps(P, e_t, e_b):
    """Both sides' rigid raw gaps on the fine half grid's nodes, shape ``(2, m + 1, ny + 1)`` (m)."""
    m, ny = _dims(P)
    w = content_work(P, stiffness=np.zeros(0)) if P[FP_KMAT] > 0.0 else content_work(P)
    res = np.zeros((2, m + 1, ny + 1))
    for s in range(2):
        hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = _side_views(w, s, m, ny)
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, hrn, hrx, hry, colw, arm)
        res[s] = hrn
    return res


def initial_content(P, comp, e_t=0.0, e_b=0.0, fill=1.0, work=None):
    """The content of a just-full film at ``(e_t, e_b)`` (``fill`` times ``c_0``, the dry wall's floored
    gap: ``p = 0`` at ``fill = 1``), in the state layout. With a compliance matrix the dry wall is the
    matrix's (:func:`.content.matrix_fields` with no oil; ``work`` from :func:`content_work` with the stiffness)."""
    m, ny = _dims(P)
    hr = rigid_gaps(P, e_t, e_b)
    kasp, sig, hf = P[FP_KASP], 1.0 / P[FP_SIGMA], P[FP_HF]
    out = np.empty(n_content(P))
    dry = None
    if P[FP_KMAT] > 0.0:
        if work is None:
            raise ValueError("initial_content: a compliance matrix run needs its work array (content_work)")
        G, wk, iwk, prev = _matrix_views(work, m, ny)
        dry = np.empty_like(hr)
        f = np.zeros((3, m + 1, ny + 1))
        for s in range(2):
            if C.matrix_fields(np.zeros((m + 1, ny + 1)), hr[s], G, kasp, sig, hf, True, f[0], f[1], f[2], wk,
                               iwk, np.zeros(0)) < 0:
                raise ValueError("initial_content: the dry wall of the compliance matrix did not solve")
            dry[s] = f[1]
    n = 0
    for s in range(2):
        for i in range(1, m + 1):
            for j in range(1, ny):
                c0 = C.dry_gap(hr[s, i, j], comp, kasp, sig, hf)[1] if dry is None else _floored(dry[s, i, j], hf)
                out[n] = fill * c0
                n += 1
    return out


def side_fields(P, work):
    """Copies of both sides' last ``p, h, theta`` fields (half grids) from ``work``: shape ``(3, 2, m + 1, ny + 1)``."""
    m, ny = _dims(P)
    res = np.zeros((3, 2, m + 1, ny + 1))
    for s in range(2):
        v = _side_views(work, s, m, ny)
        res[0, s], res[1, s], res[2, s] = v[2], v[3], v[4]
    return res


def content_block_jacobian(P, comp, e_t, e_b, u, cstate, work=None, g_ends=None):
    """``d(dc/dt)/dc`` of both sides at fixed ``(e_t, e_b, u)`` (:func:`.content.content_jacobian`, exact for
    the partition) as a block-diagonal ``scipy.sparse.csr_matrix`` in the state layout.

    ``g_ends`` (4, m): the liner film ahead of the ends (:func:`content_skirt_loads_supply`); the edges' fill
    is then the supply's at ``cstate``, held fixed (its dependence on the neighbour's deflection is left out).
    None: flooded edges."""
    import scipy.sparse as sp

    if P[FP_KMAT] > 0.0:
        raise ValueError("content_block_jacobian: with a compliance matrix every content couples to every other "
                         "of its side; difference the rates (content_run._jac_analytic does)")
    m, ny = _dims(P)
    w = content_work(P) if work is None else work
    nu = m * (ny - 1)
    R, ls = P[FP_R], P[FP_LS]
    dx = R * 2.0 * P[FP_HALF_ARC] / (2 * m)
    dy = ls / ny
    blocks = []
    jac = np.zeros((5, m + 1, ny + 1))
    scratch = np.zeros((6, m + 1, ny + 1))
    for s in range(2):
        hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = _side_views(w, s, m, ny)
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, hrn, hrx, hry, colw, arm)
        c[1:, 1:ny] = np.asarray(cstate[s * nu:(s + 1) * nu]).reshape(m, ny - 1)
        tbc[:] = 1.0
        if g_ends is not None:
            _edge_fill_side(P, comp, c, hrn, hry, tbc, m, ny, float(g_ends[2 * s]), float(g_ends[2 * s + 1]))
        C.content_jacobian(c, hrn, hrx, hry, tbc, dx, dy, P[FP_ETA], u, comp, P[FP_KASP], 1.0 / P[FP_SIGMA],
                           P[FP_HF], True, 1.0, jac, scratch)
        blocks.append(C.jacobian_matrix(jac, True))
    return sp.block_diag(blocks, format="csr")


@numba.njit(cache=True, inline="always")
def _f2_slope(lam):
    # d F_2 / d Lambda of the Greenwood-Tripp area function, central difference (as skirt._asperity_slope)
    if lam >= 4.0 + 1e-6:
        return 0.0
    e = 1e-6
    return (gt_f2_scalar(lam + e) - gt_f2_scalar(lam - e)) / (2.0 * e)


@numba.njit(cache=True)
def load_gradient(e_t, e_b, u, P, comp, cstate, work, G):
    """``d(F_lat, M_pin, F_fric)/dc`` of :func:`content_skirt_loads` (``G``, shape ``(3, n_content)``), analytic.

    Each load is a sum of node terms (the trapezoid of the film and asperity pressure, their moment, the three
    friction parts on the node's fields), and a node's fields depend on its own content only
    (:func:`.content.node_state`: ``dp/dc``, ``dh/dc``, ``d theta/dc`` exact for the partition; the Greenwood-Tripp slopes by central differences,
    as the kernel's). The edge nodes carry no state. Fills the work's rigid gaps (as the kernel does). The Winkler
    wall's only: with a compliance matrix (``P[FP_KMAT]``) a node's fields depend on every content of its side,
    and :func:`.content_run._jac_analytic` differences the rates instead."""
    m, ny, nu, R, dx, dy, dA, eta, kasp, sig, hf, kaa, tau_e, cpb, nprof, kt, sgn = _prologue(P, e_t, e_b, u)
    pin = P[FP_PIN_OFF]
    for s in range(2):
        hrn, c, p, h, th, dc, tbc, hrx, hry, colw, arm, ko = _side_views(work, s, m, ny)
        _side_gap(P, m, ny, 0.0 if s == 0 else math.pi, e_t, e_b, hrn, hrx, hry, colw, arm)
        n = s * nu
        for i in range(1, m + 1):
            cn = colw[i]
            w = (2.0 if i < m else 1.0) * dA
            for j in range(1, ny):
                cc = cstate[n]
                pp, hh, tt, c0, dpdc, dhdc, dtdc = C.node_state(cc, hrn[i, j], comp, kasp, sig, hf)
                dpa = _asperity_slope(kasp, sig, hh) * dhdc
                dl = w * cn * (dpdc + dpa)
                dmom = dl * arm[j]
                y = j * dy
                slope = _surface_slope(P, y, cn, kt, nprof)
                he = _floored(hh, hf)
                if tt < 1.0:
                    dcou = eta * u * dtdc / he
                else:
                    dcou = -eta * u * _floored_slope(hh, hf) * dhdc / (he * he)
                dfa2 = _f2_slope(hh * sig) * sig * dhdc
                dfy = w * (dcou - 0.5 * dpdc * slope + sgn * (tau_e * kaa * dfa2 + cpb * dpa))
                G[0, n] = -dl
                G[1, n] = -dmom + R * cn * dfy - pin * dfy
                G[2, n] = -dfy
                n += 1
