"""A linearly-implicit stiff stepper: the Rosenbrock-W pair ROS34PW2 (order 3, embedded 2), compiled.

Rang, J. & Angermann, L. (2005), "New Rosenbrock W-methods of order 3 for partial
differential algebraic equations of index 1", BIT 45, 761-787 (method ROS34PW2: four stages,
stiffly accurate, L-stable). A *W*-method: its order 3 holds with any matrix ``J`` in
``W = I - h gamma J`` (only stability and efficiency want the true Jacobian). That is what
lets the wet skirt model use a Jacobian with the squeeze-film damping exact and the
displacement columns by finite differences, leave out ``df/dt``, and treat quadrature
states (work integrals) with ``J = 0`` in their rows (an explicit rule of the same order
for them, on the same stages). No Newton iteration: one LU of a small dense matrix per step.

Stages (Hairer & Wanner, Solving ODEs II, IV.7 (7.4), with ``T ~ df/dt``)::

    (I - h gamma J) k_i = h f(t + alpha_i h, y + sum_j<i a_ij k_j) + h J sum_j<i g_ij k_j + gamma_i h^2 T
    y1 = y + sum_i b_i k_i,          err = sum_i (b_i - bhat_i) k_i

The stepper is split into helpers that do not call the right-hand side
(:func:`stage_state`, :func:`stage_solve`, :func:`finish`): a caller evaluates its own
compiled model between them (so the model stays cacheable), and :func:`solve_fixed`
drives any Python or compiled ``fun`` for order studies. Deterministic: no threads, a
fixed operation order.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from pistones.models.linalg import lu_factor, lu_solve  # noqa: F401  (re-exported: the steppers' LU)

#: ROS34PW2 (Rang & Angermann 2005, Table 4.2 of the paper)
GAMMA = 0.43586652150845900
N_STAGES = 4
A = np.array([[0.0, 0.0, 0.0, 0.0],
              [0.87173304301691801, 0.0, 0.0, 0.0],
              [0.84457060015369423, -0.11299064236484185, 0.0, 0.0],
              [0.0, 0.0, 1.0, 0.0]])
G = np.array([[0.0, 0.0, 0.0, 0.0],
              [-0.87173304301691801, 0.0, 0.0, 0.0],
              [-0.90338057013044082, 0.054180672388095326, 0.0, 0.0],
              [0.24212380706095346, -1.2232505839045147, 0.54526025533510214, 0.0]])
B = np.array([0.24212380706095346, -1.2232505839045147, 1.54526025533510214, 0.43586652150845900])
BHAT = np.array([0.37810903145819369, -0.096042292212423178, 0.5, 0.21793326075422950])
ALPHA = A.sum(axis=1)
GAMMA_I = G.sum(axis=1) + GAMMA
#: order of the propagated solution (the error estimate is of order 2, i.e. O(h^3))
ORDER = 3
EST_ORDER = 2


@numba.njit(cache=True)
def factor_w(J, h, n_impl, W, piv):
    """``W = I - h gamma J`` on the first ``n_impl`` components, LU-factored in place; False if singular."""
    return factor_w_m(J, h, GAMMA, n_impl, W, piv)


@numba.njit(cache=True)
def stage_state(i, t, y, h, K, ytmp):
    """Stage ``i``'s argument ``y + sum_j<i a_ij k_j`` into ``ytmp``; returns its time."""
    return stage_state_m(A, ALPHA, i, t, y, h, K, ytmp)


@numba.njit(cache=True)
def stage_solve(i, fi, h, J, T, n_impl, W, piv, K, tmp):
    """Stage ``i``'s increment ``k_i`` into ``K[i]`` from ``fi = f(stage state)`` (``W`` from :func:`factor_w`)."""
    stage_solve_m(G, GAMMA_I, i, fi, h, J, T, n_impl, W, piv, K, tmp)


@numba.njit(cache=True)
def finish(y, K, y_new, err):
    """The step's end ``y + sum b_i k_i`` and error estimate ``sum (b_i - bhat_i) k_i``."""
    finish_m(B, BHAT, N_STAGES, y, K, y_new, err)


@numba.njit(cache=True)
def hermite(y0, f0, y1, f1, h, s, n, out):
    """Cubic Hermite interpolant at fraction ``s`` of a step from the ends' values and slopes."""
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s)
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0)
    for i in range(n):
        out[i] = h00 * y0[i] + h * h10 * f0[i] + h01 * y1[i] + h * h11 * f1[i]


@numba.njit(cache=True)
def error_sum(err, y, y_new, i0, i1, rtol, atol):
    """Sum of ``(err / (atol + rtol max(|y|, |y_new|)))^2`` over the components ``i0..i1-1``: the terms of
    :func:`error_norm` (also read per group of states by the content film's stepper, which states bound a step)."""
    acc = 0.0
    for i in range(i0, i1):
        sc = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
        acc += (err[i] / sc) ** 2
    return acc


