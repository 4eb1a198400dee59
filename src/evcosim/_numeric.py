"""Small compiled numeric helpers for the hot path."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def interp1(x, xp, fp):
    """Linear interpolation of (xp, fp) at the scalar x, held at the ends.

    Same values as ``np.interp`` for increasing ``xp``; numba's ``np.interp`` wraps a
    scalar argument in an array on every call, which made it ~25x slower here
    (220 ns against 9 ns for a 7-point table, measured in a compiled loop).
    """
    n = xp.size
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    i = np.searchsorted(xp, x) - 1
    return fp[i] + (fp[i + 1] - fp[i]) * (x - xp[i]) / (xp[i + 1] - xp[i])


@njit(cache=True, inline="always")
def bracket(x, xp):
    """(i, s): x between xp[i] and xp[i + 1] at the fraction s in [0, 1], held at the
    ends (``xp`` increasing, at least two points): the index and weight of a linear
    or, per axis, a bilinear interpolation."""
    k = xp.size
    if x <= xp[0]:
        return 0, 0.0
    if x >= xp[k - 1]:
        return k - 2, 1.0
    i = np.searchsorted(xp, x) - 1
    return i, (x - xp[i]) / (xp[i + 1] - xp[i])
