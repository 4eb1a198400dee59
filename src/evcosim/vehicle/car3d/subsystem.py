"""The 3D car as an evcosim subsystem: the multibody sedan on its tyres, with
driveline, brakes and aero, and its static equilibrium.

:func:`build` packs the car (the template's multibody model, four Magic Formula
tyres from a ``.tir`` file with the right-hand ones mirrored, the road) into one
parameter vector for the compiled functions of :mod:`.kernel`, and starts it from
the static equilibrium (:func:`static_equilibrium`). Inputs and outputs are those
of :data:`.kernel.INPUTS` and :data:`.kernel.OUTPUTS` (the longitudinal model's
plus the handling signals); the state is the multibody y = [z; z_i'], two
transient slips per wheel, the distance travelled and the energy integrals.

Static equilibrium (before t = 0, no pre-run): with zero velocities, the chassis
x, y and yaw and the wheel spins held, the remaining independent coordinates
(chassis heave, pitch, roll and the four suspension travels) solve
z_i'' = 0 by Powell's hybrid method (``scipy.optimize.root``), every evaluation
closing the loops first (the position problem); the transient slip states, which
carry the carcass deflection at rest, are set so that each tyre holds no
horizontal force (the camber thrust of a cambered wheel at rest is taken up by
the carcass, not passed to the car). The grade is left out of the solve (a car
on a slope without brakes has no static state); the run starts on it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from ...errors import ConfigError, ModelError
from ...multibody import JointForce, MultibodySystem, MultibodyError, Spring, Wrench
from ...multibody.compile import H_UCONST, H_WSIZE
from ...multibody.dynamics import new_workspace
from ...subsystem import Subsystem
from ..tyre import TyreData, coefficient_array, load_tyre
from ..tyre import mf
from . import kernel as K
from . import road as roadmod
from .template import CORNERS, car_model
from .curves import steer_per_rack
from .template import column_ratio

DRIVEN = {"front": ("fl", "fr"), "rear": ("rl", "rr"), "all": ("fl", "fr", "rl", "rr")}
"""Driven wheels by the car file's ``driveline.driven_axles``."""

ENERGY = (
    ("bond: axle work received", "state", "E_drive", -1),
    ("friction brakes", "state", "E_brake", 1),
    ("aerodynamic drag", "state", "E_aero", 1),
    ("suspension dampers", "state", "E_damper", 1),
    ("tyre longitudinal slip", "state", "E_slip_long", 1),
    ("tyre lateral slip", "state", "E_slip_lat", 1),
    ("tyre radial spring and damper", "state", "E_vertical", 1),
    ("rolling resistance", "state", "E_roll", 1),
    ("tyre aligning and overturning moments", "state", "E_moments", 1),
    ("kinetic energy change", "delta", "E_kin", 1),
    ("potential energy change (gravity, springs, stops)", "delta", "E_pot", 1),
)

EVENTS = ("rollover", "pitchover") + tuple(f"airborne_{c}" for c in K.CORNERS)
EVENT_TEXT = {"rollover": f"the car rolled over (|roll| reached {math.degrees(K.ROLLOVER_RAD):g} deg)",
              "pitchover": f"the car pitched over (|pitch| reached {math.degrees(K.ROLLOVER_RAD):g} deg)",
              **{f"airborne_{c}": f"wheel {c} was off the road for {K.AIRBORNE_MAX_S:g} s" for c in K.CORNERS}}

_WHEEL_UNITS = dict(Fz="N", Fx="N", Fy="N", Mz="N m", kappa="-", alpha="rad", camber="rad", toe="rad",
                    steer="rad", omega="rad/s", travel="m", F_spring="N", F_damper="N")
UNITS = dict(V="m/s", speed_kmh="km/h", omega_axle="rad/s", s="m", x="m", y="m", z="m", roll="rad",
             pitch="rad", yaw="rad", vx="m/s", vy="m/s", vz="m/s", ax="m/s^2", ay="m/s^2", az="m/s^2",
             roll_rate="rad/s", pitch_rate="rad/s",
             yaw_rate="rad/s", beta="rad", rack="m", steer_hw="rad", road_wheel_angle="rad", E_kin="J",
             E_pot="J", T_axle="N m", T_brake_front="N m", T_brake_rear="N m", steer_hw_rate="rad/s",
             steer_hw_acc="rad/s^2",
             **{f"{q}_{c}": u for c in K.CORNERS for q, u in _WHEEL_UNITS.items()},
             **{s: "J" for s in K.ENERGY_STATES if s.startswith("E_")})


