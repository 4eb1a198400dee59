"""Every registered integrator against analytic solutions, events, failures, stats."""

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(__file__)))
from _odes import below_threshold, linear_until  # noqa: E402

from evcosim.errors import ConfigError  # noqa: E402
from evcosim.solvers import solve  # noqa: E402
from evcosim.solvers.base import OdeProblem, SolverOptions  # noqa: E402
from evcosim.solvers.registry import SOLVERS, get_solver  # noqa: E402

RTOL = 1e-6
ATOL = 1e-9
H_RK4 = 1e-3
# Allowed max error relative to the solution's scale, as a multiple of RTOL (global
# error accumulates over the interval and the error estimates are local): the
# low-order methods get the widest margin. rk4 is fixed-step: its bound is absolute.
TOL_FACTOR = {
    "rk45": 50, "rk23": 50, "dop853": 50, "radau": 50, "bdf": 100, "lsoda": 100,
    "cvode-bdf": 100, "cvode-adams": 100, "cvode-bdf-py": 100, "cvode-adams-py": 100,
    "rosenbrock23": 200, "trapezoid": 200,
}
RK4_TOL = 1e-9
STIFF = [name for name, cls in SOLVERS.items() if cls.stiff]
NAMES = list(SOLVERS)


def lin(A, *extra, t_nan=np.inf):
    """Parameters of linear_until: the matrix row by row, the NaN time, extras."""
    return np.concatenate([np.ravel(A), [t_nan], extra]).astype(float)


def opts(name, **kw):
    if name == "rk4":
        return SolverOptions(h=kw.pop("h", H_RK4), **kw)
    return SolverOptions(rtol=RTOL, atol=ATOL, **kw)


def tol(name):
    return RK4_TOL if name == "rk4" else TOL_FACTOR.get(name, 100) * RTOL


def check_stats(r, n_states):
    s = r.stats
    assert s.n_steps > 0
    assert s.n_rhs >= s.n_steps
    assert s.n_rejected >= 0 and s.n_jac >= 0 and s.n_lu >= 0
    assert s.n_rhs >= s.n_steps + n_states * s.n_jac
    if s.n_jac:
        assert s.n_lu >= 1
    assert set(s.as_dict()) == {"n_steps", "n_rejected", "n_rhs", "n_jac", "n_lu", "wall_time_s"}


@pytest.mark.parametrize("name", NAMES)
def test_exponential_decay(name):
    k = 1.3
    pr = OdeProblem(rhs=linear_until, p=lin([-k]), y0=np.array([2.0]))
    te = np.linspace(0.0, 3.0, 31)
    r = get_solver(name).solve(pr, te, opts(name))
    assert r.status == "success" and r.success and r.message == "" and r.event is None
    assert r.solver == name
    np.testing.assert_array_equal(r.t, te)
    exact = 2.0 * np.exp(-k * te)
    assert np.max(np.abs(r.y[:, 0] - exact)) / 2.0 <= tol(name)
    assert r.t_reached == pytest.approx(3.0)
    check_stats(r, 1)


@pytest.mark.parametrize("name", NAMES)
def test_linear_oscillator(name):
    w = 2.0  # y'' = -w^2 y as a 2x2 system
    pr = OdeProblem(rhs=linear_until, p=lin([0.0, 1.0, -w * w, 0.0]), y0=np.array([1.0, 0.0]))
    te = np.linspace(0.0, 5.0, 101)
    r = get_solver(name).solve(pr, te, opts(name))
    assert r.status == "success"
    exact = np.column_stack([np.cos(w * te), -w * np.sin(w * te)])
    scale = np.array([1.0, w])
    assert np.max(np.abs(r.y - exact) / scale) <= tol(name)
    check_stats(r, 2)


