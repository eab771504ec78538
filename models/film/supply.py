"""The finite oil supply of the skirt film: the liner's oil film along the stroke (issue 21 item 2).

``lube.supply = "liner-film"`` (with ``lube.cavitation = "mass-conserving"``,
docs/lubrication.md s.11.2.2). The liner carries, per skirt side (TS, ATS), an oil film
``g(X)`` (m) on a fixed grid over the liner's axial position ``X`` (m, up from the crank axis),
covering every position the skirt passes. A skirt node at ``y`` below the skirt top sits at
``X = x_pin + a - y``; the top end at ``X_top = x_pin + a``, the bottom end at
``X_top - L_s``. Both ends are held at a fill fraction set from the liner just outside them:

    theta_edge = min(1, 2 g_ahead / h_face)

so that the Couette inflow of the mass-conserving scheme, ``U theta h / 2`` (oil carried at the
mean speed of the two surfaces), equals the oil the liner brings, ``U g`` (its film rides on the
liner at ``U``): what the leading end meets is what the film takes up, while it is starved.
Where ``2 g > h`` the inlet is full and takes up less than it meets; the rest stays on the liner
(it passes under the skirt, in reality a bank ahead of it, and is met again later).

The liner changes only at the two ends, by the film's net flux through each (the kernel's end
fluxes, integrated over the integrator's step as states, :data:`.skirt.N_END_FLUX`): a positive
flux (oil into the film) is taken from the liner the end sweeps, a negative one (oil leaving
the film) is laid down where the end has just left the liner, i.e. behind the trailing end
(or just ahead of an end that did not retreat). Within a liner cell, the oil not yet met by an
advancing end is taken to lie in the cell's part ahead of the end, so an end that crosses a
cell takes up its oil linearly (not geometrically). Oil volume is conserved exactly by these
updates: what the liner loses is what the film gained through the ends, bar a deficit (the
film took more than the whole liner ahead held), which is recorded. The oil leaving the film
sideways (Poiseuille flow out of the circumferential edges of a side) leaves the tracked
strips: it is recorded as side leakage. There is no resupply (ring pack, splash): the liner's
oil is the initial film ``lube.liner_film`` (estimate) and what the skirt lays down.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .skirt import (FP_A, FP_C, FP_HALF_ARC, FP_HF, FP_LINER_DX, FP_LINER_N, FP_LINER_X0, FP_LS,
                    FP_NC, FP_NY, FP_R, FP_RF, FP_RICH, FP_YC, N_END_FLUX, _floored, _surface,
                    inflow_slot)

__all__ = ["LINER_CELL", "liner_layout", "liner_slot", "liner_grid", "set_edge_fill", "liner_exchange",
           "liner_oil_volume", "ahead_film", "ends_film", "pin_travel", "strip_width"]

#: liner cell length as a fraction of the film grid's axial spacing (numerics): 0.5 puts two liner
#: cells under every axial film interval (0.78 mm at the default 16 intervals)
LINER_CELL = 0.5
#: the film grid's axial intervals on each side of the travel the liner grid adds as margin
_MARGIN_CELLS = 2


def pin_travel(params, n=7201):
    """Lowest and highest pin height above the crank axis over a crank turn (m), from the exact kinematics."""
    from pistones.models.kinematics import kinematic_offset, slider_crank

    e = params.engine
    x = slider_crank(np.linspace(0.0, 2.0 * math.pi, n), 1.0, e.crank_radius, e.conrod, kinematic_offset(params))[0]
    return float(x.min()), float(x.max())


def liner_layout(params, ny: int) -> tuple[float, float, int]:
    """The liner grid ``(x0, dx, n)``: its lowest edge and cell width (m, up from the crank axis) and
    cell count, covering every liner position the skirt passes, with a margin, for a film grid of
    ``ny`` axial intervals. :func:`~pistones.models.film.skirt.pack_film_params` packs them."""
    lo, hi = pin_travel(params)
    ls = params.piston.skirt_length
    a = params.piston.a
    dy = ls / ny
    dx = LINER_CELL * dy
    x0 = lo + a - ls - _MARGIN_CELLS * dy
    x1 = hi + a + _MARGIN_CELLS * dy
    return x0, dx, int(math.ceil((x1 - x0) / dx))


@numba.njit(cache=True)
def liner_slot(P):
    """Index in the kernel's work array of the liner film (TS cells, then ATS; m); the deficit slot follows."""
    return inflow_slot(P) + 1 + N_END_FLUX


