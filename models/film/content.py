"""The film on a Winkler skirt with the deflection as a state: the oil content per area as the unknown.

Quasi-static elasticity (:mod:`.ehl`, the Winkler skirt of :mod:`.skirt`) solves film and
deflection together at every call but leaves the deflection's rate out of the squeeze term,
and its complementarity problem can fold (docs/lubrication.md s.11.3.1). Here the state of
every unknown node is its oil content per area ``c = theta h_eff`` (m; ``h_eff`` the smoothly
floored gap of :mod:`.skirt`, ``= h`` without a floor), and pressure, gap and fill fraction
are *algebraic* functions of ``(c, h_rigid)``. With the Winkler wall ``h = h_r + delta`` and
``k delta = p + p_a(h)`` (film plus Greenwood-Tripp asperity pressure, as
:func:`.skirt.winkler_deflection`), ``g(h) = k (h - h_r) - p_a(h)`` is increasing, so:

- ``h_0``: the dry wall's gap, ``g(h_0) = 0`` (``p = 0``; :func:`.skirt.winkler_deflection` at
  ``p = 0``; ``h_0 = h_r`` without asperity pressure), ``c_0 = h_eff(h_0)``;
- ``c >= c_0``: full film, ``h = h_eff^-1(c)``, ``theta = 1``, ``p = g(h) >= 0``;
- ``c < c_0``: cavitated, ``p = 0``, ``h = h_0``, ``theta = c / c_0``.

``h_eff^-1`` of the floor ``h_eff = h_f + (d + sqrt(d^2 + h_f^2))/2`` (``d = h - h_f``) is
closed-form: ``h = h_f + e - h_f^2 / (4 e)``, ``e = c - h_f``. The map ``c -> p`` is monotone
and continuous (at ``c = c_0``: ``p = 0``, ``h = h_0`` from both sides), so there is nothing to
solve and nothing to fold. The rate is the conservation law on the finite-volume grid of
:mod:`.reynolds` / :mod:`.masscons` (nodes ``x_i = i dx``, ``y_j = j dy``)::

    A_k dc_k/dt = sum over the node's faces of the inflow,
    q_x = -cx H^3/(12 eta) (p_E - p_P)/dx * dy,
    q_y = [-H^3/(12 eta) (p_N - p_P)/dy + (U/2) theta_up H] * dx      (halved on a symmetry row)

with the face film ``H = h_eff(h_r,face + (delta_a + delta_b)/2)`` (the mean deflection of its
two nodes, as :mod:`.ehl` and :mod:`.skirt`), ``theta_up`` the upwind node's fill (the
:mod:`.masscons` Couette flux ``(U/2) theta_up h_face``) and ``cx`` a factor on the
cross conductance (1; 0 for the infinitely wide slider, no side leakage). Edge nodes are held
at ``p = 0`` with the supply's fill ``theta_bc`` (their content ``theta_bc c_0`` is no state),
a symmetry east edge (``sym``) carries half a control volume. Each face flux leaves one node
and enters the other, so ``sum_k A_k dc_k/dt`` equals the net inflow through the edges to
rounding. The piston's motion changes ``h_r`` and hence ``p`` at fixed ``c``; the oil moves
only by the fluxes: the deflection's rate is in the squeeze term exactly.

The price: a full node's ``dp/dc = (k - dp_a/dh) dh/dc`` makes the film a diffusion with rate
``~ k H^3 / (12 eta dx^2)``, stiff where the film is thick (:func:`content_jacobian`,
:func:`stiffness_bound`; docs/lubrication.md s.11.3.2).

:func:`content_rates` is compiled and allocation-free (it needs no workspace: the deflection
is ``h - h_r``); :func:`content_jacobian` fills ``d(dc/dt)/dc`` as five diagonals (a
workspace of six node fields), :func:`jacobian_matrix` assembles it as a scipy sparse matrix.
:func:`content_rates_reference` is a separate, vectorised numpy implementation (bisection for
``h_0``, face fluxes by array slicing) for the tests.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from pistones.models.linalg import lu_factor, lu_solve

from .asperity import gt_f52, gt_f52_scalar
from .skirt import _asperity_slope, _floored, _floored_slope, winkler_deflection

__all__ = ["N_CONTENT_OUT", "CONTENT_OUT_NAMES", "node_state", "content_rates", "content_jacobian",
           "jacobian_matrix", "unknown_index", "node_areas", "stiffness_bound", "content_rates_reference",
           "dry_gap", "matrix_fields", "content_rates_matrix", "rates_from_fields", "matrix_scratch"]

#: the integrated channels of :func:`content_rates` (``out``)
CONTENT_OUT_NAMES = ("W", "Wa", "M", "Q_in", "V", "h_min", "n_full")
(CO_W, CO_WA, CO_M, CO_QIN, CO_V, CO_HMIN, CO_NFULL) = range(len(CONTENT_OUT_NAMES))
N_CONTENT_OUT = len(CONTENT_OUT_NAMES)


@numba.njit(cache=True, inline="always")
def _inv_floored(he, hf):
    # the raw gap whose floored value is he (> hf): h = hf + e - hf^2 / (4 e), e = he - hf; no floor: he
    if hf == 0.0:
        return he
    e = he - hf
    return hf + e - hf * hf / (4.0 * e)


@numba.njit(cache=True, inline="always")
def _pa(kasp, sig, h):
    lam = h * sig
    if lam >= 4.0:
        return 0.0
    return kasp * gt_f52_scalar(lam)


@numba.njit(cache=True)
def node_state(c, hr, comp, kasp, sig, hf):
    """The algebra of one node: ``(p, h, theta, c_0, dp/dc, d delta/dc, d theta/dc)``.

    ``c`` the content (m, >= 0), ``hr`` the rigid gap (m), ``comp = 1/k`` (m/Pa, > 0), ``kasp`` the
    asperity coefficient (Pa; 0: none), ``sig = 1/sigma`` (1/m), ``hf`` the floor (m; 0: none; without
    a floor and asperities a closed rigid gap, ``hr <= 0``, has ``c_0 = 0``: the node is full at any
    content). ``h`` is the raw deformed gap, ``delta = h - hr``.
    """
    d0, _ = winkler_deflection(0.0, hr, comp, kasp, sig)
    h0 = hr + d0
    c0 = _floored(h0, hf)
    if c >= c0:
        h = _inv_floored(c, hf)
        if h < h0:
            h = h0
        p = (h - hr) / comp - _pa(kasp, sig, h)
        if p < 0.0:
            p = 0.0
        e = c - hf
        dhdc = 1.0 + hf * hf / (4.0 * e * e) if hf > 0.0 else 1.0
        dpdc = (1.0 / comp - _asperity_slope(kasp, sig, h)) * dhdc
        return p, h, 1.0, c0, dpdc, dhdc, 0.0
    return 0.0, h0, c / c0, c0, 0.0, 0.0, 1.0 / c0


@numba.njit(cache=True)
def dry_gap(hr, comp, kasp, sig, hf):
    """``(h_0, c_0)``: the dry wall's raw gap and its floored value (the content of a just-full node)."""
    d0, _ = winkler_deflection(0.0, hr, comp, kasp, sig)
    return hr + d0, _floored(hr + d0, hf)


