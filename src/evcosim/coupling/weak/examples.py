"""Small co-simulation test problems with known answers.

**Two-mass oscillator split in two** (the classic test of explicit coupling,
e.g. Arnold, CISM 507; Gomes et al. 2018): masses m1, m2 on ground springs k1, k2 and dampers d1, d2,
joined by a stiff spring-damper kc, dc that belongs to the second unit
(force-displacement coupling):

    unit "m1": m1 x1'' = -k1 x1 - d1 v1 - F            input F,  outputs x1, v1
    unit "m2": m2 x2'' = -k2 x2 - d2 v2 + F            inputs x1, v1,  outputs F, x2, v2
               F = kc (x1 - x2) + dc (v1 - v2)  (direct feedthrough x1, v1 -> F)

The graph has feedthrough in one unit only, so no algebraic loop; Jacobi with
constant extrapolation is stable only below a macro step set by the spectral radius
of its one-step map (:func:`oscillator_jacobi0_map`).

**Algebraic loop**: unit "a" (state x, x' = -x) outputs y_a = x + g_a u_a, unit "b"
(stateless) outputs y_b = g_b u_b; joined a.y -> b.u, b.y -> a.u the outputs
satisfy y_a = x / (1 - g_a g_b): a loop through direct feedthrough in both units.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...subsystem import Subsystem
from .native import NativeUnit

# p = [m, k, kc, dc, d]  (d: damper to ground)


@njit(cache=True)
def mass1_derivatives(t, x, u, p, dx):
    dx[0] = x[1]
    dx[1] = (-p[1] * x[0] - p[4] * x[1] - u[0]) / p[0]


@njit(cache=True)
def mass1_outputs(t, x, u, p, v):
    v[0] = x[0]
    v[1] = x[1]


@njit(cache=True)
def mass2_derivatives(t, x, u, p, dx):
    F = p[2] * (u[0] - x[0]) + p[3] * (u[1] - x[1])
    dx[0] = x[1]
    dx[1] = (-p[1] * x[0] - p[4] * x[1] + F) / p[0]


@njit(cache=True)
def mass2_outputs(t, x, u, p, v):
    v[0] = p[2] * (u[0] - x[0]) + p[3] * (u[1] - x[1])
    v[1] = x[0]
    v[2] = x[1]


def oscillator(m1=1.0, m2=1.0, k1=1.0, k2=1.0, kc=1e4, dc=2.0, d1=0.5, d2=0.5, x10=0.0, x20=1e-3):
    """(subsystems m1, m2; connections) of the split two-mass oscillator [SI]."""
    s1 = Subsystem("m1", ("x1", "v1"), ("F",), ("x1", "v1"),
                   {"x1": "m", "v1": "m/s", "F": "N"}, np.array([m1, k1, kc, dc, d1]),
                   np.array([x10, 0.0]), mass1_derivatives, mass1_outputs, atol=np.array([1e-12, 1e-10]))
    s2 = Subsystem("m2", ("x2", "v2"), ("x1", "v1"), ("F", "x2", "v2"),
                   {"x2": "m", "v2": "m/s", "x1": "m", "v1": "m/s", "F": "N"},
                   np.array([m2, k2, kc, dc, d2]), np.array([x20, 0.0]), mass2_derivatives, mass2_outputs,
                   feedthrough=("x1", "v1"), atol=np.array([1e-12, 1e-10]))
    conns = [("m1.x1", "m2.x1"), ("m1.v1", "m2.v1"), ("m2.F", "m1.F")]
    return s1, s2, conns


def oscillator_matrix(m1=1.0, m2=1.0, k1=1.0, k2=1.0, kc=1e4, dc=2.0, d1=0.5, d2=0.5, **_):
    """A of the monolithic system z' = A z, z = [x1, v1, x2, v2]."""
    return np.array([[0, 1, 0, 0],
                     [-(k1 + kc) / m1, -(dc + d1) / m1, kc / m1, dc / m1],
                     [0, 0, 0, 1],
                     [kc / m2, dc / m2, -(k2 + kc) / m2, -(dc + d2) / m2]], float)


def oscillator_jacobi0_map(H, m1=1.0, m2=1.0, k1=1.0, k2=1.0, kc=1e4, dc=2.0, d1=0.5, d2=0.5, **_):
    """The one-step map z_n+1 = Phi z_n of Jacobi coupling with constant
    extrapolation: over [T, T+H] unit 1 holds F_n = kc (x1 - x2) + dc (v1 - v2) at
    T_n, unit 2 holds x1, v1 at T_n; each integrates exactly. Built from the
    augmented system w = [x1, v1, F_hold, x2, v2, x1_hold, v1_hold] with zero
    rates for the held inputs, Phi = P expm(M H) Q."""
    from scipy.linalg import expm
    M = np.zeros((7, 7))
    M[0, 1] = 1.0
    M[1, 0], M[1, 1], M[1, 2] = -k1 / m1, -d1 / m1, -1.0 / m1
    M[3, 4] = 1.0
    M[4, 3], M[4, 4] = -(k2 + kc) / m2, -(dc + d2) / m2
    M[4, 5], M[4, 6] = kc / m2, dc / m2
    Q = np.zeros((7, 4))
    Q[0, 0] = Q[1, 1] = Q[3, 2] = Q[4, 3] = 1.0
    Q[2] = [kc, dc, -kc, -dc]
    Q[5, 0] = Q[6, 1] = 1.0
    P = np.zeros((4, 7))
    P[0, 0] = P[1, 1] = P[2, 3] = P[3, 4] = 1.0
    return P @ expm(M * H) @ Q


def oscillator_units(method="cvode-bdf", rtol=1e-10, **params):
    from ...solvers.base import SolverOptions
    s1, s2, conns = oscillator(**params)
    opts = SolverOptions(rtol=rtol, atol=1.0)
    return [NativeUnit("m1", [s1], method=method, options=opts),
            NativeUnit("m2", [s2], method=method, options=opts)], conns


# --- algebraic loop --------------------------------------------------------------
# p = [g]

@njit(cache=True)
def loop_a_derivatives(t, x, u, p, dx):
    dx[0] = -x[0]


@njit(cache=True)
def loop_a_outputs(t, x, u, p, v):
    v[0] = x[0] + p[0] * u[0]


@njit(cache=True)
def loop_b_derivatives(t, x, u, p, dx):
    return


@njit(cache=True)
def loop_b_outputs(t, x, u, p, v):
    v[0] = p[0] * u[0]


def algebraic_loop(ga=0.5, gb=0.8, x0=1.0):
    """(subsystems a, b; connections) of the loop y_a = x + ga y_b, y_b = gb y_a."""
    a = Subsystem("a", ("x",), ("u",), ("y",), {}, np.array([ga]), np.array([x0]),
                  loop_a_derivatives, loop_a_outputs, feedthrough=("u",))
    b = Subsystem("b", (), ("u",), ("y",), {}, np.array([gb]), np.zeros(0),
                  loop_b_derivatives, loop_b_outputs, feedthrough=("u",))
    return a, b, [("a.y", "b.u"), ("b.y", "a.u")]
