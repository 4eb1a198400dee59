"""The natively driven CVODE (compiled callbacks and output loop)."""

import numpy as np
import pytest

from _odes import below_threshold, linear, nan_after
from evcosim.errors import ConfigError
from evcosim.solvers import cvode_native
from evcosim.solvers.base import OdeProblem, SolverOptions

pytestmark = pytest.mark.skipif(not cvode_native.available(),
                                reason="SUNDIALS libraries of scikit-sundae not found")

TIGHT = SolverOptions(rtol=1e-9, atol=1e-12)
BOTH = [cvode_native.NativeCvodeBDF, cvode_native.NativeCvodeAdams]


def _linear(A, y0, **kw):
    A = np.asarray(A, float)
    return OdeProblem(rhs=linear, p=A.ravel(), y0=np.asarray(y0, float), **kw)


@pytest.mark.parametrize("cls", BOTH)
def test_exponential_decay(cls):
    t = np.linspace(0.0, 5.0, 51)
    r = cls().solve(_linear([[-1.0]], [1.0]), t, TIGHT)
    assert r.status == "success" and r.solver == cls.name
    np.testing.assert_array_equal(r.t, t)
    assert np.max(np.abs(r.y[:, 0] - np.exp(-t))) < 1e-7


@pytest.mark.parametrize("cls", BOTH)
def test_oscillator(cls):
    t = np.linspace(0.0, 4 * np.pi, 200)
    r = cls().solve(_linear([[0.0, 1.0], [-1.0, 0.0]], [1.0, 0.0]), t, TIGHT)
    assert r.status == "success"
    assert np.max(np.abs(r.y[:, 0] - np.cos(t))) < 1e-6
    assert np.max(np.abs(r.y[:, 1] + np.sin(t))) < 1e-6


def test_stiff_linear_bdf():
    # y1 = exp(-t) + exp(-1000 t), y2 = exp(-t)
    t = np.linspace(0.0, 10.0, 101)
    pr = _linear([[-1000.0, 999.0], [0.0, -1.0]], [2.0, 1.0])
    r = cvode_native.NativeCvodeBDF().solve(pr, t, SolverOptions(rtol=1e-8, atol=1e-10))
    assert r.status == "success"
    exact = np.c_[np.exp(-t) + np.exp(-1000 * t), np.exp(-t)]
    assert np.max(np.abs(r.y - exact)) < 1e-6
    assert r.stats.n_steps < 1000  # stiff-capable: no explicit-method step limit


def test_event_threshold_crossing():
    t = np.linspace(0.0, 5.0, 11)
    pr = OdeProblem(rhs=linear, p=np.array([-1.0, 0.3]), y0=np.array([1.0]),
                    events=below_threshold, event_names=("low",),
                    event_messages=("y fell below the threshold",))
    r = cvode_native.NativeCvodeBDF().solve(pr, t, TIGHT)
    te = np.log(1 / 0.3)
    assert r.status == "event" and r.event == "low"
    assert r.message == "y fell below the threshold"
    assert abs(r.t_reached - te) < 1e-6 and r.t[-1] == r.t_reached
    np.testing.assert_array_equal(r.t[:-1], t[t < te])
    assert abs(r.y[-1, 0] - 0.3) < 1e-7
    # interchangeable with the scikit-sundae path
    from evcosim.solvers.cvode import CvodeBDF
    s = CvodeBDF().solve(pr, t, TIGHT)
    assert s.status == "event" and s.event == r.event and s.y.shape == r.y.shape
    np.testing.assert_allclose(s.t, r.t, rtol=1e-9)
    np.testing.assert_allclose(s.y, r.y, rtol=1e-7)


def test_failure_nan_after_half():
    t = np.linspace(0.0, 2.0, 21)
    pr = OdeProblem(rhs=nan_after, p=np.array([0.5]), y0=np.array([1.0, 2.0]))
    r = cvode_native.NativeCvodeBDF().solve(pr, t, SolverOptions(rtol=1e-6, atol=1e-9))
    assert r.status == "failed" and not r.success
    assert abs(r.t_reached - 0.5) < 1e-3
    assert "CV_" in r.message and "t = " in r.message
    assert np.isfinite(r.h_last) and r.h_last > 0
    assert 0 < r.t.size < t.size and r.t[-1] <= 0.5 + 1e-3
    assert np.all(np.isfinite(r.y))
    np.testing.assert_allclose(r.y[:, 0], np.exp(-r.t), rtol=1e-4)


def test_stats_filled():
    t = np.linspace(0.0, 10.0, 11)
    r = cvode_native.NativeCvodeBDF().solve(_linear([[-1000.0, 999.0], [0.0, -1.0]], [2.0, 1.0]),
                                            t, SolverOptions())
    s = r.stats
    assert s.n_steps > 0 and s.n_rhs > s.n_steps and s.n_jac > 0 and s.n_lu >= s.n_jac
    assert s.n_rejected >= 0


