"""Known-answer mechanisms built with the engine (tests, benchmarks, templates).

Every function returns a :class:`~evcosim.multibody.model.Model`; lengths in m,
masses in kg, angles in rad. Frames: z up unless stated (gravity -9.81 m/s^2 along z).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kinematics import harmonic
from .model import Body, Coupling, Cut, Joint, JointForce, JointSpring, Model, Spring, Wrench

G = 9.81


def _rod_inertia(m, L, axis="x"):
    """Slender rod along ``axis`` (small radial thickness to keep it non-degenerate)."""
    i = m * L * L / 12.0
    e = 1e-6 * m
    return {"x": (e, i, i), "y": (i, e, i), "z": (i, i, e)}[axis]


def pendulum(length=1.0, mass=1.0, theta0=0.1, point_mass=True) -> Model:
    """A bob on a massless rod, hinge about x through the origin; theta from -z."""
    J = (0.0, 0.0, 0.0) if point_mass else _rod_inertia(mass, length, "z")
    return Model("pendulum", bodies=[Body("bob", mass, com=(0, 0, -length), inertia=J)],
                 joints=[Joint("hinge", "revolute", "ground", "bob", axis=(1, 0, 0), q0=(theta0,))],
                 output_bodies=("bob",))


def double_pendulum(l1=1.0, l2=1.0, m1=1.0, m2=1.0, q0=(1.2, -0.6), qd0=(0.0, 0.0)) -> Model:
    """Two uniform rods hinged about x (a compound double pendulum)."""
    return Model("double_pendulum",
                 bodies=[Body("link1", m1, com=(0, 0, -l1 / 2), inertia=_rod_inertia(m1, l1, "z")),
                         Body("link2", m2, com=(0, 0, -l2 / 2), inertia=_rod_inertia(m2, l2, "z"))],
                 joints=[Joint("j1", "revolute", "ground", "link1", axis=(1, 0, 0), q0=(q0[0],), qd0=(qd0[0],)),
                         Joint("j2", "revolute", "link1", "link2", point=(0, 0, -l1), axis=(1, 0, 0),
                               q0=(q0[1],), qd0=(qd0[1],))])


def prismatic_spring(mass=2.0, k=800.0, c=0.0, x0=0.05, v0=0.0, gravity=True) -> Model:
    """A mass on a vertical prismatic joint held by a spring to the ground; x is the
    joint coordinate (0 at the spring's free length)."""
    return Model("prismatic_spring", bodies=[Body("mass", mass, inertia=(0.01, 0.01, 0.01))],
                 joints=[Joint("slide", "prismatic", "ground", "mass", axis=(0, 0, 1), q0=(x0,), qd0=(v0,))],
                 forces=[JointSpring("spring", "slide", stiffness=k, damping=c),
                         JointForce("push", "slide")],
                 gravity=(0, 0, -G) if gravity else (0, 0, 0))


def top(mass=1.0, l=0.1, I1=2e-3, I3=4e-3, theta=0.5, spin=150.0, precession=None) -> Model:
    """A heavy symmetric top on a spherical joint at the origin (zxz Euler angles:
    precession psi, nutation theta, spin phi); centre of mass at l on the body z axis.
    I1, I3 are the moments about the centre of mass; default ``precession`` is the
    slow steady rate (:func:`steady_precession` with I1 + m l^2 about the pivot)."""
    if precession is None:
        precession = steady_precession(mass, l, I1 + mass * l * l, I3, theta, spin)[0]
    return Model("top", bodies=[Body("top", mass, com=(0, 0, l), inertia=(I1, I1, I3))],
                 joints=[Joint("pivot", "spherical", "ground", "top", sequence="zxz",
                               q0=(0.0, theta, 0.0), qd0=(precession, 0.0, spin))])


def steady_precession(m, l, I1, I3, theta, spin):
    """Steady precession rates (slow, fast) of a heavy symmetric top: the roots Ω of
    (I3 - I1) cosθ Ω² + I3 φ̇ Ω - m g l = 0 (I1 the transverse moment about the pivot,
    φ̇ the spin relative to the precessing frame, θ the tilt from the vertical)."""
    a = (I3 - I1) * np.cos(theta)
    b = I3 * spin
    c = -m * G * l
    if abs(a) < 1e-15:
        return (-c / b, np.inf)
    disc = np.sqrt(b * b - 4 * a * c)
    r1, r2 = (-b + disc) / (2 * a), (-b - disc) / (2 * a)
    return tuple(sorted((r1, r2), key=abs))


def four_bar(a=1.0, b=3.0, c=2.5, d=3.0, theta2=0.6, omega2=2.0, masses=(1.0, 2.0, 1.5),
             independent=("crank",), cut="revolute", gravity=False) -> Model:
    """Planar four-bar in the xy plane: crank a (pivot at the origin), coupler b, rocker c
    (pivot at (d, 0, 0)); the coupler-rocker pin is the cut (a 3D revolute cut: three of
    its five equations are redundant in the plane, which the partition detects)."""
    th3, th4 = four_bar_angles(a, b, c, d, theta2)
    ma, mb, mc = masses
    return Model(
        "four_bar",
        bodies=[Body("crank", ma, com=(a / 2, 0, 0), inertia=_rod_inertia(ma, a)),
                Body("coupler", mb, com=(b / 2, 0, 0), inertia=_rod_inertia(mb, b)),
                Body("rocker", mc, com=(c / 2, 0, 0), inertia=_rod_inertia(mc, c))],
        joints=[Joint("crank", "revolute", "ground", "crank", q0=(theta2,), qd0=(omega2,)),
                Joint("coupler", "revolute", "crank", "coupler", point=(a, 0, 0),
                      q0=(th3 - theta2 + 0.05,)),
                Joint("rocker", "revolute", "ground", "rocker", point=(d, 0, 0), q0=(th4 - 0.05,))],
        cuts=[Cut("pin", cut, "coupler", (b, 0, 0), "rocker", (c, 0, 0))],
        independent=tuple(independent), gravity=(0, -G, 0) if gravity else (0, 0, 0))


def four_bar_angles(a, b, c, d, theta2, branch=1):
    """Closed-form position analysis: coupler and rocker angles (absolute, from x) for
    crank angle theta2, by intersecting the circles about the crank tip and the rocker
    pivot (``branch`` +1: the open configuration with the coupler above the x axis)."""
    Ax, Ay = a * np.cos(theta2), a * np.sin(theta2)
    dx, dy = d - Ax, -Ay
    e = np.hypot(dx, dy)
    cos_g = (b * b + e * e - c * c) / (2 * b * e)
    g = np.arccos(np.clip(cos_g, -1, 1))
    th3 = np.arctan2(dy, dx) + branch * g
    Bx, By = Ax + b * np.cos(th3), Ay + b * np.sin(th3)
    th4 = np.arctan2(By, Bx - d)
    return th3, th4


def slider_crank(r=0.1, l=0.35, theta0=0.4, omega0=20.0, masses=(1.0, 0.8, 0.5),
                 gravity=False) -> Model:
    """Crank r about z at the origin, connecting rod l, slider on a prismatic joint along
    x; the rod-slider pin is a revolute cut (redundant in the plane)."""
    ma, mb, mc = masses
    x = slider_position(r, l, theta0)
    phi = np.arcsin(-r * np.sin(theta0) / l)
    return Model(
        "slider_crank",
        bodies=[Body("crank", ma, com=(r / 2, 0, 0), inertia=_rod_inertia(ma, r)),
                Body("rod", mb, com=(l / 2, 0, 0), inertia=_rod_inertia(mb, l)),
                Body("slider", mc, inertia=(1e-4, 1e-4, 1e-4))],
        joints=[Joint("crank", "revolute", "ground", "crank", q0=(theta0,), qd0=(omega0,)),
                Joint("rod", "revolute", "crank", "rod", point=(r, 0, 0), q0=(phi - theta0 + 0.03,)),
                Joint("slider", "prismatic", "ground", "slider", axis=(1, 0, 0), q0=(x - 0.01,))],
        cuts=[Cut("pin", "revolute", "rod", (l, 0, 0), "slider", (0, 0, 0))],
        independent=("crank",), gravity=(0, -G, 0) if gravity else (0, 0, 0))


def slider_position(r, l, theta):
    """Closed-form slider position x(θ) = r cos θ + sqrt(l² - r² sin² θ)."""
    return r * np.cos(theta) + np.sqrt(l * l - (r * np.sin(theta)) ** 2)


def free_body(mass=2.0, inertia=(0.1, 0.2, 0.3), v0=(0.3, -0.2, 0.1), w0=(0.5, 0.1, 2.0),
              symmetric=False) -> Model:
    """A free-floating body (floating joint, zyx angles), no gravity. The body angular
    velocity w0 is given in body axes at zero angles (= global axes there)."""
    J = (inertia[0], inertia[0], inertia[2]) if symmetric else inertia
    return Model("free_body", bodies=[Body("body", mass, inertia=J)],
                 joints=[Joint("free", "floating", "ground", "body",
                               q0=(0, 0, 0, 0.0, 0.0, 0.0), qd0=(*v0, w0[2], w0[1], w0[0]))],
                 gravity=(0, 0, 0), output_bodies=("body",))


def chassis_on_springs(mass=400.0, inertia=(120.0, 400.0, 450.0), k=2.0e4, c=2.0e3,
                       wheel_mass=20.0, k_tyre=2.0e5, c_tyre=500.0, k_shear=1.0e5, c_shear=5.0e3,
                       half_track=0.75,
                       half_base=1.3, z0=0.5, tilt=(0.02, -0.03)) -> Model:
    """A floating chassis on four prismatic spring-dampers (the suspension, along the
    chassis z axis) carrying four wheel bodies that rest on the ground through
    vertical tyre springs (point-to-point, anchored 5 m below). Starts tilted by
    ``tilt`` (roll, pitch) and settles to static equilibrium, where the four
    suspension forces sum to the chassis weight."""
    corners = [(half_base, half_track), (half_base, -half_track), (-half_base, half_track),
               (-half_base, -half_track)]
    bodies = [Body("chassis", mass, inertia=inertia)]
    joints = [Joint("chassis", "floating", "ground", "chassis",
                    q0=(0, 0, z0, 0, tilt[1], tilt[0]))]
    forces = []
    for i, (x, y) in enumerate(corners):
        n = f"wheel{i}"
        bodies.append(Body(n, wheel_mass, inertia=(0.5, 0.8, 0.5)))
        joints.append(Joint(f"susp{i}", "prismatic", "chassis", n, point=(x, y, -0.3), axis=(0, 0, 1)))
        forces.append(JointSpring(f"spring{i}", f"susp{i}", stiffness=k, damping=c))
        forces.append(Spring(f"tyre{i}", n, (0, 0, 0), "ground", (x, y, -5.0), stiffness=k_tyre,
                             damping=c_tyre, free_length=5.0 + z0 - 0.3 + 0.01))
        zw = z0 - 0.3
        for axis, (dx, dy) in (("x", (50.0, 0.0)), ("y", (0.0, 50.0))):  # tyre shear
            forces.append(Spring(f"tyre{i}_{axis}", n, (0, 0, 0), "ground", (x + dx, y + dy, zw),
                                 stiffness=k_shear, damping=c_shear, free_length=50.0))
    return Model("chassis_on_springs", bodies=bodies, joints=joints, forces=forces,
                 output_bodies=("chassis",))


def chain(n=10, length=0.3, mass=0.5, joint="revolute") -> Model:
    """A hanging chain of n links about alternating x / y axes (a universal joint's
    second axis is the other of the two)."""
    bodies, joints = [], []
    parent = "ground"
    for i in range(n):
        b = f"link{i}"
        bodies.append(Body(b, mass, com=(0, 0, -length / 2), inertia=_rod_inertia(mass, length, "z")))
        ax, other = ((1, 0, 0), (0, 1, 0)) if i % 2 == 0 else ((0, 1, 0), (1, 0, 0))
        joints.append(Joint(f"j{i}", joint, parent, b, point=(0, 0, -length if i else 0), axis=ax,
                            axis2=other if joint == "universal" else None,
                            q0=(0.1,) * (2 if joint == "universal" else 1)))
        parent = b
    return Model(f"chain{n}", bodies=bodies, joints=joints)


def random_tree(n=8, seed=0, types=("revolute", "prismatic", "cylindrical", "universal",
                                    "spherical", "floating"), gravity=(0.0, 0.0, -9.81)) -> Model:
    """A random open tree of n bodies with random joints, axes, points and inertias."""
    rng = np.random.default_rng(seed)
    bodies, joints = [], []

    def unit():
        v = rng.normal(size=3)
        return tuple(v / np.linalg.norm(v))

    for i in range(n):
        m = float(rng.uniform(0.5, 3.0))
        dims = rng.uniform(0.1, 0.6, size=3)
        Id = m / 12 * np.array([dims[1] ** 2 + dims[2] ** 2, dims[0] ** 2 + dims[2] ** 2,
                                dims[0] ** 2 + dims[1] ** 2])
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        J = Q @ np.diag(Id) @ Q.T
        J = 0.5 * (J + J.T)
        bodies.append(Body(f"b{i}", m, com=tuple(rng.uniform(-0.3, 0.3, 3)), inertia=J))
        parent = "ground" if i == 0 else f"b{int(rng.integers(0, i))}"
        t = types[int(rng.integers(0, len(types)))] if i else ("floating" if "floating" in types else types[0])
        a = unit()
        a2 = unit()
        while np.linalg.norm(np.cross(a, a2)) < 0.3:
            a2 = unit()
        joints.append(Joint(f"j{i}", t, parent, f"b{i}", point=tuple(rng.uniform(-0.5, 0.5, 3)),
                            child_point=tuple(rng.uniform(-0.2, 0.2, 3)), axis=a, axis2=a2,
                            sequence="zyx"))
    return Model(f"random{n}_{seed}", bodies=bodies, joints=joints, gravity=gravity)


def car_rig(mass=1200.0, k=3.0e4, c=3.0e3) -> Model:
    """A car-like test rig: floating chassis (6 dof) and four corners, each a lower arm
    (revolute on the chassis), an upright (spherical on the lower arm), an upper arm
    (revolute on the chassis) closed on the upright by a spherical cut, a tie rod
    (distance cut chassis - upright) and a wheel (revolute on the upright): 2 dof per
    corner (wheel travel and spin), 14 dof, 30 coordinates, 16 constraint equations.
    Wheel torques are inputs (``drive0..3`` [N m]), tyre forces enter as wrenches
    (``tyre0..3``)."""
    bodies = [Body("chassis", mass, com=(0, 0, 0.1), inertia=(450.0, 1800.0, 2000.0))]
    joints = [Joint("chassis", "floating", "ground", "chassis", q0=(0, 0, 0.5, 0, 0, 0))]
    cuts, forces = [], []
    for i, (x, s) in enumerate([(1.3, 1), (1.3, -1), (-1.3, 1), (-1.3, -1)]):
        la, up, ua, wh = f"lower{i}", f"upright{i}", f"upper{i}", f"wheel{i}"
        bodies += [Body(la, 8.0, com=(0, 0.2 * s, 0), inertia=(0.1, 0.02, 0.1)),
                   Body(up, 12.0, com=(0, 0, 0.15), inertia=(0.2, 0.2, 0.05)),
                   Body(ua, 5.0, com=(0, 0.175 * s, 0), inertia=(0.05, 0.01, 0.05)),
                   Body(wh, 15.0, inertia=(0.5, 0.9, 0.5))]
        joints += [Joint(la, "revolute", "chassis", la, point=(x, 0.3 * s, -0.2), axis=(1, 0, 0)),
                   Joint(up, "spherical", la, up, point=(0, 0.4 * s, 0)),
                   Joint(ua, "revolute", "chassis", ua, point=(x, 0.35 * s, 0.1), axis=(1, 0, 0)),
                   Joint(wh, "revolute", up, wh, point=(0, 0.1 * s, 0.05), axis=(0, 1, 0))]
        cuts += [Cut(f"ball{i}", "spherical", ua, (0, 0.35 * s, 0), up, (0, 0, 0.3)),
                 Cut(f"tierod{i}", "distance", "chassis", (x + 0.15, 0.35 * s, -0.05), up,
                     (0.15, 0, 0.15), length=0.35)]
        forces += [Spring(f"spring{i}", "chassis", (x, 0.5 * s, 0.3), la, (0, 0.3 * s, 0),
                          stiffness=k, damping=c, free_length=float(np.hypot(0.3, 0.2)) + 0.05),
                   JointForce(f"drive{i}", wh), Wrench(f"tyre{i}", wh)]
    return Model("car_rig", bodies=bodies, joints=joints, cuts=cuts, forces=forces,
                 output_bodies=("chassis",),
                 output_coordinates=tuple(f"wheel{i}" for i in range(4)))


def _disc(J):
    """Inertia (J/2, J/2, J) of a thin disc spinning about z [kg m^2]."""
    return (0.5 * J, 0.5 * J, J)


def geared_flywheels(J1=0.2, J2=0.05, ratio=3.0, w0=1.0) -> Model:
    """Two flywheels on revolute joints about z, geared q2 = ratio q1 (coupling
    ``gear``); the torque on the first is the input ``torque`` [N m]. Closed form:
    q1'' = T / (J1 + ratio^2 J2)."""
    return Model("geared_flywheels",
                 bodies=[Body("wheel1", 1.0, inertia=_disc(J1)), Body("wheel2", 1.0, inertia=_disc(J2))],
                 joints=[Joint("spin1", "revolute", "ground", "wheel1", q0=(0.0,), qd0=(w0,)),
                         Joint("spin2", "revolute", "ground", "wheel2", point=(1.0, 0, 0))],
                 couplings=[Coupling.gear("gear", "spin1", "spin2", ratio)],
                 forces=[JointForce("torque", "spin1")], independent=("spin1",), gravity=(0, 0, -G))


def open_differential(Jm=0.05, Jc=0.02, Jl=1.0, Jr=1.5, ratio=4.0) -> Model:
    """A motor flywheel (``motor``) geared to a differential carrier (``carrier``,
    q_carrier = q_motor / ratio) and two half-shaft wheels (``left``, ``right``) with
    (q_l + q_r) / 2 = q_carrier: couplings ``final_drive`` and ``differential``. Inputs:
    the motor torque ``motor_torque`` and the wheel load torques ``load_left``,
    ``load_right`` [N m]. 2 dof."""
    spins = [("motor", Jm, 0.0), ("carrier", Jc, 1.0), ("left", Jl, 2.0), ("right", Jr, 3.0)]
    return Model("open_differential",
                 bodies=[Body(n, 1.0, inertia=_disc(J)) for n, J, _ in spins],
                 joints=[Joint(n, "revolute", "ground", n, point=(x, 0, 0)) for n, _, x in spins],
                 couplings=[Coupling.gear("final_drive", "motor", "carrier", 1.0 / ratio),
                            Coupling("differential", ("left", "right", "carrier"), (1.0, 1.0, -2.0))],
                 forces=[JointForce("motor_torque", "motor"), JointForce("load_left", "left"),
                         JointForce("load_right", "right")],
                 independent=("motor", "left"), gravity=(0, 0, -G))


@njit(cache=True)
def harmonic_outputs(t, x, u, p, v):
    """Per signal i: offset + amplitude sin(ω t + phase) and its first two derivatives,
    from p = [offset, amplitude, ω, phase] per signal (the arithmetic of a harmonic
    driven coordinate, so that both give the same numbers)."""
    for i in range(p.size // 4):
        v[3 * i], v[3 * i + 1], v[3 * i + 2] = harmonic(p[4 * i:4 * i + 4], t)


def harmonic_source(name: str, signal: str, offset=0.0, amplitude=1.0, frequency_hz=1.0, phase=0.0,
                    unit: str = "rad"):
    """A stateless subsystem with the outputs ``signal``, ``signal_rate`` and
    ``signal_acc``: offset + amplitude sin(2 pi frequency_hz t + phase) and its
    derivatives, the inputs of a coordinate driven by input ``signal``."""
    from ..signals import no_derivatives
    from ..subsystem import Subsystem
    outs = (signal, f"{signal}_rate", f"{signal}_acc")
    return Subsystem(name=name, states=(), inputs=(), outputs=outs,
                     units=dict(zip(outs, (unit, f"{unit}/s", f"{unit}/s^2"))),
                     params=np.array([offset, amplitude, 2 * np.pi * frequency_hz, phase], float),
                     x0=np.zeros(0), derivatives=no_derivatives, outputs_fn=harmonic_outputs)
