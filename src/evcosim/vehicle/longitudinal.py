r"""Longitudinal car: one translational and one driven-axle rotational degree of freedom.

.. math::

    m_t \frac{dV}{dt} &= F_x - F_{aero} - F_{roll} - F_{grade} - F_{brake,rear} \\
    J_f \frac{d\omega}{dt} &= T_{axle} - T_{brake,front}\, \mathrm{sg}(\omega) - F_x r \\
    \frac{ds}{dt} &= V

with :math:`m_t = m + 2 J_{wheel} / r^2` (the rear wheels roll without slip, their
spin inertia reflected), :math:`J_f = 2 J_{wheel} + J_{driveline}` (the driven wheels
plus the motor rotor reflected through the gear, :math:`J_{motor} i_g^2`), and

.. math::

    F_{aero} &= \tfrac{1}{2} \rho C_x A_f V |V| \\
    F_{roll} &= (f_0 + f_v |V|^n) m g \cos\theta \, \mathrm{sg}(V) \\
    F_{grade} &= m g \sin\theta \\
    F_x &= \mu F_{z,f} \, \mathrm{MF}(\kappa), \qquad
        \kappa = \frac{\omega r - V}{\sqrt{V^2 + v_{lo}^2}} \\
    \mathrm{MF}(k) &= \sin\left(C \arctan\left(B k - E (B k - \arctan(B k))\right)\right) \\
    F_{z,f} &= m g \cos\theta \, \frac{l_r}{L} - m g \sin\theta \, \frac{h}{L}

(MF the Pacejka Magic Formula with D = 1, :math:`F_{z,f}` the static front axle load);
:math:`\mathrm{sg}(v) = \tanh(v / v_\varepsilon)` regularises the sign of the
resisting forces at standstill so that a car at rest with no torque stays at rest;
the slip denominator keeps :math:`\kappa` defined from standstill (:math:`v_{lo}`),
so a full-throttle launch on low :math:`\mu` spins the wheel instead of passing more
force than the road can take. The front axle load is the static one (no load
transfer from acceleration in this model).

Power:

.. math::

    T_{axle} \omega &= \frac{d}{dt}\left(\frac{m_t V^2}{2} + \frac{J_f \omega^2}{2}
        + m g s \sin\theta\right) \\
    &\quad + F_{aero} V + F_{roll} V + F_x (\omega r - V)
        + T_{bf}\, \mathrm{sg}(\omega)\, \omega + F_{br} V

every term is integrated as an energy state (J) for the energy audit. The 3D
multibody car replaces this model with the same inputs and outputs.

All-wheel drive (``powertrain.driven_axle = "both"``), through an open centre
differential: both axles spin (states ``omega_f``, ``omega_r``), each with its own
slip, static load and brake, and each takes half the axle torque,

.. math::

    m \frac{dV}{dt} = F_{x,f} + F_{x,r} - F_{aero} - F_{roll} - F_{grade}, \qquad
    J_a \frac{d\omega_k}{dt} = \frac{T_{axle}}{2} - T_{b,k}\,\mathrm{sg}(\omega_k) - F_{x,k} r

with :math:`J_a = 2 J_{wheel} + J_{driveline}/2` and the axle speed the powertrain
sees :math:`(\omega_f + \omega_r)/2`, so that :math:`T_{axle} (\omega_f + \omega_r)/2`
is the power both axles take. The rotor's inertia is split between the half-shafts
(exact while the axles turn alike; an open differential's coupling of the two
through the rotor is left out).

Rear-wheel drive (``powertrain.driven_axle = "rear"``): the rear axle spins instead
(the state keeps its name ``omega_f``: the driven axle's speed), its static load is
:math:`F_{z,r} = m g \cos\theta \, l_f / L + m g \sin\theta \, h / L`, the rear
brake torque acts on it and the front one as a force on the car; ``Fz_front``
reports the front axle's load either way.

Rolling without slip (``tyre = "rolling"``), for energy studies: the driven wheels
turn at :math:`\omega = V / r`, so the spin state, the slip and the adhesion limit
go; every inertia is reflected to the car,

.. math::

    m_e \frac{dV}{dt} = \frac{T_{axle} - T_{bf}\, \mathrm{sg}(V)}{r} - F_{aero} - F_{roll}
        - F_{grade} - F_{brake,rear}, \qquad m_e = m + \frac{4 J_{wheel} + J_{driveline}}{r^2}

with the power balance :math:`T_{axle} V / r = d(m_e V^2/2 + m g s \sin\theta)/dt +
F_{aero} V + F_{roll} V + T_{bf} \mathrm{sg}(V) V / r + F_{br} V`. This is the road
load of backward-facing tools (FASTSim, ADVISOR). It removes the slip model's
fastest mechanical mode, the wheel's slip, and with it a quarter of the integrator's
steps on UDDS.

Defaults: a documented mid-size front-wheel-drive car (1500 kg, Cx 0.30, Af
2.2 m^2, f0 0.012); wheel radius 0.437264 m, the reference study's value.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem
from .road_load import ROAD_LOAD

SCHEMA = Schema("vehicle", [
    *ROAD_LOAD,
    Param("mu", 1.0, "-", "tyre-road friction coefficient", lo=0.0, lo_open=True),
    Param("wheel_inertia_kgm2", 1.0, "kg m^2", "spin inertia of one wheel", lo=0.0),
    Param("wheelbase_m", 2.6, "m", "wheelbase L", lo=0.0, lo_open=True),
    Param("cg_to_front_m", 1.1, "m", "centre of mass behind the front axle", lo=0.0),
    Param("cg_height_m", 0.55, "m", "centre of mass height", lo=0.0),
    Param("tyre_B", 10.0, "-", "Magic Formula stiffness factor", lo=0.0, lo_open=True),
    Param("tyre_C", 1.65, "-", "Magic Formula shape factor", lo=0.0, lo_open=True),
    Param("tyre_E", 0.0, "-", "Magic Formula curvature factor", hi=1.0),
    Param("slip_speed_min_mps", 1.0, "m/s", "low-speed regularisation v_lo of the slip denominator",
          lo=0.0, lo_open=True),
    Param("brake_w_eps_radps", 0.5, "rad/s", "regularisation speed of the wheel brake sign", lo=0.0, lo_open=True),
    Param("v0_mps", 0.0, "m/s", "initial speed (wheels rolling without slip)"),
    Param("tyre", "magic-formula", "-", "driven-wheel tyre: 'magic-formula' (a wheel-spin state, "
          "longitudinal slip and the adhesion limit) or 'rolling' (rolling without slip: no spin "
          "state, no adhesion limit; for energy studies)", kind="str", choices=("magic-formula", "rolling")),
], doc="longitudinal car")

#: keys only the slip tyre reads (refused with tyre = "rolling" unless left at their defaults)
SLIP_KEYS = ("mu", "wheelbase_m", "cg_to_front_m", "cg_height_m", "tyre_B", "tyre_C", "tyre_E",
             "slip_speed_min_mps", "brake_w_eps_radps")

STATES = ("s", "V", "omega_f", "E_aero", "E_roll", "E_slip", "E_brake", "E_drive")
INPUTS = ("T_axle", "T_brake_front", "T_brake_rear")
OUTPUTS = ("V", "speed_kmh", "omega_axle", "s", "slip", "Fx", "Fz_front",
           "F_aero", "F_roll", "F_grade", "E_kin", "E_pot")
UNITS = dict(s="m", V="m/s", omega_f="rad/s", T_axle="N m", T_brake_front="N m", T_brake_rear="N m",
             speed_kmh="km/h", omega_axle="rad/s", slip="-", Fx="N", Fz_front="N",
             F_aero="N", F_roll="N", F_grade="N", E_kin="J", E_pot="J",
             **{s: "J" for s in STATES if s.startswith("E_")})

ENERGY = (
    ("bond: axle work received", "state", "E_drive", -1),
    ("aerodynamic drag", "state", "E_aero", 1),
    ("rolling resistance", "state", "E_roll", 1),
    ("tyre slip loss", "state", "E_slip", 1),
    ("friction brakes", "state", "E_brake", 1),
    ("kinetic energy change", "delta", "E_kin", 1),
    ("potential energy change", "delta", "E_pot", 1),
)

# LR_L, H_L: the driven axle's static load share and the grade's transfer to it;
# I_SPIN, I_FORCE: the brake inputs acting on the spinning (driven) axle and on the other
(M, RHO_CXA, G, F0, FV, FVN, SIN_T, COS_T, MU, R, MT, JF, LR_L, H_L, B, C, E, VLO, VEPS, WEPS,
 I_SPIN, I_FORCE, FRONT) = range(23)


@njit(cache=True, inline="always")
def _road_load(V, p):
    """(F_aero, F_roll, F_grade [N], sg(V)) at the speed V [m/s]: every tyre model's."""
    Fa = 0.5 * p[RHO_CXA] * V * abs(V)
    sgv = math.tanh(V / p[VEPS])
    Fr = (p[F0] + p[FV] * abs(V) ** p[FVN]) * p[M] * p[G] * p[COS_T] * sgv
    return Fa, Fr, p[M] * p[G] * p[SIN_T], sgv


