# Template: the step loop shared by the suite's compiled integrators.
#
# This file is not imported as such: evcosim.solvers._compiled glues it together
# with one method file (_kernel_rk4.py, ...) and a problem's right-hand side and
# event functions into one generated module, so that numba can cache the whole
# loop on disk (a compiled loop receiving the right-hand side as an argument is
# recompiled in every process, because numba keys its cache on the identity of
# the dispatcher type).
#
# Names bound by the generated module: _rhs(t, y, p, dy), _events(t, y, p, g),
# and, from the method file, _attempt(...), FIXED, ERR_EXP, HYST, JAC_EVERY_STEP.
#
# Integer state ist: 0 accepted steps, 1 rejected, 2 rhs evaluations, 3 Jacobians,
#   4 LU factorisations, 5 next output row, 6 event index, 7 Jacobian state
#   (0 none, 1 fresh at the current point, 2 carried over), 8 reason of the last
#   rejection or failure.
# Float state fst: 0 t, 1 next step size, 2 last step size, 3 step size of the
#   current LU factors (-1 none).
# <bindings>
_rhs = None
_events = None
# </bindings>
import numpy as np
from numba import njit

from evcosim.solvers._linalg import all_finite, hermite, lu_factor, lu_solve, wrms

EPS = 2.220446049250313e-16
DONE = 0
CHUNK = 1
EVENT = 2
NONFINITE = -1
TOO_SMALL = -2
MAX_STEPS = -3
NEWTON = -4
SINGULAR = -5


@njit(cache=True)
def _fd_jac(t, y, f0, p, atol, rtol, J, ytmp, ftmp, ist):
    """Forward-difference Jacobian df/dy at (t, y) into J; False if not finite."""
    n = y.size
    sq = np.sqrt(EPS)
    for i in range(n):
        ytmp[i] = y[i]
    ok = True
    for j in range(n):
        d = sq * max(abs(y[j]), atol[j] / rtol)
        if d == 0.0:
            d = sq
        ytmp[j] = y[j] + d
        d = ytmp[j] - y[j]
        _rhs(t, ytmp, p, ftmp)
        for i in range(n):
            J[i, j] = (ftmp[i] - f0[i]) / d
            if not np.isfinite(J[i, j]):
                ok = False
        ytmp[j] = y[j]
    ist[2] += n
    ist[3] += 1
    return ok


@njit(cache=True)
def _locate(t0, h, y0, f0, y1, f1, p, g0, g1, ne, gt, yt):
    """Earliest sign change of g over the step, by bisection on the interpolant.

    Returns (k, te) with k = -1 when no event fired; te is the first time found
    past the crossing (the condition holds there), within ~1e-12 relative."""
    best_k = -1
    best_t = t0 + h
    tol = 1e-12 * max(abs(t0), abs(h)) + 1e-300
    for k in range(ne):
        a = g0[k]
        b = g1[k]
        if not ((a < 0.0 and b >= 0.0) or (a > 0.0 and b <= 0.0)):
            continue
        lo = t0
        hi = t0 + h
        glo = a
        for _ in range(200):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            hermite(t0, h, y0, f0, y1, f1, mid, yt)
            _events(mid, yt, p, gt)
            gm = gt[k]
            if (glo < 0.0 and gm >= 0.0) or (glo > 0.0 and gm <= 0.0):
                hi = mid
            else:
                lo = mid
                glo = gm
        if best_k < 0 or hi < best_t:
            best_k = k
            best_t = hi
    return best_k, best_t


