"""Integrators that advance in pieces: the stepping interface used by co-simulation.

A co-simulation unit advances its subsystem from one communication point to the
next, many times per run. Restarting an integrator at every point throws away its
step size and history; CVODE can instead be *carried on*: its memory is kept,
``CVode`` is simply called again with the next stop time, and the model's
parameters (which hold the unit's input polynomials) are changed in place between
calls, because the compiled right-hand side reads them through CVODE's user data.
Where an input jumps (a new extrapolation polynomial does not in general join the
previous one), the history is no longer valid and the integrator is restarted
cleanly with ``CVodeReInit`` (order 1, new first step), keeping the memory and
the linear solver.

    st = make_stepper("cvode-bdf", problem, options)
    st.p[k] = ...                   # change inputs (parameters) in place
    st.reinit(t, y)                 # restart cleanly at (t, y): after a jump or a rollback
    flag = st.advance(t_out, t_stop)  # integrate to t_out, never past t_stop
    st.t, st.y                      # time reached, state there (a view: copy to keep)

``advance`` returns :data:`OK`, :data:`EVENT` (a stop event of the problem fired at
``st.t``; ``st.event`` is its index) or :data:`FAILED` (``st.message`` says why).

Two implementations:

* :class:`CvodeStepper` (``cvode-bdf``, ``cvode-adams``): one CVODE memory for the
  whole run, the same SUNDIALS libraries and compiled callbacks as
  :mod:`evcosim.solvers.cvode_native`.
* :class:`RestartStepper` (every other registered integrator): each ``advance``
  is a fresh ``solve`` from ``(t, y)`` to ``t_out``. Correct for any integrator,
  but every call restarts it. A fixed-step method (rk4) without a step ``h``
  takes one step per call, like a co-simulation unit whose step is its
  communication step (then the unit's rate sets its accuracy).
"""

from __future__ import annotations

import ctypes

import numpy as np

from .base import OdeProblem, SolverOptions, SolverStats

OK, EVENT, FAILED = 0, 1, -1

#: CVODE's counters read into the statistics: steps, error-test and nonlinear
#: failures (rejected), rhs and linear-solver rhs evaluations, Jacobians, LU setups
COUNTERS = ("CVodeGetNumSteps", "CVodeGetNumErrTestFails", "CVodeGetNumNonlinSolvConvFails",
            "CVodeGetNumRhsEvals", "CVodeGetNumLinRhsEvals", "CVodeGetNumJacEvals",
            "CVodeGetNumLinSolvSetups")



class CvodeStepper:
    """CVODE kept alive across calls.

    Parameters
    ----------
    problem : OdeProblem; its ``p`` is copied into the user data, and
        :attr:`p` (n_p,) is the live view the callbacks read.
    options : SolverOptions (rtol, atol, first_step, max_step, max_steps).
    method : "cvode-bdf" or "cvode-adams".
    """

    def __init__(self, problem: OdeProblem, options: SolverOptions | None = None,
                 method: str = "cvode-bdf"):
        from . import cvode_native as cn

        options = options or SolverOptions()
        self.name = method
        self._S = S = cn.sundials()
        self._flag_text = cn.flag_text
        self._ROOT = cn.CV_ROOT_RETURN
        n = problem.n
        self.n = n
        self._problem = problem
        self.t = float(problem.t0)
        max_steps = int(min(options.max_steps, 2**31 - 1))
        self._cv = cn.CvodeMemory(S, cn.CV_BDF if method == "cvode-bdf" else cn.CV_ADAMS, method, problem,
                                  options, extra=[("CVodeSetMaxNumSteps",
                                                   lambda mem: S.CVodeSetMaxNumSteps(mem, max_steps))])
        self._ud, self.p = self._cv.ud, self._cv.p
        self._mem, self._yv, self._ydata = self._cv.mem, self._cv.y, self._cv.ydata
        self.y = np.ctypeslib.as_array((ctypes.c_double * n).from_address(self._ydata))
        self._tret = ctypes.c_double(self.t)
        self._cvode = S.CVode
        self._set_stop = S.CVodeSetStopTime
        self.n_reinit = 0
        self._acc = [0, 0, 0, 0, 0]
        self._long = ctypes.c_long()
        self._tbuf = np.zeros(1)
        self._nbuf = np.zeros(1, dtype=np.int64)
        self.event: int | None = None
        self.message = ""

    def reinit(self, t: float, y=None) -> None:
        """Restart cleanly at ``t`` from ``y`` (default: the current state)."""
        if y is not None:
            self.y[:] = y
        acc = self._counts()  # CVodeReInit zeroes the counters: book them first
        for k in range(5):
            self._acc[k] += acc[k]
        flag = self._S.CVodeReInit(self._mem, float(t), self._yv)
        if flag != 0:
            raise RuntimeError(f"CVodeReInit: {self._flag_text(flag)}")
        self.t = float(t)
        self.n_reinit += 1

    def advance(self, t_out: float, t_stop: float | None = None) -> int:
        t_stop = t_out if t_stop is None else t_stop
        self._set_stop(self._mem, float(t_stop))
        flag = self._cvode(self._mem, float(t_out), self._yv, ctypes.byref(self._tret), 1)
        self.t = self._tret.value
        return self._result(flag)

    def _counts(self) -> list:
        S, mem, out = self._S, self._mem, self._long
        vals = []
        for name in COUNTERS:
            vals.append(out.value if getattr(S, name)(mem, ctypes.byref(out)) == 0 else 0)
        return [vals[0], vals[1] + vals[2], vals[3] + vals[4], vals[5], vals[6]]

    def advance_to_each(self, t_outs, i0: int, i1: int, Y, t_stop: float) -> tuple[int, int]:
        """Integrate through ``t_outs[i0:i1]`` (never past ``t_stop``), the state at
        each into ``Y[i]``, in one compiled loop; returns (flag, rows filled up to)."""
        from .cvode_native import _drive
        self._set_stop(self._mem, float(t_stop))
        S = self._S
        flag, i = _drive(S.addr["CVode"], S.addr["CVodeGetNumSteps"], S.addr["CVodeSetMaxNumSteps"],
                         self._mem.value, self._yv, self._ydata, t_outs, i0, i1, Y, 0,
                         self._tbuf, self._nbuf, *self._cv.drive_args())
        self.t = float(self._tbuf[0])
        return self._result(int(flag)), int(i)

    def _result(self, flag: int) -> int:
        """OK, EVENT (``event``, ``message`` set) or FAILED (``message``) for a CVode flag."""
        if flag == self._ROOT:
            self.event = self._cv.first_root()
            self.message = self._problem.event_message(self.event)
            return EVENT
        if flag < 0:
            self.message = f"{self.name}: {self._flag_text(flag)} at t = {self.t:.10g}"
            return FAILED
        return OK

    def stats(self) -> SolverStats:
        """Counts over the whole run (restarts included)."""
        c = [a + b for a, b in zip(self._acc, self._counts())]
        return SolverStats(n_steps=c[0], n_rejected=c[1], n_rhs=self._cv.n_rhs(c[2], c[3]), n_jac=c[3],
                           n_lu=c[4])

    def close(self) -> None:
        if getattr(self, "_cv", None) is not None:
            self.y = self.y.copy()  # the view dies with the vector
            self._cv.close()
            self._cv = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass


class RestartStepper:
    """Any registered integrator, restarted from ``(t, y)`` at every ``advance``."""

    def __init__(self, problem: OdeProblem, options: SolverOptions | None = None,
                 method: str = "rk45"):
        from .registry import get_solver

        self.name = method
        self._solver = get_solver(method)
        self._problem = problem
        self._options = options or SolverOptions()
        self.p = problem.p
        self.y = problem.y0.copy()
        self.t = float(problem.t0)
        self.n_reinit = 0
        self.event: int | None = None
        self.message = ""
        self._stats = SolverStats()

    def reinit(self, t: float, y=None) -> None:
        if y is not None:
            self.y[:] = y
        self.t = float(t)
        self.n_reinit += 1

    def advance(self, t_out: float, t_stop: float | None = None) -> int:
        from dataclasses import replace

        pb = replace(self._problem, y0=self.y.copy(), t0=self.t, p=self.p)
        opts = self._options
        if getattr(self._solver, "fixed", False) and (not opts.h or opts.h > t_out - self.t):
            opts = replace(opts, h=t_out - self.t)  # one step per call unless h is smaller
        sol = self._solver.solve(pb, np.array([t_out]), opts)
        for k, v in sol.stats.as_dict().items():
            setattr(self._stats, k, getattr(self._stats, k) + v)
        self.t = float(sol.t_reached) if np.isfinite(sol.t_reached) else float(sol.t[-1])
        self.y[:] = sol.y[-1]
        if sol.status == "event":
            self.event = list(self._problem.event_names).index(sol.event)
            self.message = sol.message
            return EVENT
        if sol.status == "failed":
            self.message = sol.message
            return FAILED
        return OK

    def stats(self) -> SolverStats:
        return self._stats

    def close(self) -> None:
        pass


class NullStepper:
    """A problem without states (a stateless unit): time only advances."""

    def __init__(self, problem: OdeProblem, options=None, method: str = ""):
        self.name = method
        self.p = problem.p
        self.y = np.zeros(0)
        self.t = float(problem.t0)
        self.n_reinit = 0
        self.event: int | None = None
        self.message = ""

    def reinit(self, t: float, y=None) -> None:
        self.t = float(t)

    def advance(self, t_out: float, t_stop: float | None = None) -> int:
        self.t = float(t_out)
        return OK

    def stats(self) -> SolverStats:
        return SolverStats()

    def close(self) -> None:
        pass


#: integrators that can be carried on across calls
CARRIED = {"cvode-bdf": CvodeStepper, "cvode-adams": CvodeStepper}


def make_stepper(method: str, problem: OdeProblem, options: SolverOptions | None = None):
    """A stepper for ``method``: CVODE carried on, any other registry solver restarted."""
    cls = NullStepper if problem.n == 0 else CARRIED.get(method, RestartStepper)
    return cls(problem, options, method=method)