@numba.njit(cache=True)
def error_norm(err, y, y_new, n, rtol, atol):
    """RMS of ``err / (atol + rtol max(|y|, |y_new|))`` over the first ``n`` components."""
    return math.sqrt(error_sum(err, y, y_new, 0, n, rtol, atol) / n)


#: step-size controller: safety factor and bounds of the ratio h_new / h (a PI controller
#: took 12 % more film solves on the wet model: fewer rejections, more steps)
SAFETY = 0.8
GROW_MAX = 5.0
SHRINK_MIN = 0.2


@numba.njit(cache=True)
def step_factor(err_norm):
    """Ratio ``h_new / h`` for an error norm (``err^(-1/3)``: the estimate is O(h^3))."""
    if err_norm == 0.0:
        return GROW_MAX
    return min(GROW_MAX, max(SHRINK_MIN, SAFETY * err_norm ** (-1.0 / (EST_ORDER + 1))))



# ---- a method as a table: ROS34PW2 and the order-4 Rosenbrock pair RODASP (issue 26 item 4) ----------

class RosMethod(NamedTuple):
    """A linearly implicit pair in the form of the module docstring (numba-compatible).

    ``a`` / ``g`` the stage coefficients ``a_ij`` / ``g_ij`` (``g_ij = beta_ij - a_ij`` of Hairer &
    Wanner's ``beta``), ``gamma`` the diagonal, ``b`` / ``bhat`` the propagated and embedded
    weights, ``alpha`` / ``gamma_i`` the row sums (``gamma_i`` including ``gamma``), ``order`` /
    ``est_order`` the orders of the solution and of the embedded one (the estimate is
    ``O(h^(est_order + 1))``), ``w_method`` whether the order holds with any ``J`` and ``T = 0``.
    """

    name: str
    gamma: float
    a: np.ndarray
    g: np.ndarray
    b: np.ndarray
    bhat: np.ndarray
    alpha: np.ndarray
    gamma_i: np.ndarray
    n_stages: int
    order: int
    est_order: int
    w_method: bool


def _method(name, gamma, a, g, b, bhat, order, est_order, w_method):
    a = np.ascontiguousarray(a, dtype=float)
    g = np.ascontiguousarray(g, dtype=float)
    return RosMethod(name, float(gamma), a, g, np.asarray(b, dtype=float), np.asarray(bhat, dtype=float),
                     a.sum(axis=1), g.sum(axis=1) + gamma, a.shape[0], order, est_order, w_method)


#: ROS34PW2 as a table (the same numbers as the module's globals, which the default wet path uses)
ROS34PW2 = _method("ROS34PW2", GAMMA, A, G, B, BHAT, ORDER, EST_ORDER, True)

# RODASP: Steinebach, G. (1995), "Order-reduction of ROW-methods for DAEs and method of lines
# applications", Preprint 1741, TH Darmstadt; the coefficients as tabulated in Hairer & Wanner's
# beta form (beta_ij = a_ij + g_ij) in the RODAS family: six stages, order 4 (also for linear
# parabolic problems, no order reduction on Prothero-Robinson), embedded order 3, stiffly
# accurate (b_i = beta_6i, the embedded solution is stage 6's argument, bhat_i = beta_5i) and
# L-stable. Not a W-method: the order needs the exact Jacobian and df/dt. The order conditions
# up to 4 are checked numerically in tests/analysis/backends/test_stiff_methods.py.
_RP_GAMMA = 0.25
_RP_A = np.zeros((6, 6))
_RP_A[1, 0] = 0.75
_RP_A[2, :2] = (8.6120400814152190e-2, 0.1238795991858478)
_RP_A[3, :3] = (0.7749345355073236, 0.1492651549508680, -0.2941996904581916)
_RP_A[4, :4] = (5.308746682646142, 1.330892140037269, -5.374137811655562, -0.2655010110278497)
_RP_A[5, :5] = (-1.764437648774483, -0.4747565572063027, 2.369691846915802, 0.6195023590649829, 0.25)
_RP_BETA = np.zeros((6, 6))
_RP_BETA[2, :2] = (-0.049392, -0.014112)
_RP_BETA[3, :3] = (-0.4820494693877561, -0.1008795555555556, 0.9267290249433117)
_RP_BETA[4, :4] = (-1.764437648774483, -0.4747565572063027, 2.369691846915802, 0.6195023590649829)
_RP_BETA[5, :5] = (-8.0368370789113464e-2, -5.6490613592447572e-2, 0.4882856300427991, 0.5057162114816189,
                   -0.1071428571428569)
RODASP = _method("RODASP", _RP_GAMMA, _RP_A, _RP_BETA - _RP_A,
                 np.append(_RP_BETA[5, :5], _RP_GAMMA), np.append(np.append(_RP_BETA[4, :4], _RP_GAMMA), 0.0),
                 4, 3, False)

