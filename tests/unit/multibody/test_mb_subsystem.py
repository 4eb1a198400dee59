"""The engine as an evcosim subsystem: interface, outputs, tight coupling with projection,
every registered integrator, reactions, driven coordinates, energy balance, callbacks."""

from dataclasses import replace

import numpy as np
import pytest

from evcosim.coupling.tight import Assembly
from evcosim.multibody import (Driven, JointForce, JointSpring, MultibodyError, MultibodySystem,
                               UserForce)
from evcosim.multibody import examples as ex
from evcosim.signals import table_source
from evcosim.solvers.base import SolverOptions
from evcosim.solvers.registry import SOLVERS, get_solver
from _mbtools import run

G = 9.81


def test_subsystem_shape_and_evaluate():
    s = MultibodySystem(ex.car_rig())
    sub = s.subsystem("car")
    assert sub.n_x == 30 + 14 and sub.states[0] == "q[chassis.x]"
    assert sub.inputs[:7] == ("drive0", "tyre0.fx", "tyre0.fy", "tyre0.fz", "tyre0.mx", "tyre0.my", "tyre0.mz")
    assert sub.units["drive0"] == "N m" and sub.units["tyre0.fx"] == "N"
    assert "chassis.z" in sub.outputs and "qd[wheel0]" in sub.outputs
    u = np.zeros(sub.n_u)
    dx, v = sub.evaluate(0.0, sub.x0, u)
    np.testing.assert_array_equal(dx, s.problem().f()(0.0, s.y0))
    assert v[sub.outputs.index("chassis.z")] == pytest.approx(0.5)
    assert v[sub.outputs.index("chassis.R11")] == pytest.approx(1.0)


def test_outputs_match_body_queries():
    s = MultibodySystem(ex.pendulum(length=0.7, theta0=0.4))
    sub = s.subsystem()
    y = np.array([0.4, 1.5])
    _, v = sub.evaluate(0.0, y, np.zeros(0))
    o = {n: v[i] for i, n in enumerate(sub.outputs)}
    np.testing.assert_allclose([o["bob.x"], o["bob.y"], o["bob.z"]], [0, 0, 0], atol=1e-15)
    com = s.point_position(0.0, y, "bob", (0, 0, -0.7))
    np.testing.assert_allclose(com, [0, 0.7 * np.sin(0.4), -0.7 * np.cos(0.4)], atol=1e-15)
    vel = s.point_velocity(0.0, y, "bob", (0, 0, -0.7))
    np.testing.assert_allclose(vel, 1.5 * 0.7 * np.array([0, np.cos(0.4), np.sin(0.4)]), atol=1e-14)
    assert o["qd[hinge]"] == 1.5 and o["bob.wx"] == 1.5


def _fourbar_driven():
    m = ex.four_bar(omega2=1.0)
    return replace(m, forces=(JointForce("tau", "crank"), JointSpring("k", "rocker", 5.0, 0.5, 1.0)))


def test_tight_coupling_with_projection_matches_standalone():
    # a table source drives the crank torque; the projection hook works on the assembled
    # problem's p and y (offsets); results agree with the standalone run to 1e-9
    tau = 3.0
    s1 = MultibodySystem(_fourbar_driven())
    ref = run(s1, 1.0, n_out=11, rtol=1e-10, atol=1e-3, u=[tau])
    s2 = MultibodySystem(_fourbar_driven())
    src = table_source("src", [0.0, 10.0], [[tau], [tau]], ["tau"])
    asm = Assembly([src, s2.subsystem("mb")], [("src.tau", "mb.tau")])
    prob = asm.problem()
    prob.project = s2.projector(prob.p, x_offset=asm.x_slices["mb"][0], p_offset=asm.p_slices["mb"][0])
    res = get_solver("dop853").solve(prob, np.linspace(0, 1.0, 11), SolverOptions(rtol=1e-10, atol=1e-3))
    assert res.success
    assert np.abs(res.y - ref.y).max() < 1e-9
    assert max(a for _, _, a in s2.residual_log) < 1e-10


@pytest.mark.parametrize("method", list(SOLVERS))
def test_every_registered_integrator(method):
    from evcosim.solvers import cvode_native
    if method.startswith("cvode-") and not method.endswith("-py") and not cvode_native.available():
        pytest.skip("SUNDIALS libraries of scikit-sundae not found (the native CVODE cannot load)")
    solver = get_solver(method)      # any other construction failure fails the test
    # the slider-crank under a constant crank torque over 0.3 s against a tight reference;
    # tolerance scaled with the method: 1e-5 rad (adaptive at rtol 1e-8), 1e-4 rad for
    # fixed-step / low-order methods at their default step
    m = replace(ex.slider_crank(omega0=5.0), forces=(JointForce("tau", "crank"),))
    s = MultibodySystem(m)
    s.set_inputs([0.5])
    ref = get_solver("dop853").solve(s.problem(), np.linspace(0, 0.3, 4), SolverOptions(rtol=1e-12, atol=1e-4))
    s2 = MultibodySystem(m)
    s2.set_inputs([0.5])
    prob = s2.problem()
    opts = SolverOptions(rtol=1e-8, atol=1e-2, h=2e-4)
    res = solver.solve(prob, np.linspace(0, 0.3, 4), opts)
    assert res.success, res.message
    ic = s.cindex["crank"]
    tol = 1e-5 if method in ("rk45", "dop853", "radau", "bdf", "lsoda", "cvode-bdf", "cvode-adams") else 1e-4
    assert np.abs(res.y[:, ic] - ref.y[:, ic]).max() < tol


