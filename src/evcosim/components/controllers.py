r"""Motor controllers: field-weakening laws and pedal (armature duty) laws.

Both return a chopper channel command (c [V], d [-], lo, hi): the channel voltage
is :math:`c + d U`, its duty :math:`c / U + d` limited to [lo, hi] (see chopper.py).

Field-weakening control (FWC)
-----------------------------
* ``source`` -- the reference study's law, as published. With :math:`n_m` the motor
  speed in rpm and :math:`U_b` the battery voltage,

  .. math::

      \beta = \frac{R_f I_f}{U_b} + \delta, \qquad
      \delta = \begin{cases}
          0 & n_m \le 2800 \\
          -0.01 & 2800 < n_m \le 4000 \\
          0 & 4000 < n_m \le 4300 \\
          -0.005 & n_m > 4300
      \end{cases}

  and :math:`\delta = 0` whenever :math:`I_f \le 0.1` A (a negative field current
  would brake the car). :math:`R_f I_f / U_b` holds :math:`I_f`
  (:math:`dI_f/dt = 0`); :math:`\delta` weakens the field. The law is discontinuous
  in speed; the study saw :math:`I_f` oscillate with several integrators. Kept for
  reproduction.
* ``smooth`` (default) -- :math:`I_{f,ref} = I_{f0} \min(1, n_{base} / |n_m|)`,
  its corner at the base speed rounded over :math:`|n_m / n_{base} - 1| < 0.02` by a
  step function all of whose derivatives vanish at the blend's ends
  (:func:`field_ratio`), so that the reference is infinitely differentiable: a corner
  in it is a corner in the field current's rate, which an adaptive integrator steps
  over with an error beyond its tolerance,
  tracked by :math:`\beta = (R_f I_{f,ref} + L_f (I_{f,ref} - I_f) / \tau_f) / U_b`,
  clipped to [0, 1].

Pedal laws (armature duty alpha)
--------------------------------
* ``source`` -- :math:`\alpha = \mathrm{gas} - \mathrm{brake} \in [-1, 1]`, as in the
  reference study. With the car moving and :math:`\alpha < 0` the armature voltage
  reverses ("plugging"): the battery discharges while braking. No friction brakes.
* ``regen`` (default) -- a two-quadrant chopper, :math:`\alpha \in [0, 1]`. Gas
  :math:`g` sets the armature voltage between the back-emf (no current, coasting)
  and the full bus voltage: :math:`U_a = (1 - g) U_i + g U`. Brake :math:`b` (which
  wins over gas) asks for the wheel torque :math:`b T_{brake,max}`; the rear axle
  takes its share (1 - front_share) by friction, and the front share :math:`T_f` is
  served regeneration first (series blending): a current controller

  .. math::

      \alpha = \mathrm{clip}\left(\frac{U_i + R_a I_{a,ref}}{U}, 0, 1\right), \qquad
      I_{a,ref} = -\min\left(\frac{T_f \eta}{i_g L_m I_f}, I_{a,regen,max},
      \frac{U_i}{2 R_a}\right) w(v)

  at most the current of the maximum recovered power :math:`U_i I_a - R_a I_a^2`
  (beyond it the copper loss eats the gain and the pack would discharge while
  braking), :math:`w` fading regeneration out smoothly between the cut-off speed
  :math:`v_{cut}` and :math:`2 v_{cut}` (below :math:`v_{cut}` friction only); front
  friction supplies what regeneration does not.

As a subsystem (:func:`build`, no states): inputs the pedals ``gas``, ``brake``
[-], the axle and motor speeds ``omega_axle``, ``wm`` [rad/s], the motor's
back-emf ``Ui`` [V] and field current ``If`` [A] and the axle torque ``T_axle``
[N m]; outputs the two chopper channel commands (``c_a``, ``d_a``, ``lo_a``,
``hi_a`` for the armature, ``c_f`` ... for the field) and the friction brake
torques ``T_brake_front``, ``T_brake_rear`` [N m]. It holds the machine and gear
constants its laws use (a controller is tuned to its plant).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("controller", [
    Param("pedal_law", "regen", "-", "armature duty law", kind="str", choices=("regen", "source")),
    Param("fwc_law", "smooth", "-", "field-weakening law", kind="str", choices=("smooth", "source")),
    Param("Ia_regen_max_A", 300.0, "A", "largest regenerative armature current (regen law)", lo=0.0),
    Param("regen_cutoff_kmh", 5.0, "km/h", "below this speed no regeneration, friction only", lo=0.0),
    Param("tau_field_s", 0.2, "s", "field current tracking time constant (smooth FWC)", lo=0.0, lo_open=True),
    Param("fw_base_speed_rpm", 2800.0, "rpm", "speed above which the smooth law weakens the field",
          lo=0.0, lo_open=True),
    Param("brake_torque_max_Nm", 6000.0, "N m", "total friction brake torque at full pedal (all wheels)", lo=0.0),
    Param("brake_front_share", 0.7, "-", "front axle share of the brake torque", lo=0.0, hi=1.0),
], doc="motor controllers and brake blending")

PEDAL_LAWS = {"regen": 0, "source": 1}
FWC_LAWS = {"smooth": 0, "source": 1}

RPM = 60.0 / (2.0 * 3.141592653589793)   # rad/s -> rpm


@njit(cache=True)
def smoothstep(x):
    """0 for x <= 0, 1 for x >= 1, C1 in between."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


