# Template: one step of TR-BDF2 (trapezoidal stage then BDF2 stage).
# Glued after _kernel_common.py into a generated module (see that file).
FIXED = False
ERR_EXP = 1.0 / 3.0
HYST = 1.2
JAC_EVERY_STEP = False

GAM = 2.0 - np.sqrt(2.0)
D_TR = GAM / 2.0
W_TR = np.sqrt(2.0) / 4.0
# embedded third-order weights (same stages): error = h sum (bh - b) f_i
E0 = (1.0 - W_TR) / 3.0 - W_TR
E1 = (3.0 * W_TR + 1.0) / 3.0 - W_TR
E2 = D_TR / 3.0 - D_TR
NEWTON_MAXIT = 6
KAPPA = 0.05


@njit(cache=True)
def _newton(tz, hd, c, z, p, atol, rtol, M, piv, fz, dz, sc, ist):
    """Simplified Newton for z = c + hd f(tz, z) with the factored W = I - hd J."""
    n = z.size
    for i in range(n):
        sc[i] = atol[i] + rtol * abs(z[i])
    nd_prev = 0.0
    for it in range(NEWTON_MAXIT):
        _rhs(tz, z, p, fz)
        ist[2] += 1
        if not all_finite(fz):
            return NONFINITE
        for i in range(n):
            dz[i] = c[i] + hd * fz[i] - z[i]
        lu_solve(M, piv, dz)
        for i in range(n):
            z[i] += dz[i]
        nd = wrms(dz, sc)
        if not np.isfinite(nd):
            return NONFINITE
        if it == 0:
            if nd <= 1e-3 * KAPPA:
                return 0
        else:
            rate = nd / nd_prev if nd_prev > 0.0 else 0.0
            if rate >= 0.9:
                return NEWTON
            if rate / (1.0 - rate) * nd <= KAPPA or nd <= 1e-3 * KAPPA:
                return 0
        nd_prev = nd
    return NEWTON


@njit(cache=True)
def _attempt(t, h, y, f, p, atol, rtol, J, M, piv, K, fst, ist):
    """Stage 1 (trapezoidal rule over gamma h):  z = y + d h (f_n + f(t + gamma h, z));
    stage 2 (BDF2):  y1 = y + h (w f_n + w f_g + d f(t + h, y1)); both solved by
    simplified Newton with W = I - d h J (one LU serves both).  Error: the
    embedded third-order formula on the same stages, filtered by W^-1."""
    n = y.size
    y1 = K[0]
    f1 = K[1]
    sc = K[3]
    z = K[4]
    fg = K[5]
    c = K[6]
    fz = K[7]
    dz = K[8]
    yt = K[9]
    ft = K[10]
    if ist[7] == 0:
        if not _fd_jac(t, y, f, p, atol, rtol, J, yt, ft, ist):
            return NONFINITE, 0.0
        ist[7] = 1
        fst[3] = -1.0
    hd = D_TR * h
    if fst[3] != h:
        for i in range(n):
            for j in range(n):
                M[i, j] = -hd * J[i, j]
            M[i, i] += 1.0
        ist[4] += 1
        if not lu_factor(M, piv):
            fst[3] = -1.0
            return SINGULAR, 0.0
        fst[3] = h
    for i in range(n):
        c[i] = y[i] + hd * f[i]
        z[i] = y[i] + GAM * h * f[i]
    code = _newton(t + GAM * h, hd, c, z, p, atol, rtol, M, piv, fz, dz, sc, ist)
    if code != 0:
        return code, 0.0
    _rhs(t + GAM * h, z, p, fg)
    ist[2] += 1
    if not all_finite(fg):
        return NONFINITE, 0.0
    for i in range(n):
        c[i] = y[i] + h * W_TR * (f[i] + fg[i])
        y1[i] = z[i] + (1.0 - GAM) * h * fg[i]
    code = _newton(t + h, hd, c, y1, p, atol, rtol, M, piv, fz, dz, sc, ist)
    if code != 0:
        return code, 0.0
    _rhs(t + h, y1, p, f1)
    ist[2] += 1
    if not all_finite(f1):
        return NONFINITE, 0.0
    for i in range(n):
        dz[i] = h * (E0 * f[i] + E1 * fg[i] + E2 * f1[i])
    lu_solve(M, piv, dz)
    for i in range(n):
        sc[i] = atol[i] + rtol * max(abs(y[i]), abs(y1[i]))
    return 0, wrms(dz, sc)