@numba.njit(cache=True)
def content_rates(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, comp, kasp, sig, hf, sym, cx, colw, arm,
                  p, h, theta, dcdt, out):
    """Pressure, gap, fill and the content's rate on every node, and the integrated loads (compiled).

    Parameters
    ----------
    c : ndarray, shape (nx + 1, ny + 1)
        Oil content per area ``theta h_eff`` (m) on the unknown nodes (edge entries unused).
    hrn, hrx, hry : ndarray
        Rigid raw gap on the nodes ``(nx + 1, ny + 1)``, x-faces ``(nx, ny + 1)``, y-faces ``(nx + 1, ny)`` (m).
    theta_bc : ndarray, shape (nx + 1, ny + 1)
        Fill fraction on the edge nodes (the supply); interior unused.
    dx, dy, eta, u : float
        Spacings (m), viscosity (Pa s), sum of the surface speeds along +y (m/s).
    comp, kasp, sig, hf : float
        ``1/k`` (m/Pa), asperity coefficient (Pa), ``1/sigma`` (1/m), film floor (m): :func:`node_state`.
    sym : bool
        East edge a symmetry line (its nodes unknowns with half a control volume).
    cx : float
        Factor on the x-conductance (1; 0: no side leakage).
    colw : ndarray, shape (nx + 1,)
        Load weight of each grid column (1 for a plane patch, ``cos psi`` on a skirt side).
    arm : ndarray, shape (ny + 1,)
        Moment arm of each grid row (m), e.g. ``a - y`` about the pin.
    p, h, theta, dcdt : ndarray, shape (nx + 1, ny + 1)
        Out: film pressure (Pa), raw deformed gap (m), fill fraction, ``dc/dt`` (m/s; 0 on the edges).
    out : ndarray, shape (N_CONTENT_OUT,)
        Out: ``W = int p colw dA``, ``Wa = int p_a colw dA`` (N), ``M = int (p + p_a) colw arm dA``
        (N m; trapezoid on the nodes; with ``sym`` the mirrored half counts too, as in
        :mod:`.skirt`), ``Q_in`` the net oil inflow through the edges (m^3/s), ``V = sum_k A_k c_k``
        the oil in the unknown nodes' control volumes (m^3), ``h_min`` the smallest raw gap (m)
        and ``n_full`` the number of full unknown nodes.
    """
    nx1, ny1 = hrn.shape
    # the nodes' algebra (edges: p = 0 at the dry wall's gap, the supply's fill)
    for i in range(nx1):
        for j in range(ny1):
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if edge:
                d0, _ = winkler_deflection(0.0, hrn[i, j], comp, kasp, sig)
                p[i, j] = 0.0
                h[i, j] = hrn[i, j] + d0
            else:
                pp, hh, tt, _, _, _, _ = node_state(c[i, j], hrn[i, j], comp, kasp, sig, hf)
                p[i, j] = pp
                h[i, j] = hh
                theta[i, j] = tt
    rates_from_fields(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, kasp, sig, hf, sym, cx, colw, arm, p, h, theta,
                      dcdt, out)