def test_pendulum_hinge_reaction():
    # point mass: the hinge pulls the bob towards the pivot with T = m g cos(th) + m L w^2,
    # and passes no moment; tolerance 1e-12 N
    m_, L, th, w = 1.3, 0.9, 0.5, 2.0
    s = MultibodySystem(replace(ex.pendulum(length=L, theta0=th), bodies=(ex.pendulum().bodies[0].__class__(
        "bob", m_, com=(0, 0, -L)),)))
    r = s.reactions(0.0, np.array([th, w]))
    F, N = r["joints"]["hinge"]
    bob = np.array([0, L * np.sin(th), -L * np.cos(th)])
    T = m_ * G * np.cos(th) + m_ * L * w * w
    np.testing.assert_allclose(F, -T * bob / L, atol=1e-12)
    np.testing.assert_allclose(N, 0.0, atol=1e-12)


def test_four_bar_reactions_balance():
    # the ground joints carry the whole mechanism: sum of ground reactions = sum m a_G - gravity
    s = MultibodySystem(ex.four_bar(gravity=True))
    y = s.y0
    r = s.reactions(0.0, y)
    zdd = s.accelerations(0.0, y)
    h = 1e-6
    ma = np.zeros(3)
    zd = s.velocities(0.0, y)
    for b in s.model.bodies:
        def gvel(dt):
            z = y[:3] + zd * dt + 0.5 * zdd * dt * dt
            yy = np.concatenate([z, [zd[s.cindex["crank"]] + zdd[s.cindex["crank"]] * dt]])
            return s.point_velocity(0.0, yy, b.name, b.com)
        ma += b.mass * (gvel(h) - gvel(-h)) / (2 * h)
    total = r["joints"]["crank"][0] + r["joints"]["rocker"][0]
    weight = sum(b.mass for b in s.model.bodies) * np.array([0, -G, 0])
    np.testing.assert_allclose(total + weight, ma, atol=1e-5)


def test_driven_coordinate_torque_and_motion():
    # hinge driven by A sin(w t): zero dof, no velocity states; the drive torque equals
    # m L^2 th'' + m g L sin(th) (tolerance 1e-10 N m); speeds follow A w cos(w t)
    A, w, L, m_ = 0.3, 4.0, 0.8, 1.0
    model = replace(ex.pendulum(length=L), driven=(Driven("hinge", "harmonic", amplitude=A, frequency_hz=w / 2 / np.pi),))
    s = MultibodySystem(model)
    assert s.ni == 0 and s.dependent == ("hinge",)
    for t in (0.1, 0.37):
        y = np.array([A * np.sin(w * t)])
        th, thdd = A * np.sin(w * t), -A * w * w * np.sin(w * t)
        tau = s.reactions(t, y)["driven"]["hinge"]
        assert abs(tau - (m_ * L * L * thdd + m_ * G * L * np.sin(th))) < 1e-10
        assert abs(s.velocities(t, y)[0] - A * w * np.cos(w * t)) < 1e-12


@pytest.mark.parametrize("kind", ["table", "spline"])
def test_driven_tables_followed_after_projection(kind):
    tt = np.linspace(0, 1, 6)
    vals = 0.5 * np.sin(2 * tt)
    model = replace(ex.double_pendulum(), driven=(Driven("j1", kind, t=tuple(tt), values=tuple(vals)),))
    s = MultibodySystem(model)
    res = run(s, 1.0, n_out=11, rtol=1e-10)
    assert max(a for _, _, a in s.residual_log) < 1e-10
    if kind == "spline":
        from scipy.interpolate import CubicSpline
        f = CubicSpline(tt, vals, bc_type="clamped")
    else:
        f = lambda t: np.interp(t, tt, vals)  # noqa: E731
    proj = s.projector()
    for t, y in zip(res.t, res.y):
        assert abs(proj(t, y)[0] - f(t)) < 1e-10


def test_work_state_energy_balance():
    # damped spring, constant input force and a driven coordinate: T + V - W_nc constant
    # to 1e-8 relative
    m = ex.prismatic_spring(c=3.0)
    s = MultibodySystem(m, work_state=True)
    res = run(s, 1.0, n_out=11, rtol=1e-12, atol=1e-4, u=[5.0])
    E = np.array([s.energy(t, y) for t, y in zip(res.t, res.y)])
    assert abs(res.y[-1, -1]) > 1e-3
    assert np.ptp(E) / (abs(E).max() + abs(res.y[:, -1]).max()) < 1e-8
    model = replace(ex.double_pendulum(), driven=(Driven("j1", "harmonic", amplitude=0.4, frequency_hz=0.7),))
    s = MultibodySystem(model, work_state=True)
    res = run(s, 1.0, n_out=11, rtol=1e-12, atol=1e-4)
    E = np.array([s.energy(t, y) for t, y in zip(res.t, res.y)])
    assert abs(res.y[-1, -1]) > 1e-3
    assert np.ptp(E) / (abs(E).max() + abs(res.y[:, -1]).max()) < 1e-8


def test_user_force_callback_python_path():
    # a viscous user force equals a joint damper; user callbacks are refused by the
    # compiled subsystem
    c = 4.0
    base = ex.prismatic_spring()
    ref = MultibodySystem(replace(base, forces=(JointSpring("spring", "slide", 800.0, c),
                                               JointForce("push", "slide"))))
    cb = UserForce("drag", "mass", lambda t, pos, R, v, w: (-c * v, np.zeros(3)))
    s = MultibodySystem(replace(base, forces=base.forces + (cb,)))
    y = np.array([0.02, 0.7])
    np.testing.assert_allclose(s.python_rhs()(0.0, y), ref.problem().f()(0.0, y), rtol=1e-13, atol=1e-13)
    with pytest.raises(MultibodyError, match="'drag'"):
        s.subsystem()