FW_BLEND = 0.02   # half-width of the rounded corner of the smooth law, in n_m / n_base


@njit(cache=True)
def field_ratio(r):
    """min(1, 1/r) for the speed ratio r = n_m / n_base >= 0, with its corner at r = 1
    rounded: 1 / (1 + (r - 1) sigma(s)) over |r - 1| < FW_BLEND, s = (r - 1 + FW_BLEND)
    / (2 FW_BLEND), with the C-infinity step sigma(s) = e^(-1/s) / (e^(-1/s) + e^(-1/(1-s))),
    whose every derivative vanishes at s = 0 and 1: infinitely differentiable
    everywhere and exactly min(1, 1/r) outside the blend (inside it at most 0.13 %
    above 1 just below the base speed)."""
    w = FW_BLEND
    if r <= 1.0 - w:
        return 1.0
    if r >= 1.0 + w:
        return 1.0 / r
    s = (r - 1.0 + w) / (2.0 * w)
    a = math.exp(-1.0 / s)
    sigma = a / (a + math.exp(-1.0 / (1.0 - s)))
    return 1.0 / (1.0 + (r - 1.0) * sigma)


@njit(cache=True)
def field_command(law, If, wm, Rf, Lf, If0, n_base_rpm, tau_f):
    """Field channel (c [V], d, lo, hi) for FWC law code ``law``."""
    nm = abs(wm) * RPM
    if law == 1:
        delta = 0.0
        if If > 0.1:
            if 2800.0 < nm <= 4000.0:
                delta = -0.01
            elif nm > 4300.0:
                delta = -0.005
        return Rf * If, delta, 0.0, 1.0
    If_ref = If0 * field_ratio(nm / n_base_rpm)
    return Rf * If_ref + Lf * (If_ref - If) / tau_f, 0.0, 0.0, 1.0


@njit(cache=True)
def regen_current(T_front, Lm, If, ig, eta, Ui, Ra, Ia_regen_max, fade):
    """Armature current reference [A] (<= 0) that brakes the front axle with T_front
    [N m], limited to Ia_regen_max and to the maximum-power point |Ui| / (2 Ra) (more
    current would recover less: Ra Ia^2 grows faster than Ui Ia), weighted by the
    low-speed fade w(v)."""
    kt = Lm * max(If, 1e-6) * ig / eta      # wheel torque per armature ampere
    return -min(T_front / kt, Ia_regen_max, abs(Ui) / (2.0 * Ra)) * fade


@njit(cache=True)
def armature_command(law, gas, brake, Ui, Ra, Ia_ref):
    """Armature channel (c [V], d, lo, hi); ``Ia_ref`` the regenerative current reference."""
    if law == 1:
        return 0.0, gas - brake, -1.0, 1.0
    if brake > 0.0:
        return Ui + Ra * Ia_ref, 0.0, 0.0, 1.0
    return (1.0 - gas) * Ui, gas, 0.0, 1.0