@numba.njit(cache=True)
def rates_from_fields(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, kasp, sig, hf, sym, cx, colw, arm, p, h, theta,
                      dcdt, out):
    """The face fluxes, the rates per area and the integrals of :func:`content_rates` from the nodes' fields
    ``p, h, theta`` (whatever wall law made them: the Winkler nodes of :func:`node_state` or the compliance
    matrix of :func:`matrix_fields`); the edge nodes' fill set to ``theta_bc`` here."""
    nx1, ny1 = hrn.shape
    i_hi = nx1 if sym else nx1 - 1
    hmin = math.inf
    nfull = 0
    for i in range(nx1):
        for j in range(ny1):
            dcdt[i, j] = 0.0
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if edge:
                theta[i, j] = theta_bc[i, j]
            elif theta[i, j] >= 1.0:
                nfull += 1
            if h[i, j] < hmin:
                hmin = h[i, j]
    c12 = 1.0 / (12.0 * eta)
    qin = 0.0
    # x-faces (i + 1/2, j) of the interior rows: Poiseuille only
    gx = cx * c12 * dy / dx
    for i in range(nx1 - 1):
        for j in range(1, ny1 - 1):
            hh = _floored(hrx[i, j] + 0.5 * ((h[i, j] - hrn[i, j]) + (h[i + 1, j] - hrn[i + 1, j])), hf)
            q = gx * hh * hh * hh * (p[i, j] - p[i + 1, j])
            dcdt[i, j] -= q
            dcdt[i + 1, j] += q
            if i == 0:
                qin += q
            if i + 1 == nx1 - 1 and not sym:
                qin -= q
    # y-faces (i, j + 1/2) of the unknown columns: Poiseuille and Couette
    for i in range(1, i_hi):
        wl = dx * (0.5 if (sym and i == nx1 - 1) else 1.0)
        for j in range(ny1 - 1):
            hh = _floored(hry[i, j] + 0.5 * ((h[i, j] - hrn[i, j]) + (h[i, j + 1] - hrn[i, j + 1])), hf)
            tup = theta[i, j] if u >= 0.0 else theta[i, j + 1]
            if tup > 1.0:
                tup = 1.0
            q = wl * (c12 * hh * hh * hh * (p[i, j] - p[i, j + 1]) / dy + 0.5 * u * tup * hh)
            dcdt[i, j] -= q
            dcdt[i, j + 1] += q
            if j == 0:
                qin += q
            if j + 1 == ny1 - 1:
                qin -= q
    # per area; the edges carry no state; the integrals (trapezoid)
    dA = dx * dy
    vol = 0.0
    w_f = 0.0
    w_a = 0.0
    mom = 0.0
    for i in range(nx1):
        if sym:
            wi = (1.0 if i == 0 else 2.0) if i < nx1 - 1 else 1.0
        else:
            wi = 0.5 if (i == 0 or i == nx1 - 1) else 1.0
        for j in range(ny1):
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if edge:
                dcdt[i, j] = 0.0
            else:
                area = dA * (0.5 if (sym and i == nx1 - 1) else 1.0)
                dcdt[i, j] /= area
                vol += area * c[i, j]
            w = wi * (0.5 if (j == 0 or j == ny1 - 1) else 1.0) * dA * colw[i]
            pas = _pa(kasp, sig, h[i, j])
            w_f += w * p[i, j]
            w_a += w * pas
            mom += w * (p[i, j] + pas) * arm[j]
    out[CO_W] = w_f
    out[CO_WA] = w_a
    out[CO_M] = mom
    out[CO_QIN] = qin
    out[CO_V] = vol
    out[CO_HMIN] = hmin
    out[CO_NFULL] = nfull


