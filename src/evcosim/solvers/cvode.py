"""SUNDIALS CVODE through scikit-sundae (``cvode-bdf-py``, ``cvode-adams-py``).

CVODE (Hindmarsh et al., "SUNDIALS: Suite of nonlinear and differential/algebraic
equation solvers", ACM TOMS 31, 2005; Gardner et al., ACM TOMS 48, 2022) in
variable-order, variable-step fixed-leading-coefficient form: BDF of orders 1-5
(stiff; MATLAB's ode15s family) or Adams-Moulton of orders 1-12 (non-stiff;
ode113's family), Newton iteration with a dense direct linear solver and an
internal difference-quotient Jacobian.

The whole run is one ``solve`` call over ``[t0, t_eval...]`` (CVODE's own
interpolation of the method's order gives the output rows), with per-state
absolute tolerances ``options.atol * problem.atol``, ``max_num_steps`` raised to
``options.max_steps`` and the problem's events as terminal root functions.

Statistics: right-hand side evaluations are counted at the call (so they
include the Jacobian's difference quotients). Steps, rejections (error-test plus
convergence failures), linear-solver setups (one LU each) and the last step size
are read from the CVODE memory with the SUNDIALS getter functions; scikit-sundae
does not expose that memory, so its address is taken from the wrapper object
and accepted only if the counters read through it agree with the ones the
wrapper reports (otherwise the fields stay -1). ``problem.project`` is not
applied: CVODE keeps its own history, and restarting it after every step would
defeat the one-call design. Nor is ``problem.projection``: scikit-sundae's interface
does not expose CVODE's projection (``CVodeSetProjFn``); the compiled path
(:mod:`.cvode_native`) applies it.

The registry's ``cvode-bdf``/``cvode-adams`` are the same integrator driven from
compiled callbacks (:mod:`evcosim.solvers.cvode_native`); this module is the
plain scikit-sundae path (a Python call per right-hand side), kept as the
reference the compiled path is checked against.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from ._compiled import check_t_eval, finish
from .base import OdeProblem, SolveResult, SolverOptions, SolverStats

def _getter(S, mem, name, ctype=ctypes.c_long):
    out = ctype()
    flag = getattr(S, name)(mem, ctypes.byref(out))
    return out.value if flag == 0 else None


def cvode_counters(solver, nfev: int, njev: int) -> dict | None:
    """Steps, failures, setups and last step read from the CVODE memory, or None.

    The inner Cython object holds the ``void*`` CVODE memory followed by its
    SUNContext; the memory record starts with that context. A candidate slot is
    accepted only if that holds and its rhs/Jacobian counters equal the
    wrapper's ``nfev``/``njev``."""
    from .cvode_native import available, sundials  # the libraries, loaded once
    inner = getattr(solver, "_CVODE__CVODE", None)
    if inner is None or not available():
        return None
    lib = sundials()
    nslots = type(inner).__basicsize__ // ctypes.sizeof(ctypes.c_void_p)
    slots = (ctypes.c_void_p * nslots).from_address(id(inner))
    for i in range(2, nslots - 1):
        v, nxt = slots[i], slots[i + 1]
        if not v or not nxt or ctypes.c_void_p.from_address(v).value != nxt:
            continue
        mem = ctypes.c_void_p(v)
        if _getter(lib, mem, "CVodeGetNumRhsEvals") != nfev or \
                _getter(lib, mem, "CVodeGetNumJacEvals") != njev:
            continue
        netf = _getter(lib, mem, "CVodeGetNumErrTestFails") or 0
        ncf = _getter(lib, mem, "CVodeGetNumNonlinSolvConvFails") or 0
        return dict(n_steps=_getter(lib, mem, "CVodeGetNumSteps"), n_rejected=netf + ncf,
                    n_lu=_getter(lib, mem, "CVodeGetNumLinSolvSetups"),
                    h_last=_getter(lib, mem, "CVodeGetLastStep", ctypes.c_double))
    return None


