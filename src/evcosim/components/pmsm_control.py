r"""Controllers of the PMSM drive: torque command from the pedals, current references
by MTPA, field weakening and MTPV, PI current control in the rotating frame, brake
blending.

1. **DC-link voltage.** The controller measures the DC-link voltage through a
   first-order filter, :math:`\tau_U \dot U_m = U - U_m` (a sensor and its filter; it
   also keeps the controller's outputs independent of the bus voltage being solved,
   so there is no algebraic loop). The largest phase-voltage amplitude is
   :math:`V_{lim} = U_m / \sqrt 3` (space-vector PWM, linear range) and the flux limit
   the references respect :math:`\psi_{max} = (k_V V_{lim} - R_s I_{max}) /
   |\omega_e|`: the resistive drop at full current and a margin :math:`k_V` < 1 for
   the current controller are held back.
2. **Torque command.** The envelope :math:`T_{env}` is the machine's largest torque
   within its current limit and :math:`\psi_{max}`
   (:func:`evcosim.components.pmsm.max_torque`), capped at :math:`P_{max} /
   |\omega_m|` (the drive's power rating, which also keeps the pack within what it can
   deliver). Gas :math:`g` asks for :math:`g\,T_{env}`. Brake :math:`b` (which wins over
   gas) asks for the wheel torque :math:`b T_{brake,max}`; the rear axle takes its share
   by friction, the front share :math:`T_f` is served by regeneration first,
   :math:`T^* = -\min(T_f \eta / i_g, T_{env})\,w(v)` with the low-speed fade
   :math:`w` between the cut-off speed and twice it, and front friction supplies the
   rest (series blending, as the DC machine's controller does).
3. **Current references** :math:`(i_d^*, i_q^*)` for :math:`T^*`: MTPA where its flux
   fits within :math:`\psi_{max}`, else the constant-torque curve's point on the flux
   limit (:func:`evcosim.components.pmsm.current_for_torque`).
4. **PI current control** with decoupling, tuned by pole-zero cancellation to the
   bandwidth :math:`\omega_c`:

   .. math::

       v_d = \omega_c L_d e_d + \omega_c R_s \textstyle\int e_d - \omega_e L_q i_q, \qquad
       v_q = \omega_c L_q e_q + \omega_c R_s \textstyle\int e_q + \omega_e (L_d i_d + \lambda_{pm})

   with :math:`e = i^* - i`, so that each axis follows its reference as
   :math:`1 / (1 + s / \omega_c)`. A command beyond :math:`V_{lim}` is scaled back
   onto it, and the integrators then hold (conditional integration, no windup).

Subsystem (:func:`build`): states ``U_meas`` [V], ``xi_d``, ``xi_q`` [A s]; inputs
``gas``, ``brake``, ``omega_axle``, ``wm``, ``id``, ``iq``, ``T_axle`` and the bus
voltage ``U_batt`` (read by the filter's derivative only); outputs ``vd``, ``vq``
[V], ``id_ref``, ``iq_ref`` [A], ``T_ref`` [N m], ``T_brake_front``,
``T_brake_rear`` [N m] and ``U_meas``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem
from .controllers import friction_brakes, regen_fade
from .transmission import axle_torque
from .pmsm import (N_MACHINE, P_IMAX, P_LAM, P_LD, P_LQ, P_PP, P_RS, current_for_torque, machine_params,
                   max_torque)

SCHEMA = Schema("pmsm_control", [
    Param("current_bandwidth_Hz", 200.0, "Hz", "bandwidth of the PI current control", lo=0.0, lo_open=True),
    Param("voltage_margin", 0.95, "-", "share of the modulation limit the current references may use",
          lo=0.0, lo_open=True, hi=1.0),
    Param("tau_U_s", 0.002, "s", "time constant of the DC-link voltage measurement", lo=0.0, lo_open=True),
    Param("P_max_W", 50000.0, "W", "power rating of the drive (motoring and generating)", lo=0.0, lo_open=True),
    Param("regen_cutoff_kmh", 5.0, "km/h", "below this speed no regeneration, friction only", lo=0.0),
    Param("brake_torque_max_Nm", 6000.0, "N m", "total friction brake torque at full pedal (all wheels)", lo=0.0),
    Param("brake_front_share", 0.7, "-", "front axle share of the brake torque", lo=0.0, hi=1.0),
], doc="PMSM drive controllers: torque command, MTPA / field weakening / MTPV, PI current control")

STATES = ("U_meas", "xi_d", "xi_q")
INPUTS = ("gas", "brake", "omega_axle", "wm", "id", "iq", "T_axle", "U_batt")
OUTPUTS = ("vd", "vq", "id_ref", "iq_ref", "T_ref", "T_brake_front", "T_brake_rear", "U_meas")
UNITS = dict(U_meas="V", xi_d="A s", xi_q="A s", gas="-", brake="-", omega_axle="rad/s", wm="rad/s", id="A",
             iq="A", T_axle="N m", U_batt="V", vd="V", vq="V", id_ref="A", iq_ref="A", T_ref="N m",
             T_brake_front="N m", T_brake_rear="N m")
(C_WC, C_KV, C_TAU, C_PMAX, C_VCUT, C_TBMAX, C_FRONT, C_RW, C_IG, C_ETA) = range(N_MACHINE, N_MACHINE + 10)
N_P = N_MACHINE + 10
# after the constants, the last outputs evaluation: its key (t, x, u[:7]) and the
# references and voltage-limit flag the derivatives read, so that the rates at the
# same point do not repeat the current-vector search
K_T = N_P + 1
K_X = K_T + 1
K_U = K_X + 3
K_REF = K_U + 7
K_V = K_REF + 3       # scratch: the outputs of a recomputation (8)
N_CACHE = K_V + 8 - N_P
SQRT3 = math.sqrt(3.0)


@njit(cache=True)
def envelope(q, wm, U):
    """The torque the drive can give at the shaft speed wm [rad/s] from the DC-link
    voltage U [V]: the machine's envelope at the flux limit, capped by the power rating."""
    we = abs(q[P_PP] * wm)
    # what the references may use of the modulation limit: the margin, less the
    # resistive drop at full current
    V = max(q[C_KV] * U / SQRT3 - q[P_RS] * q[P_IMAX], 0.0)
    psi = V / we if we > 0.0 else 1e30
    T = max_torque(q, psi)[0]
    if abs(wm) > 0.0:
        T = min(T, q[C_PMAX] / abs(wm))
    return T, psi


