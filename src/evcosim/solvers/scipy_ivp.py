"""SciPy integrators (``rk45``, ``rk23``, ``dop853``, ``radau``, ``bdf``, ``lsoda``).

The ``scipy.integrate`` step objects are driven one step at a time, so that
events, dense output, projection and the failure report work the same way as in
the suite's own integrators:

* rk45: Dormand-Prince 5(4) (Dormand & Prince, J. Comp. Appl. Math. 6, 1980),
  quartic dense output; MATLAB's ode45.
* rk23: Bogacki-Shampine 3(2) (Appl. Math. Lett. 2, 1989), cubic dense output;
  MATLAB's ode23.
* dop853: Dormand-Prince 8(5,3) (Hairer, Norsett & Wanner, *Solving ODEs I*,
  sec. II.10), seventh-order dense output.
* radau: Radau IIA, 3 stages, order 5 (Hairer & Wanner, *Solving ODEs II*, sec.
  IV.8), collocation polynomial dense output.
* bdf: variable-order (1-5) BDF/NDF in quasi-constant step form (Shampine &
  Reichelt 1997, the formulas of MATLAB's ode15s), interpolating polynomial.
* lsoda: ODEPACK LSODA (Petzold, SIAM J. Sci. Stat. Comput. 4, 1983), switching
  between Adams (orders 1-12) and BDF (1-5) on detected stiffness.

Statistics: right-hand side evaluations are counted at the call (finite-
difference Jacobian columns included), Jacobians and LU factorisations come from
the step object. SciPy does not report rejected steps: for the explicit RK
methods they are recovered exactly (every attempt costs ``n_stages``
evaluations); for bdf too (every evaluation of an attempt, Newton iterations and
Jacobian columns, is at that attempt's new time, so each change of the time
between calls within one step is one rejected attempt) and for radau (each
attempt's Newton sweeps evaluate f at its own collocation times t + c_i h). For
lsoda the bdf rule is applied (its corrector and Jacobian evaluations are at the
attempted time too); that is inferred from ODEPACK's structure, as LSODA keeps
its failure counters to itself. Projection is applied after each accepted step for the RK
methods, radau and bdf (state, and the stored derivative or difference array,
replaced); lsoda keeps its own state and ignores it. Events are located by
bisection on the method's dense output.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau

try:
    from scipy.integrate._ivp.radau import C as RADAU_C  # collocation nodes
except ImportError:  # pragma: no cover - the nodes are fixed by the method
    RADAU_C = np.array([(4 - 6 ** 0.5) / 10, (4 + 6 ** 0.5) / 10, 1.0])

from ._compiled import check_t_eval, finish
from .base import OdeProblem, SolveResult, SolverOptions, SolverStats


def locate_event(sol, ev, t0, t1, g0, g1):
    """Earliest sign change of the event vector over [t0, t1] by bisection on the
    interpolant ``sol``; returns (k, te) or (-1, None)."""
    best_k, best_t = -1, None
    for k in range(g0.size):
        a, b = g0[k], g1[k]
        if not ((a < 0 <= b) or (a > 0 >= b)):
            continue
        lo, hi, glo = t0, t1, a
        tol = 1e-12 * max(abs(t0), abs(t1 - t0)) + 1e-300
        for _ in range(200):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            gm = ev(mid, sol(mid))[k]
            if (glo < 0 <= gm) or (glo > 0 >= gm):
                hi = mid
            else:
                lo, glo = mid, gm
        if best_k < 0 or hi < best_t:
            best_k, best_t = k, hi
    return best_k, best_t


def radau_rejections(calls, t):
    """Rejected attempts of one Radau step from the times of its f evaluations.

    Every Newton sweep of an attempt with step h evaluates f at t + c_1 h, t + c_2 h,
    t + c_3 h in turn (other evaluations are at t or at the accepted t_new); the
    number of distinct h found in such pairs, less one, is the number of rejections
    (a Newton failure halves h, an error-test failure shrinks it)."""
    hs = []
    for a, b in zip(calls, calls[1:]):
        h = (a - t) / RADAU_C[0]
        if h <= 0 or abs((b - t) - RADAU_C[1] * h) > 1e-9 * h:
            continue
        if not hs or abs(h - hs[-1]) > 1e-9 * h:
            hs.append(h)
    return max(0, len(hs) - 1)


class ScipySolver:
    name = ""
    stiff = False
    compiled = False
    cls = None
    explicit_rk = False

    def solve(self, problem: OdeProblem, t_eval, options: SolverOptions | None = None) -> SolveResult:
        options = options or SolverOptions()
        t_eval = check_t_eval(problem, t_eval)
        wall0 = time.perf_counter()
        rhs, p, n = problem.rhs, problem.p, problem.n
        count = [0]

        calls = [] if self.name in ("bdf", "radau", "lsoda") else None  # times in one step

        def fun(t, y):
            count[0] += 1
            if calls is not None:
                calls.append(t)
            dy = np.empty(n)
            rhs(t, y, p, dy)
            return dy

        ev = problem.g() if problem.events is not None else None
        t0, t_end = float(problem.t0), float(t_eval[-1])
        y = problem.y0.copy()
        m = t_eval.size
        Y = np.zeros((m, n))
        i_out = 0
        while i_out < m and t_eval[i_out] <= t0:
            Y[i_out] = y
            i_out += 1
        stats = SolverStats()
        jac_lu = [0, 0]  # of step objects replaced after a breakdown

        def done(status, msg="", event=None, t_r=t0, y_r=y, h_last=np.nan, solver=None):
            stats.n_jac, stats.n_lu = jac_lu
            if solver is not None:
                stats.n_jac += int(getattr(solver, "njev", 0) or 0)
                stats.n_lu += int(getattr(solver, "nlu", 0) or 0)
            stats.n_rhs = count[0]
            stats.wall_time_s = time.perf_counter() - wall0
            return finish(problem, t_eval, Y, i_out, status, msg, event, t_r, y_r, h_last,
                          self.name, stats)

        if t_end <= t0:
            return done("success", t_r=t0)
        kw = dict(rtol=options.rtol, atol=options.atol * problem.atol)
        if options.first_step:
            kw["first_step"] = options.first_step
        if options.max_step:
            kw["max_step"] = options.max_step
        try:
            with np.errstate(all="ignore"):
                solver = self.cls(fun, t0, y, t_end, **kw)
        except Exception as e:  # e.g. a non-finite first derivative
            return done("failed", f"{self.name}: could not start: {e}")
        g_prev = ev(t0, y) if ev is not None else None
        project = problem.project if self.name != "lsoda" else None
        h_last = np.nan
        h_restart = None
        progress = options.progress
        while solver.status == "running":
            if progress is not None:
                progress(solver.t)
            if stats.n_steps >= options.max_steps:
                return done("failed", f"{self.name}: maximum number of steps exceeded at t = "
                            f"{solver.t:.10g}", t_r=solver.t, y_r=solver.y, h_last=h_last,
                            solver=solver)
            t_old = solver.t
            planned = getattr(solver, "h_abs", None)
            c0 = count[0]
            if calls is not None:
                calls.clear()
            with np.errstate(all="ignore"):
                try:
                    msg = solver.step()
                    crashed = None
                except Exception as e:  # LinAlgError and the like: a failed run, not a crash
                    msg = crashed = f"{type(e).__name__}: {e}"
            bad = crashed is not None or (solver.status != "failed"
                                          and not np.all(np.isfinite(solver.y)))
            if bad:
                # a step object hit non-finite values (e.g. the Jacobian's LU): restart it
                # from the last accepted point with a smaller first step, counted as one
                # rejection, until the step size underflows
                stats.n_rejected += 1
                if h_restart is None:
                    h_restart = planned if planned else (h_last if h_last == h_last else
                                                         1e-3 * (t_end - t0))
                h_restart = h_try = 0.1 * min(h_restart, planned or np.inf)
                jac_lu[0] += int(getattr(solver, "njev", 0) or 0)
                jac_lu[1] += int(getattr(solver, "nlu", 0) or 0)
                if h_try > 16 * np.finfo(float).eps * max(abs(t_old), abs(t_end)):
                    try:
                        with np.errstate(all="ignore"):
                            solver = self.cls(fun, t_old, y, t_end, **{**kw, "first_step": h_try})
                        continue
                    except Exception:
                        pass
                reason = crashed or "non-finite value (NaN or inf) in the state"
                return done("failed", f"{self.name}: {reason}; step size too small at t = "
                            f"{t_old:.10g}", t_r=t_old, y_r=y, h_last=h_try, solver=None)
            if solver.status == "failed":
                h = getattr(solver, "h_abs", np.nan)
                return done("failed", f"{self.name}: {msg} at t = {t_old:.10g}", t_r=t_old,
                            y_r=y, h_last=h if h is not None else np.nan, solver=solver)
            t1 = solver.t
            h_last = t1 - t_old
            h_restart = None
            stats.n_steps += 1
            if self.explicit_rk:
                stats.n_rejected += max(0, (count[0] - c0) // solver.n_stages - 1)
            elif self.name in ("bdf", "lsoda"):
                # evaluations of an attempt (corrector and Jacobian alike) are at its t_new;
                # lsoda's first call also evaluates f at the start time
                tt = [c for c in calls if c != t_old]
                stats.n_rejected += sum(1 for a, b in zip(tt, tt[1:]) if a != b)
            elif self.name == "radau":
                stats.n_rejected += radau_rejections(calls, t_old)
            sol = None
            if ev is not None:
                g1 = ev(t1, solver.y)
                if np.any(np.sign(g1) != np.sign(g_prev)):
                    sol = solver.dense_output()
                    k, te = locate_event(sol, ev, t_old, t1, g_prev, g1)
                    if k >= 0:
                        j = i_out
                        while j < m and t_eval[j] < te:
                            j += 1
                        if j > i_out:
                            Y[i_out:j] = sol(t_eval[i_out:j]).T
                        i_out = j
                        ye = solver.y.copy() if te >= t1 else sol(te)
                        name = problem.event_names[k]
                        msg = problem.event_message(k)
                        return done("event", msg, name, t_r=te, y_r=ye, h_last=h_last,
                                    solver=solver)
                g_prev = g1
            j = i_out
            while j < m and t_eval[j] <= t1:
                j += 1
            if j > i_out:
                tt = t_eval[i_out:j]
                if tt[0] < t1:
                    sol = sol or solver.dense_output()
                    Y[i_out:j] = sol(tt).T
                    Y[j - 1] = solver.y if tt[-1] >= t1 else Y[j - 1]
                else:
                    Y[i_out:j] = solver.y
                i_out = j
            if project is not None:
                yp = np.asarray(project(t1, solver.y.copy()), dtype=float)
                if isinstance(solver, BDF):
                    solver.D[0] = yp
                    solver.y = yp
                else:
                    solver.y = yp
                    solver.f = fun(t1, yp)
                if ev is not None:
                    g_prev = ev(t1, yp)
                j = i_out - 1
                while j >= 0 and t_eval[j] >= t1:  # rows at the step's end: projected state
                    Y[j] = yp
                    j -= 1
            y = solver.y.copy()
        if solver.status == "failed":
            return done("failed", f"{self.name}: failed at t = {solver.t:.10g}", t_r=solver.t,
                        y_r=solver.y, h_last=h_last, solver=solver)
        while i_out < m:
            Y[i_out] = solver.y
            i_out += 1
        return done("success", t_r=solver.t, y_r=solver.y, h_last=h_last, solver=solver)


def _make(nm, klass, stiff, explicit_rk):
    return type(nm.upper().replace("DOP853", "Dop853"), (ScipySolver,),
                {"name": nm, "cls": klass, "stiff": stiff, "explicit_rk": explicit_rk,
                 "__doc__": f"SciPy {klass.__name__} behind the suite's protocol."})


ScipyRK45 = _make("rk45", RK45, False, True)
ScipyRK23 = _make("rk23", RK23, False, True)
ScipyDOP853 = _make("dop853", DOP853, False, True)
ScipyRadau = _make("radau", Radau, True, False)
ScipyBDF = _make("bdf", BDF, True, False)
ScipyLSODA = _make("lsoda", LSODA, True, False)
