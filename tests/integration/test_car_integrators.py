"""Every registered integrator runs the 3D car's launch, against the
default integrator (a file of its own: most of its time is compiling each
integrator's loop over the car, which the test workers share out by file)."""

import numpy as np
import pytest

from evcosim.simulate import simulate
from evcosim.solvers.registry import SOLVERS

@pytest.fixture(scope="module")
def reference_1s():
    r = simulate("car-full-throttle", ["scenario.t_end_s=1"])
    assert r.status == "success", r.message
    return r


RK4_STEP_S = 5e-4


@pytest.mark.parametrize("method", sorted(SOLVERS))
def test_every_integrator_runs_the_launch(method, reference_1s):
    """1 s of car-full-throttle with each registered integrator at its defaults (RK4
    at h = 0.5 ms): it reaches the end and agrees with cvode-bdf on the speed to
    1e-4 (measured 5.3e-6 at worst, cvode-bdf-py), or fails with a SolverError that
    says where and why."""
    from evcosim.errors import SolverError
    kw = dict(h=RK4_STEP_S) if getattr(SOLVERS[method], "fixed", False) else {}
    try:
        r = simulate("car-full-throttle", ["scenario.t_end_s=1"], method=method, **kw)
    except SolverError as exc:      # a clear failure is allowed: it says where and why
        assert "t =" in str(exc) and len(str(exc)) > 20, str(exc)
        return
    if r.status == "failed":
        assert f"the integrator {method} failed at t = " in r.message and ":" in r.message, r.message
        return
    assert r.status == "success", r.message
    assert r.t[-1] == pytest.approx(1.0)
    v, v_ref = r["vehicle.V"][-1], reference_1s["vehicle.V"][-1]
    assert abs(v / v_ref - 1.0) < 1e-4


@pytest.fixture(scope="module")
def launch_jacobian():
    """The assembled problem of the launch, the state at 2 s and the difference
    Jacobian there (n, n)."""
    from evcosim.scenarios.build import build_model
    from evcosim.simulate import run_model
    m = build_model("car-full-throttle", ["scenario.t_end_s=2"])
    r = run_model(m)
    prob = m.assembly.problem()
    y = np.array([r.columns[n][-1] for n in prob.state_names])
    return prob, y, prob.jacobian(2.0, y)


def test_the_quadrature_states_are_read_by_no_derivative(launch_jacobian):
    """The compiled Jacobian skips the quadrature columns (the energy books of the
    car and the powertrain): changing those states by 1 kJ changes no derivative."""
    prob, y, _ = launch_jacobian
    assert len(prob.quadrature) >= 15
    f0 = np.empty(y.size)
    prob.rhs(2.0, y, prob.p, f0)
    for j in prob.quadrature:
        yp = y.copy()
        yp[j] += 1e3
        f = np.empty(y.size)
        prob.rhs(2.0, yp, prob.p, f)
        np.testing.assert_array_equal(f, f0, err_msg=prob.state_names[j])


def test_the_car_has_a_lightly_damped_wheel_spin_mode(launch_jacobian):
    """Why the car's problem is ``lightly_damped`` (CVODE's stability limit
    detection): at 6 m/s its Jacobian has an eigenvalue pair between 5 and 50 Hz
    more than 73.35 deg from the negative real axis (outside BDF4's stability
    wedge), whose mode is mostly the wheels' spin rates (measured: the rear wheels
    at 16.6 Hz, 87.7 deg, damping ratio 0.040; the front at 11.1 Hz, 85.0 deg)."""
    prob, _, J = launch_jacobian
    assert prob.lightly_damped
    w, V = np.linalg.eig(J)
    hz = np.abs(w) / (2 * np.pi)
    angle = np.degrees(np.arccos(np.clip(-w.real / np.maximum(np.abs(w), 1e-300), -1, 1)))
    pick = [k for k in range(w.size) if w[k].imag > 0 and 5 < hz[k] < 50 and angle[k] > 73.35]
    assert pick
    spins = [i for i, n in enumerate(prob.state_names) if n.startswith("vehicle.qd[wheel_")]
    share = [np.sum(np.abs(V[spins, k]) ** 2) / np.sum(np.abs(V[:, k]) ** 2) for k in pick]
    assert max(share) > 0.8, [(hz[k], angle[k], s) for k, s in zip(pick, share)]
