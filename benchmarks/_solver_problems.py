"""Stiff test problems of the solver benchmark (module-level compiled functions)."""

import numpy as np
from numba import njit


@njit(cache=True)
def robertson(t, y, p, dy):
    """Robertson's chemical kinetics (3 states, stiff; Hairer & Wanner II, sec. IV.1)."""
    k1, k2, k3 = p[0], p[1], p[2]
    dy[0] = -k1 * y[0] + k3 * y[1] * y[2]
    dy[1] = k1 * y[0] - k3 * y[1] * y[2] - k2 * y[1] * y[1]
    dy[2] = k2 * y[1] * y[1]


@njit(cache=True)
def heat_chain(t, y, p, dy):
    """Diffusion with cubic loss on n nodes, driven at the left end (stiff for large D).

    p = [D, drive amplitude, drive frequency]; eigenvalues down to about -4 D (n + 1)^2."""
    n = y.size
    D, a, w = p[0], p[1], p[2]
    left = a * np.sin(w * t)
    for i in range(n):
        yl = y[i - 1] if i > 0 else left
        yr = y[i + 1] if i < n - 1 else 0.0
        dy[i] = D * (n + 1) ** 2 * (yl - 2.0 * y[i] + yr) - y[i] ** 3
