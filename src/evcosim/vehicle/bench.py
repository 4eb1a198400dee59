r"""Powertrain bench: the motor shaft against a lumped road-load torque.

The reference study integrated the electrics alone with the shaft angle and speed
as extra states and a lumped load on the motor shaft,

.. math::

    T_{load} = \frac{r}{i_g \eta} (R_{aero} + R_{roll} + R_{grade} + F_{inertia}),
    \qquad V = \frac{\omega_m r}{i_g}

with :math:`F_{inertia}` an equivalent inertia force (2000 kg x 1.4 m/s^2). Here the
shaft is written on the axle side of the gear so that it takes the powertrain's axle
torque unchanged (the same subsystem as in the car):

.. math::

    J_m i_g^2 \frac{d\omega_{axle}}{dt} = T_{axle} - r F(V), \qquad
    \omega_m = i_g \omega_{axle}, \qquad \frac{d\theta_m}{dt} = \omega_m

Motoring, :math:`T_{axle} = T_m i_g \eta`, this is
:math:`J_m \, d\omega_m/dt = T_m - T_{load}` with the rotor inertia seen as
:math:`J_m / \eta` (a 2 % difference from the study's shaft equation, the price of
exact energy bookkeeping across the gear). Resisting forces carry the regularised
sign :math:`\tanh(V / v_\varepsilon)` so that the shaft does not turn backwards at
standstill.

States [theta_m (rad), wm (rad/s), E_load, E_drive (J)]; input T_axle; outputs omega_axle,
wm, V, Tload, E_kin, s (equivalent distance).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem
from .road_load import ROAD_LOAD

SCHEMA = Schema("bench", [
    *ROAD_LOAD,
    Param("inertia_force_N", 2800.0, "N", "equivalent inertia force F_inertia (2000 kg x 1.4 m/s^2)", lo=0.0),
], doc="powertrain bench load")

STATES = ("theta_m", "wm", "E_load", "E_drive")
INPUTS = ("T_axle",)
OUTPUTS = ("omega_axle", "wm", "V", "speed_kmh", "Tload", "E_kin", "s")
ENERGY = (
    ("bond: axle work received", "state", "E_drive", -1),
    ("road load work", "state", "E_load", 1),
    ("shaft kinetic energy change", "delta", "E_kin", 1),
)

UNITS = dict(theta_m="rad", wm="rad/s", E_load="J", E_drive="J", T_axle="N m", omega_axle="rad/s", V="m/s",
             speed_kmh="km/h", Tload="N m", E_kin="J", s="m")

M, RHO_CXA, G, F0, FV, FVN, SIN_T, COS_T, FIN, R, IG, ETA, JM, VEPS = range(14)


@njit(cache=True, inline="always")
def load_force(V, p):
    """Road load F(V) [N] at vehicle speed V [m/s]."""
    sg = math.tanh(V / p[VEPS])
    return (0.5 * p[RHO_CXA] * V * abs(V)
            + (p[F0] + p[FV] * abs(V) ** p[FVN]) * p[M] * p[G] * p[COS_T] * sg
            + p[M] * p[G] * p[SIN_T] + p[FIN] * sg)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    wm = x[1]
    V = wm * p[R] / p[IG]
    F = load_force(V, p)
    dx[0] = wm
    dx[1] = (u[0] - p[R] * F) / (p[JM] * p[IG])
    dx[2] = F * V
    dx[3] = u[0] * wm / p[IG]


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    wm = x[1]
    V = wm * p[R] / p[IG]
    v[0] = wm / p[IG]
    v[1] = wm
    v[2] = V
    v[3] = 3.6 * V
    v[4] = p[R] * load_force(V, p) / (p[IG] * p[ETA])
    v[5] = 0.5 * p[JM] * wm * wm
    v[6] = x[0] * p[R] / p[IG]


def build(b: dict, *, motor_inertia: float, ratio: float, efficiency: float, name: str = "bench") -> Subsystem:
    theta = math.atan(b["grade_percent"] / 100.0)
    p = np.zeros(14)
    p[[M, RHO_CXA, G, F0, FV, FVN]] = (b["mass_kg"], b["air_density_kgm3"] * b["Cx"] * b["frontal_area_m2"],
                                       b["g_mps2"], b["f0"], b["fv"], b["fv_exponent"])
    p[[SIN_T, COS_T, FIN, R, IG, ETA, JM, VEPS]] = (math.sin(theta), math.cos(theta), b["inertia_force_N"],
                                                    b["wheel_radius_m"], ratio, efficiency,
                                                    max(motor_inertia, 1e-6), b["v_eps_mps"])
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
                     x0=np.zeros(4), derivatives=derivatives, outputs_fn=outputs,
                     quadrature=("E_load", "E_drive"), atol=np.array([1e-3, 1e-3, 1.0, 1.0]),
                     meta=dict(energy=ENERGY, event_actions={}))
