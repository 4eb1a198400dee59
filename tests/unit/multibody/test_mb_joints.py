"""Joint types not covered elsewhere: fixed joints with an orientation, rotational
spring-dampers on revolute joints; long-run drift control."""

import numpy as np

from evcosim.multibody import Body, Joint, JointSpring, Model, MultibodySystem
from evcosim.multibody import examples as ex
from _mbtools import run


def test_fixed_joint_with_orientation_equals_composite_body():
    # a body fixed (rotated 90 deg about x, offset) to a pendulum arm gives the same
    # dynamics as one body with the combined mass properties; tolerance 1e-12
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)
    mA, cA, JA = 1.0, np.array([0, 0, -0.5]), np.diag([0.02, 0.03, 0.01])
    mB, off, JB = 0.7, np.array([0.1, 0.2, -1.0]), np.diag([0.01, 0.02, 0.025])
    two = Model("two", bodies=[Body("arm", mA, com=tuple(cA), inertia=JA), Body("tip", mB, inertia=JB)],
                joints=[Joint("hinge", "revolute", "ground", "arm", axis=(1, 0, 0), q0=(0.4,), qd0=(1.0,)),
                        Joint("weld", "fixed", "arm", "tip", point=tuple(off), orientation=Rx)])
    m = mA + mB
    c = (mA * cA + mB * off) / m

    def shift(J, mass, d):
        return J + mass * (d @ d * np.eye(3) - np.outer(d, d))
    J = shift(JA, mA, cA - c) + shift(Rx @ JB @ Rx.T, mB, off - c)
    one = Model("one", bodies=[Body("arm", m, com=tuple(c), inertia=J)],
                joints=[Joint("hinge", "revolute", "ground", "arm", axis=(1, 0, 0), q0=(0.4,), qd0=(1.0,))])
    a, b = MultibodySystem(two), MultibodySystem(one)
    assert a.nz == 1
    np.testing.assert_allclose(a.problem().f()(0.0, a.y0), b.problem().f()(0.0, b.y0), rtol=1e-12)
    _, R = a.pose(0.0, a.y0, "tip")
    c4, s4 = np.cos(0.4), np.sin(0.4)
    np.testing.assert_allclose(R, np.array([[1, 0, 0], [0, c4, -s4], [0, s4, c4]]) @ Rx, atol=1e-15)


def test_rotational_spring_damper():
    # torsional oscillator: theta(t) = theta0 exp(-zeta w t) cos(wd t) + ... (no gravity);
    # tolerance 1e-9 rad
    J, k, c, th0 = 0.05, 2.0, 0.02, 0.3
    m = Model("torsion", bodies=[Body("disc", 1.0, inertia=(0.03, 0.03, J))],
              joints=[Joint("shaft", "revolute", "ground", "disc", q0=(th0,))],
              forces=[JointSpring("spring", "shaft", stiffness=k, damping=c)], gravity=(0, 0, 0))
    s = MultibodySystem(m)
    res = run(s, 2.0, n_out=41, rtol=1e-12, atol=1e-3)
    w = np.sqrt(k / J)
    zeta = c / (2 * np.sqrt(k * J))
    wd = w * np.sqrt(1 - zeta ** 2)
    th = th0 * np.exp(-zeta * w * res.t) * (np.cos(wd * res.t) + zeta * w / wd * np.sin(wd * res.t))
    assert np.abs(res.y[:, 0] - th).max() < 1e-9


def test_four_bar_long_run_residuals():
    # 30 s (about 10 crank turns) at a moderate tolerance: every accepted step ends with
    # a constraint residual below 1e-10 after projection
    s = MultibodySystem(ex.four_bar(omega2=2.0), fixed=("crank",))
    res = run(s, 30.0, n_out=7, method="rk45", rtol=1e-7)
    after = np.array([a for _, _, a in s.residual_log])
    before = np.array([b for _, b, _ in s.residual_log])
    assert len(after) > 200 and after.max() < 1e-10 and before.max() > 1e-10
    assert res.y[-1, s.cindex["crank"]] > 2 * np.pi * 5