@pytest.mark.parametrize("name", STIFF)
def test_stiff_linear(name):
    # eigenvalues -1 (vector [1, 1]) and -1e4 (vector [1, -1]); y0 = [2, 0]
    a, b = -0.5 * (1.0 + 1e4), 0.5 * (1e4 - 1.0)
    pr = OdeProblem(rhs=linear_until, p=lin([a, b, b, a]), y0=np.array([2.0, 0.0]))
    te = np.linspace(0.0, 2.0, 41)
    r = get_solver(name).solve(pr, te, opts(name))
    assert r.status == "success"
    slow, fast = np.exp(-te), np.exp(-1e4 * te)
    exact = np.column_stack([slow + fast, slow - fast])
    assert np.max(np.abs(r.y - exact)) <= tol(name)
    # a stiff method needs no step near the explicit stability limit 2.8e-4
    assert r.stats.n_steps < 2000
    assert r.stats.n_jac >= 1
    check_stats(r, 2)


@pytest.mark.parametrize("name", NAMES)
def test_stop_event(name):
    k, level = 1.0, 0.3
    pr = OdeProblem(rhs=linear_until, p=lin([-k], level), y0=np.array([1.0]),
                    events=below_threshold, event_names=("low",),
                    event_messages=("y fell below its threshold",))
    te = np.linspace(0.0, 3.0, 16)
    r = get_solver(name).solve(pr, te, opts(name))
    t_cross = math.log(1.0 / level) / k
    assert r.status == "event" and r.success
    assert r.event == "low" and r.message == "y fell below its threshold"
    # the event time is as good as the solution near it
    assert r.t_reached == pytest.approx(t_cross, abs=10 * tol(name))
    assert r.t[-1] == r.t_reached
    assert np.all(r.t[:-1] < r.t[-1])
    np.testing.assert_array_equal(r.t[:-1], te[te < r.t[-1]])
    assert r.y[-1, 0] == pytest.approx(level, abs=10 * tol(name))
    assert r.y.shape == (r.t.size, 1)
    check_stats(r, 1)


@pytest.mark.parametrize("name", NAMES)
def test_failure_is_reported(name):
    pr = OdeProblem(rhs=linear_until, p=lin([-1.0], t_nan=0.5), y0=np.array([1.0]))
    te = np.linspace(0.0, 2.0, 21)
    r = get_solver(name).solve(pr, te, opts(name, h=0.01) if name == "rk4" else opts(name))
    assert r.status == "failed" and not r.success
    assert r.message
    slack = 0.011 if name == "rk4" else 1e-6
    assert 0.5 - slack <= r.t_reached <= 0.5 + 1e-12
    assert np.isfinite(r.h_last)
    # output up to the failure, every row finite, the last row at the time reached
    assert r.t[-1] == pytest.approx(r.t_reached, abs=1e-12)
    assert np.all(r.t[:-1] <= 0.5 + 1e-12) and r.t.size >= 5
    assert np.all(np.isfinite(r.y))
    np.testing.assert_allclose(r.y[:, 0], np.exp(-r.t), rtol=1e-4)


@pytest.mark.parametrize("name", ["rk4", "rk45", "trapezoid", "rosenbrock23"])
def test_projection_called_after_each_step(name):
    calls = []

    def project(t, y):
        calls.append(t)
        return y / np.hypot(y[0], y[1] / 2.0)  # back onto the energy ellipse

    pr = OdeProblem(rhs=linear_until, p=lin([0.0, 1.0, -4.0, 0.0]), y0=np.array([1.0, 0.0]),
                    project=project)
    r = get_solver(name).solve(pr, np.linspace(0.0, 1.0, 11), opts(name, h=0.01))
    assert r.status == "success"
    assert len(calls) == r.stats.n_steps
    assert np.all(np.diff(calls) > 0)
    np.testing.assert_allclose(np.hypot(r.y[:, 0], r.y[:, 1] / 2.0), 1.0, atol=1e-12)