def test_output_rows_at_t0_and_single_time():
    pr = _linear([[-1.0]], [1.0])
    r = cvode_native.NativeCvodeBDF().solve(pr, np.array([0.0, 0.0, 1.0]), TIGHT)
    np.testing.assert_allclose(r.y[:, 0], [1.0, 1.0, np.exp(-1)], rtol=1e-7)
    r = cvode_native.NativeCvodeBDF().solve(pr, np.array([2.0]), TIGHT)
    assert r.status == "success" and abs(r.y[0, 0] - np.exp(-2)) < 1e-8


def test_max_steps_failure():
    pr = _linear([[-1.0]], [1.0])
    r = cvode_native.NativeCvodeBDF().solve(pr, np.linspace(0, 100, 5),
                                            SolverOptions(rtol=1e-10, atol=1e-14, max_steps=20))
    assert r.status == "failed" and "CV_TOO_MUCH_WORK" in r.message
    assert r.stats.n_steps <= 21


def test_unavailable_libraries(monkeypatch):
    monkeypatch.setattr(cvode_native, "_SUN", None)
    monkeypatch.setattr(cvode_native, "_SUN_ERROR", "OSError: missing")
    with pytest.raises(ConfigError, match="SUNDIALS"):
        cvode_native.NativeCvodeBDF()
    assert not cvode_native.available()


def _rss_kb() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


@pytest.fixture(scope="module")
def full_throttle():
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import solver_options
    m = build_model("full-throttle")
    return m.assembly.problem(), m.t_eval, solver_options(m.config)


def test_agrees_with_scikit_sundae_full_throttle(full_throttle):
    from evcosim.solvers.cvode import CvodeBDF
    pr, t, o = full_throttle
    a = CvodeBDF().solve(pr, t, o)
    b = cvode_native.NativeCvodeBDF().solve(pr, t, o)
    assert a.status == b.status and a.event == b.event
    np.testing.assert_allclose(a.t, b.t, rtol=1e-12)
    # the same library with the same settings: agreement far inside the tolerance
    scale = np.abs(a.y).max(axis=0) + o.atol * pr.atol
    assert np.max(np.abs(a.y - b.y) / scale) < 1e-6
    # the scikit-sundae path reads CVODE's own counters: the same steps
    assert a.stats.n_steps > 0 and b.stats.n_steps == a.stats.n_steps


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/statm"), reason="no /proc")
def test_no_leak_over_many_runs(full_throttle):
    pr, t, o = full_throttle
    s = cvode_native.NativeCvodeBDF()
    for _ in range(20):
        s.solve(pr, t, o)
    before = _rss_kb()
    for _ in range(200):
        r = s.solve(pr, t, o)
    assert r.success
    assert _rss_kb() - before < 2048  # kB; leaking the SUNDIALS objects would cost ~4 MB here


def test_stability_limit_detection_for_lightly_damped_problems():
    """A 200 rad/s oscillator at damping ratio 0.02 (eigenvalues 88.9 deg from the
    negative real axis, outside the stability wedges of BDF3 to BDF5) beside a slow
    decay: once the oscillation has died out, BDF at order 5 would take the slow mode
    in long steps that the fast eigenvalues do not allow. With ``lightly_damped`` it
    detects the stability limit and lowers its order: far fewer steps (measured
    5054 against 61 599), both runs within their tolerance of the closed form
    (measured 2.2e-6 and 2.1e-10 on the slow mode)."""
    from scipy.linalg import expm
    w, z, lam = 200.0, 0.02, -0.02
    A = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * z * w, 0.0], [0.0, 0.0, lam]])
    t = np.linspace(0.0, 200.0, 101)
    y0 = np.array([1e-3, 0.0, 1.0])
    exact = np.array([expm(A * ti) @ y0 for ti in t])
    steps = {}
    for flag in (False, True):
        pr = OdeProblem(rhs=linear, p=A.ravel(), y0=y0, lightly_damped=flag)
        r = cvode_native.NativeCvodeBDF().solve(pr, t, SolverOptions(rtol=1e-6, atol=1e-9))
        assert r.status == "success"
        assert np.max(np.abs(r.y - exact)) < 1e-5
        steps[flag] = r.stats.n_steps
    assert steps[True] < 0.25 * steps[False], steps


def test_compiled_jacobian_skips_the_quadrature_columns():
    """A problem with ``dq_scale`` (the compiled difference Jacobian): marking the
    state that nothing reads as quadrature leaves the trajectory bit for bit (its
    column is zero either way) and saves its right-hand side per Jacobian."""
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.0], [0.5, 0.0, 0.0]])   # y2 = integral
    t = np.linspace(0.0, 5.0, 21)
    out = {}
    for quad in ((), (2,)):
        pr = OdeProblem(rhs=linear, p=A.ravel(), y0=np.array([1.0, 0.0, 0.0]),
                        dq_scale=np.full(3, 1e-3), quadrature=quad)
        r = cvode_native.NativeCvodeBDF().solve(pr, t, TIGHT)
        assert r.status == "success"
        out[quad] = (r.y, r.stats.n_jac, r.stats.n_rhs)
    (y0, jac0, rhs0), (y1, jac1, rhs1) = out[()], out[(2,)]
    np.testing.assert_array_equal(y0, y1)
    assert jac0 == jac1 > 0
    # the statistics count the Jacobian's evaluations: one fewer per Jacobian
    assert rhs0 - rhs1 == jac0
