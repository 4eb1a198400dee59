"""Pendulums: periods against the small-angle formula and the elliptic integral;
double pendulum energy conservation and a short-horizon check against Lagrange."""

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from evcosim.multibody import MultibodySystem
from evcosim.multibody import examples as ex
from _mbtools import crossings, run

G = 9.81


def _period(theta0, L=1.0):
    s = MultibodySystem(ex.pendulum(length=L, theta0=theta0))
    T_guess = 2 * np.pi * np.sqrt(L / G) * (1 + theta0 ** 2 / 16) * 1.2
    res = run(s, 1.1 * T_guess, n_out=4001, rtol=1e-11, atol=1e-3)
    th = res.y[:, 0]
    down = crossings(res.t, th, -1)
    up = crossings(res.t, th, +1)
    return 2 * (up[0] - down[0])


def test_small_angle_period():
    # tolerance: the finite-amplitude correction at 0.01 rad is theta0^2/16 = 6e-6
    L = 0.8
    T = _period(0.01, L)
    assert abs(T / (2 * np.pi * np.sqrt(L / G)) - 1) < 2e-5


def test_large_angle_period_elliptic():
    # exact period 4 sqrt(L/g) K(sin^2(theta0/2)); tolerance 1e-7 relative
    theta0 = 2.0
    T = _period(theta0)
    T_exact = 4 * np.sqrt(1.0 / G) * ellipk(np.sin(theta0 / 2) ** 2)
    assert abs(T / T_exact - 1) < 1e-7


def test_double_pendulum_energy_conserved():
    # chaotic motion from q = (1.2, -0.6); energy drift below 1e-8 relative over 10 s
    s = MultibodySystem(ex.double_pendulum())
    res = run(s, 10.0, n_out=101, rtol=1e-12, atol=1e-4)
    E = np.array([s.energy(t, y) for t, y in zip(res.t, res.y)])
    scale = abs(E[0]) + s.kinetic_energy(0.0, s.y0) + 1.0
    assert np.abs(E - E[0]).max() / abs(E[0]) < 1e-8, (E[0], np.abs(E - E[0]).max(), scale)


def _lagrange_double(l1=1.0, l2=1.0, m1=1.0, m2=1.0):
    """Independent Lagrange equations of two uniform rods (absolute angles a, b)."""
    I1, I2 = m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12

    def f(t, y):
        a, b, ad, bd = y
        M = np.array([[I1 + m1 * l1 ** 2 / 4 + m2 * l1 ** 2, m2 * l1 * l2 / 2 * np.cos(a - b)],
                      [m2 * l1 * l2 / 2 * np.cos(a - b), I2 + m2 * l2 ** 2 / 4]])
        rhs = np.array([-m2 * l1 * l2 / 2 * np.sin(a - b) * bd ** 2 - (m1 / 2 + m2) * G * l1 * np.sin(a),
                        m2 * l1 * l2 / 2 * np.sin(a - b) * ad ** 2 - m2 * G * l2 / 2 * np.sin(b)])
        acc = np.linalg.solve(M, rhs)
        return [ad, bd, acc[0], acc[1]]
    return f


def test_double_pendulum_short_horizon_against_lagrange():
    # trajectory comparison only over 1 s (chaotic); tolerance 1e-7 rad
    s = MultibodySystem(ex.double_pendulum())
    res = run(s, 1.0, n_out=11, rtol=1e-12, atol=1e-4)
    ref = solve_ivp(_lagrange_double(), (0, 1.0), [1.2, 0.6, 0.0, 0.0], t_eval=res.t,
                    rtol=1e-12, atol=1e-12, method="DOP853")
    a = res.y[:, 0]
    b = res.y[:, 0] + res.y[:, 1]  # relative -> absolute
    assert np.abs(a - ref.y[0]).max() < 1e-7
    assert np.abs(b - ref.y[1]).max() < 1e-7
