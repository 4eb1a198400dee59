"""Free-floating body without gravity: momenta conserved, torque-free precession;
floating chassis on four prismatic spring-dampers settling to static equilibrium."""

import numpy as np

from evcosim.multibody import MultibodySystem
from evcosim.multibody import examples as ex
from _mbtools import run


def _momenta(s, t, y):
    s._kin(t, y)
    b = s.model.bodies[0]
    pos, R, v, w = s.body_state(b.name)
    J = R @ np.asarray(b.inertia) @ R.T
    p = b.mass * v
    return p, np.cross(pos, p) + J @ w, R, w


def test_free_body_momenta_conserved():
    # linear and angular momentum about the origin conserved to 1e-9 relative over 3 s
    s = MultibodySystem(ex.free_body())
    res = run(s, 3.0, n_out=31, rtol=1e-12, atol=1e-3)
    p0, H0, _, _ = _momenta(s, 0.0, res.y[0])
    for t, y in zip(res.t, res.y):
        p, H, _, _ = _momenta(s, t, y)
        assert np.abs(p - p0).max() < 1e-9 * np.linalg.norm(p0)
        assert np.abs(H - H0).max() < 1e-9 * np.linalg.norm(H0)
    E = [s.energy(t, y) for t, y in zip(res.t, res.y)]
    assert np.ptp(E) < 1e-9 * E[0]


def test_torque_free_precession_symmetric_body():
    # I1 = I2: in body axes omega_3 is constant and (omega_1, omega_2) turns at
    # lambda = (I3 - I1) / I1 omega_3; phase error below 1e-8 rad over 3 s
    I1, I3 = 0.2, 0.3
    s = MultibodySystem(ex.free_body(inertia=(I1, I1, I3), symmetric=True, w0=(0.4, 0.0, 2.0)))
    res = run(s, 3.0, n_out=31, rtol=1e-12, atol=1e-3)
    lam = (I3 - I1) / I1 * 2.0
    for t, y in zip(res.t, res.y):
        _, _, R, w = _momenta(s, t, y)
        wb = R.T @ w
        assert abs(wb[2] - 2.0) < 1e-9
        phase = np.angle((wb[0] + 1j * wb[1]) * np.exp(-1j * lam * t))
        assert abs(phase) < 1e-8 and abs(np.hypot(wb[0], wb[1]) - 0.4) < 1e-9


def test_chassis_settles_spring_forces_equal_weight():
    # after 4 s the motion has died out (speeds < 1e-6) and the four suspension forces
    # sum to the chassis weight within 1e-6 relative
    m = ex.chassis_on_springs()
    s = MultibodySystem(m)
    res = run(s, 4.0, n_out=5, rtol=1e-8, atol=1.0)
    y = res.y[-1]
    assert np.abs(y[s.nz:]).max() < 1e-6
    springs = [f for f in m.forces if type(f).__name__ == "JointSpring"]
    F = sum(-f.stiffness * (y[s.cindex[f.coordinate]] - f.q_free) for f in springs)
    W = m.body("chassis").mass * 9.81
    assert abs(-F / W - 1) < 1e-6
    # and the reactions report agrees: the tyre springs carry the whole weight
    total = sum(b.mass for b in m.bodies) * 9.81
    tyres = 0.0
    for f in m.forces:
        if type(f).__name__ == "Spring" and "_" not in f.name:
            pa = s.point_position(4.0, y, f.body_a, f.point_a)
            L = np.linalg.norm(pa - np.asarray(f.point_b))
            tyres += f.stiffness * (f.free_length - L)
    assert abs(tyres / total - 1) < 1e-5