#: partition passes of :func:`matrix_fields` that flip every violating node at once (a primal-dual active set);
#: after them one node at a time, the smallest index first (Murty's rule: finite for the P-matrix problem)
MATRIX_ALL_FLIPS = 20
#: the cap on :func:`matrix_fields`' partition passes and on its Newton steps per pass
MATRIX_MAX_PASSES = 400
MATRIX_MAX_NEWTON = 60


@numba.njit(cache=True, inline="always")
def _wall_excess(G, hr, h, a, kasp, sig):
    # node a's wall load less its asperity pressure, [G (h - hr)]_a - p_a(h_a) (Pa): its film pressure if full,
    # zero if it has none
    s = 0.0
    for b in range(hr.shape[0]):
        s += G[a, b] * (h[b] - hr[b])
    return s - _pa(kasp, sig, h[a])


@numba.njit(cache=True)
def _wall_residual(G, hr, h, kset, nk, kasp, sig, r):
    # r_q = _wall_excess of the nodes without film pressure (kset[:nk]); returns the largest |r_q|
    big = 0.0
    for q in range(nk):
        s = _wall_excess(G, hr, h, int(kset[q]), kasp, sig)
        r[q] = s
        if abs(s) > big:
            big = abs(s)
    return big


@numba.njit(cache=True, inline="always")
def _factor_views(w, o, n):
    # matrix_fields' factor block at offset o of w: the LU (n x n), its pivots, node set and two flags
    A = w[o:o + n * n].reshape((n, n))
    o += n * n
    return A, w[o:o + n], w[o + n:o + 2 * n], w[o + 2 * n:o + 2 * n + 2]


