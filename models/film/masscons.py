"""Mass-conserving (Elrod-Adams / JFO) cavitation in complementarity form, compiled.

The same film and grid as :mod:`.reynolds` (nodes ``x_i = i dx``, ``y_j = j dy``, film on the
faces), but the oil fill fraction ``theta`` (``theta h`` is the oil per area) is an unknown
beside the pressure, and mass is balanced at every node, also where the film cavitates::

    d/dx(h^3/(12 eta) dp/dx) + d/dy(h^3/(12 eta) dp/dy) = d/dy(U theta h / 2) + d(theta h)/dt
    p >= 0,   theta <= 1,   p (1 - theta) = 0

(Giacopini, Fowell, Dini & Strozzi, J. Tribol. 132, 041702, 2010; Almqvist, Fabricius,
Larsson & Wall, J. Tribol. 136, 011706, 2014). With the void fraction ``r = 1 - theta`` the
pair ``(p, r)`` is complementary: ``p >= 0, r >= 0, p r = 0``; where ``r = 0`` the film is
full and the equation is Reynolds, where ``p = 0`` it transports a partly filled film.

Discretisation (conservative finite volumes, as :mod:`.reynolds`, times ``12 eta``): the
Poiseuille part is the same symmetric M-matrix ``K``; the Couette flux through the face
``j + 1/2`` is ``(U/2) theta_up hy[i, j]`` with ``theta`` taken from the upwind node
(``j`` for ``U > 0``, ``j + 1`` for ``U < 0``); the time derivative is backward Euler,
``(theta h - (theta h)_old) / dt`` at the node, so the fill field of the previous step is
the state the next one starts from (``dt = inf``: steady). With ``theta = 1`` everywhere
the scheme is exactly :func:`.reynolds.coefficients_into`'s flooded one (same ``K``, same
``f``). On an edge node the fill fraction is given (``theta_bc``: the supply where oil flows
in; unused where it flows out) and ``p = 0``.

Node equation, unknowns ``p`` and ``s = -r`` (interior nodes; ``U > 0`` shown)::

    (K p)_k + D_k s_k - E_k s_(k-1) = g_k,
    D_k = 6 eta U hn_k / dy + 12 eta h_k / dt,   E_k = 6 eta U hs_k / dy
    g_k = f_k(theta = 1) - 12 eta (h_k - (theta h)_old,k) / dt   (- E_k r_bc on the inlet row)

A column of ``s`` has ``D_k`` on the diagonal and ``-E_(k+1) = -6 eta U hn_k / dy`` below it:
column sums ``12 eta h_k / dt >= 0``. So whatever the partition into pressurised nodes
(unknown ``p``) and cavitated ones (unknown ``s``), the system matrix is a Z-matrix with
non-negative column sums and a positive diagonal, an M-matrix: its banded LU needs no
pivoting. The complementarity problem is solved by the primal-dual active-set method
(the one of :mod:`.reynolds`, extended to the pair): solve with the current partition, move
pressurised nodes with ``p < 0`` to the cavitated set and cavitated nodes with ``r < 0``
(``theta > 1``) to the pressurised set, until nothing moves. Warm-started from the
previous call's fields, one or two factorisations are the usual cost. :func:`solve_elrod_gs`
is an independent check (the Elrod-Adams universal variable swept by projected
Gauss-Seidel, as in Ausas, Jai & Buscaglia, J. Tribol. 131, 031702, 2009).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .reynolds import coefficients_into

__all__ = ["workspace_size_mc", "solve_mass_conserving_ws", "solve_mass_conserving", "solve_elrod_gs",
           "film_oil_volume"]


def workspace_size_mc(nx1, ny1, sym):
    """Length of the scratch of :func:`solve_mass_conserving_ws` (floats)."""
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    bw = min(ni, nj)
    n = ni * nj
    return n * (2 * bw + 1) + 3 * n


@numba.njit(cache=True)
def _assemble_mc(aw, ae, as_, an, cd, ce_s, ce_n, g, kind, lb, z, ni, nj, si, sj, bw, u):
    """Banded matrix (``lb[k, bw + (c - k)] = A[k, c]``) and right-hand side of the mixed system.

    ``kind[k]``: 0 pressurised (unknown p), 1 cavitated (unknown s = -r).
    """
    n = ni * nj
    w = 2 * bw + 1
    for k in range(n):
        for d in range(w):
            lb[k, d] = 0.0
    for i in range(ni):
        for j in range(nj):
            k = i * si + j * sj
            gi = i + 1
            gj = j + 1
            z[k] = g[gi, gj]
            # Poiseuille couplings (columns of pressurised neighbours; Dirichlet edges drop out)
            if kind[k] < 0.5:
                lb[k, bw] += aw[gi, gj] + ae[gi, gj] + as_[gi, gj] + an[gi, gj]
            if i > 0 and kind[k - si] < 0.5:
                lb[k, bw - si] -= aw[gi, gj]
            if i < ni - 1 and kind[k + si] < 0.5:
                lb[k, bw + si] -= ae[gi, gj]
            if j > 0 and kind[k - sj] < 0.5:
                lb[k, bw - sj] -= as_[gi, gj]
            if j < nj - 1 and kind[k + sj] < 0.5:
                lb[k, bw + sj] -= an[gi, gj]
            # Couette transport of the void and the time term (columns of cavitated nodes)
            if kind[k] > 0.5:
                lb[k, bw] += cd[gi, gj]
            if u >= 0.0:
                if j > 0 and kind[k - sj] > 0.5:
                    lb[k, bw - sj] -= ce_s[gi, gj]
            else:
                if j < nj - 1 and kind[k + sj] > 0.5:
                    lb[k, bw + sj] -= ce_n[gi, gj]


@numba.njit(cache=True)
def _lu_solve(lb, z, n, bw):
    """In-place banded LU (no pivoting: an M-matrix) and solve; ``lb`` as :func:`_assemble_mc`."""
    for k in range(n):
        piv = lb[k, bw]
        rhi = k + bw if k + bw < n - 1 else n - 1
        for r in range(k + 1, rhi + 1):
            l = lb[r, bw + k - r] / piv
            if l == 0.0:
                continue
            lb[r, bw + k - r] = l
            for c in range(k + 1, rhi + 1):
                lb[r, bw + c - r] -= l * lb[k, bw + c - k]
            z[r] -= l * z[k]
    for k in range(n - 1, -1, -1):
        s = z[k]
        chi = k + bw if k + bw < n - 1 else n - 1
        for c in range(k + 1, chi + 1):
            s -= lb[k, bw + c - k] * z[c]
        z[k] = s / lb[k, bw]


@numba.njit(cache=True)
def _mc_terms(hy, hn, th_old_h, dx, dy, eta, u, inv_dt, sym, theta_bc, f, cd, ce_s, ce_n, g):
    """The void-transport coefficients and the right-hand side ``g`` (``f``: flooded rhs)."""
    nx1, ny1 = hn.shape
    i_hi = nx1 if sym else nx1 - 1
    for i in range(nx1):
        for j in range(ny1):
            cd[i, j] = 0.0
            ce_s[i, j] = 0.0
            ce_n[i, j] = 0.0
            g[i, j] = 0.0
    c6 = 6.0 * eta * abs(u) / dy
    for i in range(1, i_hi):
        half = 0.5 if (sym and i == nx1 - 1) else 1.0
        for j in range(1, ny1 - 1):
            hs = hy[i, j - 1]
            hnf = hy[i, j]
            tt = 12.0 * eta * inv_dt
            # the void leaves through the downwind face, enters through the upwind one
            down = hnf if u >= 0.0 else hs
            cd[i, j] = half * (c6 * down + tt * hn[i, j])
            ce_s[i, j] = half * c6 * hs
            ce_n[i, j] = half * c6 * hnf
            gij = f[i, j] - half * tt * (hn[i, j] - th_old_h[i, j])
            # a given fill on the upwind edge node: its void's Couette flux is known
            if u >= 0.0 and j == 1:
                gij -= ce_s[i, j] * (1.0 - theta_bc[i, 0])
            if u < 0.0 and j == ny1 - 2:
                gij -= ce_n[i, j] * (1.0 - theta_bc[i, ny1 - 1])
            g[i, j] = gij


@numba.njit(cache=True)
def solve_mass_conserving_ws(hx, hy, hn, th_old_h, dx, dy, eta, u, inv_dt, theta_bc, p, theta, max_iter, sym,
                             coef, scratch):
    """Exact solution of the discrete mass-conserving problem on a caller's scratch.

    Parameters
    ----------
    hx, hy : ndarray
        Film on the x- and y-faces (m), as :func:`.reynolds.coefficients_into`.
    hn : ndarray, shape (nx + 1, ny + 1)
        Film on the nodes (m).
    th_old_h : ndarray, shape (nx + 1, ny + 1)
        ``theta h`` of the previous time level on the nodes (m); unused if ``inv_dt = 0``.
    dx, dy, eta, u : float
        Spacings (m), viscosity (Pa s), sum of the surface speeds along +y (m/s).
    inv_dt : float
        ``1 / dt`` (1/s); 0 for the steady problem.
    theta_bc : ndarray, shape (nx + 1, ny + 1)
        Fill fraction on the edge nodes (the supply where oil flows in); interior unused.
    p, theta : ndarray, shape (nx + 1, ny + 1)
        In: warm start (its partition: cavitated where ``p <= 0`` and ``theta < 1``). Out:
        pressure (Pa) and fill fraction; edges ``p = 0``, ``theta = theta_bc``.
    max_iter : int
        Cap on active-set steps.
    sym : bool
        East edge a symmetry line.
    coef : ndarray, shape (9, nx + 1, ny + 1)
        Scratch for the coefficients.
    scratch : ndarray
        :func:`workspace_size_mc` floats.

    Returns
    -------
    n_iter : int
        Factorisations; ``-max_iter`` if the partition had not settled.
    """
    nx1, ny1 = p.shape
    ni = nx1 - 1 if sym else nx1 - 2
    nj = ny1 - 2
    n = ni * nj
    if ni <= nj:
        si, sj, bw = 1, ni, ni
    else:
        si, sj, bw = nj, 1, nj
    aw = coef[0]
    ae = coef[1]
    as_ = coef[2]
    an = coef[3]
    f = coef[4]
    cd = coef[5]
    ce_s = coef[6]
    ce_n = coef[7]
    g = coef[8]
    # the flooded coefficients with dh/dt = 0 (the time term is the mass-conserving one)
    ht0 = g
    for i in range(nx1):
        for j in range(ny1):
            ht0[i, j] = 0.0
    coefficients_into(hx, hy, ht0, dx, dy, eta, u, sym, aw, ae, as_, an, f)
    _mc_terms(hy, hn, th_old_h, dx, dy, eta, u, inv_dt, sym, theta_bc, f, cd, ce_s, ce_n, g)
    w = 2 * bw + 1
    lb = scratch[:n * w].reshape((n, w))
    z = scratch[n * w:n * (w + 1)]
    kind = scratch[n * (w + 1):n * (w + 2)]
    for i in range(nx1):
        for j in range(ny1):
            if i == 0 or j == 0 or j == ny1 - 1 or (i == nx1 - 1 and not sym):
                p[i, j] = 0.0
                theta[i, j] = theta_bc[i, j]
    for i in range(ni):
        for j in range(nj):
            gi = i + 1
            gj = j + 1
            kind[i * si + j * sj] = 1.0 if (p[gi, gj] <= 0.0 and theta[gi, gj] < 1.0) else 0.0
    for it in range(1, max_iter + 1):
        _assemble_mc(aw, ae, as_, an, cd, ce_s, ce_n, g, kind, lb, z, ni, nj, si, sj, bw, u)
        _lu_solve(lb, z, n, bw)
        pmax = 0.0
        for i in range(ni):
            for j in range(nj):
                k = i * si + j * sj
                gi = i + 1
                gj = j + 1
                if kind[k] < 0.5:
                    p[gi, gj] = z[k]
                    theta[gi, gj] = 1.0
                    if z[k] > pmax:
                        pmax = z[k]
                else:
                    p[gi, gj] = 0.0
                    theta[gi, gj] = 1.0 + z[k]        # s = -r = theta - 1
        changed = False
        ptol = 1e-13 * pmax
        for i in range(ni):
            for j in range(nj):
                k = i * si + j * sj
                gi = i + 1
                gj = j + 1
                if kind[k] < 0.5:
                    if p[gi, gj] < -ptol:
                        kind[k] = 1.0
                        changed = True
                elif theta[gi, gj] > 1.0 + 1e-13:
                    kind[k] = 0.0
                    changed = True
        if not changed:
            for i in range(ni):
                for j in range(nj):
                    gi = i + 1
                    gj = j + 1
                    if p[gi, gj] < 0.0:
                        p[gi, gj] = 0.0
                    if theta[gi, gj] > 1.0:
                        theta[gi, gj] = 1.0
            return it
    return -max_iter


def solve_mass_conserving(hx, hy, hn, dx, dy, eta, u, *, theta_bc=1.0, dt=math.inf, theta_h_old=None, p0=None,
                          theta0=None, max_iter=200, sym=False):
    """Python entry of :func:`solve_mass_conserving_ws` (see the module docstring).

    Parameters
    ----------
    hx, hy, hn : ndarray
        Film on the x-faces ``(nx, ny + 1)``, y-faces ``(nx + 1, ny)`` and nodes ``(nx + 1, ny + 1)`` (m).
    dx, dy, eta, u : float
        Spacings (m), viscosity (Pa s), sum of the surface speeds along +y (m/s).
    theta_bc : float or ndarray, shape (nx + 1, ny + 1)
        Fill fraction on the edges (the supply where oil enters).
    dt : float
        Time step (s) of the backward-Euler ``d(theta h)/dt``; ``inf`` for the steady problem.
    theta_h_old : ndarray, optional
        ``theta h`` at the previous time level (m); needed if ``dt`` is finite.
    p0, theta0 : ndarray, optional
        Warm start.

    Returns
    -------
    p, theta : ndarray, shape (nx + 1, ny + 1)
        Pressure (Pa) and fill fraction (-).
    n_iter : int
        Factorisations; negative if not settled.
    """
    hn = np.ascontiguousarray(hn, dtype=float)
    shape = hn.shape
    hx = np.ascontiguousarray(hx, dtype=float)
    hy = np.ascontiguousarray(hy, dtype=float)
    if hx.shape != (shape[0] - 1, shape[1]) or hy.shape != (shape[0], shape[1] - 1) or min(shape) < 3:
        raise ValueError(f"inconsistent grid shapes hx {hx.shape}, hy {hy.shape}, hn {shape}")
    tbc = np.broadcast_to(np.asarray(theta_bc, dtype=float), shape).copy()
    inv_dt = 0.0 if not math.isfinite(dt) else 1.0 / float(dt)
    tho = np.zeros(shape) if theta_h_old is None else np.ascontiguousarray(theta_h_old, dtype=float)
    if inv_dt > 0.0 and theta_h_old is None:
        raise ValueError("a finite dt needs theta_h_old")
    p = np.zeros(shape) if p0 is None else np.array(p0, dtype=float)
    th = np.ones(shape) if theta0 is None else np.array(theta0, dtype=float)
    coef = np.zeros((9,) + shape)
    scratch = np.zeros(workspace_size_mc(shape[0], shape[1], bool(sym)))
    it = solve_mass_conserving_ws(hx, hy, hn, tho, float(dx), float(dy), float(eta), float(u), inv_dt, tbc, p, th,
                                  int(max_iter), bool(sym), coef, scratch)
    return p, th, it


@numba.njit(cache=True)
def _elrod_gs(hy, hn, dy, eta, u, theta_bc, z, omega, tol, max_iter):
    # 1-D steady Elrod-Adams on one grid line: universal variable z (p = max(z, 0) scaled,
    # theta = 1 + min(z, 0)), swept by projected Gauss-Seidel
    ny1 = hn.shape[0]
    c6 = 6.0 * eta * abs(u) / dy
    for it in range(1, max_iter + 1):
        dmax = 0.0
        zmax = 1e-300
        for j in range(1, ny1 - 1):
            hs = hy[j - 1]
            hnf = hy[j]
            a_s = hs * hs * hs / (dy * dy)
            a_n = hnf * hnf * hnf / (dy * dy)
            pw = max(z[j - 1], 0.0) if j > 1 else 0.0
            pe = max(z[j + 1], 0.0) if j < ny1 - 2 else 0.0
            th_up = (1.0 + min(z[j - 1], 0.0)) if j > 1 else theta_bc[0]
            # pressurised guess: Reynolds with theta = 1 here
            pz = (a_s * pw + a_n * pe - c6 * (hnf - th_up * hs)) / (a_s + a_n)
            if pz >= 0.0:
                new = pz
            else:
                # cavitated: p = 0, the Couette balance gives theta
                th = (th_up * hs * c6 + a_s * pw + a_n * pe) / (c6 * hnf)
                new = min(th, 1.0) - 1.0
            new = z[j] + omega * (new - z[j])
            d = abs(new - z[j])
            if d > dmax:
                dmax = d
            z[j] = new
            if abs(new) > zmax:
                zmax = abs(new)
        if dmax <= tol * zmax:
            return it
    return -max_iter


def solve_elrod_gs(hy_line, hn_line, dy, eta, u, *, theta_in=1.0, omega=1.0, tol=1e-13, max_iter=2_000_000):
    """Independent 1-D steady reference (``U > 0``): Elrod-Adams by projected Gauss-Seidel.

    Returns ``p`` (Pa), ``theta`` on the line's nodes and the sweeps used.
    """
    hy_line = np.ascontiguousarray(hy_line, dtype=float)
    hn_line = np.ascontiguousarray(hn_line, dtype=float)
    z = np.zeros(hn_line.shape)
    it = _elrod_gs(hy_line, hn_line, float(dy), float(eta), float(u), np.array([float(theta_in)]), z, float(omega),
                   float(tol), int(max_iter))
    p = np.maximum(z, 0.0)
    th = 1.0 + np.minimum(z, 0.0)
    th[0] = theta_in
    p[0] = p[-1] = 0.0
    return p, th, it


def film_oil_volume(theta, hn, dx, dy, sym=False):
    """Oil volume ``int theta h dA`` (m^3) by the nodes' control volumes (edges half, corners quarter)."""
    wx = np.ones(hn.shape[0])
    wx[0] = 0.5
    if not sym:
        wx[-1] = 0.5
    else:
        wx[-1] = 0.5
    wy = np.ones(hn.shape[1])
    wy[0] = wy[-1] = 0.5
    return float((wx[:, None] * wy[None, :] * theta * hn).sum() * dx * dy)