# -- the subsystem -----------------------------------------------------------------------
INPUTS = ("gas", "brake", "omega_axle", "wm", "Ui", "If", "T_axle")
OUTPUTS = ("c_a", "d_a", "lo_a", "hi_a", "c_f", "d_f", "lo_f", "hi_f", "T_brake_front", "T_brake_rear")
UNITS = dict(gas="-", brake="-", omega_axle="rad/s", wm="rad/s", Ui="V", If="A", T_axle="N m", c_a="V",
             d_a="-", lo_a="-", hi_a="-", c_f="V", d_f="-", lo_f="-", hi_f="-", T_brake_front="N m",
             T_brake_rear="N m")
(P_PEDAL, P_FWC, P_IA_REGEN, P_V_CUT, P_TAU_F, P_N_BASE, P_TB_MAX, P_FRONT, P_R_WHEEL, P_RA, P_LM, P_RF,
 P_LF, P_IF0, P_IG, P_ETA) = range(16)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    pass


@njit(cache=True, inline="always")
def regen_fade(w_axle, r_wheel, v_cut):
    """The low-speed fade w(v) of regeneration at the axle speed w_axle [rad/s]: 0 below
    the cut-off speed v_cut [m/s], 1 above twice it."""
    return smoothstep((abs(w_axle) * r_wheel - v_cut) / max(v_cut, 1e-9))


@njit(cache=True, inline="always")
def friction_brakes(T_req, front, T_axle):
    """(front, rear) friction torques [N m] for the wheel torque T_req asked of the
    brakes, in series with regeneration: the rear takes its share (1 - front), the
    front friction what regeneration (the negative axle torque T_axle) leaves of the
    front share."""
    return max(T_req * front - max(-T_axle, 0.0), 0.0), T_req * (1.0 - front)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    gas, brake, w_axle, wm, Ui, If, T_axle = u[0], u[1], u[2], u[3], u[4], u[5], u[6]
    fade = regen_fade(w_axle, p[P_R_WHEEL], p[P_V_CUT])
    T_req = brake * p[P_TB_MAX]
    Ia_ref = regen_current(T_req * p[P_FRONT], p[P_LM], If, p[P_IG], p[P_ETA], Ui, p[P_RA], p[P_IA_REGEN], fade)
    law = int(p[P_PEDAL])
    v[0], v[1], v[2], v[3] = armature_command(law, gas, brake, Ui, p[P_RA], Ia_ref)
    v[4], v[5], v[6], v[7] = field_command(int(p[P_FWC]), If, wm, p[P_RF], p[P_LF], p[P_IF0], p[P_N_BASE],
                                           p[P_TAU_F])
    # friction brakes (source law: none)
    v[8], v[9] = friction_brakes(T_req, p[P_FRONT], T_axle) if law == 0 else (0.0, 0.0)


def build(ct: dict, m: dict, tr: dict, *, wheel_radius: float, name: str = "controller") -> Subsystem:
    """The DC machine's controllers from the resolved ``[controller]``, ``[motor]``
    and ``[transmission]`` sections; ``wheel_radius`` [m] turns the regeneration
    cut-off speed into an axle speed."""
    p = np.zeros(16)
    p[[P_PEDAL, P_FWC]] = PEDAL_LAWS[ct["pedal_law"]], FWC_LAWS[ct["fwc_law"]]
    p[[P_IA_REGEN, P_V_CUT, P_TAU_F, P_N_BASE]] = (ct["Ia_regen_max_A"], ct["regen_cutoff_kmh"] / 3.6,
                                                   ct["tau_field_s"], ct["fw_base_speed_rpm"])
    p[[P_TB_MAX, P_FRONT, P_R_WHEEL]] = ct["brake_torque_max_Nm"], ct["brake_front_share"], wheel_radius
    p[[P_RA, P_LM, P_RF, P_LF, P_IF0]] = m["Ra_ohm"], m["Lm_H"], m["Rf_ohm"], m["Lf_H"], m["If0_A"]
    p[[P_IG, P_ETA]] = tr["ratio"], tr["efficiency"]
    return Subsystem(name=name, states=(), inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
                     x0=np.zeros(0), derivatives=derivatives, outputs_fn=outputs, feedthrough=INPUTS)
