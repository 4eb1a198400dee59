# Template: one step of Shampine's modified Rosenbrock 2(3) (MATLAB's ode23s).
# Glued after _kernel_common.py into a generated module (see that file).
FIXED = False
ERR_EXP = 1.0 / 3.0
HYST = 1.0
JAC_EVERY_STEP = True

D_ROS = 1.0 / (2.0 + np.sqrt(2.0))
E32 = 6.0 + np.sqrt(2.0)


@njit(cache=True)
def _attempt(t, h, y, f, p, atol, rtol, J, M, piv, K, fst, ist):
    """W = I - h d J;  k1 = W^-1 (F0 + h d T);  F1 = f(t + h/2, y + h/2 k1);
    k2 = W^-1 (F1 - k1) + k1;  y1 = y + h k2;  F2 = f(t + h, y1);
    k3 = W^-1 (F2 - e32 (k2 - F1) - 2 (k1 - F0) + h d T);
    error estimate h/6 (k1 - 2 k2 + k3).  J = df/dy and T = df/dt by forward
    differences, once per step (kept through rejections at the same point)."""
    n = y.size
    y1 = K[0]
    f1 = K[1]
    sc = K[3]
    k1 = K[4]
    k2 = K[5]
    k3 = K[6]
    F1 = K[7]
    yt = K[8]
    ft = K[9]
    T = K[10]
    if ist[7] == 0:
        ok = _fd_jac(t, y, f, p, atol, rtol, J, yt, ft, ist)
        dt = np.sqrt(EPS) * max(abs(t), abs(h))
        _rhs(t + dt, y, p, ft)
        ist[2] += 1
        for i in range(n):
            T[i] = (ft[i] - f[i]) / dt
        if not (ok and all_finite(T)):
            return NONFINITE, 0.0
        ist[7] = 1
    hd = h * D_ROS
    for i in range(n):
        for j in range(n):
            M[i, j] = -hd * J[i, j]
        M[i, i] += 1.0
    ist[4] += 1
    if not lu_factor(M, piv):
        return SINGULAR, 0.0
    for i in range(n):
        k1[i] = f[i] + hd * T[i]
    lu_solve(M, piv, k1)
    for i in range(n):
        yt[i] = y[i] + 0.5 * h * k1[i]
    _rhs(t + 0.5 * h, yt, p, F1)
    ist[2] += 1
    if not all_finite(F1):
        return NONFINITE, 0.0
    for i in range(n):
        k2[i] = F1[i] - k1[i]
    lu_solve(M, piv, k2)
    for i in range(n):
        k2[i] += k1[i]
        y1[i] = y[i] + h * k2[i]
    _rhs(t + h, y1, p, f1)
    ist[2] += 1
    if not (all_finite(f1) and all_finite(y1)):
        return NONFINITE, 0.0
    for i in range(n):
        k3[i] = f1[i] - E32 * (k2[i] - F1[i]) - 2.0 * (k1[i] - f[i]) + hd * T[i]
    lu_solve(M, piv, k3)
    for i in range(n):
        k3[i] = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])
        sc[i] = atol[i] + rtol * max(abs(y[i]), abs(y1[i]))
    return 0, wrms(k3, sc)