@njit(cache=True)
def run(t_eval, Y, y, f, G, ne, p, atol, rtol, t_end, hmax, max_steps, chunk, restart,
        fst, ist, J, M, piv, K):
    """Integrate from fst[0] to t_end (or ``chunk`` accepted steps); status code."""
    m = t_eval.size
    y1 = K[0]
    f1 = K[1]
    yt = K[2]
    sc = K[3]
    g = G[0]
    gn = G[1]
    gt = G[2]
    if restart:
        t = fst[0]
        _rhs(t, y, p, f)
        ist[2] += 1
        if not all_finite(f):
            ist[8] = NONFINITE
            return NONFINITE
        if ne > 0:
            _events(t, y, p, g)
        if ist[7] == 1:
            ist[7] = 2
        i = ist[5]
        while i < m and t_eval[i] <= t:
            Y[i, :] = y
            i += 1
        ist[5] = i
        if fst[1] <= 0.0:
            for j in range(y.size):
                sc[j] = atol[j] + rtol * abs(y[j])
            d0 = wrms(y, sc)
            d1 = wrms(f, sc)
            if d0 > 1e-5 and d1 > 1e-5:
                h0 = 0.01 * d0 / d1
            else:
                h0 = 1e-6
            h0 = min(h0, hmax, t_end - t)
            fst[1] = max(h0, 1e-10 * (t_end - t))
    steps = 0
    rejected_last = False
    while True:
        t = fst[0]
        span_tol = 1e-13 * max(abs(t), abs(t_end))
        if t >= t_end - span_tol:
            i = ist[5]
            while i < m:
                Y[i, :] = y
                i += 1
            ist[5] = i
            return DONE
        if ist[0] >= max_steps:
            ist[8] = MAX_STEPS
            return MAX_STEPS
        if chunk > 0 and steps >= chunk:
            return CHUNK
        h = min(fst[1], hmax)
        last = False
        if FIXED:
            if t + h >= t_end - span_tol:
                h = t_end - t
                last = True
        elif t + 1.05 * h >= t_end:
            h = t_end - t
            last = True
        hmin = 16.0 * EPS * max(abs(t), abs(t_end))
        code, err = _attempt(t, h, y, f, p, atol, rtol, J, M, piv, K, fst, ist)
        if code == 0 and not (err <= 1e300):
            code = NONFINITE
        if code != 0 or err > 1.0:
            ist[1] += 1
            fst[2] = h
            if FIXED:
                ist[8] = code
                return code
            if code == NONFINITE:
                fac = 0.25
            elif code == NEWTON or code == SINGULAR:
                if ist[7] == 2:
                    ist[7] = 0
                    fac = 1.0
                else:
                    fac = 0.5
            else:
                fac = max(0.2, 0.9 * err ** (-ERR_EXP))
            ist[8] = code if code != 0 else TOO_SMALL
            hn = h * fac
            if hn < hmin:
                return TOO_SMALL
            fst[1] = hn
            rejected_last = True
            continue
        t1 = t_end if last else t + h
        if ne > 0:
            _events(t1, y1, p, gn)
            k, te = _locate(t, h, y, f, y1, f1, p, g, gn, ne, gt, yt)
            if k >= 0:
                i = ist[5]
                while i < m and t_eval[i] < te:
                    hermite(t, h, y, f, y1, f1, t_eval[i], Y[i])
                    i += 1
                ist[5] = i
                if te >= t1:
                    y[:] = y1
                else:
                    hermite(t, h, y, f, y1, f1, te, yt)
                    y[:] = yt
                fst[0] = te
                fst[2] = h
                ist[0] += 1
                ist[6] = k
                return EVENT
            g[:] = gn
        i = ist[5]
        while i < m and t_eval[i] <= t1:
            if t_eval[i] >= t1:
                Y[i, :] = y1
            else:
                hermite(t, h, y, f, y1, f1, t_eval[i], Y[i])
            i += 1
        ist[5] = i
        y[:] = y1
        f[:] = f1
        fst[0] = t1
        fst[2] = h
        ist[0] += 1
        steps += 1
        if JAC_EVERY_STEP:
            ist[7] = 0
        elif ist[7] == 1:
            ist[7] = 2
        if not FIXED and not last:
            if err > 0.0:
                fac = 0.9 * err ** (-ERR_EXP)
            else:
                fac = 5.0
            fac = min(5.0, max(0.2, fac))
            if rejected_last:
                fac = min(fac, 1.0)
            if 1.0 <= fac <= HYST:
                fac = 1.0
            fst[1] = h * fac
        rejected_last = False
