"""Small dense linear algebra, compiled: an in-place LU with partial pivoting and its solve.

Shared by the models (the compliance matrix's wall problem, :mod:`pistones.models.film.content`) and the
analysis's steppers (:mod:`pistones.analysis.backends.ode.stiff` re-exports them). The pivots may be kept in
an integer or a float array (a work array's slice): they are read through ``int()``.
"""
from __future__ import annotations

import numba

__all__ = ["lu_factor", "lu_solve"]


@numba.njit(cache=True)
def lu_factor(A, n, piv):
    """In-place LU with partial pivoting of ``A[:n, :n]``; returns False if singular."""
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@numba.njit(cache=True)
def lu_solve(LU, n, piv, b):
    """Solve ``LU x = b`` in place on ``b[:n]`` (factors and pivots of :func:`lu_factor`)."""
    for k in range(n):
        p = int(piv[k])
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]
