"""Compiled Reynolds solver for a thin film on a rectangle, with Swift-Stieber cavitation.

The iso-viscous Reynolds equation on ``0 <= x <= X``, ``0 <= y <= Y``::

    d/dx(h^3 dp/dx) + d/dy(h^3 dp/dy) = 6 eta U dh/dy + 12 eta dh/dt
    p = 0 on the four edges;   cavitation: p >= 0,  where p > 0 the equation holds

``U`` is the sum of the two surfaces' speeds along ``+y`` (m/s; one surface at rest), ``eta``
the viscosity (Pa s), ``h`` the film thickness (m) and ``dh/dt`` its rate (m/s).

Discretisation (finite volumes on the nodes ``x_i = i dx``, ``y_j = j dy``): the control
volume of node ``(i, j)`` balances the Poiseuille fluxes ``h^3/(12 eta) dp/dn`` and the
Couette flux ``U h / 2`` through its four faces with ``h`` taken *at the faces*
(``hx[i, j] = h(x_{i+1/2}, y_j)``, ``hy[i, j] = h(x_i, y_{j+1/2})``), and the squeeze term at
the node::

    [hx3_{i} (p_{i+1,j} - p_ij) - hx3_{i-1} (p_ij - p_{i-1,j})] / dx^2
  + [hy3_{j} (p_{i,j+1} - p_ij) - hy3_{j-1} (p_ij - p_{i,j-1})] / dy^2
        = 6 eta U (hy_{i,j} - hy_{i,j-1}) / dy + 12 eta ht_ij

which is conservative and second-order accurate. Written as ``K p = f``, ``K`` is a
symmetric M-matrix (positive diagonal, non-positive couplings, diagonally dominant with
the Dirichlet edges), so the cavitation problem is the linear complementarity problem
(LCP)::

    p >= 0,   r = K p - f >= 0,   p_k r_k = 0

(the discrete Swift-Stieber condition: the film either carries pressure and satisfies
Reynolds, or cavitates at zero gauge pressure with an outflow ``r >= 0``).

Solution: the primal-dual active-set method (semismooth Newton; Hintermueller, Ito &
Kunisch, SIAM J. Optim. 13, 2003), which for an M-matrix reaches the *exact* solution of
the discrete LCP in finitely many steps from any start. Each step solves the Reynolds
system on the current pressurised set by a banded Cholesky factorisation (bandwidth the
smaller interior grid dimension), then moves nodes with negative pressure to the
cavitated set and cavitated nodes with negative outflow back. Warm-started from a
previous pressure field (its zero set is the initial guess), the usual cost is one
factorisation. Because the answer does not depend on the start, a warm start changes the
cost, never the result: a right-hand side that calls the solver stays a pure function of
its inputs.

:func:`solve_psor` is an independent method (projected successive over-relaxation,
Cryer 1971) used to check the active-set solver; it stops at a tolerance, so it is the
slower, approximate reference.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["reynolds_coefficients", "coefficients_into", "solve_active_set", "solve_active_set_ws",
           "solve_factored_ws",
           "workspace_size", "solve_psor", "solve_reynolds", "lcp_residual"]


@numba.njit(cache=True)
def coefficients_into(hx, hy, ht, dx, dy, eta, u, sym, aw, ae, as_, an, f):
    """:func:`reynolds_coefficients` writing into given arrays (no allocation).

    Each face's coupling is computed once and shared by the two nodes it joins (``ae[i, j] =
    aw[i + 1, j]``, ``an[i, j] = as_[i, j + 1]``: the same operations, so the same bits), and only
    the entries no interior node writes are zeroed.
    """
    nx1, ny1 = ht.shape
    idx2 = 1.0 / (dx * dx)
    idy2 = 1.0 / (dy * dy)
    c6 = 6.0 * eta * u
    c12 = 12.0 * eta
    i_hi = nx1 if sym else nx1 - 1
    # the entries no interior node writes: the edge rows and columns, and ae on the symmetry row
    for j in range(ny1):
        for i in (0, nx1 - 1):
            aw[i, j] = 0.0
            ae[i, j] = 0.0
            as_[i, j] = 0.0
            an[i, j] = 0.0
            f[i, j] = 0.0
    for i in range(nx1):
        for j in (0, ny1 - 1):
            aw[i, j] = 0.0
            ae[i, j] = 0.0
            as_[i, j] = 0.0
            an[i, j] = 0.0
            f[i, j] = 0.0
    for i in range(1, i_hi):
        # the symmetry line carries half a control volume: its row is halved, which keeps
        # K symmetric (the coupling to the west neighbour is then the neighbour's own)
        half = 0.5 if (sym and i == nx1 - 1) else 1.0
        for j in range(1, ny1 - 1):
            hs = hy[i, j - 1]
            hn = hy[i, j]
            if i > 1:
                aw[i, j] = ae[i - 1, j]
            else:
                hw = hx[i - 1, j]
                aw[i, j] = hw * hw * hw * idx2
            if i < nx1 - 1:
                he = hx[i, j]
                ae[i, j] = he * he * he * idx2
            if j > 1:
                as_[i, j] = an[i, j - 1]
            else:
                as_[i, j] = half * hs * hs * hs * idy2
            an[i, j] = half * hn * hn * hn * idy2
            f[i, j] = -half * (c6 * (hn - hs) / dy + c12 * ht[i, j])


@numba.njit(cache=True)
def reynolds_coefficients(hx, hy, ht, dx, dy, eta, u, sym=False):
    """Five-point coefficients and right-hand side of ``K p = f`` on the interior nodes.

    Parameters
    ----------
    hx : ndarray, shape (nx, ny + 1)
        Film thickness on the x-faces, ``hx[i, j] = h(x_{i+1/2}, y_j)`` (m).
    hy : ndarray, shape (nx + 1, ny)
        Film thickness on the y-faces, ``hy[i, j] = h(x_i, y_{j+1/2})`` (m).
    ht : ndarray, shape (nx + 1, ny + 1)
        ``dh/dt`` on the nodes (m/s).
    dx, dy : float
        Grid spacings (m).
    eta : float
        Viscosity (Pa s).
    u : float
        Sum of the surface speeds along +y (m/s).
    sym : bool
        False: ``p = 0`` on all four edges. True: the east edge ``x = X`` is a symmetry
        line (``dp/dx = 0``, the film mirrored beyond it) and its nodes are unknowns.

    Returns
    -------
    aw, ae, as_, an, f : ndarray, shape (nx + 1, ny + 1)
        Couplings to the west/east/south/north neighbours (m), so that the interior
        equation reads ``(aw + ae + as + an) p - aw p_W - ae p_E - as p_S - an p_N = f``
        with ``f`` in Pa m (edge entries are zero and unused).
    """
    nx1, ny1 = ht.shape
    aw = np.zeros((nx1, ny1))
    ae = np.zeros((nx1, ny1))
    as_ = np.zeros((nx1, ny1))
    an = np.zeros((nx1, ny1))
    f = np.zeros((nx1, ny1))
    coefficients_into(hx, hy, ht, dx, dy, eta, u, sym, aw, ae, as_, an, f)
    return aw, ae, as_, an, f


@numba.njit(cache=True)
def _residual_at(p, aw, ae, as_, an, f, i, j):
    r = ((aw[i, j] + ae[i, j] + as_[i, j] + an[i, j]) * p[i, j] - aw[i, j] * p[i - 1, j]
         - as_[i, j] * p[i, j - 1] - an[i, j] * p[i, j + 1] - f[i, j])
    if i + 1 < p.shape[0]:
        r -= ae[i, j] * p[i + 1, j]
    return r


@numba.njit(cache=True)
def lcp_residual(p, aw, ae, as_, an, f, sym=False):
    """``r = K p - f`` on the unknown nodes (Pa m; zero on the Dirichlet edges)."""
    nx1, ny1 = p.shape
    r = np.zeros((nx1, ny1))
    for i in range(1, nx1 if sym else nx1 - 1):
        for j in range(1, ny1 - 1):
            r[i, j] = _residual_at(p, aw, ae, as_, an, f, i, j)
    return r


@numba.njit(cache=True)
def _factor_solve(aw, ae, as_, an, f, active, p, lb, z, ni):
    """Banded Cholesky solve of ``K p = f`` with the active (cavitated) nodes held at 0.

    ``ni`` unknown columns ``i = 1..ni``; ``active`` and ``z`` are flat, ``lb`` is
    ``(n, bw + 1)`` with ``lb[k, d] = L[k, k - d]``.
    """
    ny1 = p.shape[1]
    nj = ny1 - 2
    n = ni * nj
    # order the unknowns with the shorter grid line inner: bandwidth min(ni, nj)
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    for k in range(n):
        for d in range(bw + 1):
            lb[k, d] = 0.0
    for i in range(ni):
        for j in range(nj):
            k = i * si + j * sj
            gi = i + 1
            gj = j + 1
            if active[k] > 0.5:
                lb[k, 0] = 1.0
                z[k] = 0.0
                continue
            lb[k, 0] = aw[gi, gj] + ae[gi, gj] + as_[gi, gj] + an[gi, gj]
            z[k] = f[gi, gj]
            # couplings to the lower-numbered neighbours (k - si: west, k - sj: south)
            if i > 0 and active[k - si] < 0.5:
                lb[k, si] = -aw[gi, gj]
            if j > 0 and active[k - sj] < 0.5:
                lb[k, sj] = -as_[gi, gj]
    # in-place banded Cholesky
    for k in range(n):
        qlo = k - bw if k > bw else 0
        for m in range(qlo, k + 1):
            s = lb[k, k - m]
            for q in range(qlo, m):
                s -= lb[k, k - q] * lb[m, m - q]
            if m == k:
                lb[k, 0] = math.sqrt(s)
            else:
                lb[k, k - m] = s / lb[m, 0]
    _tri_solve(lb, z, n, bw)
    for i in range(ni):
        for j in range(nj):
            p[i + 1, j + 1] = z[i * si + j * sj]


@numba.njit(cache=True)
def _tri_solve(lb, z, n, bw):
    # forward L z = f, backward L^T p = z, in place
    for k in range(n):
        s = z[k]
        qlo = k - bw if k > bw else 0
        for q in range(qlo, k):
            s -= lb[k, k - q] * z[q]
        z[k] = s / lb[k, 0]
    for k in range(n - 1, -1, -1):
        s = z[k]
        rhi = k + bw if k + bw < n - 1 else n - 1
        for r in range(k + 1, rhi + 1):
            s -= lb[r, r - k] * z[r]
        z[k] = s / lb[k, 0]


@numba.njit(cache=True)
def _tri_solve2(lb, z, z2, n, bw):
    # _tri_solve for two right-hand sides at once (each the same operations in the same order)
    for k in range(n):
        s = z[k]
        s2 = z2[k]
        qlo = k - bw if k > bw else 0
        for q in range(qlo, k):
            s -= lb[k, k - q] * z[q]
            s2 -= lb[k, k - q] * z2[q]
        z[k] = s / lb[k, 0]
        z2[k] = s2 / lb[k, 0]
    for k in range(n - 1, -1, -1):
        s = z[k]
        s2 = z2[k]
        rhi = k + bw if k + bw < n - 1 else n - 1
        for r in range(k + 1, rhi + 1):
            s -= lb[r, r - k] * z[r]
            s2 -= lb[r, r - k] * z2[r]
        z[k] = s / lb[k, 0]
        z2[k] = s2 / lb[k, 0]


@numba.njit(cache=True)
def solve_factored_ws(rhs, q, sym, scratch):
    """Solve with the factor the last :func:`solve_active_set_ws` call left in ``scratch``.

    ``K_I q = rhs`` on that call's pressurised set, ``q = 0`` on its cavitated set and the
    Dirichlet edges: the derivative of the pressure with respect to a parameter that
    enters only the right-hand side linearly (``rhs = df/dparameter``), the active set
    being locally constant. ``rhs`` and ``q`` have the grid's shape ``(nx + 1, ny + 1)``
    (``q`` is overwritten and may not be ``rhs``).
    """
    nx1, ny1 = q.shape
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    n = ni * nj
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    lb = scratch[:n * (bw + 1)].reshape((n, bw + 1))
    z = scratch[n * (bw + 1):n * (bw + 2)]
    act = scratch[n * (bw + 2):n * (bw + 3)]
    for i in range(ni):
        for j in range(nj):
            k = i * si + j * sj
            z[k] = 0.0 if act[k] > 0.5 else rhs[i + 1, j + 1]
    _tri_solve(lb, z, n, bw)
    for i in range(nx1):
        for j in range(ny1):
            q[i, j] = 0.0
    for i in range(ni):
        for j in range(nj):
            q[i + 1, j + 1] = z[i * si + j * sj]


def workspace_size(nx1, ny1, sym):
    """Length of the ``(lb, z, active)`` scratch of :func:`solve_active_set_ws` (floats)."""
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    bw = min(ni, nj)
    return ni * nj * (bw + 3)


@numba.njit(cache=True)
def solve_active_set_ws(aw, ae, as_, an, f, p, cavitation, max_iter, sym, scratch, forced):
    """:func:`solve_active_set` on a caller's flat ``scratch`` (see :func:`workspace_size`).

    ``forced`` (flat, in the unknowns' order ``i * si + j * sj`` of the scratch; length 0 for
    none): nodes with ``forced > 0.5`` are held cavitated (``p = 0``) whatever their outflow,
    the partly filled nodes of the mass-conserving film (:mod:`.skirt`).
    """
    nf = forced.shape[0]
    nx1, ny1 = p.shape
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    n = ni * nj
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    lb = scratch[:n * (bw + 1)].reshape((n, bw + 1))
    z = scratch[n * (bw + 1):n * (bw + 2)]
    act = scratch[n * (bw + 2):n * (bw + 3)]
    active = act          # cavitated-set flags (1.0 / 0.0), flat in the unknowns' order
    for k in range(n):
        active[k] = 0.0
    for i in range(nx1):
        p[i, 0] = 0.0
        p[i, ny1 - 1] = 0.0
    for j in range(ny1):
        p[0, j] = 0.0
        if not sym:
            p[nx1 - 1, j] = 0.0
    if not cavitation:
        _factor_solve(aw, ae, as_, an, f, active, p, lb, z, ni)
        return 1
    # warm start: cavitated where the previous pressure is zero and the new outflow positive
    for i in range(ni):
        for j in range(nj):
            gi = i + 1
            gj = j + 1
            if p[gi, gj] <= 0.0 or (nf > 0 and forced[i * si + j * sj] > 0.5):
                p[gi, gj] = 0.0
    for i in range(ni):
        for j in range(nj):
            gi = i + 1
            gj = j + 1
            if nf > 0 and forced[i * si + j * sj] > 0.5:
                active[i * si + j * sj] = 1.0
            elif p[gi, gj] <= 0.0:
                if _residual_at(p, aw, ae, as_, an, f, gi, gj) > 0.0:
                    active[i * si + j * sj] = 1.0
    for it in range(1, max_iter + 1):
        _factor_solve(aw, ae, as_, an, f, active, p, lb, z, ni)
        # small tolerances against round-off ping-pong between the two sets
        pmax = 0.0
        for i in range(ni):
            for j in range(nj):
                if p[i + 1, j + 1] > pmax:
                    pmax = p[i + 1, j + 1]
        ptol = 1e-13 * pmax
        changed = False
        for i in range(ni):
            for j in range(nj):
                gi = i + 1
                gj = j + 1
                k = i * si + j * sj
                if nf > 0 and forced[k] > 0.5:
                    continue
                if active[k] > 0.5:
                    r = _residual_at(p, aw, ae, as_, an, f, gi, gj)
                    diag = aw[gi, gj] + ae[gi, gj] + as_[gi, gj] + an[gi, gj]
                    if r < -1e-13 * diag * pmax:
                        active[k] = 0.0
                        changed = True
                elif p[gi, gj] < -ptol:
                    active[k] = 1.0
                    changed = True
        if not changed:
            for i in range(ni):
                for j in range(nj):
                    if p[i + 1, j + 1] < 0.0:
                        p[i + 1, j + 1] = 0.0
            return it
    return -max_iter


@numba.njit(cache=True)
def solve_active_set(aw, ae, as_, an, f, p, cavitation, max_iter, sym=False):
    """Exact solution of the discrete Reynolds problem, with or without cavitation.

    Parameters
    ----------
    aw, ae, as_, an, f : ndarray, shape (nx + 1, ny + 1)
        From :func:`reynolds_coefficients` (same ``sym``).
    p : ndarray, shape (nx + 1, ny + 1)
        In: warm start (its non-positive unknown nodes are the first cavitated-set
        guess; zeros give a cold start). Out: the pressure (Pa), zero on the edges.
    cavitation : bool
        True: Swift-Stieber LCP (``p >= 0``). False: full Sommerfeld (one linear solve).
    max_iter : int
        Cap on active-set steps (each one factorisation).
    sym : bool
        East edge a symmetry line (as in :func:`reynolds_coefficients`).

    Returns
    -------
    n_iter : int
        Factorisations used; ``-max_iter`` if the active set had not settled.
    """
    nx1, ny1 = p.shape
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    bw = ni if ni <= nj else nj
    scratch = np.zeros(ni * nj * (bw + 3))
    return solve_active_set_ws(aw, ae, as_, an, f, p, cavitation, max_iter, sym, scratch, np.zeros(0))


@numba.njit(cache=True)
def solve_psor(aw, ae, as_, an, f, p, cavitation, omega, tol, max_iter, sym=False):
    """Projected SOR for the same discrete problem (independent reference method).

    Sweeps ``p_ij <- max(0, (1 - omega) p_ij + omega (f + sum a_nb p_nb) / a_P)`` (without
    the ``max`` for full Sommerfeld) until the largest change in a sweep is below
    ``tol * max(p)``.

    Returns
    -------
    n_sweeps : int
        Sweeps used; ``-max_iter`` if not converged.
    """
    nx1, ny1 = p.shape
    i_hi = nx1 if sym else nx1 - 1
    for it in range(1, max_iter + 1):
        dmax = 0.0
        pmax = 0.0
        for i in range(1, i_hi):
            for j in range(1, ny1 - 1):
                ap = aw[i, j] + ae[i, j] + as_[i, j] + an[i, j]
                g = f[i, j] + aw[i, j] * p[i - 1, j] + as_[i, j] * p[i, j - 1] + an[i, j] * p[i, j + 1]
                if i + 1 < nx1:
                    g += ae[i, j] * p[i + 1, j]
                new = (1.0 - omega) * p[i, j] + omega * g / ap
                if cavitation and new < 0.0:
                    new = 0.0
                d = abs(new - p[i, j])
                if d > dmax:
                    dmax = d
                p[i, j] = new
                if abs(new) > pmax:
                    pmax = abs(new)
        if dmax <= tol * pmax:
            return it
    return -max_iter


def solve_reynolds(hx, hy, ht, dx, dy, eta, u, *, cavitation=True, p0=None, method="active-set",
                   max_iter=200, omega=1.8, tol=1e-12, sym=False):
    """Solve the Reynolds problem on a rectangle (Python entry; see the module docstring).

    Parameters
    ----------
    hx, hy, ht, dx, dy, eta, u
        As in :func:`reynolds_coefficients` (m, m, m/s, m, m, Pa s, m/s).
    cavitation : bool
        Swift-Stieber ``p >= 0`` (default) or full Sommerfeld.
    sym : bool
        East edge a symmetry line instead of ``p = 0`` (see :func:`reynolds_coefficients`).
    p0 : ndarray, shape (nx + 1, ny + 1), optional
        Warm start (copied, not modified).
    method : {"active-set", "psor"}
    max_iter : int
        Active-set steps or PSOR sweeps.
    omega, tol : float
        PSOR relaxation factor and relative stopping tolerance.

    Returns
    -------
    p : ndarray, shape (nx + 1, ny + 1)
        Pressure (Pa).
    n_iter : int
        Factorisations (active set) or sweeps (PSOR); negative if not converged.
    """
    hx = np.ascontiguousarray(hx, dtype=float)
    hy = np.ascontiguousarray(hy, dtype=float)
    ht = np.ascontiguousarray(ht, dtype=float)
    if hx.shape[0] + 1 != ht.shape[0] or hx.shape[1] != ht.shape[1] or hy.shape[0] != ht.shape[0] \
            or hy.shape[1] + 1 != ht.shape[1] or min(ht.shape) < 3:
        raise ValueError(f"inconsistent grid shapes hx {hx.shape}, hy {hy.shape}, ht {ht.shape}")
    coef = reynolds_coefficients(hx, hy, ht, float(dx), float(dy), float(eta), float(u), bool(sym))
    p = np.zeros(ht.shape) if p0 is None else np.array(p0, dtype=float)
    if method == "active-set":
        n = solve_active_set(*coef, p, bool(cavitation), int(max_iter), bool(sym))
    elif method == "psor":
        n = solve_psor(*coef, p, bool(cavitation), float(omega), float(tol), int(max_iter), bool(sym))
    else:
        raise ValueError(f"method must be 'active-set' or 'psor', not {method!r}")
    return p, n
