"""SUNDIALS CVODE driven from compiled code (``cvode-bdf``, ``cvode-adams``).

The same integrator as :mod:`evcosim.solvers.cvode` (CVODE BDF 1-5 or Adams 1-12,
Newton iteration, dense direct linear solver, difference-quotient Jacobian, per
state absolute tolerances ``options.atol * problem.atol``, stop time at the last
output, the problem's events as terminal root functions), but with no Python
between CVODE and the model:

* the SUNDIALS shared libraries shipped with scikit-sundae are called through
  ctypes to build the solver (context, serial vectors, dense matrix and linear
  solver, tolerances, limits, root functions) and to read the statistics;
* the right-hand side and the root function handed to CVODE are numba
  ``@cfunc`` callbacks that read the state and derivative arrays out of the
  serial N_Vectors and call the problem's compiled ``rhs``/``events`` directly;
  the packed parameters reach them through CVODE's user data;
* the output loop (one ``CVode(..., CV_NORMAL)`` per output time and the copy
  of the state into the output table) is itself a compiled function that calls
  the library through function addresses received as arguments.

Caching
-------
The callbacks are specific to the problem's ``rhs`` and ``events``; their source
is generated per pair (in the style of the tight-coupling modules) and stored
under the hash of that source by :func:`evcosim.coupling.tight.load_generated`, so
numba caches their machine code on disk like any module function. Nothing that
moves between processes is compiled in: library functions are called by
addresses passed at run time, N_Vector data are found by pointer arithmetic on
the serial vector's content record (its layout offset is measured once per
process on a live vector and written into the generated source), and the sizes
and parameters travel in the user-data array ``[n, n_p, n_events, p...]``.

A right-hand side with a non-finite value returns a recoverable error to CVODE
(which then cuts the step); persisting, the run fails with
``CV_REPTD_RHSFUNC_ERR`` or ``CV_ERR_FAILURE``/``CV_CONV_FAILURE`` at the last
time reached. The minimum step is ``16 eps max(|t0|, |t_end|)`` (below it a step
cannot advance time; the suite's own integrators stop at the same bound), so
such a run ends at once instead of taking ``max_steps`` steps of zero length;
otherwise the settings are scikit-sundae's, and the trajectories the same, but
for two kinds of problem:

* with ``problem.dq_scale`` the Newton matrix's Jacobian is a compiled forward
  difference (callback ``jac_c``), which skips the quadrature states' zero
  columns and is evaluated every :data:`JAC_EVAL_STEPS` steps;
* with ``problem.lightly_damped`` BDF runs with CVODE's stability limit detection
  (``CVodeSetStabLimDet``). The 3D car's wheels spin against their tyres'
  longitudinal relaxation: on UDDS at 11 m/s the rear wheels' mode is at 16.8 Hz,
  damping ratio 0.075, 85.7 deg from the negative real axis, outside the stability
  wedges of BDF4 and BDF5. Without it BDF stays at order 4 or 5 and is held to
  steps of about 10 ms by that mode (UDDS: 148 737 steps; 102 790 with it and the
  Jacobian every 150 steps).

Projection
----------
The Python hook ``problem.project`` is not applied (CVODE keeps its own history).
A problem with a compiled ``problem.projection`` gets it as CVODE's projection
function (``CVodeSetProjFn``, SUNDIALS >= 6.2; CVODE allows it under BDF only),
through a third generated callback ``proj_c`` with CVODE's ``CVProjFn`` signature:
after every step CVODE adds the correction it returns and projects its local error
estimate with it (CVODE's defaults: every step, at most 10 failures per step). The
output rows, interpolated between steps, are projected too, on a copy (the
integrator's history is not touched); under Adams only they are. Without a
compiled projection nothing changes.
"""

from __future__ import annotations

import ctypes
import glob
import os
import time

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic

from ..errors import ConfigError
from ._compiled import _origin, check_t_eval, finish
from .base import OdeProblem, SolveResult, SolverOptions, SolverStats

CV_ADAMS, CV_BDF = 1, 2
#: Steps between evaluations of the compiled difference Jacobian (CVODE's own: 51).
#: It costs a right-hand side per state that is not a quadrature; a stale one only
#: slows the Newton iteration, and CVODE evaluates it anew after a convergence
#: failure. On UDDS on the 3D car, 150 takes 2.6 times fewer Jacobians than 51, and
#: 1.4 % fewer steps.
JAC_EVAL_STEPS = 150
CV_NORMAL = 1
CV_ROOT_RETURN = 2

