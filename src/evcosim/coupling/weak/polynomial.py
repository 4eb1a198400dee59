"""Input polynomials: extrapolation and interpolation of exchanged signals.

Between communication points a unit sees each input as a polynomial in the time
since the start of the step, ``u_i(t) = sum_j c_ij (t - T)^j``:

* extrapolation of order k through the source's values at the last k + 1
  communication points T_n, T_n-1, ... (constant, linear, quadratic); the
  polynomial's error over a step of length H is O(H^(k+1)), which sets the global
  order of the non-iterative schemes (Kübler & Schiehlen 2000; Arnold, CISM 507);
* interpolation of order k through k + 1 samples of the source's outputs inside
  the step just computed (Gauss-Seidel, iterated coupling).

Inside a native unit the polynomial is evaluated by a stateless *input source*
subsystem whose compiled outputs read the coefficients from its parameter vector:

    p = [n_u, K, T, c_00 .. c_0(K-1), c_10 .. , c_(n_u-1)(K-1)]      (K = k_max + 1)

so the master changes inputs by writing into the assembled parameter vector, with
no recompilation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...subsystem import Subsystem


@njit(cache=True)
def polynomial_outputs(t, x, u, p, v):
    n = int(p[0])
    K = int(p[1])
    s = t - p[2]
    for i in range(n):
        a = 3 + i * K
        acc = p[a + K - 1]
        for j in range(K - 2, -1, -1):
            acc = acc * s + p[a + j]
        v[i] = acc


@njit(cache=True)
def polynomial_derivatives(t, x, u, p, dx):
    return


def input_source(name: str, names, max_order: int = 2, units=None) -> Subsystem:
    """A stateless subsystem whose outputs ``names`` are polynomials of degree
    <= ``max_order`` in ``t - T`` (coefficients and T in its parameters)."""
    names = tuple(names)
    K = max_order + 1
    p = np.zeros(3 + len(names) * K)
    p[0], p[1] = len(names), K
    return Subsystem(name=name, states=(), inputs=(), outputs=names, units=dict(units or {}),
                     params=p, x0=np.zeros(0), derivatives=polynomial_derivatives,
                     outputs_fn=polynomial_outputs)


@njit(cache=True)
def fit(s, v, m, order, out):
    """Coefficients (ascending powers) into ``out[:k + 1]`` of the polynomial in
    ``s`` through the samples ``v[:m]`` at the increasing abscissae ``s[:m]``, in
    Newton's divided-difference form: through all of them when m = order + 1 or
    fewer (the order is then reduced to k = m - 1: extrapolation through the
    latest points), through order + 1 evenly spread ones when there are more
    (interpolation over a step). ``out`` beyond k is left as it is."""
    k = min(order, m - 1)
    if k == 0:
        out[0] = v[m - 1]
        return
    if m == k + 1:
        i0, i1, i2 = 0, 1, 2
    else:  # evenly spread, rounded half to even
        i0 = 0
        i1 = int(np.rint((m - 1) / k))
        i2 = m - 1
    if k == 1:
        d = (v[i1] - v[i0]) / (s[i1] - s[i0])
        out[0] = v[i1] - d * s[i1]
        out[1] = d
        return
    s0, s1, s2 = s[i0], s[i1], s[i2]
    d01 = (v[i1] - v[i0]) / (s1 - s0)
    d12 = (v[i2] - v[i1]) / (s2 - s1)
    d = (d12 - d01) / (s2 - s0)
    out[0] = v[i2] - d12 * s2 + d * s2 * s1
    out[1] = d12 - d * (s2 + s1)
    out[2] = d


@njit(cache=True)
def value(c, s):
    """The polynomial with coefficients ``c`` (ascending powers) at ``s``."""
    acc = 0.0
    for j in range(c.size - 1, -1, -1):
        acc = acc * s + c[j]
    return acc


@njit(cache=True)
def power_integral(t, y, c, T):
    """Trapezoid integral over the samples of y(t) times the polynomial c(t - T):
    the work of a power bond's effort (or flow) against the other side's input."""
    acc = 0.0
    for j in range(t.size - 1):
        p0 = y[j] * value(c, t[j] - T)
        p1 = y[j + 1] * value(c, t[j + 1] - T)
        acc += 0.5 * (p1 + p0) * (t[j + 1] - t[j])
    return acc