@dataclasses.dataclass
class CarBuild:
    """What :func:`build` made: the subsystem and the parts a report or test needs."""

    subsystem: Subsystem
    system: MultibodySystem
    tyre: object
    steer_gain_m_per_rad: float
    static: dict


def _model(car, gravity):
    """The template's model with the rack on inputs, without the seams (the kernel
    applies tyres and drive itself), under ``gravity``."""
    m = car_model(car, rack="input")
    forces = [f for f in m.forces if not isinstance(f, (Wrench, JointForce))]
    return dataclasses.replace(m, forces=forces, gravity=tuple(gravity))


def build(car, *, tyre: str | None = None, driveline_inertia: float = 0.0, driven: str | None = None,
          mu=(1.0, 1.0), profiles=(("flat",), ("flat",)), grade: float = 0.0, g: float = 9.81,
          v0: float = 0.0, brake_w_eps: float = 0.5, name: str = "vehicle") -> CarBuild:
    """The car subsystem.

    car : :class:`~evcosim.vehicle.car3d.data.CarData`; tyre : a shipped set or a
    ``.tir`` path (default the car file's ``wheels.tyre_set``); driveline_inertia
    [kg m^2] : rotating inertia reflected to the mean driven-wheel speed (the motor
    rotor, J_m i_g^2); driven : ``front``, ``rear`` or ``all`` (default the car
    file's); mu : friction (left, right); profiles : road profiles (left, right),
    see :func:`.road.pack`; grade [rad] : road grade (gravity leans back by it);
    v0 [m/s] : initial forward speed (wheels rolling free); brake_w_eps [rad/s] :
    regularisation speed of the brake torque's sign."""
    c = car.data
    driven = driven or c["driveline"]["driven_axles"]
    if driven not in DRIVEN:
        raise ConfigError(f"driven axles {driven!r}", key="driveline.driven_axles", allowed=", ".join(DRIVEN))
    gravity = (-g * math.sin(grade), 0.0, -g * math.cos(grade))
    level = _model(car, (0.0, 0.0, -g))
    td = tyre if isinstance(tyre, TyreData) else load_tyre(tyre or c["wheels"]["tyre_set"])
    tyres = [coefficient_array(td, side="left" if s > 0 else "right") for _, _, s in CORNERS]
    try:
        sys_ = MultibodySystem(level, assemble=True)
    except MultibodyError as e:   # hardpoints that cannot make the mechanism
        raise ConfigError(f"the car's suspension loops cannot close: {e}", source=car.source,
                          allowed="hardpoints, link lengths and axes that assemble") from None
    gain = _steer_gain(car)
    p = _pack(car, sys_, tyres, td, driven, driveline_inertia, mu, profiles, brake_w_eps, gain)
    n_mb = sys_.nz + sys_.ni
    x_static, info = static_equilibrium(sys_, p)
    # the run's gravity (the grade) goes into the packed multibody block
    if grade:
        run = MultibodySystem(_model(car, gravity), assemble=False)
        mb = run.cm.p
        a = int(p[K.OFF_MB])
        from ...multibody.compile import H_GX, H_GY, H_GZ
        p[a + H_GX], p[a + H_GY], p[a + H_GZ] = mb[H_GX], mb[H_GY], mb[H_GZ]
    x0 = x_static.copy()
    if v0:
        x0 = _rolling(sys_, p, x0, v0)
    states = tuple(sys_.state_names) + tuple(f"{s}_{c_}" for c_ in K.CORNERS for s in ("kappa_t", "tan_alpha_t")) \
        + K.ENERGY_STATES + K.AIR_STATES
    units = dict(UNITS)
    for st in sys_.state_names:
        coord = st[st.index("[") + 1:-1]
        lin = sys_.cm.coord_kind[sys_.cindex[coord]] == "prismatic"
        units[st] = ("m" if lin else "rad") if st.startswith("q[") else ("m/s" if lin else "rad/s")
    units.update({f"{s}_{c_}": "-" for c_ in K.CORNERS for s in ("kappa_t", "tan_alpha_t")})
    units.update({s: "s" for s in K.AIR_STATES})
    atol = np.concatenate([np.full(sys_.nz, 1e-8), np.full(sys_.ni, 1e-6), np.full(8, 1e-6),
                           np.full(len(K.ENERGY_STATES), 1e-3), np.full(4, 1e-3)])
    sub = Subsystem(name=name, states=states, inputs=K.INPUTS, outputs=K.OUTPUTS, units=units, params=p,
                    x0=x0, derivatives=K.derivatives, outputs_fn=K.outputs,
                    outputs_derivatives_fn=K.outputs_derivatives,
                    feedthrough=("steer_hw", "steer_hw_rate", "steer_hw_acc"),
                    quadrature=tuple(s for s in K.ENERGY_STATES if s.startswith("E_")), atol=atol,
                    block_projection=K.projection, projection_tol=1e-10, report_flag=K.REPORT,
                    # typical magnitudes for the difference Jacobian: 1e-4 m (rad), 1e-2 m/s
                    # (rad/s) and slips; at rest CVODE's own increments (about 1e-14 for the
                    # spins) drown in round-off and its Newton iteration fails at every stop
                    dq_scale=1e4 * atol,
                    # each wheel's spin against its tyre's longitudinal relaxation: an
                    # 11 to 17 Hz mode at damping ratios 0.04 to 0.2 (solvers.cvode_native)
                    lightly_damped=True,
                    events_fn=K.events, event_names=EVENTS,
                    event_messages=tuple(EVENT_TEXT[e] for e in EVENTS),
                    meta=dict(energy=ENERGY, event_actions={e: "error" for e in EVENTS}, bodies=len(level.bodies),
                              layout=f"{car.name!r}, {len(level.bodies)} bodies: {sys_.nz} relative coordinates "
                                     f"and {sys_.ni} independent velocities ({n_mb} mechanical states), "
                                     f"{sys_.nm} constraints; {4 * K.TYRE_STATES} transient tyre slips; "
                                     f"{len(K.ENERGY_STATES) + len(K.AIR_STATES)} distance, energy and "
                                     "airborne-time integrals",
                              coordinates=sys_.nz, independent=sys_.independent, constraints=sys_.nm,
                              tyre=str(td.source), driven=driven, mechanical_states=n_mb,
                              derived=derived_columns))
    return CarBuild(sub, sys_, td, gain, info)