@njit(cache=True, inline="always")
def _tyre(p, Fz, w, V):
    """(Fx [N], kappa [-]) of an axle with load Fz spinning at w [rad/s] on a car at V."""
    kappa = (w * p[R] - V) / math.sqrt(V * V + p[VLO] * p[VLO])
    bk = p[B] * kappa
    return p[MU] * Fz * math.sin(p[C] * math.atan(bk - p[E] * (bk - math.atan(bk)))), kappa


@njit(cache=True, inline="always")
def forces(x, u, p):
    """(Fx, Fz_f, slip, F_aero, F_roll, F_grade, F_brake_rear, T_brake_front_eff); the
    outputs use only the states (no direct feedthrough from the torque inputs)."""
    V, w = x[1], x[2]
    Fz = max(p[M] * p[G] * (p[COS_T] * p[LR_L] - p[SIN_T] * p[H_L]), 0.0)
    Fx, kappa = _tyre(p, Fz, w, V)
    Fa, Fr, Fg, sgv = _road_load(V, p)
    Fbr = u[int(p[I_FORCE])] / p[R] * sgv
    Tbf = u[int(p[I_SPIN])] * math.tanh(w / p[WEPS])
    return Fx, Fz, kappa, Fa, Fr, Fg, Fbr, Tbf


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    V, w = x[1], x[2]
    Fx, Fz, kappa, Fa, Fr, Fg, Fbr, Tbf = forces(x, u, p)
    dx[0] = V
    dx[1] = (Fx - Fa - Fr - Fg - Fbr) / p[MT]
    dx[2] = (u[0] - Tbf - Fx * p[R]) / p[JF]
    dx[3] = Fa * V
    dx[4] = Fr * V
    dx[5] = Fx * (w * p[R] - V)
    dx[6] = Tbf * w + Fbr * V
    dx[7] = u[0] * w


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    s, V, w = x[0], x[1], x[2]
    Fx, Fz, kappa, Fa, Fr, Fg, Fbr, Tbf = forces(x, u, p)
    v[0] = V
    v[1] = 3.6 * V
    v[2] = w
    v[3] = s
    v[4] = kappa
    v[5] = Fx
    v[6] = Fz if p[FRONT] != 0.0 else max(p[M] * p[G] * p[COS_T] - Fz, 0.0)   # the front axle's
    v[7] = Fa
    v[8] = Fr
    v[9] = Fg
    v[10] = 0.5 * p[MT] * V * V + 0.5 * p[JF] * w * w
    v[11] = p[M] * p[G] * p[SIN_T] * s


