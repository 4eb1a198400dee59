"""Tree mass matrix and bias forces against brute force (differentiation of the kinetic
energy built from body poses only), and positive definiteness on random configurations."""

from dataclasses import replace

import numpy as np
import pytest

from evcosim.multibody import MultibodySystem
from evcosim.multibody import examples as ex


def _poses(s, z):
    forward = np.concatenate([z, np.zeros(s.ni)])
    s._kin(0.0, forward)
    out = []
    for b in s.model.bodies:
        pos, R, _, _ = s.body_state(b.name)
        out.append((pos + R @ np.asarray(b.com), R))
    return out


def _kinetic_fd(s, z, zd):
    """T(z, zd) with body velocities from Richardson-extrapolated central differences of
    the poses along zd (no use of the engine's velocity recursion)."""
    P = {h: (_poses(s, z + h * zd), _poses(s, z - h * zd)) for h in (1e-3, 5e-4)}
    base = _poses(s, z)
    T = 0.0
    for i, b in enumerate(s.model.bodies):
        def d(h):
            (gp, Rp), (gm, Rm) = P[h][0][i], P[h][1][i]
            return (gp - gm) / (2 * h), (Rp - Rm) / (2 * h)
        v1, R1 = d(1e-3)
        v2, R2 = d(5e-4)
        v, Rd = (4 * v2 - v1) / 3, (4 * R2 - R1) / 3
        R = base[i][1]
        W = Rd @ R.T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        T += 0.5 * b.mass * v @ v + 0.5 * w @ (R @ np.asarray(b.inertia) @ R.T) @ w
    return T


def _universal_chain(n):
    return replace(ex.chain(n, joint="universal"), gravity=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("build, seed", [
    (lambda: ex.random_tree(5, seed=1, gravity=(0, 0, 0)), 1),
    (lambda: ex.random_tree(5, seed=2, gravity=(0, 0, 0)), 2),
    (lambda: _universal_chain(3), 3),          # universal joints in series
])
def test_mass_matrix_and_bias_against_brute_force(build, seed):
    # tolerance 1e-8 relative to the largest entry
    s = MultibodySystem(build())
    rng = np.random.default_rng(seed)
    n = s.nz
    z, zd = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    M, Q = s.mass_matrix(z, zd=zd)
    E = np.eye(n)
    Ti = [_kinetic_fd(s, z, E[i]) for i in range(n)]
    Mb = np.array([[2 * Ti[i] if i == j else _kinetic_fd(s, z, E[i] + E[j]) - Ti[i] - Ti[j]
                    for j in range(n)] for i in range(n)])
    assert np.abs(M - Mb).max() < 1e-8 * np.abs(M).max()
    # Lagrange: Q = -Mdot zd + 1/2 zd^T dM/dz zd (no applied forces); dM/dz by central
    # differences of the (just verified) mass matrix
    h = 1e-5
    dM = [(s.mass_matrix(z + h * E[k])[0] - s.mass_matrix(z - h * E[k])[0]) / (2 * h) for k in range(n)]
    Qb = -sum(dM[k] * zd[k] for k in range(n)) @ zd + 0.5 * np.array([zd @ dM[k] @ zd for k in range(n)])
    assert np.abs(Q - Qb).max() < 1e-8 * np.abs(Q).max()


def test_gravity_forces_against_potential():
    # Q_gravity = -dV/dz by central differences; tolerance 1e-8 relative
    s = MultibodySystem(ex.random_tree(6, seed=4))
    rng = np.random.default_rng(4)
    z = rng.uniform(-1, 1, s.nz)
    _, Q = s.mass_matrix(z)
    h = 1e-6
    V = lambda zz: s.potential_energy(0.0, np.concatenate([zz, np.zeros(s.ni)]))
    dV = np.array([(V(z + h * e) - V(z - h * e)) / (2 * h) for e in np.eye(s.nz)])
    assert np.abs(Q + dV).max() < 1e-8 * np.abs(Q).max()


def test_mass_matrix_symmetric_positive_definite():
    for seed in range(3):
        s = MultibodySystem(ex.random_tree(8, seed=10 + seed))
        rng = np.random.default_rng(seed)
        for _ in range(4):
            M, _ = s.mass_matrix(rng.uniform(-np.pi, np.pi, s.nz))
            assert np.abs(M - M.T).max() == 0.0
            assert np.linalg.eigvalsh(M).min() > 0.0
    # the reduced mass matrix of a closed-loop system as well
    s = MultibodySystem(ex.car_rig())
    Mi = s.reduced_mass_matrix(0.0, s.y0)
    assert np.abs(Mi - Mi.T).max() < 1e-9 * np.abs(Mi).max()
    assert np.linalg.eigvalsh(Mi).min() > 0.0


@pytest.mark.parametrize("n", [2, 5])
def test_universal_chain_builds_with_perpendicular_axes(n):
    m = ex.chain(n, joint="universal")
    assert len(m.coordinates) == 2 * n
    for j in m.joints:
        assert j.type == "universal" and abs(np.dot(j.axis, j.axis2)) == 0.0
    s = MultibodySystem(m)
    assert s.nz == 2 * n and np.linalg.eigvalsh(s.mass_matrix(np.full(s.nz, 0.3))[0]).min() > 0.0
