"""The solver protocol: one problem record in, one result record out.

Every integrator of the suite is a class registered in
:data:`evcosim.solvers.registry.SOLVERS` with

    solve(problem: OdeProblem, t_eval: ndarray, options: SolverOptions) -> SolveResult

``problem.rhs(t, y, p, dy)`` is a compiled (numba) function writing dy/dt into
``dy``; solvers written in numba call it directly inside their compiled loop, the
others through :meth:`OdeProblem.f`. A solver never raises for a failed
integration: it returns ``status = "failed"`` with the time reached, the last step
and the reason, and the output up to that time. Stop events end a run with
``status = "event"`` and the event's name and time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np


@dataclass
class OdeProblem:
    """dy/dt = rhs(t, y; p), y(t0) = y0, integrated to t_end.

    Attributes
    ----------
    rhs : numba dispatcher ``rhs(t, y, p, dy)``; y, dy shape (n,).
    p : ndarray (n_p,) packed parameters handed to ``rhs`` and ``events``.
    y0 : ndarray (n,).
    t0 : float [s].
    events : numba dispatcher ``events(t, y, p, g)`` with g shape (n_events,), or None.
        A sign change of ``g[k]`` between two accepted steps is a terminal event.
    event_names, event_messages : per event; the message is shown to the user.
    atol : ndarray (n,) absolute tolerance scale per state (multiplied by the
        solver's ``atol`` option, so ``atol=1`` means "use the problem's scales").
    state_names : names for reports.
    project : optional Python callable ``project(t, y) -> y`` applied after each
        accepted step by the solvers that support it (drift control of
        constrained mechanical models); None for none.
    projection : optional module-level compiled (numba) function
        ``projection(t, y, p, tol, corr, err, with_err) -> int`` for the integrators
        that project inside their step (CVODE's projection, SUNDIALS >= 6.2): it
        writes the correction ``corr`` (n,) = projected y - y, projects the local
        error estimate ``err`` (n,) in place when ``with_err``, and returns 0, or 1
        when the projection failed (the step is then retried with a smaller one).
        None for none: the CVODE paths then run unchanged.
    projection_tol : tolerance handed to ``projection`` (its units are the
        problem's; the largest accepted constraint residual for the multibody
        engine [m, rad]).
    dq_scale : optional (n,) typical magnitude of each state [its unit]: the
        compiled CVODE drivers then form the Newton matrix's Jacobian by forward
        differences with the increments ``sqrt(eps) max(abs(y_j), dq_scale_j)`` instead of
        CVODE's own, whose increments near zero follow the absolute tolerances (for
        a state at rest far below its round-off in the derivatives). None: CVODE's.
    quadrature : indices of the states that no derivative reads (pure integrals such
        as the energy books): their Jacobian columns are zero, and the compiled
        difference Jacobian (with ``dq_scale``) does not evaluate them.
    lightly_damped : the problem has lightly damped oscillatory modes, whose
        eigenvalues lie near the imaginary axis, where BDF of order 3 to 5 is not
        stable (its stability angle is 86, 73 and 52 deg): the compiled CVODE BDF
        driver then turns on CVODE's stability limit detection, which lowers the
        order when the step is held by stability instead of accuracy.
    """

    rhs: Callable
    p: np.ndarray
    y0: np.ndarray
    t0: float = 0.0
    events: Callable | None = None
    event_names: tuple[str, ...] = ()
    event_messages: tuple[str, ...] = ()
    atol: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    project: Callable | None = None
    projection: Callable | None = None
    projection_tol: float = 1e-12
    dq_scale: np.ndarray | None = None
    quadrature: tuple[int, ...] = ()
    lightly_damped: bool = False

    def __post_init__(self):
        self.y0 = np.ascontiguousarray(self.y0, dtype=np.float64)
        self.p = np.ascontiguousarray(self.p, dtype=np.float64)
        if self.atol is None:
            self.atol = np.ones(self.n)
        self.atol = np.ascontiguousarray(self.atol, dtype=np.float64)

    @property
    def n(self) -> int:
        return self.y0.size

    @property
    def n_events(self) -> int:
        """Stop events the integrators watch (none without an ``events`` function)."""
        return len(self.event_names) if self.events is not None else 0

    def event_message(self, k: int) -> str:
        """The message of event ``k`` (its name when none was given)."""
        return self.event_messages[k] if k < len(self.event_messages) else self.event_names[k]

    def f(self) -> Callable:
        """A Python callable ``f(t, y) -> dy`` (a new array each call), for SciPy."""
        rhs, p, n = self.rhs, self.p, self.n

        def f(t, y):
            dy = np.empty(n)
            rhs(t, y, p, dy)
            return dy

        return f

    def g(self) -> Callable | None:
        """A Python callable ``g(t, y) -> ndarray (n_events,)``, or None."""
        if self.n_events == 0:
            return None
        ev, p, m = self.events, self.p, self.n_events

        def g(t, y):
            out = np.empty(m)
            ev(t, y, p, out)
            return out

        return g

    def jacobian(self, t: float, y) -> np.ndarray:
        """d rhs / dy (n, n) at (t, y) by forward differences from Python, with the
        compiled CVODE Jacobian's increments ``sqrt(eps) max(abs(y_j), dq_scale_j)``
        (the absolute tolerance scales without ``dq_scale``) and its zero quadrature
        columns: for analysis (modes, eigenvalues), not for integrating."""
        y = np.asarray(y, dtype=np.float64)
        scale = self.dq_scale if self.dq_scale is not None else self.atol
        f0, f = np.empty(self.n), np.empty(self.n)
        self.rhs(t, y, self.p, f0)
        J = np.zeros((self.n, self.n))
        quad = set(self.quadrature)
        for j in range(self.n):
            if j in quad:
                continue
            yp = y.copy()
            yp[j] += np.sqrt(np.finfo(float).eps) * max(abs(y[j]), scale[j])
            self.rhs(t, yp, self.p, f)
            J[:, j] = (f - f0) / (yp[j] - y[j])
        return J


def fixed_step_count(span: float, h: float) -> float:
    """Steps of a fixed length ``h`` [s] that cover ``span`` [s], as a float (inf past
    the float range); a span a rounding error above a whole number of steps does
    not count one more."""
    return float(np.ceil(span / h * (1 - 1e-12)))


@dataclass
class SolverOptions:
    """Options shared by every integrator.

    rtol : relative tolerance.
    atol : absolute tolerance, multiplied by ``OdeProblem.atol`` per state.
    h : fixed step [s] for fixed-step methods (RK4); ignored by adaptive ones.
    first_step, max_step : [s], None for the method's own choice.
    max_steps : safety limit on the number of steps (failure past it).
    progress : optional callable ``progress(t)`` told the time reached now and then,
        by the solvers that can without changing their result (a progress bar).
    """

    rtol: float = 1e-6
    atol: float = 1.0
    h: float | None = None
    first_step: float | None = None
    max_step: float | None = None
    max_steps: int = 10_000_000
    progress: Callable | None = None


@dataclass
class SolverStats:
    n_steps: int = 0        # accepted steps
    n_rejected: int = 0     # rejected steps (error test or convergence failure)
    n_rhs: int = 0          # rhs evaluations, finite-difference Jacobian columns included
    n_jac: int = 0          # Jacobian evaluations
    n_lu: int = 0           # LU factorisations
    wall_time_s: float = 0.0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class SolveResult:
    """One result record for every solver.

    t : (m,) output times actually reached (a prefix of t_eval, plus the event or
        failure time as last row when the run stopped early).
    y : (m, n) states at t.
    status : "success" | "event" | "failed".
    message : why the run stopped (empty on success).
    event : name of the event that stopped the run, or None.
    t_reached, h_last : time reached and last step size [s].
    """

    t: np.ndarray
    y: np.ndarray
    status: str
    message: str = ""
    event: str | None = None
    t_reached: float = float("nan")
    h_last: float = float("nan")
    solver: str = ""
    stats: SolverStats = field(default_factory=SolverStats)

    @property
    def success(self) -> bool:
        return self.status in ("success", "event")


class Solver(Protocol):
    """What every registered integrator offers."""

    name: str
    stiff: bool       # suited to stiff problems
    compiled: bool    # the step loop itself is compiled (no Python per step)

    def solve(self, problem: OdeProblem, t_eval: np.ndarray, options: SolverOptions) -> SolveResult:
        ...