def build(v: dict, *, driveline_inertia: float, driven_axle: str = "front", name: str = "vehicle") -> Subsystem:
    """Longitudinal car from the resolved ``vehicle`` section, with the tyre its
    ``tyre`` key names (:data:`TYRES`).

    ``driveline_inertia`` [kg m^2] is the motor rotor inertia reflected to the
    driven axle (J_motor ig^2), lumped into the driven wheels; ``driven_axle`` is
    "front", "rear" or "both" (the powertrain's layout).
    """
    return TYRES[v["tyre"]](v, driveline_inertia, name, driven_axle)


def _road_params(v: dict, theta: float) -> np.ndarray:
    """The packed parameters every tyre model reads: the road load, the grade, the
    wheel radius and the sign's regularisation (the rest zero)."""
    p = np.zeros(23)
    p[[M, RHO_CXA, G, F0, FV, FVN]] = (v["mass_kg"], v["air_density_kgm3"] * v["Cx"] * v["frontal_area_m2"],
                                       v["g_mps2"], v["f0"], v["fv"], v["fv_exponent"])
    p[[SIN_T, COS_T, R, VEPS]] = math.sin(theta), math.cos(theta), v["wheel_radius_m"], v["v_eps_mps"]
    return p


def _build_slip(v: dict, driveline_inertia: float, name: str, driven_axle: str = "front") -> Subsystem:
    if driven_axle == "both":
        return _build_awd(v, driveline_inertia, name)
    theta = math.atan(v["grade_percent"] / 100.0)
    r = v["wheel_radius_m"]
    L = v["wheelbase_m"]
    if v["cg_to_front_m"] > L:
        from ..errors import ConfigError
        raise ConfigError(f"{v['cg_to_front_m']} m is behind the rear axle (vehicle.wheelbase_m = {L} m)",
                          key="vehicle.cg_to_front_m", allowed=f"[0, {L}] m, at most vehicle.wheelbase_m")
    p = _road_params(v, theta)
    p[MU] = v["mu"]
    p[MT] = v["mass_kg"] + 2.0 * v["wheel_inertia_kgm2"] / r ** 2
    p[JF] = 2.0 * v["wheel_inertia_kgm2"] + driveline_inertia
    front = driven_axle == "front"
    # the driven axle's static share and the grade's load transfer (uphill: to the rear)
    p[[LR_L, H_L]] = ((L - v["cg_to_front_m"]) / L, v["cg_height_m"] / L) if front else \
        (v["cg_to_front_m"] / L, -v["cg_height_m"] / L)
    p[[I_SPIN, I_FORCE, FRONT]] = (1, 2, 1.0) if front else (2, 1, 0.0)
    p[[B, C, E, VLO, WEPS]] = (v["tyre_B"], v["tyre_C"], v["tyre_E"], v["slip_speed_min_mps"],
                               v["brake_w_eps_radps"])
    x0 = np.zeros(len(STATES))
    x0[1] = v["v0_mps"]
    x0[2] = v["v0_mps"] / r
    # absolute tolerance scales: 1 cm, 0.1 mm/s, 1e-4 rad/s, 1 J
    atol = np.array([1e-2, 1e-4, 1e-4] + [1.0] * 5)
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
                     params=p, x0=x0, derivatives=derivatives, outputs_fn=outputs,
                     quadrature=tuple(s for s in STATES if s.startswith("E_")), atol=atol,
                     meta=dict(energy=ENERGY, m_translational_kg=p[MT], J_driven_axle_kgm2=p[JF], grade_rad=theta,
                               event_actions={}, layout=f"magic-formula tyre: the driven ({driven_axle}) axle spins "
                               "(s, V, omega_f)"))