def liner_grid(P):
    """Cell centres of the liner grid (m, up from the crank axis)."""
    n = int(P[FP_LINER_N])
    return P[FP_LINER_X0] + (np.arange(n) + 0.5) * P[FP_LINER_DX]


@numba.njit(cache=True, inline="always")
def _cell(P, x, outward):
    """The cell just outside position ``x`` in direction ``outward`` (+1 up, -1 down), clamped."""
    dx = P[FP_LINER_DX]
    n = int(P[FP_LINER_N])
    r = (x - P[FP_LINER_X0]) / dx
    k = int(math.floor(r)) if outward > 0 else int(math.ceil(r)) - 1
    return min(max(k, 0), n - 1)


@numba.njit(cache=True, inline="always")
def _unmet(P, k, x, outward):
    """Length of cell ``k`` outside position ``x`` in direction ``outward`` (m), at least a millionth of a cell."""
    dx = P[FP_LINER_DX]
    lo = P[FP_LINER_X0] + k * dx
    L = (lo + dx - x) if outward > 0 else (x - lo)
    return min(max(L, 1e-6 * dx), dx)


@numba.njit(cache=True)
def ahead_film(P, g, x, outward):
    """The liner film just outside an end at ``x`` (m): the cell's oil over its part not yet met."""
    k = _cell(P, x, outward)
    return g[k] * P[FP_LINER_DX] / _unmet(P, k, x, outward)


@numba.njit(cache=True)
def ends_film(P, liner, x_top, out):
    """The liner film just outside the four ends (m; TS top, TS bottom, ATS top, ATS bottom, the order of
    :data:`.skirt.N_END_FLUX`), the skirt top at ``x_top``, into ``out`` (4); what the content film's supply
    edges take (:func:`~pistones.models.film.content_skirt.content_skirt_loads_supply`)."""
    n = int(P[FP_LINER_N])
    ls = P[FP_LS]
    for s in range(2):
        g = liner[s * n:(s + 1) * n]
        out[2 * s] = ahead_film(P, g, x_top, 1)
        out[2 * s + 1] = ahead_film(P, g, x_top - ls, -1)
    return out


@numba.njit(cache=True)
def set_edge_fill(P, theta, e_t, e_b, x_top, liner):
    """Set the fill fraction of both ends' edge nodes of both sides and grids from the liner.

    ``theta`` are the fill states (:func:`.skirt.n_theta` of them), ``x_top`` the skirt top's liner
    position (m), ``liner`` both sides' liner film (:func:`liner_slot`). An end's fill is
    ``min(1, 2 g_ahead / h_face)`` with ``h_face`` the (floored) film at its first face.
    """
    n = int(P[FP_LINER_N])
    ls = P[FP_LS]
    c = P[FP_C]
    yc = P[FP_YC]
    inv2rf = 0.5 / P[FP_RF]
    half = P[FP_HALF_ARC]
    hf = P[FP_HF]
    k = (e_b - e_t) / ls
    o = 0
    for grid in range(2 if P[FP_RICH] > 0.0 else 1):
        m = int(P[FP_NC]) // 2 if grid == 0 else int(P[FP_NC]) // 4
        ny = int(P[FP_NY]) if grid == 0 else int(P[FP_NY]) // 2
        dy = ls / ny
        dpsi = 2.0 * half / (2 * m)
        for s in range(2):
            gs = liner[s * n:(s + 1) * n]
            g_top = ahead_film(P, gs, x_top, 1)
            g_bot = ahead_film(P, gs, x_top - ls, -1)
            psi0 = (0.0 if s == 0 else math.pi) - half
            for i in range(m + 1):
                cn = math.cos(psi0 + i * dpsi)
                for end in range(2):
                    y = 0.5 * dy if end == 0 else ls - 0.5 * dy
                    h = _floored(c - (e_t + k * y) * cn + _surface(P, y, cn, yc, inv2rf), hf)
                    gg = g_top if end == 0 else g_bot
                    th = 2.0 * gg / h
                    theta[o + i * (ny + 1) + (0 if end == 0 else ny)] = th if th < 1.0 else 1.0
            o += (m + 1) * (ny + 1)