class CvodeSolver:
    name = ""
    method = "BDF"
    stiff = True
    compiled = False

    def solve(self, problem: OdeProblem, t_eval, options: SolverOptions | None = None) -> SolveResult:
        from sksundae.cvode import CVODE

        options = options or SolverOptions()
        t_eval = check_t_eval(problem, t_eval)
        wall0 = time.perf_counter()
        rhs, p, n, t0 = problem.rhs, problem.p, problem.n, float(problem.t0)
        count = [0]

        def f(t, y, yp):
            count[0] += 1
            rhs(t, y, p, yp)

        kw = dict(method=self.method, rtol=float(options.rtol),
                  atol=np.ascontiguousarray(options.atol * problem.atol, dtype=float),
                  max_num_steps=int(min(options.max_steps, 2**31 - 1)))
        if options.first_step:
            kw["first_step"] = float(options.first_step)
        # a floor on h turns a stalled run (non-finite rhs ahead) into a prompt failure
        t_span_end = float(t_eval[-1])
        kw["min_step"] = 16 * np.finfo(float).eps * max(abs(t0), abs(t_span_end))
        kw["max_step"] = float(options.max_step) if options.max_step else 1e300
        ne = problem.n_events
        if ne:
            ev = problem.events

            def g(t, y, out):
                ev(t, y, p, out)

            g.terminal = [True] * ne
            g.direction = [0] * ne
            kw.update(eventsfn=g, num_events=ne)
        m = t_eval.size
        Y = np.zeros((m, n))
        n_pre = int(np.searchsorted(t_eval, t0, side="right"))  # rows at t0
        Y[:n_pre] = problem.y0
        stats = SolverStats()
        if n_pre == m:
            stats.wall_time_s = time.perf_counter() - wall0
            return finish(problem, t_eval, Y, m, "success", "", None, t0, problem.y0, np.nan,
                          self.name, stats)
        # CVODE wants strictly increasing times: solve at the distinct ones
        tu, inv = np.unique(t_eval[n_pre:], return_inverse=True)
        if tu.size == 1:  # a 2-point span would output every internal step
            tspan = np.array([t0, 0.5 * (t0 + tu[0]), tu[0]])
            row_of = np.array([2])
        else:
            tspan = np.concatenate([[t0], tu])
            row_of = np.arange(1, tspan.size)
        solver = CVODE(f, **kw)
        try:
            sol = solver.solve(tspan, problem.y0.copy())
        except Exception as e:  # never raise for a failed integration
            stats.n_rhs = count[0]
            stats.wall_time_s = time.perf_counter() - wall0
            return finish(problem, t_eval, Y, n_pre, "failed", f"{self.name}: {e}", None, t0,
                          problem.y0, np.nan, self.name, stats)
        wall = time.perf_counter() - wall0
        info = cvode_counters(solver, int(sol.nfev), int(sol.njev)) or {}
        stats = SolverStats(n_steps=info.get("n_steps", -1), n_rejected=info.get("n_rejected", -1),
                            n_rhs=count[0], n_jac=int(sol.njev), n_lu=info.get("n_lu", -1),
                            wall_time_s=wall)
        h_last = info.get("h_last", np.nan)
        ts, ys = np.asarray(sol.t), np.asarray(sol.y).reshape(-1, n)
        # rows of ts matching the requested span (event/failure rows come after)
        n_span = 0
        while n_span < ts.size and n_span < tspan.size and ts[n_span] == tspan[n_span]:
            n_span += 1
        reached = int(np.count_nonzero(row_of < n_span))  # distinct times reached
        n_got = int(np.count_nonzero(inv < reached))  # inv is non-decreasing: a prefix
        n_out = n_pre + n_got
        Y[n_pre:n_out] = ys[row_of[inv[:n_got]]]
        status_event = ne and sol.t_events is not None and len(sol.t_events) > 0 and sol.success
        if status_event:
            te = float(sol.t_events[-1])
            ye = np.asarray(sol.y_events).reshape(-1, n)[-1]
            k = int(np.flatnonzero(np.asarray(sol.i_events).reshape(-1, ne)[-1])[0])
            # rows exactly at the event time belong after it: drop them
            while n_out > n_pre and t_eval[n_out - 1] >= te:
                n_out -= 1
            msg = problem.event_message(k)
            return finish(problem, t_eval, Y, n_out, "event", msg, problem.event_names[k], te, ye,
                          h_last, self.name, stats)
        if sol.success and n_out == m:
            return finish(problem, t_eval, Y, m, "success", "", None, float(t_eval[-1]), Y[-1],
                          h_last, self.name, stats)
        t_r = float(ts[-1]) if ts.size else t0
        y_r = ys[-1] if ts.size else problem.y0
        if not np.all(np.isfinite(y_r)):
            y_r = Y[n_out - 1] if n_out else problem.y0
        return finish(problem, t_eval, Y, n_out, "failed",
                      f"{self.name}: {sol.message} (CVODE status {sol.status}) at t = {t_r:.10g}",
                      None, t_r, y_r, h_last, self.name, stats)


class CvodeBDF(CvodeSolver):
    name = "cvode-bdf-py"
    method = "BDF"
    stiff = True


class CvodeAdams(CvodeSolver):
    name = "cvode-adams-py"
    method = "Adams"
    stiff = False