@numba.njit(cache=True)
def matrix_fields(c, hrn, G, kasp, sig, hf, sym, p, h, theta, wk, iwk, prev):
    """Film pressure, gap and fill of every node on a wall with a compliance matrix (compiled).

    The wall law ``delta = C (p + p_a(h))`` over the grid's nodes (row-major ``q = i (ny + 1) + j``), written
    with its inverse ``G = C^-1`` (on a skirt side's half grid the folded matrix of
    :func:`pistones.models.film.profile.compliance_half_grid`). Every node is either

    - *full* (an unknown node whose content fills its gap): ``h_eff(h) = c``, ``p = [G (h - h_r)] - p_a(h) >= 0``;
    - or without film pressure (``p = 0``; every edge node, and the cavitated unknown nodes with
      ``h_eff(h) >= c``, ``theta = c / h_eff(h)``): ``[G (h - h_r)] = p_a(h)``.

    With ``C`` diagonal (``G = k I``) this is :func:`node_state` node by node. On a partition the gaps of the
    nodes without pressure solve ``G_KK (h_K - h_r,K) - p_a(h_K) = -G_KF (h_F - h_r,F)`` (``p_a`` decreasing):
    Newton's method with its Jacobian ``G_KK - diag(p_a')`` by an LU with partial pivoting, the step halved
    while the residual grows (not once the step is below the tolerance: there the residual is rounding), from the
    gaps of the previous pass (the rigid ones at first); without asperity
    pressure on those nodes it is linear: one step. The partition starts at ``c >= h_eff(h_r)`` and is updated
    from the violations (a full node with ``p < 0``, a node without pressure whose content exceeds its gap):
    :data:`MATRIX_ALL_FLIPS` passes flipping them all, then one at a time, the smallest index first (for
    ``C`` positive definite, a P-matrix problem with one solution).

    ``c, hrn`` (nx + 1, ny + 1): contents (m; edge entries unused) and rigid gaps (m); ``G`` (N, N);
    ``kasp, sig, hf, sym``: :func:`content_rates`. Out: ``p, h, theta`` (edge theta left as it was: the caller
    sets the supply's). ``wk`` float scratch of ``N^2 + 7 N + 2``, ``iwk`` of ``2 N`` (node indices, as floats)
    (:func:`matrix_scratch`). ``prev`` (:func:`matrix_state_size`; any other length: not used) the last
    solution's gaps and partition and the last LU factor, where the next call starts (NaN in ``prev[0]``: from
    the rigid gaps, a factor anew): a call near the last one takes one pass, and its Newton steps are chord steps
    with the old factor while they contract fourfold a step (its node set unchanged; the residual is exact, so
    the answer is the same to the Newton tolerance, ``1e-14`` of the largest gap). Returns the partition passes, negative when they did not settle or a Newton solve
    failed (then ``p`` is NaN everywhere, which the integrators take as a failed evaluation).
    """
    nx1, ny1 = hrn.shape
    n = nx1 * ny1
    hrv = wk[:n]
    hv = wk[n:2 * n]
    r = wk[2 * n:3 * n]
    hold = wk[3 * n:4 * n]
    stp = wk[4 * n:5 * n]
    full = iwk[:n]
    kset = iwk[n:2 * n]
    warm = prev.shape[0] == matrix_state_size(n) and not math.isnan(prev[0])
    # the factor, its pivots, node set and (size, asperity terms): with ``prev`` it lives on with the solution (the
    # next call starts from both), else in the scratch
    A, piv, fk, meta = _factor_views(prev, 2 * n, n) if prev.shape[0] == matrix_state_size(n) else \
        _factor_views(wk, 5 * n, n)
    if not warm:
        meta[0] = -1.0
    for i in range(nx1):
        for j in range(ny1):
            q = i * ny1 + j
            hrv[q] = hrn[i, j]
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if warm:
                hv[q] = prev[q]
                full[q] = 0.0 if edge else prev[n + q]
            else:
                hv[q] = hrn[i, j]
                full[q] = 0.0 if edge else (1.0 if c[i, j] >= _floored(hrn[i, j], hf) else 0.0)
    passes = 0
    ok = False
    while passes < MATRIX_MAX_PASSES:
        passes += 1
        nk = 0
        for q in range(n):
            if full[q] == 1:
                e = c[q // ny1, q % ny1]
                hv[q] = _inv_floored(e, hf)
            else:
                kset[nk] = q
                nk += 1
        # the factor of an earlier call or pass serves while its node set is this one (a chord step), else anew
        same = int(meta[0]) == nk
        if same:
            for q in range(nk):
                if fk[q] != kset[q]:
                    same = False
                    break
        if not same:
            meta[0] = -1.0
        # the gaps of the nodes without film pressure: Newton on the convex wall problem
        solved = nk == 0
        res = _wall_residual(G, hrv, hv, kset, nk, kasp, sig, r)
        last = math.inf
        refresh = False
        for _ in range(MATRIX_MAX_NEWTON if nk > 0 else 0):
            asp = False
            for q in range(nk):
                if hv[int(kset[q])] * sig < 4.0 + 1e-6:
                    asp = True
            if meta[0] < 0.0 or refresh:
                for q in range(nk):
                    a = int(kset[q])
                    for t in range(nk):
                        A[q, t] = G[a, int(kset[t])]
                    A[q, q] -= _asperity_slope(kasp, sig, hv[a])
                    fk[q] = kset[q]
                if not lu_factor(A, nk, piv):
                    meta[0] = -1.0
                    break
                meta[0] = nk
                meta[1] = 1.0 if asp else 0.0
                refresh = False
            lu_solve(A, nk, piv, r)
            smax = 0.0
            hmax = 0.0
            for q in range(nk):
                a = int(kset[q])
                stp[q] = r[q]
                hold[a] = hv[a]
                hv[a] -= stp[q]
                if abs(stp[q]) > smax:
                    smax = abs(stp[q])
                if abs(hv[a]) > hmax:
                    hmax = abs(hv[a])
            tiny = smax <= 1e-14 * hmax + 1e-20
            new = _wall_residual(G, hrv, hv, kset, nk, kasp, sig, r)
            lam = 1.0
            while new > res and lam > 1e-6 and not tiny:
                lam *= 0.5
                for q in range(nk):
                    a = int(kset[q])
                    hv[a] = hold[a] - lam * stp[q]
                new = _wall_residual(G, hrv, hv, kset, nk, kasp, sig, r)
            res = new
            if not asp:
                for q in range(nk):
                    if hv[int(kset[q])] * sig < 4.0 + 1e-6:
                        asp = True
            if (not asp and meta[1] == 0.0) or tiny:
                # linear on both ends with the factor its exact Jacobian (the step was exact), or converged
                solved = True
                break
            # a chord step that contracts slowly, or needed halving: the Jacobian anew
            refresh = lam < 1.0 or smax > 0.25 * last
            last = smax * lam
        if not solved:
            break
        # the film pressure of the full nodes, and the partition's violations
        pmax = 0.0
        for q in range(n):
            if full[q] == 1:
                s = _wall_excess(G, hrv, hv, q, kasp, sig)
                r[q] = s
                if abs(s) > pmax:
                    pmax = abs(s)
            else:
                r[q] = 0.0
        tol_p = 1e-12 * pmax
        flips = 0
        for q in range(n):
            i, j = q // ny1, q % ny1
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if edge:
                continue
            viol = False
            if full[q] == 1:
                viol = r[q] < -tol_p
            else:
                viol = c[i, j] > _floored(hv[q], hf) * (1.0 + 1e-14)
            if viol:
                if passes <= MATRIX_ALL_FLIPS or flips == 0:
                    full[q] = 1.0 - full[q]
                    flips += 1
        if flips == 0:
            ok = True
            break
    if ok and prev.shape[0] == matrix_state_size(n):
        for q in range(n):
            prev[q] = hv[q]
            prev[n + q] = full[q]
    for i in range(nx1):
        for j in range(ny1):
            q = i * ny1 + j
            h[i, j] = hv[q]
            if not ok:
                p[i, j] = math.nan
            elif full[q] == 1:
                p[i, j] = r[q] if r[q] > 0.0 else 0.0
                theta[i, j] = 1.0
            else:
                p[i, j] = 0.0
                edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
                if not edge:
                    theta[i, j] = c[i, j] / _floored(hv[q], hf)
    return passes if ok else -passes


@numba.njit(cache=True)
def content_rates_matrix(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, G, kasp, sig, hf, sym, cx, colw, arm,
                         p, h, theta, dcdt, out, wk, iwk, prev):
    """:func:`content_rates` on a wall with a compliance matrix: :func:`matrix_fields` (``G``, the scratch ``wk``,
    ``iwk``), then :func:`rates_from_fields`. Returns :func:`matrix_fields`' passes."""
    passes = matrix_fields(c, hrn, G, kasp, sig, hf, sym, p, h, theta, wk, iwk, prev)
    rates_from_fields(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, kasp, sig, hf, sym, cx, colw, arm, p, h, theta,
                      dcdt, out)
    return passes


@numba.njit(cache=True)
def matrix_state_size(n_nodes):
    """The length of :func:`matrix_fields`' ``prev``: the last gaps and partition (``2 N``), the LU factor of the
    wall's Jacobian on its node set, its pivots and node set (``N^2 + 2 N``), that set's size and whether the
    factor holds asperity terms (2)."""
    return n_nodes * n_nodes + 4 * n_nodes + 2


def matrix_scratch(n_nodes):
    """The scratch arrays ``(wk, iwk, prev)`` of :func:`matrix_fields` for a grid of ``n_nodes`` nodes (``prev``
    not yet set: a cold start)."""
    return (np.zeros(n_nodes * n_nodes + 7 * n_nodes + 2), np.zeros(2 * n_nodes),
            np.full(matrix_state_size(n_nodes), np.nan))


@numba.njit(cache=True)
def content_jacobian(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, comp, kasp, sig, hf, sym, cx, jac, work):
    """``d(dc/dt)/dc`` on the unknown nodes as five diagonals (compiled, exact for the current partition).

    ``jac`` (5, nx + 1, ny + 1): ``jac[0, i, j]`` the derivative of node ``(i, j)``'s rate by its
    own content, ``jac[1..4]`` by its west, east, south, north neighbour's (zero where that
    neighbour is an edge node). ``work`` (6, nx + 1, ny + 1) scratch: the nodes' ``p``, ``delta``,
    ``theta``, ``dp/dc``, ``d delta/dc``, ``d theta/dc``. Inputs as :func:`content_rates`. At a
    node exactly at ``c = c_0`` the full branch's derivatives are taken.
    """
    nx1, ny1 = hrn.shape
    i_hi = nx1 if sym else nx1 - 1
    pw = work[0]
    dl = work[1]
    th = work[2]
    dpc = work[3]
    ddc = work[4]
    dtc = work[5]
    for s in range(5):
        for i in range(nx1):
            for j in range(ny1):
                jac[s, i, j] = 0.0
    for i in range(nx1):
        for j in range(ny1):
            edge = i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym)
            if edge:
                d0, _ = winkler_deflection(0.0, hrn[i, j], comp, kasp, sig)
                pw[i, j] = 0.0
                dl[i, j] = d0
                th[i, j] = theta_bc[i, j]
                dpc[i, j] = 0.0
                ddc[i, j] = 0.0
                dtc[i, j] = 0.0
            else:
                pp, hh, tt, _, dp, dd, dt = node_state(c[i, j], hrn[i, j], comp, kasp, sig, hf)
                pw[i, j] = pp
                dl[i, j] = hh - hrn[i, j]
                th[i, j] = tt
                dpc[i, j] = dp
                ddc[i, j] = dd
                dtc[i, j] = dt
    c12 = 1.0 / (12.0 * eta)
    gx = cx * c12 * dy / dx
    # x-faces: q = gx H^3 (p_a - p_b), H = floor(hrx + (delta_a + delta_b)/2), a = (i, j), b = (i + 1, j)
    for i in range(nx1 - 1):
        a_unk = i >= 1
        b_unk = (i + 1 <= nx1 - 2) or sym
        area_b = dx * dy * (0.5 if (sym and i + 1 == nx1 - 1) else 1.0)
        for j in range(1, ny1 - 1):
            raw = hrx[i, j] + 0.5 * (dl[i, j] + dl[i + 1, j])
            hh = _floored(raw, hf)
            hs = _floored_slope(raw, hf)
            dq_dh = 3.0 * gx * hh * hh * (pw[i, j] - pw[i + 1, j]) * hs * 0.5
            qa = gx * hh * hh * hh * dpc[i, j] + dq_dh * ddc[i, j]
            qb = -gx * hh * hh * hh * dpc[i + 1, j] + dq_dh * ddc[i + 1, j]
            _scatter(jac, i, j, i + 1, j, 2, 1, qa, qb, a_unk, b_unk, dx * dy, area_b)
    # y-faces: q = wl [c12 H^3 (p_a - p_b) / dy + (U/2) theta_up H]
    for i in range(1, i_hi):
        half = 0.5 if (sym and i == nx1 - 1) else 1.0
        wl = dx * half
        area = dx * dy * half
        for j in range(ny1 - 1):
            a_unk = j >= 1
            b_unk = j + 1 <= ny1 - 2
            raw = hry[i, j] + 0.5 * (dl[i, j] + dl[i, j + 1])
            hh = _floored(raw, hf)
            hs = _floored_slope(raw, hf)
            up_a = u >= 0.0
            tup = th[i, j] if up_a else th[i, j + 1]
            cap = tup > 1.0
            if cap:
                tup = 1.0
            dq_dh = wl * (3.0 * c12 * hh * hh * (pw[i, j] - pw[i, j + 1]) / dy + 0.5 * u * tup) * hs * 0.5
            g = wl * c12 * hh * hh * hh / dy
            qa = g * dpc[i, j] + dq_dh * ddc[i, j]
            qb = -g * dpc[i, j + 1] + dq_dh * ddc[i, j + 1]
            if not cap:
                if up_a:
                    qa += wl * 0.5 * u * hh * dtc[i, j]
                else:
                    qb += wl * 0.5 * u * hh * dtc[i, j + 1]
            _scatter(jac, i, j, i, j + 1, 4, 3, qa, qb, a_unk, b_unk, area, area)


