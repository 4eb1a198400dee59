"""The master loop compiled: native CVODE units with no Python per step.

:class:`.master.Master` runs its macro steps in Python: per unit and step a few
library calls through ctypes, the polynomial fits and the bookkeeping, some
100 us per macro step, which is more than the integration of a small unit over
the step. When every unit is a :class:`.native.NativeUnit` carried on by CVODE,
the whole run after the set-up is instead one compiled function
(:func:`run_kernel`) doing exactly what the Python master does, in the same
order and the same arithmetic:

* Jacobi, Gauss-Seidel and iterated macro steps (Jacobi or Gauss-Seidel inner
  sweep, save / restore of the units, the weighted change test), the iterated
  start-up after t0 and after each breakpoint, multirate samples;
* the fixed step and both adaptive step controls (Richardson, extrapolation
  defect) with their checkpoint, rollback and step-size rule;
* per unit: the jump test and ``CVodeReInit`` of :meth:`.NativeUnit.set_inputs`,
  the input polynomials written into the unit's parameters, ``CVode`` to each
  output time inside the step (states recorded) and to the step's end under a
  stop time, the outputs through the unit's compiled output function;
* extrapolation / interpolation fits of :func:`.polynomial.fit_scalar`, the
  re-read of outputs with feedthrough, the power-bond energy booking and the
  NEPCE correction.

The library functions are called through their addresses and each unit's
output function through a numba ``cfunc`` generated per output function (as the
CVODE callbacks of :mod:`evcosim.solvers.cvode_native`), so the kernel holds
nothing specific to a process or a model and is compiled once and cached on
disk. Its arrays travel in one ``StructRef`` (:class:`Work`): a tuple of some
forty arrays would be unpacked and reference-counted (atomic operations) at
every call of a helper, which measured a third of the loop's time. The tests
hold both loops to bit-equal trajectories, statistics, energies and warnings.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from numba import carray, njit, types
from numba.experimental import structref

from ...solvers.cvode_native import ccall_i32, f64_ptr

# columns of the per-unit integer table Work.ui
MEM, YV, YDATA, UD, NX, NP, OUTF, NV, VSKIP, NO, TAT, C0, K, NU, NSUB, NSUBIT, RESTART, RECOFF = range(18)
# columns of Work.fl (mutable per-unit integers) and Work.ff (floats)
STARTED, PENDING, RI, NREINIT, STOP = range(5)
JUMPTOL, TSTEP, TRET = range(3)
# save slots of Work.ysave/cursave/tsave: the iterated step's, the adaptive step's checkpoint
ITERATE_SLOT, CHECKPOINT_SLOT = 0, 1
# Work.fa: library function addresses
F_CVODE, F_SETSTOP, F_REINIT, F_COUNTS = 0, 1, 2, 3      # F_COUNTS .. F_COUNTS + 6: the getters
COUNTERS = ("CVodeGetNumSteps", "CVodeGetNumErrTestFails", "CVodeGetNumNonlinSolvConvFails",
            "CVodeGetNumRhsEvals", "CVodeGetNumLinRhsEvals", "CVodeGetNumJacEvals",
            "CVodeGetNumLinSolvSetups")
# Work.iv: run-wide integers
NH, H0, STOP_UNIT, N_MACRO, N_ITER, MAX_IT, N_NONCONV, N_ENERGY, STATUS, N_COMM, N_REJ, IB = range(12)
# Work.fv: where the loop is (it returns FULL when the history tables need more rows)
T_AT, H_AT, H_WANT = range(3)
# Work.opt: run-wide settings (floats)
(O_SCHEME, O_INNER, O_KMAX, O_STARTUP, O_MAXIT, O_ITTOL, O_NEPCE, O_MINFLOW, O_ONERROR, O_ADAPT, O_RTOL,
 O_HMIN, O_HMAX, O_FACMIN, O_FACMAX, O_SAFETY) = range(16)
# step control
OFF, RICHARDSON, DEFECT = 0, 1, 2
# schemes / sweep modes
JACOBI, GAUSS_SEIDEL, ITERATED = 0, 1, 2
# kernel status
DONE, STOPPED, NONCONVERGED, REINIT_FAILED, FULL, PAUSED = 0, 1, 2, 3, 4, 5

_WORK_FIELDS = [
    "ui", "fl", "ff", "fa", "vbuf", "lbuf", "tbuf",
    "stepped", "cur", "cursave", "ysave", "tsave", "coef", "acc",
    "links", "order", "refresh", "bonds", "atol", "coupled", "scale",
    "rt", "rec",
    "ht", "hv", "st_t", "st_v", "ns", "pv_t", "pv_v", "pns", "fresh", "C",
    "energy", "pending", "nonconv", "opt", "iv", "hused",
    "cp_scale", "cp_pending", "big", "atmin", "fv",
]


@structref.register
class WorkType(types.StructRef):
    """The kernel's workspace: one reference passed to every compiled helper (a
    tuple of its arrays would be unpacked and reference-counted at each call)."""

    def preprocess_fields(self, fields):
        return tuple((n, types.unliteral(t)) for n, t in fields)


class Work(structref.StructRefProxy):
    """Arrays of the compiled loop, by name (see the column constants above)."""


structref.define_proxy(Work, WorkType, _WORK_FIELDS)


@njit(cache=True, inline="always")
def _y(W, u):
    return carray(f64_ptr(W.ui[u, YDATA], 0), W.ui[u, NX])


@njit(cache=True, inline="always")
def _p(W, u):
    return carray(f64_ptr(W.ui[u, UD], 3), W.ui[u, NP])


@njit(cache=True)
def _reinit(W, u, t):
    """CVodeReInit at (t, current y), the counters booked first (ReInit zeroes them)."""
    mem = W.ui[u, MEM]
    vals = np.zeros(7, np.int64)
    for k in range(7):
        W.lbuf[0] = 0
        if ccall_i32(W.fa[F_COUNTS + k], (mem, W.lbuf.ctypes.data)) == 0:
            vals[k] = W.lbuf[0]
    W.acc[u, 0] += vals[0]
    W.acc[u, 1] += vals[1] + vals[2]
    W.acc[u, 2] += vals[3] + vals[4]
    W.acc[u, 3] += vals[5]
    W.acc[u, 4] += vals[6]
    flag = ccall_i32(W.fa[F_REINIT], (mem, t, W.ui[u, YV]))
    W.ff[u, TRET] = t
    W.fl[u, NREINIT] += 1
    return flag


@njit(cache=True, inline="always")
def _set_inputs(W, u, T, C, kc):
    """NativeUnit.set_inputs: C[:n_u, :kc] (zero-padded to the unit's K)."""
    Ku, nu = W.ui[u, K], W.ui[u, NU]
    if W.fl[u, STARTED] and W.ui[u, RESTART] != 2 and not W.fl[u, PENDING]:
        if W.ui[u, RESTART] == 1:
            W.fl[u, PENDING] = 1
        else:  # does the new polynomial join the one last integrated at T?
            s = T - W.ff[u, TSTEP]
            tol = W.ff[u, JUMPTOL]
            for i in range(nu):
                uo = W.stepped[u, i, Ku - 1]
                for j in range(Ku - 2, -1, -1):
                    uo = uo * s + W.stepped[u, i, j]
                if abs(C[i, 0] - uo) > tol * (1.0 + abs(uo)):
                    W.fl[u, PENDING] = 1
    p = _p(W, u)
    c0 = W.ui[u, C0]
    for i in range(nu):
        for j in range(Ku):
            c = C[i, j] if j < kc else 0.0
            W.cur[u, i, j] = c
            p[c0 + i * Ku + j] = c
    p[W.ui[u, TAT]] = T


@njit(cache=True, inline="always")
def _record(W, u, i):
    y = _y(W, u)
    a = W.ui[u, RECOFF] + i * W.ui[u, NX]
    for j in range(W.ui[u, NX]):
        W.rec[a + j] = y[j]


@njit(cache=True, inline="always")
def _cvode(W, u, t_out):
    flag = ccall_i32(W.fa[F_CVODE], (W.ui[u, MEM], t_out, W.ui[u, YV], W.tbuf.ctypes.data, np.int32(1)))
    W.ff[u, TRET] = W.tbuf[0]
    return flag


@njit(cache=True, inline="always")
def _begin(W, u, T):
    """NativeUnit._begin: the pending restart, the polynomials being integrated."""
    if W.fl[u, PENDING]:
        if _reinit(W, u, T) != 0:
            W.iv[STATUS] = REINIT_FAILED
            return
        W.fl[u, PENDING] = 0
    W.fl[u, STARTED] = 1
    Ku, nu = W.ui[u, K], W.ui[u, NU]
    for i in range(nu):
        for j in range(Ku):
            W.stepped[u, i, j] = W.cur[u, i, j]
    W.ff[u, TSTEP] = _p(W, u)[W.ui[u, TAT]]


@njit(cache=True, inline="always")
def _run_to(W, u, t_out, t_stop):
    """NativeUnit._run_to; returns 0 or the CVODE flag that stopped it (root 2, < 0)."""
    rt = W.rt
    i = W.fl[u, RI]
    tol = 1e-12 * max(1.0, abs(t_out))
    while i < rt.size and rt[i] <= W.ff[u, TRET] + tol:
        i += 1
    i1 = i
    while i1 < rt.size and rt[i1] < t_out - tol:
        i1 += 1
    mem = W.ui[u, MEM]
    if i1 > i:
        ccall_i32(W.fa[F_SETSTOP], (mem, t_stop))
        while i < i1:
            flag = _cvode(W, u, rt[i])
            if flag < 0 or flag == 2:
                W.fl[u, RI] = i
                return flag
            _record(W, u, i)
            i += 1
    W.fl[u, RI] = i
    ccall_i32(W.fa[F_SETSTOP], (mem, t_stop))
    flag = _cvode(W, u, t_out)
    if flag < 0 or flag == 2:
        return flag
    if i < rt.size and abs(rt[i] - t_out) <= 1e3 * tol:
        _record(W, u, i)
        W.fl[u, RI] = i + 1
    return 0


@njit(cache=True, inline="always")
def _outputs(W, u, dst):
    v = W.vbuf[u]
    ccall_i32(W.ui[u, OUTF], (W.ff[u, TRET], W.ui[u, YDATA], W.ui[u, UD] + 24, v.ctypes.data,
                              W.ui[u, NX], W.ui[u, NP], W.ui[u, NV]))
    a = W.ui[u, VSKIP]
    for j in range(W.ui[u, NO]):
        dst[j] = v[a + j]


@njit(cache=True)
def _save(W, u, slot):
    """NativeUnit.get_state into a save slot."""
    y = _y(W, u)
    for j in range(y.size):
        W.ysave[slot, u, j] = y[j]
    W.tsave[slot, u, 0] = W.ff[u, TRET]
    W.tsave[slot, u, 1] = _p(W, u)[W.ui[u, TAT]]
    W.cursave[slot, u, :, :] = W.cur[u, :, :]


@njit(cache=True)
def _restore(W, u, slot):
    """NativeUnit.set_state from a save slot."""
    y = _y(W, u)
    for j in range(y.size):
        y[j] = W.ysave[slot, u, j]
    t = W.tsave[slot, u, 0]
    if _reinit(W, u, t) != 0:
        W.iv[STATUS] = REINIT_FAILED
    W.cur[u, :, :] = W.cursave[slot, u, :, :]
    p = _p(W, u)
    p[W.ui[u, TAT]] = W.tsave[slot, u, 1]
    Ku, c0 = W.ui[u, K], W.ui[u, C0]
    for i in range(W.ui[u, NU]):
        for j in range(Ku):
            p[c0 + i * Ku + j] = W.cur[u, i, j]
    W.fl[u, PENDING] = 0
    W.fl[u, STARTED] = 0
    W.fl[u, STOP] = 0
    tol = 1e-12 * max(1.0, abs(t))
    W.fl[u, RI] = np.searchsorted(W.rt, t + tol)


@njit(cache=True, inline="always")
def _fit(s, v, m, order, out):
    """polynomial.fit_scalar into out[0:k+1] (same arithmetic)."""
    k = min(order, m - 1)
    if k == 0:
        out[0] = v[m - 1]
        return
    if m == k + 1:
        i0, i1, i2 = 0, 1, 2
    else:
        i0 = 0
        i1 = int(np.rint(1 * (m - 1) / k))
        i2 = int(np.rint(2 * (m - 1) / k)) if k == 2 else 0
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
def _coeffs(W, u, T, H):
    """Master._coeffs of unit u into W.C[:n_u, :K_master(u)] (rest zero)."""
    C = W.C
    C[:, :] = 0.0
    s = np.empty(W.st_t.shape[1] + 3)
    v = np.empty(W.st_t.shape[1] + 3)
    nh, h0 = W.iv[NH], W.iv[H0]
    for li in range(W.links.shape[0]):
        su, so, tu, ti, order = W.links[li, 0], W.links[li, 1], W.links[li, 2], W.links[li, 3], W.links[li, 4]
        if tu != u:
            continue
        src = W.fresh[su]
        if src == 1:
            m = W.ns[su]
            for j in range(m):
                s[j] = W.st_t[su, j] - T
                v[j] = W.st_v[su, j, so]
        elif src == 2:
            m = W.pns[su]
            for j in range(m):
                s[j] = W.pv_t[su, j] - T
                v[j] = W.pv_v[su, j, so]
        else:
            a = max(nh - order - 1, h0)   # the latest order + 1 points
            m = nh - a
            for j in range(m):
                s[j] = W.ht[a + j] - T
                v[j] = W.hv[su, a + j, so]
        _fit(s, v, m, order, C[ti])
    if W.opt[O_NEPCE] != 0.0:
        for b in range(W.bonds.shape[0]):
            le, lf = W.bonds[b, 0], W.bonds[b, 1]
            if W.links[le, 2] != u:
                continue
            f = W.hv[W.links[lf, 0], nh - 1, W.links[lf, 1]]
            if abs(f) >= W.opt[O_MINFLOW] and H > 0:
                d = W.pending[b] / (H * f)
                ti = W.links[le, 3]
                cap = 0.5 * max(W.scale[W.links[le, 0], W.links[le, 1]], abs(C[ti, 0]))
                C[ti, 0] += max(-cap, min(cap, d))
    for i in range(W.coef.shape[1]):
        for j in range(W.coef.shape[2]):
            W.coef[u, i, j] = C[i, j]


@njit(cache=True)
def _step_unit(W, u, T, H, n):
    """Master._step_unit with the inputs in W.coef[u]: n samples after T into
    st_t/st_v/ns."""
    _set_inputs(W, u, T, W.coef[u], W.coef.shape[2])
    W.st_t[u, 0] = T
    W.st_v[u, 0, :] = W.hv[u, W.iv[NH] - 1, :]
    W.ns[u] = 1
    _begin(W, u, T)
    if W.iv[STATUS] == REINIT_FAILED:
        return
    t_end = T + H
    for j in range(1, n + 1):   # NativeUnit.sample_step
        s = T + j * (H / n) if j < n else t_end
        flag = _run_to(W, u, s, t_end)
        m = W.ns[u]
        if flag != 0:
            W.fl[u, STOP] = flag
            W.iv[STOP_UNIT] = u
            W.st_t[u, m] = W.ff[u, TRET]
            _outputs(W, u, W.st_v[u, m])
            W.ns[u] = m + 1
            return
        W.st_t[u, m] = s
        _outputs(W, u, W.st_v[u, m])
        W.ns[u] = m + 1


@njit(cache=True)
def _sweep(W, T, H, mode, use_prev, col):
    """Master._sweep: Jacobi (all inputs fitted first) or Gauss-Seidel."""
    U = W.order.size
    for u in range(U):
        W.fresh[u] = 2 if use_prev else 0
    if mode == JACOBI:
        for k in range(U):
            _coeffs(W, W.order[k], T, H)
        for k in range(U):
            u = W.order[k]
            _step_unit(W, u, T, H, W.ui[u, col])
            if W.iv[STATUS] == REINIT_FAILED:
                return
    else:
        for k in range(U):
            u = W.order[k]
            _coeffs(W, u, T, H)
            _step_unit(W, u, T, H, W.ui[u, col])
            W.fresh[u] = 1
            if W.iv[STOP_UNIT] >= 0 or W.iv[STATUS] == REINIT_FAILED:
                return


@njit(cache=True)
def _iterate(W, T, H, col):
    """Master._iterate; returns the number of repetitions."""
    U = W.order.size
    for u in range(U):
        _save(W, u, ITERATE_SLOT)
    inner = int(W.opt[O_INNER])
    _sweep(W, T, H, inner, False, col)
    it = 0
    change = np.inf
    while W.iv[STOP_UNIT] < 0 and W.iv[STATUS] != REINIT_FAILED:
        if it >= W.opt[O_MAXIT]:
            n = W.iv[N_NONCONV]
            if n < W.nonconv.shape[0]:
                W.nonconv[n, 0], W.nonconv[n, 1], W.nonconv[n, 2], W.nonconv[n, 3] = T, H, change, it
            W.iv[N_NONCONV] = n + 1
            if W.opt[O_ONERROR] != 0.0:
                W.iv[STATUS] = NONCONVERGED
            break
        W.pv_t[:, :] = W.st_t[:, :]
        W.pv_v[:, :, :] = W.st_v[:, :, :]
        W.pns[:] = W.ns[:]
        for u in range(U):
            _restore(W, u, ITERATE_SLOT)
        _sweep(W, T, H, inner, True, col)
        it += 1
        change = 0.0
        for u in range(U):
            m = W.ns[u]
            if m != W.pns[u]:
                change = np.inf
                break
            for i in range(W.coupled.shape[1]):
                if not W.coupled[u, i]:
                    continue
                w = W.atol[u, i] + W.opt[O_ITTOL] * max(W.scale[u, i], abs(W.st_v[u, m - 1, i]))
                for j in range(m):
                    change = max(change, abs(W.st_v[u, j, i] - W.pv_v[u, j, i]) / w)
        if change <= 1.0:
            break
    return it


@njit(cache=True)
def _refresh(W, t):
    """Master._refresh_outputs: feedthrough outputs re-read with the sources' values."""
    C1 = np.zeros((W.C.shape[0], 1))
    for k in range(W.refresh.size):
        u = W.refresh[k]
        C1[:, 0] = 0.0
        for li in range(W.links.shape[0]):
            if W.links[li, 2] == u:
                su = W.links[li, 0]
                C1[W.links[li, 3], 0] = W.st_v[su, W.ns[su] - 1, W.links[li, 1]]
        _set_inputs(W, u, t, C1, 1)
        _outputs(W, u, W.st_v[u, W.ns[u] - 1])


@njit(cache=True)
def _macro(W, T, H):
    kmax = int(W.opt[O_KMAX])
    startup = W.opt[O_STARTUP] != 0.0 and W.iv[NH] - W.iv[H0] <= kmax
    scheme = int(W.opt[O_SCHEME])
    it = 0
    if scheme != ITERATED and not startup:
        _sweep(W, T, H, scheme, False, NSUB)
    elif startup:
        it = _iterate(W, T, H, NSUBIT)
    else:
        it = _iterate(W, T, H, NSUB)
    if W.refresh.size and W.iv[STOP_UNIT] < 0 and W.iv[STATUS] == DONE:
        _refresh(W, T + H)
    return it


@njit(cache=True, inline="always")
def _value(c, s):
    acc = 0.0
    for j in range(c.size - 1, -1, -1):
        acc = acc * s + c[j]
    return acc


@njit(cache=True)
def _commit(W, T):
    nh = W.iv[NH]
    U = W.order.size
    W.ht[nh] = W.st_t[W.order[0], W.ns[W.order[0]] - 1]
    for u in range(U):
        m = W.ns[u]
        W.hv[u, nh, :] = W.st_v[u, m - 1, :]
        for i in range(W.coupled.shape[1]):
            if W.coupled[u, i]:
                for j in range(m):
                    if abs(W.st_v[u, j, i]) > W.scale[u, i]:
                        W.scale[u, i] = abs(W.st_v[u, j, i])
    W.iv[NH] = nh + 1
    e = W.iv[N_ENERGY]
    for b in range(W.bonds.shape[0]):
        le, lf = W.bonds[b, 0], W.bonds[b, 1]
        ua, oa = W.links[le, 0], W.links[le, 1]     # effort source and its output
        ub, ob = W.links[lf, 0], W.links[lf, 1]     # flow source
        cf = W.coef[W.links[lf, 2], W.links[lf, 3]]
        ce = W.coef[W.links[le, 2], W.links[le, 3]]
        da = 0.0
        for j in range(W.ns[ua] - 1):
            y0 = W.st_v[ua, j, oa] * _value(cf, W.st_t[ua, j] - T)
            y1 = W.st_v[ua, j + 1, oa] * _value(cf, W.st_t[ua, j + 1] - T)
            da += 0.5 * (y1 + y0) * (W.st_t[ua, j + 1] - W.st_t[ua, j])
        db = 0.0
        for j in range(W.ns[ub] - 1):
            y0 = _value(ce, W.st_t[ub, j] - T) * W.st_v[ub, j, ob]
            y1 = _value(ce, W.st_t[ub, j + 1] - T) * W.st_v[ub, j + 1, ob]
            db += 0.5 * (y1 + y0) * (W.st_t[ub, j + 1] - W.st_t[ub, j])
        d = da - db
        W.energy[b, e] = d
        W.pending[b] += d
    W.iv[N_ENERGY] = e + 1


@njit(cache=True)
def _checkpoint(W):
    """Master._checkpoint: unit states, history and energy lengths, scales, pending."""
    for u in range(W.order.size):
        _save(W, u, CHECKPOINT_SLOT)
    W.cp_scale[:, :] = W.scale[:, :]
    W.cp_pending[:] = W.pending[:]
    return W.iv[H0], W.iv[NH], W.iv[N_ENERGY]


@njit(cache=True)
def _rollback(W, cp):
    """Master._restore."""
    W.iv[H0], W.iv[NH], W.iv[N_ENERGY] = cp
    for u in range(W.order.size):
        _restore(W, u, CHECKPOINT_SLOT)
    W.scale[:, :] = W.cp_scale[:, :]
    W.pending[:] = W.cp_pending[:]
    W.iv[STOP_UNIT] = -1


@njit(cache=True)
def _richardson_error(W):
    """Master._richardson_error: the two half steps' outputs against the big step's."""
    err = 0.0
    for u in range(W.order.size):
        m = W.ns[u]
        for i in range(W.coupled.shape[1]):
            if W.coupled[u, i]:
                a = W.st_v[u, m - 1, i]
                w = W.atol[u, i] + W.opt[O_RTOL] * max(W.scale[u, i], abs(a))
                err = max(err, abs(a - W.big[u, i]) / w)
    return err / (2 ** (int(W.opt[O_KMAX]) + 1) - 1)


@njit(cache=True)
def _defect(W, T, H):
    """Master._defect: every extrapolated input at T + H against its source's value."""
    err = 0.0
    c = np.zeros(3)
    s = np.zeros(3)
    v = np.zeros(3)
    nh, h0 = W.iv[NH], W.iv[H0]
    for li in range(W.links.shape[0]):
        su, so, order = W.links[li, 0], W.links[li, 1], W.links[li, 4]
        a = max(nh - order - 1, h0)
        m = nh - a
        for j in range(m):
            s[j] = W.ht[a + j] - T
            v[j] = W.hv[su, a + j, so]
        c[:] = 0.0
        _fit(s, v, m, order, c)
        actual = W.st_v[su, W.ns[su] - 1, so]
        w = W.atol[su, so] + W.opt[O_RTOL] * max(W.scale[su, so], abs(actual))
        err = max(err, abs(_value(c[:min(order, m - 1) + 1], H) - actual) / w)
    return err


@njit(cache=True)
def _at_min(W, T, err):
    if W.atmin[0] == 0.0:
        W.atmin[0], W.atmin[1], W.atmin[2] = 1.0, T, err


@njit(cache=True)
def _count(W, it):
    W.iv[N_ITER] += it
    W.iv[MAX_IT] = max(W.iv[MAX_IT], it)


@njit(cache=True)
def _accepted(W, H):
    W.iv[N_MACRO] += 1
    W.hused[0] = min(W.hused[0], H)
    W.hused[1] = max(W.hused[1], H)


@njit(cache=True)
def run_kernel(W, t_end, bps, t_pause):
    """Master.run's loop from W.fv (T, H, H_want) and W.iv[IB] (set-up done) to
    t_end; returns the status (DONE, STOPPED, NONCONVERGED, REINIT_FAILED, or, with
    the place saved, FULL when a table needs more rows and PAUSED once T >= t_pause
    for a progress report)."""
    adapt = int(W.opt[O_ADAPT])
    kmax = int(W.opt[O_KMAX])
    H_min, H_max = W.opt[O_HMIN], W.opt[O_HMAX]
    fac_min, fac_max, safety = W.opt[O_FACMIN], W.opt[O_FACMAX], W.opt[O_SAFETY]
    eps = 1e-12 * max(1.0, abs(t_end))
    T, H, H_want = W.fv[T_AT], W.fv[H_AT], W.fv[H_WANT]
    ib = W.iv[IB]
    while T < t_end - eps:
        full = (W.iv[NH] + 3 > W.ht.size or W.iv[N_ENERGY] + 3 > W.energy.shape[1]
                or W.iv[N_NONCONV] + 3 > W.nonconv.shape[0])
        if full or T >= t_pause:
            W.fv[T_AT], W.fv[H_AT] = T, H
            W.iv[IB] = ib
            return FULL if full else PAUSED
        while ib < bps.size and bps[ib] <= T + eps:
            if abs(bps[ib] - T) <= eps:   # on a breakpoint: the history restarts here
                W.iv[H0] = W.iv[NH] - 1
                if adapt != OFF:           # and so does the step control
                    H = min(H, H_want)
            ib += 1
        t_next = bps[ib] if ib < bps.size else t_end
        H = min(max(H, H_want) if adapt == OFF else H, t_next - T)
        if t_next - (T + H) < 1e-9 * H:
            H = t_next - T
        t_goal = T + H if T + H < t_next - eps else t_next
        if adapt == OFF:
            _count(W, _macro(W, T, H))
            if W.iv[STATUS] != DONE:
                return W.iv[STATUS]
            if W.iv[STOP_UNIT] >= 0:
                return STOPPED
            _commit(W, T)
            T = t_goal
            W.iv[N_COMM] += 1
            _accepted(W, H)
            continue
        cp = _checkpoint(W)
        if adapt == RICHARDSON:
            it0 = _macro(W, T, H)
            if W.iv[STATUS] != DONE:
                return W.iv[STATUS]
            for u in range(W.order.size):   # the big step's outputs at its end
                W.big[u, :] = W.st_v[u, W.ns[u] - 1, :]
            _rollback(W, cp)   # (an event in the big step is found again by the halves)
            it1 = _macro(W, T, H / 2)
            if W.iv[STATUS] != DONE:
                return W.iv[STATUS]
            _commit(W, T)
            if W.iv[STOP_UNIT] >= 0:
                return STOPPED
            it2 = _macro(W, T + H / 2, H / 2)
            if W.iv[STATUS] != DONE:
                return W.iv[STATUS]
            if W.iv[STOP_UNIT] >= 0:
                return STOPPED
            err = _richardson_error(W)
            W.iv[N_ITER] += it0 + it1 + it2
            W.iv[MAX_IT] = max(W.iv[MAX_IT], it0, it1, it2)
            fac = safety * err ** (-1.0 / (kmax + 2)) if err > 0 else fac_max
            T_kept, points = T + H / 2, 2
        else:
            _count(W, _macro(W, T, H))
            if W.iv[STATUS] != DONE:
                return W.iv[STATUS]
            if W.iv[STOP_UNIT] >= 0:
                return STOPPED
            known = W.iv[NH] - W.iv[H0] > kmax
            err = _defect(W, T, H) if known else 0.0
            if not known:      # no estimate yet (start, breakpoint): keep the step
                fac = 1.0
            else:
                fac = safety * err ** (-1.0 / (kmax + 1)) if err > 0 else fac_max
            T_kept, points = T, 1
        if err <= 1.0 or H <= H_min * (1 + 1e-9):
            if err > 1.0:
                _at_min(W, T, err)
            _commit(W, T_kept)   # the step's samples (Richardson: the second half's)
            T = t_goal
            W.iv[N_COMM] += points
            _accepted(W, H)
            H = min(H_max, max(H_min, H * min(fac_max, max(fac_min, fac))))
        else:
            _rollback(W, cp)
            W.iv[N_REJ] += 1
            H = max(H_min, H * min(1.0, max(fac_min, fac)))
    return DONE


def _grown(arrays: dict) -> dict:
    """The arrays of Work, twice the rows in the history, energy and
    non-convergence tables."""
    def bigger(a, axis):
        shape = list(a.shape)
        shape[axis] *= 2
        b = np.zeros(shape, a.dtype)
        b[tuple(slice(0, n) for n in a.shape)] = a
        return b
    return dict(arrays, ht=bigger(arrays["ht"], 0), hv=bigger(arrays["hv"], 1),
                energy=bigger(arrays["energy"], 1), nonconv=bigger(arrays["nonconv"], 0))


# --- the unit's output function as a C callback ------------------------------------

_OUTPUTS = '''\
# generated by evcosim.coupling.weak.compiled; do not edit
from numba import carray, cfunc, types
from evcosim.solvers.cvode_native import f64_ptr
from {m} import {n} as _outputs  # source hash {h}


@cfunc(types.int32(types.float64, types.int64, types.int64, types.int64, types.int64, types.int64,
                   types.int64), cache=True)
def outputs_c(t, y, p, v, n_x, n_p, n_v):
    _outputs(t, carray(f64_ptr(y, 0), n_x), carray(f64_ptr(p, 0), n_p), carray(f64_ptr(v, 0), n_v))
    return 0
'''

_out_modules: dict = {}


def outputs_address(fn) -> int:
    """Address of ``int outputs_c(double t, double* y, double* p, double* v, long n_x,
    long n_p, long n_v)`` calling the module-level compiled ``fn(t, y, p, v)``."""
    hit = _out_modules.get(fn)
    if hit is None:
        from ...solvers._compiled import _origin
        from ..tight import load_generated
        m, n, h = _origin(fn, "outputs")
        mod = load_generated(_OUTPUTS.format(m=m, n=n, h=h))
        hit = _out_modules[fn] = (mod, mod.outputs_c.address)
    return hit[1]


# --- the Python side ----------------------------------------------------------------

_RESTART = {"jump": 0, "always": 1, "never": 2}


def eligible(master) -> bool:
    """The compiled loop serves this run: no threads, every unit a native unit
    carried on by CVODE."""
    from ...solvers.stepping import CvodeStepper
    from .native import NativeUnit
    o = master.options
    return (o.compiled and not o.parallel
            and all(isinstance(u, NativeUnit) and isinstance(u._stepper, CvodeStepper) for u in master.units))


def run(master, t0: float, t_end: float, bps, progress=None) -> tuple:
    """The loop of ``master.run`` (units set up, histories started), telling
    ``progress(t)`` the time reached about every 2 % of the run;
    leaves the master and its units as the Python loop would. Returns (macro
    steps, communication points, rejected steps, iterations, most iterations in a
    step, [H_min, H_max] used)."""
    from ...solvers.cvode_native import flag_text
    from .master import CouplingError, CouplingWarning, at_limit_text, nonconvergence_text
    import warnings

    m, opts = master, master.options
    units = m.units
    U = len(units)
    idx = {u.name: i for i, u in enumerate(units)}
    S = units[0]._stepper._S
    n_o = max(len(u.outputs) for u in units)
    n_u = max(max(u._n_u for u in units), 1)
    K_u = max(u._K for u in units)
    K_m = max(m._K.values())
    rt = units[0].record_times
    nh0 = len(m._ht[m.order[0]])
    # rows of the history tables: every accepted step (grown when an adaptive step shrinks)
    N = nh0 + (1 if opts.adaptive == "off" else 2) * int(np.ceil((t_end - t0) / min(opts.H, t_end - t0)))
    N += len(bps) + 8
    n_s = max(max(m.n_sub.values()), max(m.n_sub_iter.values())) + 1

    ui = np.zeros((U, RECOFF + 1), np.int64)
    fl = np.zeros((U, STOP + 1), np.int64)
    ff = np.zeros((U, TRET + 1))
    stepped = np.zeros((U, n_u, K_u))
    cur = np.zeros((U, n_u, K_u))
    recs, off = [], 0
    for k, u in enumerate(units):
        st = u._stepper
        ui[k] = [st._mem.value, st._yv, st._ydata, st._ud.ctypes.data, st.n, st.p.size,
                 outputs_address(u._out_fn), u.assembly.n_v, u._v_skip, len(u.outputs), u._T_at, u._c0,
                 u._K, u._n_u, m.n_sub[u.name], m.n_sub_iter[u.name], _RESTART[u.restart], off]
        fl[k, :3] = [u._started, u._pending_jump, u._ri]
        ff[k, JUMPTOL], ff[k, TRET] = u.jump_tol, st.t
        if u._started:
            stepped[k, :u._n_u, :u._K] = u._stepped[0]
            ff[k, TSTEP] = u._stepped[1]
        cur[k, :u._n_u, :u._K] = u._coeffs
        recs.append(u.recorded)
        off += u.recorded.size
    rec = np.concatenate([r.ravel() for r in recs]) if recs else np.zeros(0)
    for u, r in zip(units, recs):  # the units' tables become views of the kernel's buffer
        a = int(ui[idx[u.name], RECOFF])
        u.recorded = rec[a:a + r.size].reshape(r.shape)

    links = np.array([[idx[l.su], l.so, idx[l.tu], l.ti, l.order] for l in m.links], np.int64).reshape(-1, 5)
    bonds = np.array([[m.links.index(le), m.links.index(lf)] for _, le, lf in m.bonds], np.int64).reshape(-1, 2)
    coupled = np.zeros((U, n_o), np.bool_)
    atol = np.zeros((U, n_o))
    scale = np.zeros((U, n_o))
    for u in units:
        for i in m.coupled[u.name]:
            coupled[idx[u.name], i] = True
            atol[idx[u.name], i] = m._atol(u.name, i)
    for (n, i), s in m._scale.items():
        scale[idx[n], i] = s
    ht = np.zeros(N)
    ht[:nh0] = m._ht[m.order[0]]
    hv = np.zeros((U, N, n_o))
    for u in units:
        hv[idx[u.name], :nh0, :len(u.outputs)] = m._hv[u.name]
    names = [b[0] for b in m.bonds]
    opt = np.zeros(O_SAFETY + 1)
    opt[O_SCHEME] = {"jacobi": JACOBI, "gauss-seidel": GAUSS_SEIDEL, "iterated": ITERATED}[m.scheme]
    opt[O_INNER] = JACOBI if opts.inner == "jacobi" else GAUSS_SEIDEL
    opt[O_KMAX], opt[O_STARTUP], opt[O_MAXIT] = m._k, float(m._startup), opts.max_iterations
    opt[O_ITTOL], opt[O_NEPCE], opt[O_MINFLOW] = opts.iteration_tol, float(opts.nepce), opts.nepce_min_flow
    opt[O_ONERROR] = float(opts.on_nonconvergence == "error")
    opt[O_ADAPT] = {"off": OFF, "richardson": RICHARDSON, "defect": DEFECT}[opts.adaptive]
    opt[O_RTOL], opt[O_HMIN], opt[O_HMAX] = opts.rtol, opts.H_min, opts.H_max
    opt[O_FACMIN], opt[O_FACMAX], opt[O_SAFETY] = opts.fac_min, opts.fac_max, opts.safety
    iv = np.zeros(IB + 1, np.int64)
    iv[NH], iv[H0], iv[STOP_UNIT] = nh0, m._h0, -1
    fa = np.array([S.addr[k] for k in ("CVode", "CVodeSetStopTime", "CVodeReInit", *COUNTERS)], np.int64)
    arrays = dict(ui=ui, fl=fl, ff=ff, fa=fa, vbuf=np.zeros((U, max(u._v.size for u in units))),
                  lbuf=np.zeros(1, np.int64), tbuf=np.zeros(1), stepped=stepped, cur=cur,
                  cursave=np.zeros((2, *cur.shape)), ysave=np.zeros((2, U, max(int(ui[:, NX].max()), 1))),
                  tsave=np.zeros((2, U, 2)),
                  coef=np.zeros((U, n_u, K_m)), acc=np.zeros((U, 5), np.int64),
                  links=links, order=np.array([idx[n] for n in m.order], np.int64),
                  refresh=np.array([idx[n] for n in m._refresh], np.int64), bonds=bonds, atol=atol,
                  coupled=coupled, scale=scale, rt=np.ascontiguousarray(rt, float), rec=rec,
                  ht=ht, hv=hv, st_t=np.zeros((U, n_s)), st_v=np.zeros((U, n_s, n_o)),
                  ns=np.zeros(U, np.int64), pv_t=np.zeros((U, n_s)), pv_v=np.zeros((U, n_s, n_o)),
                  pns=np.zeros(U, np.int64), fresh=np.zeros(U, np.int64), C=np.zeros((n_u, K_m)),
                  energy=np.zeros((len(names), N)), pending=np.array([m._pending[n] for n in names], float),
                  nonconv=np.zeros((64, 4)), opt=opt, iv=iv, hused=np.array([np.inf, -np.inf]),
                  cp_scale=np.zeros((U, n_o)), cp_pending=np.zeros(len(names)), big=np.zeros((U, n_o)),
                  atmin=np.zeros(3), fv=np.array([t0, min(opts.H, t_end - t0), min(opts.H, t_end - t0)]))
    W = Work(*[arrays[n] for n in _WORK_FIELDS])
    bps = np.asarray(bps, float)
    every = (t_end - t0) / 50
    t_pause = t0 + every if progress is not None else np.inf
    while (status := run_kernel(W, float(t_end), bps, t_pause)) in (FULL, PAUSED):
        if status == FULL:
            arrays = _grown(arrays)
            W = Work(*[arrays[n] for n in _WORK_FIELDS])
        else:
            progress(float(arrays["fv"][T_AT]))
            t_pause = arrays["fv"][T_AT] + every
    W = SimpleNamespace(**arrays)   # the same arrays, read from Python
    ht, hv = W.ht, W.hv

    # hand the state back to the Python objects
    nh = int(iv[NH])
    for k, u in enumerate(units):
        st = u._stepper
        st.t = float(ff[k, TRET])
        st.n_reinit += int(fl[k, NREINIT])
        for j in range(5):
            st._acc[j] += int(W.acc[k, j])
        u._started, u._pending_jump, u._ri = bool(fl[k, STARTED]), bool(fl[k, PENDING]), int(fl[k, RI])
        u._coeffs = cur[k, :u._n_u, :u._K].copy()
        u._stepped = (stepped[k, :u._n_u, :u._K].copy(), float(ff[k, TSTEP]))
        flag = int(fl[k, STOP])
        if flag == 2:
            st._root()
            u.event = (u.assembly.event_names[st.event], st.message, st.t)
        elif flag < 0:
            u.failed = f"{st.name}: {flag_text(flag)} at t = {st.t:.10g}"
        m._ht[u.name] = ht[:nh]                       # arrays where the Python loop has lists:
        m._hv[u.name] = hv[k, :nh, :len(u.outputs)]   # nothing is appended after this loop
        m._last[u.name] = m._hv[u.name][-1]
        for i in m.coupled[u.name]:
            m._scale[(u.name, i)] = float(scale[k, i])
    if iv[STOP_UNIT] >= 0:
        m._stop = units[int(iv[STOP_UNIT])].name
    ne = int(iv[N_ENERGY])
    for b, n in enumerate(names):
        m._energy[n] += list(W.energy[b, :ne])
        m._pending[n] = float(W.pending[b])
    if status == REINIT_FAILED:
        raise RuntimeError("CVodeReInit failed in the compiled master loop")
    said = []   # (t, kind, message) in the order the Python loop warns
    for j in range(min(int(iv[N_NONCONV]), W.nonconv.shape[0])):
        T, H, change, it = W.nonconv[j]
        m._nonconverged.append((T, change))
        msg = nonconvergence_text(T, H, change, it)
        if status == NONCONVERGED:
            raise CouplingError(msg)
        if len(m._nonconverged) <= 5:
            said.append((T, 0, msg))
    if W.atmin[0]:
        what = "error" if opts.adaptive == "richardson" else "defect"
        said.append((W.atmin[1], 1, at_limit_text(opts.H_min, W.atmin[1], what, W.atmin[2])))
    for _, _, msg in sorted(said, key=lambda x: x[:2]):
        m.warnings.append(msg)
        warnings.warn(msg, CouplingWarning, stacklevel=4)
    h_used = [float(W.hused[0]), float(W.hused[1])] if iv[N_MACRO] else []
    return (int(iv[N_MACRO]), int(iv[N_COMM]), int(iv[N_REJ]), int(iv[N_ITER]), int(iv[MAX_IT]),
            h_used)