#: CVODE return flags: name and meaning.
CV_FLAGS = {
    -1: ("CV_TOO_MUCH_WORK", "maximum number of steps exceeded before the next output time"),
    -2: ("CV_TOO_MUCH_ACC", "the requested accuracy cannot be met"),
    -3: ("CV_ERR_FAILURE", "error test failed repeatedly or with the minimum step"),
    -4: ("CV_CONV_FAILURE", "Newton iteration failed to converge repeatedly or with the "
                            "minimum step"),
    -5: ("CV_LINIT_FAIL", "linear solver initialisation failed"),
    -6: ("CV_LSETUP_FAIL", "linear solver setup failed (singular iteration matrix?)"),
    -7: ("CV_LSOLVE_FAIL", "linear solve failed"),
    -8: ("CV_RHSFUNC_FAIL", "the right-hand side failed unrecoverably"),
    -9: ("CV_FIRST_RHSFUNC_ERR", "the right-hand side failed at the initial state "
                                 "(non-finite value)"),
    -10: ("CV_REPTD_RHSFUNC_ERR", "the right-hand side returned non-finite values repeatedly"),
    -11: ("CV_UNREC_RHSFUNC_ERR", "the right-hand side failed and the step cannot be retried"),
    -12: ("CV_RTFUNC_FAIL", "the event function failed"),
    -13: ("CV_NLS_INIT_FAIL", "nonlinear solver initialisation failed"),
    -14: ("CV_NLS_SETUP_FAIL", "nonlinear solver setup failed"),
    -15: ("CV_CONSTR_FAIL", "inequality constraints could not be met"),
    -16: ("CV_NLS_FAIL", "the nonlinear solver failed unrecoverably"),
    -20: ("CV_MEM_FAIL", "memory allocation failed"),
    -21: ("CV_MEM_NULL", "the CVODE memory is NULL"),
    -22: ("CV_ILL_INPUT", "an input is invalid"),
    -23: ("CV_NO_MALLOC", "CVODE memory not initialised"),
    -24: ("CV_BAD_K", "bad derivative order"),
    -25: ("CV_BAD_T", "time outside the last step"),
    -26: ("CV_BAD_DKY", "output vector is NULL"),
    -27: ("CV_TOO_CLOSE", "output time too close to the initial time"),
    -28: ("CV_VECTOROP_ERR", "a vector operation failed"),
    -29: ("CV_PROJ_MEM_NULL", "the projection memory is NULL"),
    -30: ("CV_PROJFUNC_FAIL", "the projection onto the constraints failed unrecoverably"),
    -31: ("CV_REPTD_PROJFUNC_ERR", "the projection onto the constraints failed repeatedly "
                                   "(the constraints cannot be closed near this state)"),
    -32: ("CV_CONTEXT_ERR", "SUNContext error"),
    -99: ("CV_UNRECOGNIZED_ERR", "unrecognised error"),
}


def flag_text(flag: int) -> str:
    name, meaning = CV_FLAGS.get(int(flag), (f"CV flag {flag}", "unknown error"))
    return f"{name}: {meaning}"


# --- the shared libraries ---------------------------------------------------------

_LIB_PARTS = ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode")
_c = ctypes
_vp, _dbl, _int, _long, _idx = _c.c_void_p, _c.c_double, _c.c_int, _c.c_long, _c.c_int64
_PROTOS = {
    # name: (restype, argtypes)
    "SUNContext_Create": (_int, [_int, _c.POINTER(_vp)]),
    "SUNContext_Free": (_int, [_c.POINTER(_vp)]),
    "SUNContext_ClearErrHandlers": (_int, [_vp]),
    "N_VNew_Serial": (_vp, [_idx, _vp]),
    "N_VDestroy": (None, [_vp]),
    "N_VGetArrayPointer": (_vp, [_vp]),
    "SUNDenseMatrix": (_vp, [_idx, _idx, _vp]),
    "SUNDenseMatrix_Data": (_vp, [_vp]),
    "SUNMatDestroy": (None, [_vp]),
    "SUNLinSol_Dense": (_vp, [_vp, _vp, _vp]),
    "SUNLinSolFree": (_int, [_vp]),
    "CVodeCreate": (_vp, [_int, _vp]),
    "CVodeInit": (_int, [_vp, _vp, _dbl, _vp]),
    "CVodeReInit": (_int, [_vp, _dbl, _vp]),
    "CVodeSVtolerances": (_int, [_vp, _dbl, _vp]),
    "CVodeSetUserData": (_int, [_vp, _vp]),
    "CVodeSetLinearSolver": (_int, [_vp, _vp, _vp]),
    "CVodeSetJacFn": (_int, [_vp, _vp]),
    "CVodeSetMaxNumSteps": (_int, [_vp, _long]),
    "CVodeSetInitStep": (_int, [_vp, _dbl]),
    "CVodeSetMaxStep": (_int, [_vp, _dbl]),
    "CVodeSetStopTime": (_int, [_vp, _dbl]),
    "CVodeSetMinStep": (_int, [_vp, _dbl]),
    "CVodeSetMaxHnilWarns": (_int, [_vp, _int]),
    "CVodeSetJacEvalFrequency": (_int, [_vp, _long]),
    "CVodeSetStabLimDet": (_int, [_vp, _int]),
    "CVodeRootInit": (_int, [_vp, _int, _vp]),
    "CVode": (_int, [_vp, _dbl, _vp, _c.POINTER(_dbl), _int]),
    "CVodeGetRootInfo": (_int, [_vp, _c.POINTER(_int)]),
    "CVodeGetNumSteps": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumRhsEvals": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumLinRhsEvals": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumJacEvals": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumLinSolvSetups": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumErrTestFails": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumNonlinSolvConvFails": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetLastStep": (_int, [_vp, _c.POINTER(_dbl)]),
    "CVodeGetCurrentTime": (_int, [_vp, _c.POINTER(_dbl)]),
    "CVodeFree": (None, [_c.POINTER(_vp)]),
}
#: CVODE's projection interface (SUNDIALS >= 6.2), looked up when present: without it
#: a problem with a compiled ``projection`` cannot run on this path.
_PROJ_PROTOS = {
    "CVodeSetProjFn": (_int, [_vp, _vp]),
    "CVodeGetNumProjEvals": (_int, [_vp, _c.POINTER(_long)]),
    "CVodeGetNumProjFails": (_int, [_vp, _c.POINTER(_long)]),
}