@numba.njit(cache=True, inline="always")
def _scatter(jac, ia, ja, ib, jb, s_ab, s_ba, qa, qb, a_unk, b_unk, area_a, area_b):
    # the flux q leaves a and enters b; dq/dc_a = qa, dq/dc_b = qb. s_ab: slot of b in a's row
    # (east 2 / north 4), s_ba: slot of a in b's row (west 1 / south 3)
    if a_unk:
        jac[0, ia, ja] -= qa / area_a
        if b_unk:
            jac[s_ab, ia, ja] -= qb / area_a
    if b_unk:
        jac[0, ib, jb] += qb / area_b
        if a_unk:
            jac[s_ba, ib, jb] += qa / area_b


def unknown_index(shape, sym):
    """Flat index of every node in the state vector (row-major over the unknown nodes), -1 on the edges."""
    nx1, ny1 = shape
    idx = -np.ones(shape, dtype=np.int64)
    i_hi = nx1 if sym else nx1 - 1
    n = 0
    for i in range(1, i_hi):
        for j in range(1, ny1 - 1):
            idx[i, j] = n
            n += 1
    return idx


def node_areas(shape, dx, dy, sym):
    """Control-volume area (m^2) of each unknown node, in the order of :func:`unknown_index`."""
    idx = unknown_index(shape, sym)
    a = np.full(shape, dx * dy)
    if sym:
        a[-1, :] *= 0.5
    return a[idx >= 0]