@njit(cache=True, inline="always")
def _references(p, gas, brake, w_axle, wm, Um):
    """(T_ref, id_ref, iq_ref): the torque command from the pedals within the
    drive's envelope at the measured voltage Um, and its current references."""
    T_env, psi = envelope(p, wm, Um)
    if brake > 0.0:
        fade = regen_fade(w_axle, p[C_RW], p[C_VCUT])
        T_ref = -min(brake * p[C_TBMAX] * p[C_FRONT] * p[C_ETA] / p[C_IG], T_env) * fade
    else:
        T_ref = gas * T_env
    id_ref, iq_ref = current_for_torque(p, T_ref, psi)
    return T_ref, id_ref, iq_ref


@njit(cache=True, inline="always")
def _control(x, u, p, v):
    """Outputs into v; returns whether the voltage command was limited."""
    gas, brake, w_axle, wm, i_d, i_q, T_axle = u[0], u[1], u[2], u[3], u[4], u[5], u[6]
    Um = x[0]
    T_ref, id_ref, iq_ref = _references(p, gas, brake, w_axle, wm, Um)
    Tbf, Tbr = friction_brakes(brake * p[C_TBMAX], p[C_FRONT], T_axle)
    wc = p[C_WC]
    we = p[P_PP] * wm
    ed, eq = id_ref - i_d, iq_ref - i_q
    vd = wc * p[P_LD] * ed + wc * p[P_RS] * x[1] - we * p[P_LQ] * i_q
    vq = wc * p[P_LQ] * eq + wc * p[P_RS] * x[2] + we * (p[P_LD] * i_d + p[P_LAM])
    V = math.sqrt(vd * vd + vq * vq)
    V_lim = max(Um, 0.0) / SQRT3
    limited = V > V_lim
    if limited:
        k = V_lim / V
        vd *= k
        vq *= k
    v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7] = vd, vq, id_ref, iq_ref, T_ref, Tbf, Tbr, Um
    return limited


