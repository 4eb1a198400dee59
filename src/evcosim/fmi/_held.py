"""A stateless source whose outputs are polynomials in ``t - T`` (held inputs).

Packed parameters: ``p = [T, n_c, c_00, c_01, c_02, c_03, c_10, ...]``: for each
output ``i`` four coefficients (constant, linear, quadratic, cubic), so
``v_i(t) = c_i0 + c_i1 (t - T) + c_i2 (t - T)^2 + c_i3 (t - T)^3``. The layout
is fixed (four slots whatever the order used), so changing the order or the
values never changes the generated assembly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..subsystem import Subsystem

SLOTS = 4          # coefficients per output: orders 0..3
MAX_ORDER = SLOTS - 1


@njit(cache=True, inline="always")
def held_outputs(t, x, u, p, v):
    dt = t - p[0]
    nc = int(p[1])
    for i in range(nc):
        a = 2 + 4 * i
        v[i] = p[a] + dt * (p[a + 1] + dt * (p[a + 2] + dt * p[a + 3]))


@njit(cache=True, inline="always")
def held_derivatives(t, x, u, p, dx):
    return


def held_source(name: str, names, units=None) -> Subsystem:
    """A source driving ``names`` with polynomial pieces (all zero at first)."""
    names = tuple(names)
    p = np.zeros(2 + SLOTS * max(len(names), 1))
    p[1] = len(names)
    return Subsystem(name=name, states=(), inputs=(), outputs=names, units=dict(units or {}),
                     params=p, x0=np.zeros(0), derivatives=held_derivatives,
                     outputs_fn=held_outputs)


def pack_coeffs(p: np.ndarray, T: float, coeffs: np.ndarray) -> None:
    """Write the pieces ``coeffs`` (n_c, k + 1), k <= 3, starting at ``T`` into ``p``."""
    coeffs = np.asarray(coeffs, dtype=float)
    n = coeffs.shape[0]
    p[0] = T
    block = p[2:2 + SLOTS * n].reshape(n, SLOTS)
    block[:] = 0.0
    block[:, :coeffs.shape[1]] = coeffs