def jacobian_matrix(jac, sym):
    """The five diagonals of :func:`content_jacobian` as a ``scipy.sparse.csr_matrix`` on the unknowns."""
    import scipy.sparse as sp

    shape = jac.shape[1:]
    idx = unknown_index(shape, sym)
    rows, cols, vals = [], [], []
    nb = {0: (0, 0), 1: (-1, 0), 2: (1, 0), 3: (0, -1), 4: (0, 1)}
    ii, jj = np.nonzero(idx >= 0)
    for s, (di, dj) in nb.items():
        ni, nj = ii + di, jj + dj
        ok = (ni >= 0) & (ni < shape[0]) & (nj >= 0) & (nj < shape[1])
        ok[ok] &= idx[ni[ok], nj[ok]] >= 0
        rows.append(idx[ii[ok], jj[ok]])
        cols.append(idx[ni[ok], nj[ok]])
        vals.append(jac[s, ii[ok], jj[ok]])
    n = int(idx.max()) + 1
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def stiffness_bound(jac, sym):
    """Bounds of the spectral radius of ``d(dc/dt)/dc``: ``(gershgorin, largest |eigenvalue|)``.

    Gershgorin: the smaller of the largest absolute row sum and column sum. The eigenvalue by a
    dense solve when the unknowns are at most 2,000, else by ARPACK (largest magnitude).
    """
    m = jacobian_matrix(jac, sym)
    a = abs(m)
    gersh = min(float(a.sum(axis=1).max()), float(a.sum(axis=0).max()))
    n = m.shape[0]
    if n <= 2000:
        ev = np.linalg.eigvals(m.toarray())
    else:
        from scipy.sparse.linalg import eigs

        ev = eigs(m.tocsc(), k=1, which="LM", return_eigenvectors=False)
    return gersh, float(np.max(np.abs(ev)))