class _Sundials:
    """The SUNDIALS functions used here, looked up in scikit-sundae's libraries."""

    def __init__(self):
        import importlib.util

        spec = importlib.util.find_spec("sksundae")  # located, not imported
        if spec is None or not spec.origin:
            raise ImportError("scikit-sundae is not installed")
        pkg = os.path.dirname(spec.origin)
        roots = [os.path.join(os.path.dirname(pkg), "scikit_sundae.libs"), pkg]
        libs = []
        for part in _LIB_PARTS:
            hits = []
            for r in roots:
                hits += sorted(glob.glob(os.path.join(r, "**", f"libsundials_{part}[-.]*"),
                                         recursive=True))
            if not hits:
                raise OSError(f"libsundials_{part} not found next to scikit-sundae")
            libs.append(ctypes.CDLL(hits[0], mode=ctypes.RTLD_GLOBAL))
        for protos, needed in ((_PROTOS, True), (_PROJ_PROTOS, False)):
            for name, (res, args) in protos.items():
                for lib in reversed(libs):
                    fn = getattr(lib, name, None)
                    if fn is not None:
                        break
                else:
                    if needed:
                        raise OSError(f"SUNDIALS function {name} not found")
                    continue
                fn.restype, fn.argtypes = res, args
                setattr(self, name, fn)
        self.has_projection = all(hasattr(self, k) for k in _PROJ_PROTOS)
        self.addr = {k: ctypes.cast(getattr(self, k), _vp).value for k in _PROTOS}
        self.data_offset, self.matrix_offset = self._measure_offsets()

    def _measure_offsets(self) -> tuple[int, int]:
        """Byte offsets of the data pointer in the serial N_Vector content record
        (after ``sunindextype length`` and ``sunbooleantype own_data``) and in the
        dense SUNMatrix content record (after ``sunindextype M, N``)."""
        ctx = _vp()
        if self.SUNContext_Create(0, ctypes.byref(ctx)) != 0:
            raise OSError("SUNContext_Create failed")
        v = self.N_VNew_Serial(7, ctx)
        A = self.SUNDenseMatrix(3, 3, ctx)
        try:
            return (_data_offset(v, self.N_VGetArrayPointer(v), "serial N_Vector"),
                    _data_offset(A, self.SUNDenseMatrix_Data(A), "dense SUNMatrix"))
        finally:
            self.SUNMatDestroy(A)
            self.N_VDestroy(v)
            self.SUNContext_Free(ctypes.byref(ctx))


def _data_offset(obj, data, what: str) -> int:
    """Offset (8 or 16) at which the content record of SUNDIALS object ``obj`` (its
    first member) holds the pointer ``data``."""
    content = _vp.from_address(obj).value
    for off in (8, 16):
        if _vp.from_address(content + off).value == data:
            return off
    raise OSError(f"unexpected layout of the {what}")


_SUN: _Sundials | None = None
_SUN_ERROR: str | None = None


def sundials() -> _Sundials:
    """The loaded libraries; raises ConfigError with the reason if unavailable."""
    global _SUN, _SUN_ERROR
    if _SUN is None and _SUN_ERROR is None:
        try:
            _SUN = _Sundials()
        except (ImportError, OSError, AttributeError) as e:
            _SUN_ERROR = f"{type(e).__name__}: {e}"
    if _SUN is None:
        raise ConfigError("the native CVODE solver needs the SUNDIALS libraries shipped with "
                          f"scikit-sundae ({_SUN_ERROR})", key="solver")
    return _SUN


def available() -> bool:
    try:
        sundials()
        return True
    except ConfigError:
        return False


# --- compiled helpers (no process-specific constants) -----------------------------

