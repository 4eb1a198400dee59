# Template: one step of the classical fourth-order Runge-Kutta method.
# Glued after _kernel_common.py into a generated module (see that file).
FIXED = True
ERR_EXP = 0.25
HYST = 1.0
JAC_EVERY_STEP = False


@njit(cache=True)
def _attempt(t, h, y, f, p, atol, rtol, J, M, piv, K, fst, ist):
    """k1 = f (carried over), three more stages, and f at the new point (FSAL,
    used for the Hermite dense output and as the next k1)."""
    n = y.size
    y1 = K[0]
    f1 = K[1]
    k2 = K[4]
    k3 = K[5]
    k4 = K[6]
    yt = K[7]
    hh = 0.5 * h
    for i in range(n):
        yt[i] = y[i] + hh * f[i]
    _rhs(t + hh, yt, p, k2)
    for i in range(n):
        yt[i] = y[i] + hh * k2[i]
    _rhs(t + hh, yt, p, k3)
    for i in range(n):
        yt[i] = y[i] + h * k3[i]
    _rhs(t + h, yt, p, k4)
    h6 = h / 6.0
    for i in range(n):
        y1[i] = y[i] + h6 * (f[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    _rhs(t + h, y1, p, f1)
    ist[2] += 4
    if not (all_finite(y1) and all_finite(f1)):
        return NONFINITE, 0.0
    return 0, 0.0