def test_unknown_solver_names_the_allowed_ones():
    with pytest.raises(ConfigError) as e:
        get_solver("euler")
    for name in SOLVERS:
        assert name in str(e.value)


def test_rk4_requires_h():
    pr = OdeProblem(rhs=linear_until, p=lin([-1.0]), y0=np.array([1.0]))
    with pytest.raises(ConfigError, match="h"):
        get_solver("rk4").solve(pr, np.linspace(0, 1, 3), SolverOptions())


def test_solve_convenience():
    pr = OdeProblem(rhs=linear_until, p=lin([-1.0]), y0=np.array([1.0]))
    r = solve(pr, [0.0, 0.5, 1.0], method="rk45", rtol=1e-8, atol=1e-10)
    assert r.status == "success" and r.solver == "rk45"
    np.testing.assert_allclose(r.y[:, 0], np.exp(-r.t), rtol=1e-6)
    with pytest.raises(ConfigError):
        solve(pr, [0.0, 1.0], method="rk45", tolerance=1e-3)


def test_output_before_start_and_repeated_end():
    pr = OdeProblem(rhs=linear_until, p=lin([-1.0]), y0=np.array([1.0]), t0=1.0)
    for name in ("rk4", "trapezoid", "rk45", "cvode-bdf-py"):
        r = get_solver(name).solve(pr, [1.0, 1.5, 2.0], opts(name))
        assert r.status == "success"
        np.testing.assert_allclose(r.y[:, 0], np.exp(-(r.t - 1.0)), rtol=1e-4)


def test_generated_loop_is_disk_cached_and_names_its_problem():
    from evcosim.solvers._compiled import kernel_module, kernel_source

    src = kernel_source("_kernel_rk4.py", linear_until, below_threshold)
    assert src == kernel_source("_kernel_rk4.py", linear_until, below_threshold)  # stable hash
    assert "from _odes import linear_until as _rhs" in src
    assert "from _odes import below_threshold as _events" in src
    assert "_rhs = None" not in src
    mod = kernel_module("_kernel_rk4.py", linear_until, below_threshold)
    # cache=True with a real file behind it (a loop taking the rhs as an argument
    # would miss the cache in every new process)
    assert type(mod.run._cache).__name__ != "NullCache"


def test_module_level_rhs_required_for_compiled_solvers():
    from numba import njit

    @njit
    def local_rhs(t, y, p, dy):
        dy[0] = -y[0]

    pr = OdeProblem(rhs=local_rhs, p=np.zeros(1), y0=np.ones(1))
    with pytest.raises(ConfigError, match="module level"):
        get_solver("trapezoid").solve(pr, [0.0, 1.0], SolverOptions())
    assert get_solver("rk45").solve(pr, [0.0, 1.0], SolverOptions()).status == "success"


@pytest.mark.parametrize("name", NAMES)
def test_repeated_output_times(name):
    pr = OdeProblem(rhs=linear_until, p=lin([-1.0]), y0=np.array([1.0]))
    te = np.array([0.0, 0.0, 0.5, 0.5, 1.0])
    r = get_solver(name).solve(pr, te, opts(name))
    assert r.status == "success"
    np.testing.assert_array_equal(r.t, te)
    np.testing.assert_allclose(r.y[:, 0], np.exp(-te), rtol=1e-4)


def test_problem_jacobian_of_a_linear_system():
    """OdeProblem.jacobian of dy/dt = A y is A (forward differences are exact for a
    linear rhs but for round-off), with the quadrature's column skipped."""
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.0], [0.5, 0.0, 0.0]])
    pr = OdeProblem(rhs=linear_until, p=np.r_[A.ravel(), np.inf], y0=np.array([1.0, 0.0, 0.0]),
                    dq_scale=np.full(3, 1e-3), quadrature=(2,))
    J = pr.jacobian(0.0, np.array([0.3, -2.0, 5.0]))
    np.testing.assert_allclose(J, A, rtol=1e-6, atol=1e-7)