#: the methods by name (``method`` of :func:`solve_fixed`, the wet integrator's ``method`` code is the index)
METHODS = {"ROS34PW2": ROS34PW2, "RODASP": RODASP}
METHOD_CODES = tuple(METHODS)
#: most stages of a method in :data:`METHODS` (the stage array's rows)
MAX_STAGES = max(m.n_stages for m in METHODS.values())


@numba.njit(cache=True)
def factor_w_m(J, h, gamma, n_impl, W, piv):
    """:func:`factor_w` with the method's ``gamma``."""
    hg = h * gamma
    for i in range(n_impl):
        for j in range(n_impl):
            W[i, j] = -hg * J[i, j]
        W[i, i] += 1.0
    return lu_factor(W, n_impl, piv)


@numba.njit(cache=True)
def stage_state_m(a, alpha, i, t, y, h, K, ytmp):
    """:func:`stage_state` of a tabled method (``a``, ``alpha`` of a :class:`RosMethod`)."""
    n = y.shape[0]
    for c in range(n):
        acc = y[c]
        for j in range(i):
            acc += a[i, j] * K[j, c]
        ytmp[c] = acc
    return t + alpha[i] * h


@numba.njit(cache=True)
def stage_solve_m(g, gamma_i, i, fi, h, J, T, n_impl, W, piv, K, tmp):
    """:func:`stage_solve` of a tabled method (``g``, ``gamma_i`` of a :class:`RosMethod`)."""
    n = fi.shape[0]
    for c in range(n_impl):
        acc = 0.0
        for j in range(i):
            acc += g[i, j] * K[j, c]
        tmp[c] = acc
    for c in range(n):
        K[i, c] = h * fi[c] + gamma_i[i] * h * h * T[c]
    for r in range(n_impl):
        acc = 0.0
        for c in range(n_impl):
            acc += J[r, c] * tmp[c]
        K[i, r] += h * acc
    lu_solve(W, n_impl, piv, K[i])


@numba.njit(cache=True)
def finish_m(b, bhat, n_stages, y, K, y_new, err):
    """:func:`finish` of a tabled method."""
    n = y.shape[0]
    for c in range(n):
        acc = y[c]
        e = 0.0
        for j in range(n_stages):
            acc += b[j] * K[j, c]
            e += (b[j] - bhat[j]) * K[j, c]
        y_new[c] = acc
        err[c] = e


@numba.njit(cache=True)
def step_factor_m(err_norm, est_order):
    """:func:`step_factor` for an estimate of order ``est_order`` (``err^(-1/(est_order + 1))``)."""
    if err_norm == 0.0:
        return GROW_MAX
    return min(GROW_MAX, max(SHRINK_MIN, SAFETY * err_norm ** (-1.0 / (est_order + 1))))


def solve_fixed(fun, jac, t0, y0, t1, n_steps, n_impl=None, with_t=True, method="ROS34PW2"):
    """Integrate with ``n_steps`` equal steps (order studies); returns ``(y(t1), error estimates)``.

    ``fun(t, y) -> dy``; ``jac(t, y) -> (J, T)`` with ``J`` of the first ``n_impl``
    components (any approximation: a W-method keeps its order); ``with_t=False`` drops ``T``.
    ``method``: a :class:`RosMethod` or its name in :data:`METHODS` (default the module's
    ROS34PW2, whose table holds the globals the compiled wet path uses).
    """
    m = METHODS[method] if isinstance(method, str) else method
    y = np.array(y0, dtype=float)
    n = y.size
    n_impl = n if n_impl is None else n_impl
    h = (t1 - t0) / n_steps
    K = np.zeros((m.n_stages, n))
    ytmp, tmp, y_new, err = (np.zeros(n) for _ in range(4))
    W = np.zeros((n_impl, n_impl))
    piv = np.zeros(n_impl, dtype=np.int64)
    t = t0
    errs = []
    for _ in range(n_steps):
        J, T = jac(t, y)
        J = np.ascontiguousarray(J, dtype=float)
        T = np.asarray(T, dtype=float) if with_t else np.zeros(n)
        if not factor_w_m(J, h, m.gamma, n_impl, W, piv):
            raise FloatingPointError("singular iteration matrix")
        for i in range(m.n_stages):
            ti = stage_state_m(m.a, m.alpha, i, t, y, h, K, ytmp)
            stage_solve_m(m.g, m.gamma_i, i, np.asarray(fun(ti, ytmp.copy()), dtype=float), h, J, T, n_impl, W,
                          piv, K, tmp)
        finish_m(m.b, m.bhat, m.n_stages, y, K, y_new, err)
        errs.append(np.abs(err).max())
        y = y_new.copy()
        t += h
    return y, np.array(errs)