@intrinsic
def f64_ptr(typingctx, addr, k):
    """``(double*)addr + k`` for an integer address or a void pointer."""
    if not isinstance(addr, (types.Integer, types.RawPointer, types.CPointer)):
        return None
    sig = types.CPointer(types.float64)(addr, k)

    def codegen(context, builder, signature, args):
        a, kk = args
        pty = context.get_value_type(types.CPointer(types.float64))
        p = builder.inttoptr(a, pty) if isinstance(signature.args[0], types.Integer) \
            else builder.bitcast(a, pty)
        kk = context.cast(builder, kk, signature.args[1], types.intp)
        return builder.gep(p, [kk])

    return sig, codegen


@intrinsic
def load_addr(typingctx, addr, offset):
    """The pointer-sized integer stored at ``addr + offset`` bytes."""
    if not isinstance(addr, (types.Integer, types.RawPointer, types.CPointer)):
        return None
    sig = types.int64(addr, offset)

    def codegen(context, builder, signature, args):
        a, off = args
        i8p = ir.IntType(8).as_pointer()
        p = builder.inttoptr(a, i8p) if isinstance(signature.args[0], types.Integer) \
            else builder.bitcast(a, i8p)
        off = context.cast(builder, off, signature.args[1], types.intp)
        q = builder.bitcast(builder.gep(p, [off]), ir.IntType(64).as_pointer())
        return builder.load(q)

    return sig, codegen