# ---- rolling without slip -------------------------------------------------------------
STATES_ROLLING = ("s", "V", "E_aero", "E_roll", "E_brake", "E_drive")
OUTPUTS_ROLLING = ("V", "speed_kmh", "omega_axle", "s", "F_aero", "F_roll", "F_grade", "E_kin", "E_pot")
ENERGY_ROLLING = tuple(e for e in ENERGY if e[2] != "E_slip")


@njit(cache=True, inline="always")
def _rolling_forces(x, u, p):
    """(F_aero, F_roll, F_grade, F_brake_rear, sg(V)) [N, N, N, N, -]."""
    Fa, Fr, Fg, sgv = _road_load(x[1], p)
    return Fa, Fr, Fg, u[2] / p[R] * sgv, sgv


@njit(cache=True, inline="always")
def rolling_derivatives(t, x, u, p, dx):
    V = x[1]
    Fa, Fr, Fg, Fbr, sgv = _rolling_forces(x, u, p)
    Fbf = u[1] * sgv / p[R]
    dx[0] = V
    dx[1] = (u[0] / p[R] - Fbf - Fa - Fr - Fg - Fbr) / p[MT]
    dx[2] = Fa * V
    dx[3] = Fr * V
    dx[4] = (Fbf + Fbr) * V
    dx[5] = u[0] * V / p[R]


