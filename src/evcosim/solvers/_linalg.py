"""Small compiled helpers shared by the suite's own integrators.

Dense LU with partial pivoting (the systems are small: tens of states), the
weighted root-mean-square norm, and the cubic Hermite interpolant used for dense
output and event location. None of them calls a right-hand side, so they are
ordinary cached numba functions.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def lu_factor(A, piv):
    """In-place LU factorisation of ``A`` with row pivoting; False if singular."""
    n = A.shape[0]
    for k in range(n):
        p = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if amax == 0.0 or not np.isfinite(amax):
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            lik = A[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= lik * A[k, j]
    return True


@njit(cache=True)
def lu_solve(LU, piv, b):
    """Solve ``A x = b`` in place in ``b`` from :func:`lu_factor`'s output."""
    n = LU.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * b[j]
        b[i] = s / LU[i, i]


@njit(cache=True)
def wrms(v, sc):
    """sqrt(mean((v / sc)^2))."""
    n = v.size
    s = 0.0
    for i in range(n):
        r = v[i] / sc[i]
        s += r * r
    return np.sqrt(s / max(n, 1))


@njit(cache=True)
def all_finite(v):
    for i in range(v.size):
        if not np.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def hermite(t0, h, y0, f0, y1, f1, t, out):
    """Cubic Hermite interpolant on [t0, t0 + h] at ``t``, written into ``out``."""
    s = (t - t0) / h
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + s
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = s3 - s2
    for i in range(y0.size):
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]


@njit(cache=True)
def no_events(t, y, p, g):
    """Stand-in event function of problems without events (never called)."""
    return