# --------------------------------------------------------------------------- numpy reference

def _floor_np(h, hf):
    d = h - hf
    return hf + 0.5 * (d + np.sqrt(d * d + hf * hf))


def _pa_np(kasp, sigma, h):
    if kasp == 0.0:
        return np.zeros_like(h)
    lam = h / sigma
    return np.where(lam >= 4.0, 0.0, kasp * gt_f52(np.minimum(lam, 4.0)))


def content_rates_reference(c, hrn, hrx, hry, theta_bc, dx, dy, eta, u, k, kasp, sigma, hf, sym=False, cx=1.0):
    """Independent numpy implementation of :func:`content_rates`'s fields (slow; for tests).

    ``h_0`` by bisection of ``k (h - h_r) - p_a(h)`` (80 halvings), the full film's gap by
    bisection of ``h_eff(h) = c``, the fluxes by array slicing. Returns ``p, h, theta, dcdt``
    and the edge inflow ``Q_in`` (m^3/s).
    """
    c = np.asarray(c, dtype=float)
    nx1, ny1 = hrn.shape
    lo = hrn.copy()
    hi = hrn + _pa_np(kasp, sigma, hrn) / k + 1e-30
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        g = k * (mid - hrn) - _pa_np(kasp, sigma, mid)
        lo = np.where(g < 0.0, mid, lo)
        hi = np.where(g < 0.0, hi, mid)
    h0 = 0.5 * (lo + hi)
    c0 = _floor_np(h0, hf)
    unk = np.zeros((nx1, ny1), dtype=bool)
    unk[1:(nx1 if sym else nx1 - 1), 1:ny1 - 1] = True
    full = unk & (c >= c0)
    # the full film's raw gap: h_eff(h) = c by bisection on [h_0, c + hf]
    lo = h0.copy()
    hi = np.maximum(c, h0) + hf + 1e-12
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        under = _floor_np(mid, hf) < c
        lo = np.where(under, mid, lo)
        hi = np.where(under, hi, mid)
    hfull = 0.5 * (lo + hi)
    h = np.where(full, hfull, h0)
    p = np.where(full, np.maximum(k * (h - hrn) - _pa_np(kasp, sigma, h), 0.0), 0.0)
    theta = np.where(unk, np.where(full, 1.0, c / c0), theta_bc)
    dl = h - hrn
    # fluxes through the faces (volume per time, + toward larger index)
    Hx = _floor_np(hrx + 0.5 * (dl[:-1, :] + dl[1:, :]), hf)
    qx = -cx * Hx**3 / (12.0 * eta) * (p[1:, :] - p[:-1, :]) / dx * dy
    qx[:, 0] = 0.0
    qx[:, -1] = 0.0
    Hy = _floor_np(hry + 0.5 * (dl[:, :-1] + dl[:, 1:]), hf)
    tup = np.minimum(theta[:, :-1] if u >= 0.0 else theta[:, 1:], 1.0)
    wl = np.full(nx1, dx)
    if sym:
        wl[-1] *= 0.5
    qy = (-Hy**3 / (12.0 * eta) * (p[:, 1:] - p[:, :-1]) / dy + 0.5 * u * tup * Hy) * wl[:, None]
    qy[0, :] = 0.0
    if not sym:
        qy[-1, :] = 0.0
    net = np.zeros((nx1, ny1))
    net[:-1, :] -= qx
    net[1:, :] += qx
    net[:, :-1] -= qy
    net[:, 1:] += qy
    area = np.full((nx1, ny1), dx * dy)
    if sym:
        area[-1, :] *= 0.5
    dcdt = np.where(unk, net / area, 0.0)
    q_in = -float(net[~unk].sum())
    return p, h, theta, dcdt, q_in