@numba.njit(cache=True)
def _exchange_end(P, g, q, x_a, x_b, outward):
    """One end's exchange with one side's liner film ``g`` over a step: ``q`` (m^2, oil per width of the
    side, + into the film) as the end moved from ``x_a`` to ``x_b``. Returns the deficit (m^2)."""
    dx = P[FP_LINER_DX]
    n = int(P[FP_LINER_N])
    x0 = P[FP_LINER_X0]
    adv = outward * (x_b - x_a)
    if q > 0.0:
        rem = q
        # the oil the end met while it advanced: in each cell, the swept share of its unmet part
        if adv > 0.0:
            pos = x_a
            left = adv
            while left > 0.0 and rem > 0.0:
                k = _cell(P, pos, outward)
                L = _unmet(P, k, pos, outward)
                s = min(L, left)
                take = min(g[k] * dx * s / L, rem)
                g[k] = max(g[k] - take / dx, 0.0)          # (the max only clips round-off, ~1e-23 m)
                rem -= take
                left -= s
                pos += outward * s
                if (k == 0 and outward < 0) or (k == n - 1 and outward > 0):
                    break
        # the film took more than the end met: the oil just ahead of the end, cell by cell
        k = _cell(P, x_b, outward)
        while rem > 0.0 and 0 <= k < n:
            take = min(g[k] * dx, rem)
            g[k] = max(g[k] - take / dx, 0.0)
            rem -= take
            k += outward
        return rem
    if q < 0.0:
        dep = -q
        if adv < 0.0:
            # behind a retreating end: over the liner it uncovered, by length
            lo = min(x_a, x_b)
            hi = max(x_a, x_b)
            span = hi - lo
            k0 = min(max(int(math.floor((lo - x0) / dx)), 0), n - 1)
            k1 = min(max(int(math.floor((hi - x0) / dx)), 0), n - 1)
            for k in range(k0, k1 + 1):
                c_lo = max(lo, x0 + k * dx)
                c_hi = min(hi, x0 + (k + 1) * dx)
                if k == k0:
                    c_lo = lo
                if k == k1:
                    c_hi = hi
                if c_hi > c_lo:
                    g[k] += dep * (c_hi - c_lo) / span / dx
        else:
            # an end that did not retreat pushes the oil out just ahead of it
            g[_cell(P, x_b, outward)] += dep / dx
    return 0.0


@numba.njit(cache=True, inline="always")
def strip_width(P):
    """Width of a side's liner strip (m): that of the fine film grid's control volumes across the side,
    ``(2 m - 1) R dpsi`` (the edge nodes' half cells hold no oil), so that a starved end meets
    exactly the oil it takes up."""
    m = int(P[FP_NC]) // 2
    return (2 * m - 1) * P[FP_R] * 2.0 * P[FP_HALF_ARC] / (2 * m)


@numba.njit(cache=True)
def liner_exchange(P, liner, q_ends, x_top_a, x_top_b):
    """Update both sides' liner film (m) for one step: ``q_ends`` the oil that flowed into the film
    through each end over the step (m^3; TS top, TS bottom, ATS top, ATS bottom), the skirt top from
    ``x_top_a`` to ``x_top_b`` (m). Returns the deficit (m^3, oil the film took that the liner did not hold)."""
    n = int(P[FP_LINER_N])
    ls = P[FP_LS]
    width = strip_width(P)
    deficit = 0.0
    for s in range(2):
        g = liner[s * n:(s + 1) * n]
        deficit += _exchange_end(P, g, q_ends[2 * s] / width, x_top_a, x_top_b, 1) * width
        deficit += _exchange_end(P, g, q_ends[2 * s + 1] / width, x_top_a - ls, x_top_b - ls, -1) * width
    return deficit


@numba.njit(cache=True)
def liner_oil_volume(P, liner):
    """Oil on both sides' liner strips (m^3): ``sum g dX`` times the strip's width (:func:`strip_width`)."""
    v = 0.0
    for k in range(2 * int(P[FP_LINER_N])):
        v += liner[k]
    return v * P[FP_LINER_DX] * strip_width(P)


def liner_top(P, x_pin):
    """The skirt top's liner position (m) for the pin height ``x_pin`` (m)."""
    return x_pin + P[FP_A]
