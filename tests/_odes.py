"""Compiled right-hand sides of the solver tests (module level, cached on disk)."""

import numpy as np
from numba import njit


@njit(cache=True)
def linear(t, y, p, dy):
    """dy/dt = A y with A = p[:n*n] row by row."""
    n = y.size
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[i * n + j] * y[j]
        dy[i] = s


@njit(cache=True)
def below_threshold(t, y, p, g):
    """Event: y[0] - p[-1] changes sign."""
    g[0] = y[0] - p[p.size - 1]


@njit(cache=True)
def nan_after(t, y, p, dy):
    """dy/dt = -y until t = p[0], NaN afterwards."""
    for i in range(y.size):
        dy[i] = -y[i] if t <= p[0] else np.nan


@njit(cache=True)
def smooth(t, y, p, dy):
    """A smooth nonlinear problem: a forced Van der Pol-like oscillator, damping p[0]."""
    dy[0] = y[1]
    dy[1] = -y[0] - 0.5 * (y[0] * y[0] - 1.0) * y[1] * p[0] + 0.1 * np.cos(t)


@njit(cache=True)
def linear_until(t, y, p, dy):
    """dy/dt = A y with A = p[:n*n] row by row up to t = p[n*n], NaN afterwards
    (one right-hand side for all unit tests: fewer loops to compile)."""
    n = y.size
    bad = t > p[n * n]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[i * n + j] * y[j]
        dy[i] = np.nan if bad else s


@njit(cache=True)
def pedal_plant_derivatives(t, x, u, p, dx):
    """A point mass that accelerates exactly as the cycle driver's pedal scale
    assumes: dV/dt = gas a_gas(V) - brake a_brake - (c0 tanh(V / 0.01) + c2 V |V|),
    a_gas(V) = a_gas0 max(1 - V / v_gas0, k_min); p = [a_gas0, v_gas0, k_min,
    a_brake, c0, c2]; u = [gas, brake]."""
    V = x[0]
    a_gas = p[0] * max(1.0 - abs(V) / p[1], p[2])
    dx[0] = u[0] * a_gas - u[1] * p[3] - (p[4] * np.tanh(V / 0.01) + p[5] * V * abs(V))


@njit(cache=True)
def pedal_plant_outputs(t, x, u, p, v):
    v[0] = x[0]


@njit(cache=True)
def flywheel_derivatives(t, x, u, p, dx):
    """A flywheel of inertia p[0]: d omega / dt = T / J (input T)."""
    dx[0] = u[0] / p[0]


@njit(cache=True)
def flywheel_outputs(t, x, u, p, v):
    """Its speed omega, a function of the state alone."""
    v[0] = x[0]