@njit(cache=True, inline="always")
def _rates(x, u, p, id_ref, iq_ref, limited, dx):
    dx[0] = (u[7] - x[0]) / p[C_TAU]
    if limited:
        dx[1] = 0.0
        dx[2] = 0.0
    else:
        dx[1] = id_ref - u[4]
        dx[2] = iq_ref - u[5]


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    limited = _control(x, u, p, v)
    p[N_P] = 1.0
    p[K_T] = t
    for i in range(3):
        p[K_X + i] = x[i]
    for i in range(7):
        p[K_U + i] = u[i]
    p[K_REF], p[K_REF + 1], p[K_REF + 2] = v[2], v[3], 1.0 if limited else 0.0


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    same = p[N_P] == 1.0 and p[K_T] == t
    for i in range(3):
        same = same and p[K_X + i] == x[i]
    for i in range(7):
        same = same and p[K_U + i] == u[i]
    if not same:   # no allocation: the composed powertrain is compiled without reference counting
        outputs(t, x, u, p, p[K_V:K_V + 8])
    _rates(x, u, p, p[K_REF], p[K_REF + 1], p[K_REF + 2] != 0.0, dx)


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    limited = _control(x, u, p, v)
    _rates(x, u, p, v[2], v[3], limited, dx)


# -- quasi-static: the references' steady-state voltages, no current control ------------
IDEAL_INPUTS = ("gas", "brake", "omega_axle", "wm", "U_batt")


@njit(cache=True, inline="always")
def _ideal(x, u, p, v):
    # the currents at their references, the stator at their steady-state voltages; the
    # regeneration achieved is the one commanded, so front friction tops up from T_ref
    gas, brake, w_axle, wm = u[0], u[1], u[2], u[3]
    T_ref, i_d, i_q = _references(p, gas, brake, w_axle, wm, x[0])
    we = p[P_PP] * wm
    Tbf, Tbr = friction_brakes(brake * p[C_TBMAX], p[C_FRONT], axle_torque(T_ref, wm, p[C_IG], p[C_ETA]))
    v[0] = p[P_RS] * i_d - we * p[P_LQ] * i_q
    v[1] = p[P_RS] * i_q + we * (p[P_LD] * i_d + p[P_LAM])
    v[2], v[3], v[4], v[5], v[6], v[7] = i_d, i_q, T_ref, Tbf, Tbr, x[0]


@njit(cache=True, inline="always")
def ideal_outputs(t, x, u, p, v):
    _ideal(x, u, p, v)


@njit(cache=True, inline="always")
def ideal_derivatives(t, x, u, p, dx):
    dx[0] = (u[4] - x[0]) / p[C_TAU]


def build_ideal(ct: dict, m: dict, tr: dict, *, wheel_radius: float, U0: float,
                name: str = "controller") -> Subsystem:
    """The controllers of the quasi-static drive: torque command and current
    references as :func:`build`'s; the stator voltages are the references' steady
    state, v_d = R_s i_d - w_e L_q i_q, v_q = R_s i_q + w_e (L_d i_d + lambda_pm)
    (ideal current tracking, no PI states). State ``U_meas`` only."""
    full = build(ct, m, tr, wheel_radius=wheel_radius, U0=U0, name=name)
    return Subsystem(name=name, states=("U_meas",), inputs=IDEAL_INPUTS, outputs=OUTPUTS, units=UNITS,
                     params=full.params, x0=full.x0[:1], derivatives=ideal_derivatives, outputs_fn=ideal_outputs,
                     feedthrough=IDEAL_INPUTS[:4], atol=full.atol[:1])


def build(ct: dict, m: dict, tr: dict, *, wheel_radius: float, U0: float, name: str = "controller") -> Subsystem:
    """The PMSM drive's controllers from the resolved ``[pmsm_control]``, ``[pmsm]``
    and ``[transmission]`` sections; ``U0`` [V] the DC-link voltage at the start (the
    measurement starts settled)."""
    p = np.zeros(N_P + N_CACHE)
    p[:N_MACHINE] = machine_params(m)
    p[[C_WC, C_KV, C_TAU, C_PMAX, C_VCUT, C_TBMAX, C_FRONT]] = (
        2.0 * math.pi * ct["current_bandwidth_Hz"], ct["voltage_margin"], ct["tau_U_s"], ct["P_max_W"],
        ct["regen_cutoff_kmh"] / 3.6, ct["brake_torque_max_Nm"], ct["brake_front_share"])
    p[[C_RW, C_IG, C_ETA]] = wheel_radius, tr["ratio"], tr["efficiency"]
    return Subsystem(
        name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
        x0=np.array([U0, 0.0, 0.0]), derivatives=derivatives, outputs_fn=outputs,
        outputs_derivatives_fn=outputs_derivatives, feedthrough=INPUTS[:7],
        # absolute tolerance scales: 10 mV, 1e-4 A s
        atol=np.array([1e-2, 1e-4, 1e-4]))
