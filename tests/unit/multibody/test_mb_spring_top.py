"""Prismatic mass-spring (analytic oscillation) and a heavy symmetric top (steady precession)."""

import numpy as np

from evcosim.multibody import MultibodySystem
from evcosim.multibody import examples as ex
from _mbtools import run

G = 9.81


def test_prismatic_mass_spring_analytic():
    # x(t) = x_s + (x0 - x_s) cos(w t) + v0/w sin(w t), x_s = -m g / k; tolerance 1e-9 m
    m, k, x0, v0 = 2.0, 800.0, 0.05, 0.3
    s = MultibodySystem(ex.prismatic_spring(mass=m, k=k, x0=x0, v0=v0))
    res = run(s, 1.0, n_out=51, rtol=1e-12, atol=1e-3)
    w = np.sqrt(k / m)
    xs = -m * G / k
    x = xs + (x0 - xs) * np.cos(w * res.t) + v0 / w * np.sin(w * res.t)
    assert np.abs(res.y[:, 0] - x).max() < 1e-9
    v = -(x0 - xs) * w * np.sin(w * res.t) + v0 * np.cos(w * res.t)
    assert np.abs(res.y[:, 1] - v).max() < 1e-7


def test_prismatic_constant_force_input():
    # a constant input force F shifts the equilibrium by F / k; tolerance 1e-9 m
    m, k, F = 2.0, 800.0, 40.0
    s = MultibodySystem(ex.prismatic_spring(mass=m, k=k, x0=0.0, v0=0.0, gravity=False))
    res = run(s, 0.5, n_out=26, rtol=1e-12, atol=1e-3, u=[F])
    w = np.sqrt(k / m)
    assert np.abs(res.y[:, 0] - F / k * (1 - np.cos(w * res.t))).max() < 1e-9


def test_heavy_top_steady_precession():
    # started on the slow steady precession root of (I3-Ip) cos(th) W^2 + I3 phid W - m g l = 0,
    # the tilt stays constant and psi advances at W (tolerance 1e-6 relative);
    # the gyroscopic approximation W = m g l / (I3 w3) agrees within twice the term it
    # neglects, Ip W cos(th) / (I3 w3) (3 % here)
    m, l, I1, I3, th, spin = 1.0, 0.1, 2e-3, 4e-3, 0.5, 150.0
    W = ex.steady_precession(m, l, I1 + m * l * l, I3, th, spin)[0]   # I1 about the pivot
    s = MultibodySystem(ex.top(m, l, I1, I3, th, spin, W))
    res = run(s, 1.0, n_out=11, rtol=1e-11, atol=1e-3)
    psi, theta = res.y[:, 0], res.y[:, 1]
    assert np.abs(theta - th).max() < 1e-6
    rate = (psi[-1] - psi[0]) / (res.t[-1] - res.t[0])
    assert abs(rate / W - 1) < 1e-6
    w3 = spin + W * np.cos(th)
    neglected = (I1 + m * l * l) * W * np.cos(th) / (I3 * w3)
    assert abs(rate / (m * G * l / (I3 * w3)) - 1) < 2 * neglected
    E = [s.energy(t, y) for t, y in zip(res.t, res.y)]
    assert np.ptp(E) / abs(E[0]) < 1e-8