@njit(cache=True, inline="always")
def rolling_outputs(t, x, u, p, v):
    s, V = x[0], x[1]
    Fa, Fr, Fg, Fbr, sgv = _rolling_forces(x, u, p)
    v[0] = V
    v[1] = 3.6 * V
    v[2] = V / p[R]
    v[3] = s
    v[4] = Fa
    v[5] = Fr
    v[6] = Fg
    v[7] = 0.5 * p[MT] * V * V
    v[8] = p[M] * p[G] * p[SIN_T] * s


def _build_rolling(v: dict, driveline_inertia: float, name: str, driven_axle: str = "front") -> Subsystem:
    from ..errors import ConfigError
    for k in SLIP_KEYS:
        if v[k] != SCHEMA.by_key[k].default:
            raise ConfigError(f"{v[k]!r} would be ignored: only the slip tyre (vehicle.tyre = 'magic-formula') "
                              "reads it", key=f"vehicle.{k}",
                              allowed=f"the default {SCHEMA.by_key[k].default!r}, or tyre = 'magic-formula'")
    theta = math.atan(v["grade_percent"] / 100.0)
    r = v["wheel_radius_m"]
    p = _road_params(v, theta)
    p[MT] = v["mass_kg"] + (4.0 * v["wheel_inertia_kgm2"] + driveline_inertia) / r ** 2
    x0 = np.zeros(len(STATES_ROLLING))
    x0[1] = v["v0_mps"]
    atol = np.array([1e-2, 1e-4] + [1.0] * 4)   # 1 cm, 0.1 mm/s, 1 J
    return Subsystem(name=name, states=STATES_ROLLING, inputs=INPUTS, outputs=OUTPUTS_ROLLING, units=UNITS,
                     params=p, x0=x0, derivatives=rolling_derivatives, outputs_fn=rolling_outputs,
                     quadrature=tuple(s for s in STATES_ROLLING if s.startswith("E_")), atol=atol,
                     meta=dict(energy=ENERGY_ROLLING, m_translational_kg=p[MT], J_driven_axle_kgm2=0.0,
                               grade_rad=theta, event_actions={},
                               layout="rolling without slip: no spin state, no adhesion limit (s, V)"))


TYRES = {"magic-formula": _build_slip, "rolling": _build_rolling}
"""Driven-wheel tyre models: ``vehicle.tyre`` -> builder(section, driveline inertia [kg m^2], name)."""


# ---- all-wheel drive through an open centre differential -----------------------------
STATES_AWD = ("s", "V", "omega_f", "omega_r", "E_aero", "E_roll", "E_slip", "E_brake", "E_drive")
OUTPUTS_AWD = ("V", "speed_kmh", "omega_axle", "s", "slip", "slip_rear", "Fx", "Fx_front", "Fx_rear",
               "Fz_front", "Fz_rear", "F_aero", "F_roll", "F_grade", "E_kin", "E_pot")
UNITS_AWD = dict(UNITS, omega_r="rad/s", slip_rear="-", Fx_front="N", Fx_rear="N", Fz_rear="N")
(A_LF, A_LR, A_HL) = (20, 21, 22)   # front and rear static shares, h / L (in the slip model's free slots)