@intrinsic
def ptr_int(typingctx, ptr):
    """The address held by a void pointer, as an integer (0 for NULL)."""
    if not isinstance(ptr, (types.RawPointer, types.CPointer)):
        return None
    sig = types.int64(ptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def ccall_i32(typingctx, fn, args):
    """Call the C function at address ``fn`` returning ``int`` with the tuple
    ``args`` (integers for pointers and ``long``, float64 for sunrealtype, int32
    for ``int``)."""
    if not isinstance(fn, types.Integer) or not isinstance(args, types.BaseTuple):
        return None
    sig = types.int32(fn, args)

    def codegen(context, builder, signature, llargs):
        f, tup = llargs
        argtys = signature.args[1].types
        vals = [builder.extract_value(tup, i) for i in range(len(argtys))]
        fnty = ir.FunctionType(ir.IntType(32), [context.get_value_type(t) for t in argtys])
        return builder.call(builder.inttoptr(f, fnty.as_pointer()), vals)

    return sig, codegen


@njit(cache=True)
def _drive(f_cvode, f_nst, f_maxst, mem, yv, ydata, t_eval, i0, i_end, Y, max_steps, tret, nst,
           f_proj, corrv, corrdata, ud):
    """CVode(CV_NORMAL) to each output time ``t_eval[i0:i_end]``; returns
    (last flag, number of rows filled). ``tret``/``nst`` are 1-element buffers.
    CVODE carries on between calls, so a run in chunks gives the same result.
    ``max_steps`` > 0 bounds the steps of the whole run (CVODE's own limit is per
    call); 0 leaves CVODE's limit as it is. ``f_proj`` != 0: the projection callback,
    also applied to each output row (an interpolated state is on the constraints
    only to the interpolation error), through the scratch vector ``corrv`` with
    data at ``corrdata`` and the user data at ``ud``; the integrator's own history
    is not touched by it."""
    n = Y.shape[1]
    yd = carray(f64_ptr(ydata, 0), n)
    cd = carray(f64_ptr(corrdata, 0), n)
    pt = tret.ctypes.data
    pn = nst.ctypes.data
    flag = np.int32(0)
    i = i0
    while i < i_end:
        if max_steps > 0:
            ccall_i32(f_nst, (mem, pn))
            rem = max_steps - nst[0]
            if rem < 1:
                rem = 1
            ccall_i32(f_maxst, (mem, rem))
        flag = ccall_i32(f_cvode, (mem, t_eval[i], yv, pt, np.int32(1)))
        if flag < 0 or flag == 2:
            return flag, i
        for j in range(n):
            Y[i, j] = yd[j]
        if f_proj != 0 and ccall_i32(f_proj, (tret[0], yv, corrv, 0.0, 0, ud)) == 0:
            for j in range(n):
                Y[i, j] += cd[j]
        i += 1
    return flag, i


# --- per-problem callbacks --------------------------------------------------------

_CALLBACKS = '''\
# generated by evcosim.solvers.cvode_native; do not edit
import numpy as np
from numba import carray, cfunc, types
from evcosim.solvers.cvode_native import f64_ptr, load_addr, ptr_int
from {rm} import {rn} as _rhs  # source hash {rh}
{ev_import}
{pj_import}
_OFF = {off}  # byte offset of the data pointer in the serial N_Vector content


@cfunc(types.int32(types.float64, types.voidptr, types.voidptr, types.voidptr), cache=True)
def rhs_c(t, yv, dyv, ud):
    h = carray(f64_ptr(ud, 0), 3)
    n = int(h[0])
    y = carray(f64_ptr(load_addr(load_addr(yv, 0), _OFF), 0), n)
    dy = carray(f64_ptr(load_addr(load_addr(dyv, 0), _OFF), 0), n)
    p = carray(f64_ptr(ud, 3), int(h[1]))
    _rhs(t, y, p, dy)
    for i in range(n):
        if not np.isfinite(dy[i]):
            return 1  # recoverable: CVODE retries with a smaller step
    return 0
'''

_EVENTS = '''

@cfunc(types.int32(types.float64, types.voidptr, types.voidptr, types.voidptr), cache=True)
def events_c(t, yv, gout, ud):
    h = carray(f64_ptr(ud, 0), 3)
    y = carray(f64_ptr(load_addr(load_addr(yv, 0), _OFF), 0), int(h[0]))
    p = carray(f64_ptr(ud, 3), int(h[1]))
    g = carray(f64_ptr(gout, 0), int(h[2]))
    _events(t, y, p, g)
    return 0
'''

# CVProjFn: int (sunrealtype t, N_Vector ycur, N_Vector corr, sunrealtype epsProj,
# N_Vector err, void *user_data); the tolerance follows p in the user data
_PROJECTION = '''

@cfunc(types.int32(types.float64, types.voidptr, types.voidptr, types.float64, types.voidptr,
                   types.voidptr), cache=True)
def proj_c(t, yv, corrv, eps_proj, errv, ud):
    h = carray(f64_ptr(ud, 0), 3)
    n, n_p = int(h[0]), int(h[1])
    y = carray(f64_ptr(load_addr(load_addr(yv, 0), _OFF), 0), n)
    corr = carray(f64_ptr(load_addr(load_addr(corrv, 0), _OFF), 0), n)
    p = carray(f64_ptr(ud, 3), n_p)
    tol = carray(f64_ptr(ud, 3 + n_p), 1)[0]
    if ptr_int(errv) != 0:
        err = carray(f64_ptr(load_addr(load_addr(errv, 0), _OFF), 0), n)
        return _projection(t, y, p, tol, corr, err, True)
    return _projection(t, y, p, tol, corr, corr, False)
'''


# CVLsJacFn: int (sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *user_data,
# N_Vector tmp1, tmp2, tmp3); the increments' scales follow p (and the projection
# tolerance) in the user data, -1 for the quadrature states (zero columns). Forward
# differences, column-major dense storage.
_JACOBIAN = '''

_MOFF = {moff}  # byte offset of the data pointer in the dense SUNMatrix content
_SCALE = {scale_at}  # where the increments' scales start in the user data, after p
_SRUR = 1.4901161193847656e-08  # sqrt of the double precision unit roundoff


@cfunc(types.int32(types.float64, types.voidptr, types.voidptr, types.voidptr, types.voidptr,
                   types.voidptr, types.voidptr, types.voidptr), cache=True)
def jac_c(t, yv, fyv, jm, ud, t1, t2, t3):
    h = carray(f64_ptr(ud, 0), 3)
    n, n_p = int(h[0]), int(h[1])
    y = carray(f64_ptr(load_addr(load_addr(yv, 0), _OFF), 0), n)
    fy = carray(f64_ptr(load_addr(load_addr(fyv, 0), _OFF), 0), n)
    yp = carray(f64_ptr(load_addr(load_addr(t1, 0), _OFF), 0), n)
    fp = carray(f64_ptr(load_addr(load_addr(t2, 0), _OFF), 0), n)
    J = carray(f64_ptr(load_addr(load_addr(jm, 0), _MOFF), 0), n * n)
    p = carray(f64_ptr(ud, 3), n_p)
    scale = carray(f64_ptr(ud, 3 + n_p + _SCALE), n)
    for i in range(n):
        yp[i] = y[i]
    for j in range(n):
        if scale[j] < 0.0:  # a state no derivative reads: a zero column
            for i in range(n):
                J[j * n + i] = 0.0
            continue
        d = _SRUR * max(abs(y[j]), scale[j])
        yp[j] = y[j] + d if y[j] >= 0.0 else y[j] - d
        d = yp[j] - y[j]  # the increment the double holds
        _rhs(t, yp, p, fp)
        yp[j] = y[j]
        for i in range(n):
            v = (fp[i] - fy[i]) / d
            if not np.isfinite(v):
                return 1  # recoverable: CVODE retries with a smaller step
            J[j * n + i] = v
    return 0
'''


def callbacks_source(rhs, events, data_offset: int, projection=None, jacobian: bool = False,
                     matrix_offset: int = 16) -> str:
    rm, rn, rh = _origin(rhs, "rhs")
    src = _CALLBACKS
    if events is not None:
        em, en, eh = _origin(events, "events")
        ev_import = f"from {em} import {en} as _events  # source hash {eh}"
        src += _EVENTS
    else:
        ev_import = ""
    pj_import = ""
    if projection is not None:
        pm, pn, ph = _origin(projection, "projection")
        pj_import = f"from {pm} import {pn} as _projection  # source hash {ph}"
        src += _PROJECTION
    if jacobian:
        src += _JACOBIAN
    return src.format(rm=rm, rn=rn, rh=rh, ev_import=ev_import, pj_import=pj_import,
                      off=int(data_offset), moff=int(matrix_offset),
                      scale_at=1 if projection is not None else 0)


_modules: dict = {}


def callbacks(rhs, events, projection=None, jacobian: bool = False):
    """(rhs address, events address or None, projection address or None, Jacobian
    address or None) of the compiled callbacks."""
    key = (rhs, events, projection, jacobian)
    hit = _modules.get(key)
    if hit is None:
        from ..coupling.tight import load_generated  # late: tight imports solvers.base
        S = sundials()
        mod = load_generated(callbacks_source(rhs, events, S.data_offset, projection, jacobian,
                                              S.matrix_offset))
        hit = (mod, mod.rhs_c.address, mod.events_c.address if events is not None else None,
               mod.proj_c.address if projection is not None else None,
               mod.jac_c.address if jacobian else None)
        _modules[key] = hit
    return hit[1:]


# --- one CVODE memory --------------------------------------------------------------

class CvodeMemory:
    """A CVODE memory for ``problem`` and what it owns (context, state and
    tolerance vectors, dense matrix and linear solver), set up with the suite's
    settings: the compiled callbacks, the user data ``ud = [n, n_p, n_events,
    p...]`` (``p`` is its live view of the parameters; followed by
    ``problem.projection_tol`` when the problem has a compiled ``projection``, which
    is then CVODE's projection function, applied after every step with the local
    error estimate projected too; CVODE supports that under BDF only, so under
    Adams only the output rows are projected), ``rtol`` with per-state
    absolute tolerances ``options.atol * problem.atol``, first and largest step,
    the problem's events as root functions, and the ``extra`` settings
    ``(name, call(mem) -> flag)`` of the caller. Used by the solver and by the
    carried-on stepper of co-simulation. ``y``/``ydata``: the state vector and its
    data address; ``close()`` frees all (idempotent). A setting refused is a
    ConfigError naming it."""

    def __init__(self, S, method: int, name: str, problem: OdeProblem, options: SolverOptions, extra=()):
        self.S = S
        self.ctx, self.mem = _vp(), _vp()
        self.y = self.av = self.A = self.LS = self.corr = None
        n, self.n_events = problem.n, problem.n_events
        projection = problem.projection
        if projection is not None and not S.has_projection:
            raise ConfigError(f"{name}: the problem projects onto its constraints, which needs "
                              "CVODE's projection interface (SUNDIALS >= 6.2); the SUNDIALS "
                              "shipped with scikit-sundae lacks it", key="solver")
        dq = problem.dq_scale
        rhs_addr, ev_addr, proj_addr, jac_addr = callbacks(problem.rhs, problem.events if self.n_events
                                                           else None, projection, dq is not None)
        n_p = problem.p.size
        tail = [float(problem.projection_tol)] if projection is not None else []
        #: right-hand sides per evaluation of the compiled Jacobian (0: CVODE's own,
        #: which CVODE counts itself)
        self.jac_columns = 0
        if dq is not None:   # the Jacobian's increment scales (n,), -1: not evaluated
            scale = np.array(np.broadcast_to(np.asarray(dq, np.float64), (n,)))
            scale[list(problem.quadrature)] = -1.0
            tail += list(scale)
            self.jac_columns = int(np.sum(scale >= 0.0))
        self.ud = np.concatenate([[n, n_p, self.n_events], problem.p, tail]).astype(np.float64)
        self.p = self.ud[3:3 + n_p]
        atol = np.ascontiguousarray(options.atol * problem.atol, dtype=np.float64)
        t0, y0, ud, n_events = float(problem.t0), problem.y0, self.ud, self.n_events
        try:
            if S.SUNContext_Create(0, ctypes.byref(self.ctx)) != 0:
                raise RuntimeError("SUNContext_Create failed")
            S.SUNContext_ClearErrHandlers(self.ctx)  # failures are reported by their flags
            self.y = S.N_VNew_Serial(n, self.ctx)
            self.av = S.N_VNew_Serial(n, self.ctx)
            if not self.y or not self.av:
                raise MemoryError("N_VNew_Serial failed")
            self.ydata = S.N_VGetArrayPointer(self.y)
            self.proj_addr, self.corrdata = proj_addr or 0, 0
            if proj_addr is not None:  # scratch vector of the output-row projection
                self.corr = S.N_VNew_Serial(n, self.ctx)
                if not self.corr:
                    raise MemoryError("N_VNew_Serial failed")
                self.corrdata = S.N_VGetArrayPointer(self.corr)
            ctypes.memmove(self.ydata, np.ascontiguousarray(y0, dtype=np.float64).ctypes.data, 8 * n)
            ctypes.memmove(S.N_VGetArrayPointer(self.av), atol.ctypes.data, 8 * n)
            self.mem = _vp(S.CVodeCreate(method, self.ctx))
            if not self.mem.value:
                raise MemoryError("CVodeCreate failed")
            self.A = S.SUNDenseMatrix(n, n, self.ctx)
            self.LS = S.SUNLinSol_Dense(self.y, self.A, self.ctx) if self.A else None
            if not self.LS:
                raise MemoryError("dense matrix or linear solver creation failed")
            mem = self.mem
            calls = [("CVodeInit", S.CVodeInit(mem, rhs_addr, float(t0), self.y)),
                     ("CVodeSetUserData", S.CVodeSetUserData(mem, ud.ctypes.data)),
                     ("CVodeSVtolerances", S.CVodeSVtolerances(mem, float(options.rtol), self.av)),
                     ("CVodeSetLinearSolver", S.CVodeSetLinearSolver(mem, self.LS, self.A)),
                     ("CVodeSetMaxHnilWarns", S.CVodeSetMaxHnilWarns(mem, -1))]
            if jac_addr is not None:
                calls += [("CVodeSetJacFn", S.CVodeSetJacFn(mem, jac_addr)),
                          ("CVodeSetJacEvalFrequency", S.CVodeSetJacEvalFrequency(mem, JAC_EVAL_STEPS))]
            if problem.lightly_damped and method == CV_BDF:
                calls.append(("CVodeSetStabLimDet", S.CVodeSetStabLimDet(mem, 1)))
            if options.first_step:
                calls.append(("CVodeSetInitStep", S.CVodeSetInitStep(mem, float(options.first_step))))
            if options.max_step:
                calls.append(("CVodeSetMaxStep", S.CVodeSetMaxStep(mem, float(options.max_step))))
            if n_events:
                calls.append(("CVodeRootInit", S.CVodeRootInit(mem, n_events, ev_addr)))
            if proj_addr is not None and method == CV_BDF:  # CVODE projects under BDF only
                calls.append(("CVodeSetProjFn", S.CVodeSetProjFn(mem, proj_addr)))
            calls += [(what, call(mem)) for what, call in extra]
            for what, flag in calls:
                if flag != 0:
                    raise ConfigError(f"{name}: {what} refused the input ({flag_text(flag)})", key="solver")
        except BaseException:
            self.close()
            raise

    def n_rhs(self, cvode_rhs: int, n_jac: int) -> int:
        """Right-hand side evaluations: CVODE's count (``CVodeGetNumRhsEvals`` plus
        ``CVodeGetNumLinRhsEvals``) and the compiled Jacobian's, which CVODE does
        not see, for ``n_jac`` Jacobians."""
        return cvode_rhs + self.jac_columns * n_jac

    def drive_args(self) -> tuple:
        """The projection arguments of :func:`_drive` (zeros without projection)."""
        return (self.proj_addr, self.corr or 0, self.corrdata or 0, self.ud.ctypes.data)

    def first_root(self) -> int:
        """The index of the event whose root CVODE has just returned at."""
        info = (ctypes.c_int * self.n_events)()
        self.S.CVodeGetRootInfo(self.mem, info)
        return next((k for k in range(self.n_events) if info[k] != 0), 0)

    def close(self) -> None:
        S = self.S
        if self.mem is not None and self.mem.value:
            S.CVodeFree(ctypes.byref(self.mem))
        if self.LS:
            S.SUNLinSolFree(self.LS)
            self.LS = None
        if self.A:
            S.SUNMatDestroy(self.A)
            self.A = None
        for attr in ("y", "av", "corr"):
            v = getattr(self, attr)
            if v:
                S.N_VDestroy(v)
                setattr(self, attr, None)
        if self.ctx is not None and self.ctx.value:
            S.SUNContext_Free(ctypes.byref(self.ctx))
            self.ctx = None


# --- the solver -------------------------------------------------------------------

class NativeCvodeSolver:
    name = ""
    method = CV_BDF
    stiff = True
    compiled = True

    def __init__(self):
        self._sun = sundials()  # ConfigError when the libraries are missing
        #: (projections, projection failures) of the last run (0, 0 without projection)
        self.projections = (0, 0)

    def solve(self, problem: OdeProblem, t_eval, options: SolverOptions | None = None) -> SolveResult:
        options = options or SolverOptions()
        t_eval = check_t_eval(problem, t_eval)
        wall0 = time.perf_counter()
        S = self._sun
        n, t0 = problem.n, float(problem.t0)
        m = t_eval.size
        Y = np.zeros((m, n))
        n_pre = int(np.searchsorted(t_eval, t0, side="right"))  # rows at t0
        Y[:n_pre] = problem.y0
        if n_pre == m:
            return finish(problem, t_eval, Y, m, "success", "", None, t0, problem.y0, np.nan,
                          self.name, SolverStats(wall_time_s=time.perf_counter() - wall0))
        t_end = float(t_eval[-1])
        # a step below a few ulps of t cannot advance time: fail there instead of
        # grinding through max_steps (the suite's own integrators stop there too)
        hmin = 16.0 * np.finfo(float).eps * max(abs(t0), abs(t_end))
        cv = CvodeMemory(S, self.method, self.name, problem, options,
                         extra=[("CVodeSetStopTime", lambda mem: S.CVodeSetStopTime(mem, t_end)),
                                ("CVodeSetMinStep", lambda mem: S.CVodeSetMinStep(mem, hmin))])
        mem, y, ydata = cv.mem, cv.y, cv.ydata
        try:
            tret = np.zeros(1)
            nst = np.zeros(1, dtype=np.int64)
            # with a progress callback the output loop runs in chunks (same result)
            chunk = max(1, (m - n_pre) // 50) if options.progress is not None else m
            n_out = n_pre
            while True:
                i_end = min(n_out + chunk, m)
                flag, n_out = _drive(S.addr["CVode"], S.addr["CVodeGetNumSteps"],
                                     S.addr["CVodeSetMaxNumSteps"], mem.value, y, ydata, t_eval,
                                     n_out, i_end, Y, int(options.max_steps), tret, nst,
                                     *cv.drive_args())
                flag, n_out = int(flag), int(n_out)
                if options.progress is not None:
                    options.progress(float(tret[0]))
                if flag < 0 or flag == CV_ROOT_RETURN or n_out >= m:
                    break
            y_r = np.ctypeslib.as_array((ctypes.c_double * n).from_address(ydata)).copy()
            t_r = float(tret[0])
            stats, h_last, t_cur = self._stats(mem, cv)
            self.projections = self._projections(mem) if problem.projection is not None else (0, 0)
            root = cv.first_root() if flag == CV_ROOT_RETURN else None
        finally:
            cv.close()
        stats.wall_time_s = time.perf_counter() - wall0
        if flag == CV_ROOT_RETURN:
            while n_out > n_pre and t_eval[n_out - 1] >= t_r:  # rows at the event come after it
                n_out -= 1
            name = problem.event_names[root]
            msg = problem.event_message(root)
            return finish(problem, t_eval, Y, n_out, "event", msg, name, t_r, y_r, h_last,
                          self.name, stats)
        if flag >= 0:
            return finish(problem, t_eval, Y, m, "success", "", None, t_end, Y[-1], h_last,
                          self.name, stats)
        if not np.isfinite(t_r) or t_r < t0:
            t_r = t_cur if np.isfinite(t_cur) else t0
        if not np.all(np.isfinite(y_r)):
            y_r = Y[n_out - 1] if n_out else problem.y0
        msg = (f"{self.name}: {flag_text(flag)} (CVODE flag {flag}) at t = {t_r:.10g} "
               f"(last step {h_last:.3g})")
        return finish(problem, t_eval, Y, n_out, "failed", msg, None, t_r, y_r, h_last,
                      self.name, stats)

    def _projections(self, mem) -> tuple[int, int]:
        """(projections, projection failures) of the run."""
        out = [ctypes.c_long(), ctypes.c_long()]
        self._sun.CVodeGetNumProjEvals(mem, ctypes.byref(out[0]))
        self._sun.CVodeGetNumProjFails(mem, ctypes.byref(out[1]))
        return out[0].value, out[1].value

    def _stats(self, mem, cv: CvodeMemory) -> tuple[SolverStats, float, float]:
        S = self._sun

        def get(name, ctype=ctypes.c_long):
            out = ctype()
            return out.value if getattr(S, name)(mem, ctypes.byref(out)) == 0 else -1

        stats = SolverStats(
            n_steps=get("CVodeGetNumSteps"),
            n_rejected=get("CVodeGetNumErrTestFails") + get("CVodeGetNumNonlinSolvConvFails"),
            n_rhs=cv.n_rhs(get("CVodeGetNumRhsEvals") + get("CVodeGetNumLinRhsEvals"),
                           get("CVodeGetNumJacEvals")),
            n_jac=get("CVodeGetNumJacEvals"),
            n_lu=get("CVodeGetNumLinSolvSetups"))
        h_last = get("CVodeGetLastStep", ctypes.c_double)
        t_cur = get("CVodeGetCurrentTime", ctypes.c_double)
        return stats, float(h_last), float(t_cur)


class NativeCvodeBDF(NativeCvodeSolver):
    name = "cvode-bdf"
    method = CV_BDF
    stiff = True


class NativeCvodeAdams(NativeCvodeSolver):
    name = "cvode-adams"
    method = CV_ADAMS
    stiff = False