def _steer_gain(car) -> float:
    """Rack travel per hand-wheel angle [m/rad] (linear: :func:`.template.hand_wheel_to_rack`)."""
    k = steer_per_rack(car)
    if not k:
        raise ModelError(f"car {car.name!r}: the rack does not steer the wheels")
    return float(np.sign(k) * car["steering"]["rack_gain_m_per_rad"] / column_ratio(car, k))


def _pack(car, sys_, tyres, td, driven, j_drv, mu, profiles, w_eps, gain):
    c = car.data
    mb = sys_.p.copy()
    road = roadmod.pack(mu[0], mu[1], profiles)
    n_ty = tyres[0].size
    ws = new_workspace(mb)
    consts = np.zeros(K.N_CONST)
    off_mb = K.N_CONST
    off_ty = off_mb + mb.size
    off_road = off_ty + 4 * n_ty
    off_ws = off_road + road.size
    n_x = sys_.nz + sys_.ni + 4 * K.TYRE_STATES + len(K.ENERGY_STATES) + len(K.AIR_STATES)
    off_cache = off_ws + ws.size
    cache = np.zeros(5 + n_x + K.CD_X + 6 * sys_.cm.n_nodes)
    p = np.concatenate([consts, mb, *tyres, road, ws, cache])
    p[K.OFF_CACHE], p[K.CACHE_DATA] = off_cache, 5 + n_x
    p[K.REPORT] = 1.0
    p[K.OFF_MB], p[K.N_MB], p[K.OFF_TY], p[K.N_TY] = off_mb, mb.size, off_ty, n_ty
    p[K.OFF_ROAD], p[K.OFF_WS], p[K.NZ], p[K.NI] = off_road, off_ws, sys_.nz, sys_.ni
    p[K.CH_NODE] = sys_.cm.node_of_body["chassis"]
    p[K.RACK_COORD] = sys_.cindex["rack"]
    # the floating joint's zyx angles: rot1 yaw, rot2 pitch, rot3 roll
    p[K.ROLL_COORD], p[K.PITCH_COORD] = sys_.cindex["chassis.rot3"], sys_.cindex["chassis.rot2"]
    p[K.STEER_GAIN] = gain
    a = c["aero"]
    p[K.HALF_RHO_CXA] = 0.5 * a["air_density_kgm3"] * a["drag_coefficient"] * a["frontal_area_m2"]
    p[K.J_DRV] = j_drv
    p[K.W_EPS] = w_eps
    wheels = DRIVEN[driven]
    p[K.N_DRIVEN] = len(wheels)
    p[K.OFF_X_TYRE] = sys_.nz + sys_.ni
    p[K.OFF_X_E] = sys_.nz + sys_.ni + 4 * K.TYRE_STATES
    cp = sys_.cm.child_point["chassis"]
    p[K.CH_COM:K.CH_COM + 3] = np.asarray(c["chassis"]["com_m"]) - cp
    p[K.CH_COP:K.CH_COP + 3] = np.asarray(a["centre_of_pressure_m"]) - cp
    springs = [f.name for f in sys_.model.forces if isinstance(f, Spring)]
    kz, cz = td.value("VERTICAL_STIFFNESS"), td.value("VERTICAL_DAMPING")
    if not kz > 0:
        raise ConfigError(f"a radial stiffness of {kz:g} N/m cannot carry the car", key="VERTICAL_STIFFNESS",
                          source=str(td.source), line=td.lines.get("VERTICAL_STIFFNESS"), allowed="> 0 N/m")
    L_design = _spring_lengths(sys_)
    for k, (tag, sec, s) in enumerate(CORNERS):
        w = p[K.WHEEL + K.WHEEL_W * k:K.WHEEL + K.WHEEL_W * (k + 1)]
        w[K.W_NODE] = sys_.cm.node_of_body[f"wheel_{tag}"]
        w[K.W_SPIN] = sys_.cindex[f"wheel_{tag}"]
        w[K.W_SIDE] = 0 if s > 0 else 1
        w[K.W_DRIVE] = 1.0 / len(wheels) if tag in wheels else 0.0
        w[K.W_BRAKE_IN] = 1 if sec == "front_suspension" else 2
        w[K.W_BRAKE_SHARE] = 0.5
        w[K.W_KZ], w[K.W_CZ] = kz, cz
        w[K.W_J_AXLE] = c[sec]["axle_inertia_kgm2"] if tag in wheels else 0.0
        w[K.W_SPRING] = springs.index(f"spring_{tag}")
        w[K.W_DAMPER] = springs.index(f"damper_{tag}")
        w[K.W_L0] = L_design[springs.index(f"spring_{tag}")]
    return p