@njit(cache=True, inline="always")
def awd_forces(x, u, p):
    """(Fx_f, Fx_r, Fz_f, Fz_r, kappa_f, kappa_r, F_aero, F_roll, F_grade, T_brake_f, T_brake_r)."""
    V, wf, wr = x[1], x[2], x[3]
    mg = p[M] * p[G]
    Fzf = max(mg * (p[COS_T] * p[A_LR] - p[SIN_T] * p[A_HL]), 0.0)
    Fzr = max(mg * (p[COS_T] * p[A_LF] + p[SIN_T] * p[A_HL]), 0.0)
    Fxf, kf = _tyre(p, Fzf, wf, V)
    Fxr, kr = _tyre(p, Fzr, wr, V)
    Fa, Fr, Fg, sgv = _road_load(V, p)
    Tbf = u[1] * math.tanh(wf / p[WEPS])
    Tbr = u[2] * math.tanh(wr / p[WEPS])
    return Fxf, Fxr, Fzf, Fzr, kf, kr, Fa, Fr, Fg, Tbf, Tbr


@njit(cache=True, inline="always")
def awd_derivatives(t, x, u, p, dx):
    V, wf, wr = x[1], x[2], x[3]
    Fxf, Fxr, Fzf, Fzr, kf, kr, Fa, Fr, Fg, Tbf, Tbr = awd_forces(x, u, p)
    dx[0] = V
    dx[1] = (Fxf + Fxr - Fa - Fr - Fg) / p[MT]
    dx[2] = (0.5 * u[0] - Tbf - Fxf * p[R]) / p[JF]
    dx[3] = (0.5 * u[0] - Tbr - Fxr * p[R]) / p[JF]
    dx[4] = Fa * V
    dx[5] = Fr * V
    dx[6] = Fxf * (wf * p[R] - V) + Fxr * (wr * p[R] - V)
    dx[7] = Tbf * wf + Tbr * wr
    dx[8] = 0.5 * u[0] * (wf + wr)


@njit(cache=True, inline="always")
def awd_outputs(t, x, u, p, v):
    s, V, wf, wr = x[0], x[1], x[2], x[3]
    Fxf, Fxr, Fzf, Fzr, kf, kr, Fa, Fr, Fg, Tbf, Tbr = awd_forces(x, u, p)
    v[0], v[1], v[2], v[3] = V, 3.6 * V, 0.5 * (wf + wr), s
    v[4], v[5], v[6], v[7], v[8] = kf, kr, Fxf + Fxr, Fxf, Fxr
    v[9], v[10], v[11], v[12], v[13] = Fzf, Fzr, Fa, Fr, Fg
    v[14] = 0.5 * p[MT] * V * V + 0.5 * p[JF] * (wf * wf + wr * wr)
    v[15] = p[M] * p[G] * p[SIN_T] * s


def _build_awd(v: dict, driveline_inertia: float, name: str) -> Subsystem:
    slip = _build_slip(v, driveline_inertia, name)     # the checks and the common constants
    p = slip.params.copy()
    L = v["wheelbase_m"]
    p[MT] = v["mass_kg"]                               # every wheel spins with its axle
    p[JF] = 2.0 * v["wheel_inertia_kgm2"] + 0.5 * driveline_inertia
    p[[A_LF, A_LR, A_HL]] = v["cg_to_front_m"] / L, (L - v["cg_to_front_m"]) / L, v["cg_height_m"] / L
    x0 = np.zeros(len(STATES_AWD))
    x0[1] = v["v0_mps"]
    x0[2] = x0[3] = v["v0_mps"] / v["wheel_radius_m"]
    atol = np.array([1e-2, 1e-4, 1e-4, 1e-4] + [1.0] * 5)
    return Subsystem(name=name, states=STATES_AWD, inputs=INPUTS, outputs=OUTPUTS_AWD, units=UNITS_AWD,
                     params=p, x0=x0, derivatives=awd_derivatives, outputs_fn=awd_outputs,
                     quadrature=tuple(q for q in STATES_AWD if q.startswith("E_")), atol=atol,
                     meta=dict(slip.meta, m_translational_kg=p[MT], J_driven_axle_kgm2=2.0 * p[JF],
                               layout="magic-formula tyres: both axles spin, an open centre differential "
                               "(s, V, omega_f, omega_r)"))