def _spring_lengths(sys_):
    """Spring lengths [m] at the design position (travel is measured from it)."""
    from ...multibody.dynamics import spring_state
    from ...multibody.kinematics import forward_positions
    ws = new_workspace(sys_.p)
    forward_positions(sys_.p, np.ascontiguousarray(sys_.z0), ws)
    n = sum(isinstance(f, Spring) for f in sys_.model.forces)
    out = np.zeros(n)
    s4 = np.zeros((4, 3))
    for i in range(n):
        out[i] = spring_state(sys_.p, ws, i, s4[0], s4[1], s4[2], s4[3])[0]
    return out


def evaluate(p, x, u=None):
    """(dx, v) of the car at state x under inputs u (default zero), from Python."""
    u = np.zeros(len(K.INPUTS)) if u is None else np.asarray(u, float)
    dx = np.zeros(x.size)
    v = np.zeros(len(K.OUTPUTS))
    K.outputs_derivatives(0.0, np.ascontiguousarray(x, float), u, p, v, dx)
    return dx, v


def _tyre_state_at_rest(p, x, k):
    """(kappa', t') of wheel k making its Fx = Fy = 0 at rest (the carcass holds no
    horizontal force)."""
    _, v = evaluate(p, x)
    o = K.N_HEAD + K.N_WOUT * k
    fz, gamma = v[o], None
    tp = p[int(p[K.OFF_TY]) + k * int(p[K.N_TY]):int(p[K.OFF_TY]) + (k + 1) * int(p[K.N_TY])]
    if fz <= 0.0:
        return 0.0, 0.0
    camber_iso = _iso_camber(p, x, k)
    road = p[int(p[K.OFF_ROAD]):]
    side = int(p[K.WHEEL + K.WHEEL_W * k + K.W_SIDE])
    mu = road[side * roadmod.SIDE_W]
    fy = lambda a: mf.forces(tp, 0.0, a, fz, camber_iso, mu, 0.0)[1]  # noqa: E731
    if fy(0.0) == 0.0:
        return 0.0, 0.0
    alpha = brentq(fy, -0.1, 0.1, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return 0.0, math.tan(alpha)


def _iso_camber(p, x, k):
    """ISO-W camber of wheel k at state x (from the kernel's geometry)."""
    from ...multibody.compile import H_W_R
    evaluate(p, x)
    mb = p[int(p[K.OFF_MB]):int(p[K.OFF_MB]) + int(p[K.N_MB])]
    ws = p[int(p[K.OFF_WS]):]
    node = int(p[K.WHEEL + K.WHEEL_W * k + K.W_NODE])
    R = ws[int(mb[H_W_R]) + 9 * node:][:9]
    # the level road's normal is z: gamma = -asin(a_z)
    return -math.asin(R[7])


SWEEPS = 3
"""Passes of the static solve: the lateral carcass states follow the camber found."""


def static_equilibrium(sys_, p, tol: float = 1e-9, maxit: int = 60):
    """The state at rest (x (n,), info): see the module docstring. ``tol`` bounds the
    independent accelerations left [m/s^2, rad/s^2].

    Newton-Raphson with a central-difference Jacobian and step halving, from the design
    position lowered onto the tyres (MINPACK's hybrid method wanders off to far-away
    roots of these equations from there; plain Newton converges in a few steps)."""
    nz, ni = sys_.nz, sys_.ni
    n_x = nz + ni + 4 * K.TYRE_STATES + len(K.ENERGY_STATES) + len(K.AIR_STATES)
    free = ["chassis.z", "chassis.rot2", "chassis.rot3"] + [c for c in sys_.independent
                                                            if c.startswith(("lower_arm", "upper_arm",
                                                                             "trailing", "lateral"))]
    ind = list(sys_.independent)
    spins = [c for c in ind if c.startswith("wheel_")]
    rows = [ind.index(c) for c in free + spins]
    fixed = list(sys_.model.independent)
    z = sys_.z0.copy()
    # the design position lowered until the tyres carry a quarter of the weight each
    r0 = p[int(p[K.OFF_TY]) + mf.R0]
    kz = p[K.WHEEL + K.W_KZ]
    wc = min(b.com[2] for b in sys_.model.bodies if b.name.startswith("wheel_"))
    m = sum(b.mass for b in sys_.model.bodies)
    z[sys_.cindex["chassis.z"]] = r0 - m * 9.81 / 4 / kz - wc
    x = np.zeros(n_x)

    nt = 4 * K.TYRE_STATES
    n_q = len(free)

    def state_of(q):
        zz = z.copy()
        for c, val in zip(free, q[:n_q]):
            zz[sys_.cindex[c]] = val
        xx = x.copy()
        xx[:nz] = sys_.assemble(zz, fixed=fixed)
        xx[nz + ni:nz + ni + nt] = q[n_q:]
        return xx

    def residual(q):
        return evaluate(p, state_of(q))[0][nz:nz + ni][rows]

    q = np.concatenate([[z[sys_.cindex[c]] for c in free], np.zeros(nt)])
    h = 1e-7
    it = 0
    for sweep in range(SWEEPS):
        # carcass states that hold no side force (the camber thrust) at the camber reached
        xs = state_of(q)
        for k in range(4):
            q[n_q + 2 * k + 1] = _tyre_state_at_rest(p, xs, k)[1]
        for it in range(maxit):
            r = residual(q)
            res = np.abs(r).max()
            if res < 0.1 * tol:
                break
            J = np.empty((len(rows), n_q + 4))
            for j in range(n_q + 4):
                e = np.zeros(q.size)
                e[j if j < n_q else n_q + 2 * (j - n_q)] = h
                J[:, j] = (residual(q + e) - residual(q - e)) / (2 * h)
            # the positions and the longitudinal carcass states (the lateral ones stay at
            # their rest values: what is left of the horizontal balance is taken up by the
            # carcass springs as soon as the run starts, micrometres)
            try:
                d = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                # an iterate with a tyre off the road leaves its carcass state's column
                # zero: least squares keeps that state where it is
                d = np.linalg.lstsq(J, -r, rcond=None)[0]
            q = _descend(residual, q, res, _spread(d, n_q), J, r, n_q)
    xs = state_of(q)
    dx, v = evaluate(p, xs)
    acc = np.abs(dx[nz:nz + ni][rows]).max()
    if not acc < tol:
        worst = sys_.independent[rows[int(np.argmax(np.abs(dx[nz:nz + ni][rows])))]]
        raise ModelError(f"the car has no static equilibrium on its tyres: acceleration {acc:.3g} left in "
                         f"{worst} after {it + 1} Newton steps")
    loads = {c_: float(v[K.N_HEAD + K.N_WOUT * k]) for k, c_ in enumerate(K.CORNERS)}
    return xs, {"wheel_loads_N": loads, "residual_acceleration": float(acc), "newton_steps": it + 1}


MAX_STEP = 0.005
"""Largest change of a position coordinate per Newton step of the static solve [m, rad]."""


def _spread(d, n_q):
    """The Newton unknowns (positions, longitudinal carcass states) as a step of q."""
    dq = np.zeros(n_q + 2 * (d.size - n_q))
    dq[:n_q] = d[:n_q]
    dq[n_q::2] = d[n_q:]
    return dq


def _descend(residual, q, res, dq, J, r, n_q):
    """q moved along the Newton step dq, halved until the residual falls; if no
    halving does (an iterate with a tyre off the road has a singular Jacobian and a
    wild step), along Levenberg-Marquardt steps of growing damping. A step is taken
    only if it lowers the residual: the iterate never leaves for loads far off the
    tyres' range."""
    # a trust region: a full Newton step from the design position can lift a tyre
    # off the road, where the Jacobian turns singular and the iterate gets lost
    step = min(1.0, MAX_STEP / max(np.abs(dq[:n_q]).max(), 1e-300))
    while step > 1.0 / 64:
        if _smaller(residual, q + step * dq, res):
            return q + step * dq
        step *= 0.5
    JtJ, g = J.T @ J, J.T @ r
    scale = np.maximum(np.diag(JtJ), 1e-12 * max(np.diag(JtJ).max(), 1e-300))
    for lam in 10.0 ** np.arange(-4, 9):
        d = np.linalg.solve(JtJ + lam * np.diag(scale), -g)
        if _smaller(residual, q + _spread(d, n_q), res):
            return q + _spread(d, n_q)
    return q  # no descent: the caller's acceptance test names what is left


def _smaller(residual, q, res) -> bool:
    """Whether the residual at q is below ``res``; a step too long for the loops to
    close is not."""
    try:
        return np.abs(residual(q)).max() < res
    except MultibodyError:
        return False


def _rolling(sys_, p, x, v0):
    """The state x moving forward at v0 [m/s]: chassis x rate v0, every wheel spinning
    at v0 / R_l (free rolling on its loaded radius), the suspension at rest relative
    to the chassis."""
    nz, ni = sys_.nz, sys_.ni
    x = x.copy()
    ind = list(sys_.independent)
    x[nz + ind.index("chassis.x")] = v0
    _, v = evaluate(p, x)
    r0 = p[int(p[K.OFF_TY]) + mf.R0]
    for k, c_ in enumerate(K.CORNERS):
        fz = v[K.N_HEAD + K.N_WOUT * k]
        rl = r0 - fz / p[K.WHEEL + K.WHEEL_W * k + K.W_KZ]
        x[nz + ind.index(f"wheel_{c_}")] = v0 / rl
    return x


CHASSIS_COORDS = ("chassis.x", "chassis.y", "chassis.z", "chassis.rot1", "chassis.rot2", "chassis.rot3")
"""The chassis's floating-joint coordinates: translations of its node along the
global axes [m], then zyx Euler angles yaw, pitch, roll [rad]."""


def body_rates(e, de, dde):
    """Body-axis angular velocity and acceleration (n, 3) of zyx Euler angles.

    e, de, dde : (n, 3) angles [yaw psi, pitch theta, roll phi] [rad] and their first
    and second time derivatives. With R = Rz(psi) Ry(theta) Rx(phi):

        w = [phi' - psi' s_theta,  theta' c_phi + psi' c_theta s_phi,  -theta' s_phi + psi' c_theta c_phi]

    and its time derivative (the body-axis and global derivatives of w agree)."""
    ps, th, ph = e.T
    dps, dth, dph = de.T
    ddps, ddth, ddph = dde.T
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    w = np.column_stack((dph - dps * st, dth * cp + dps * ct * sp, -dth * sp + dps * ct * cp))
    dw = np.column_stack((
        ddph - ddps * st - dps * dth * ct,
        ddth * cp - dth * dph * sp + ddps * ct * sp - dps * dth * st * sp + dps * dph * ct * cp,
        -ddth * sp - dth * dph * cp + ddps * ct * cp - dps * dth * st * cp - dps * dph * ct * sp))
    return w, dw


def rotation_zyx(e):
    """R (n, 3, 3) = Rz(psi) Ry(theta) Rx(phi) of e = [psi, theta, phi] (n, 3) [rad]:
    body axes to global."""
    ps, th, ph = e.T
    cz, sz, cy, sy, cx, sx = np.cos(ps), np.sin(ps), np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    R = np.empty((e.shape[0], 3, 3))
    R[:, 0] = np.column_stack((cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx))
    R[:, 1] = np.column_stack((sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx))
    R[:, 2] = np.column_stack((-sy, cy * sx, cy * cx))
    return R


def derived_columns(y, dy, names, params):
    """Body-axis accelerations of the chassis centre of mass, ax, ay, az [m/s^2]
    (kinematic, gravity not included), from the states and their rates at the
    output times.

    y, dy : (m, n_x) the car's states and their rates; names : its state names;
    params : its packed parameters (the centre of mass in the chassis node frame,
    ``kernel.CH_COM``). The chassis coordinates are independent, so their second
    derivatives are the rates of their ``qd[...]`` states: the node's global
    acceleration r'' and, from the Euler angles, the body-axis angular velocity w
    and acceleration w' (:func:`body_rates`); with c the centre of mass in the
    node's frame,

        a_body = R^T r'' + w' x c + w x (w x c).

    Returns {"ax", "ay", "az"}: (m,) arrays."""
    idx = {n: i for i, n in enumerate(names)}
    q = np.column_stack([y[:, idx[f"q[{c}]"]] for c in CHASSIS_COORDS])
    qd = np.column_stack([y[:, idx[f"qd[{c}]"]] for c in CHASSIS_COORDS])
    qdd = np.column_stack([dy[:, idx[f"qd[{c}]"]] for c in CHASSIS_COORDS])
    R = rotation_zyx(q[:, 3:])
    w, dw = body_rates(q[:, 3:], qd[:, 3:], qdd[:, 3:])
    c = np.broadcast_to(np.asarray(params[K.CH_COM:K.CH_COM + 3], float), w.shape)
    a = np.einsum("nji,nj->ni", R, qdd[:, :3]) + np.cross(dw, c) + np.cross(w, np.cross(w, c))
    return {"ax": a[:, 0], "ay": a[:, 1], "az": a[:, 2]}
