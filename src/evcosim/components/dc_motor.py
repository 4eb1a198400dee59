r"""Separately excited DC motor.

Armature and field circuits are independent, each fed by its own chopper channel:

.. math::
   :nowrap:

    \begin{align*}
    L_a \frac{dI_a}{dt} &= U_a - R_a I_a - U_i
        && \text{(armature)} \\
    L_f \frac{dI_f}{dt} &= U_f - R_f I_f
        && \text{(field)} \\
    T_m &= L_m I_f I_a
        && \text{(electromagnetic torque) [N m]} \\
    U_i &= L_m I_f \omega_m
        && \text{(back-emf) [V]}
    \end{align*}

with :math:`L_m` the mutual inductance (torque / emf constant per field ampere). The
shaft equation :math:`J_m \, d\omega_m/dt = T_m - T_{load}` belongs to whatever
carries the rotor inertia (the bench load, or the driveline of the vehicle model),
not to the motor.

Power: :math:`U_a I_a = R_a I_a^2 + \frac{d}{dt}(L_a I_a^2 / 2) + T_m \omega_m` and
:math:`U_f I_f = R_f I_f^2 + \frac{d}{dt}(L_f I_f^2 / 2)`: copper losses and magnetic
energy, booked by the energy audit.

As a subsystem (:func:`build`): states ``Ia``, ``If`` [A] and the copper-loss
integrals ``E_arm_cu``, ``E_field_cu`` [J]; inputs the channel voltages ``Ua``,
``Uf`` [V] and the shaft speed ``wm`` [rad/s]; outputs ``Tm`` [N m], ``Ia``, ``If``,
the back-emf ``Ui`` (the only output that depends on an input, ``wm``) and the
magnetic energy ``E_mag`` [J].

Defaults: the reference EV study (separately excited DC machine, 320 V armature,
220 V field); Jm is not given there and defaults to 0.05 kg m^2.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("motor", [
    Param("Ra_ohm", 0.516, "Ohm", "armature resistance", lo=0.0, lo_open=True),
    Param("La_H", 0.02, "H", "armature inductance", lo=0.0, lo_open=True),
    Param("Rf_ohm", 150.0, "Ohm", "field resistance", lo=0.0, lo_open=True),
    Param("Lf_H", 100.0, "H", "field inductance", lo=0.0, lo_open=True),
    Param("Lm_H", 1.5, "H", "mutual inductance (torque/emf constant per field ampere)", lo=0.0, lo_open=True),
    Param("J_kgm2", 0.05, "kg m^2", "rotor inertia", lo=0.0),
    Param("If0_A", 0.4, "A", "initial (and nominal) field current", lo=0.0),
    Param("Ia0_A", 0.0, "A", "initial armature current"),
    Param("rated_armature_V", 320.0, "V", "rated armature voltage (information)", lo=0.0),
    Param("rated_field_V", 220.0, "V", "rated field voltage (information)", lo=0.0),
    Param("rated_speed_rpm", 2800.0, "rpm", "rated speed: field-weakening threshold", lo=0.0, lo_open=True),
    Param("base_speed_rpm", 1785.0, "rpm", "base speed quoted for the machine (information)", lo=0.0),
], doc="separately excited DC motor")


@njit(cache=True)
def back_emf(Lm, If, wm):
    """Ui [V] for field current If [A] and shaft speed wm [rad/s]."""
    return Lm * If * wm


@njit(cache=True)
def torque(Lm, If, Ia):
    """Electromagnetic torque Tm [N m]."""
    return Lm * If * Ia


@njit(cache=True)
def armature_rate(Ua, Ia, Ui, Ra, La):
    """dIa/dt [A/s]."""
    return (Ua - Ra * Ia - Ui) / La


@njit(cache=True)
def field_rate(Uf, If, Rf, Lf):
    """dIf/dt [A/s]."""
    return (Uf - Rf * If) / Lf


# -- the subsystem -----------------------------------------------------------------------
STATES = ("Ia", "If", "E_arm_cu", "E_field_cu")
INPUTS = ("Ua", "Uf", "wm")
OUTPUTS = ("Tm", "Ia", "If", "Ui", "E_mag")
UNITS = dict(Ia="A", If="A", E_arm_cu="J", E_field_cu="J", Ua="V", Uf="V", wm="rad/s", Tm="N m", Ui="V",
             E_mag="J")
ENERGY = (
    ("armature copper loss", "state", "E_arm_cu", 1),
    ("field copper loss", "state", "E_field_cu", 1),
    ("motor magnetic energy change", "delta", "E_mag", 1),
)
(P_RA, P_LA, P_RF, P_LF, P_LM) = range(5)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    Ia, If = x[0], x[1]
    dx[0] = armature_rate(u[0], Ia, back_emf(p[P_LM], If, u[2]), p[P_RA], p[P_LA])
    dx[1] = field_rate(u[1], If, p[P_RF], p[P_LF])
    dx[2] = p[P_RA] * Ia * Ia
    dx[3] = p[P_RF] * If * If


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    Ia, If = x[0], x[1]
    v[0] = torque(p[P_LM], If, Ia)
    v[1] = Ia
    v[2] = If
    v[3] = back_emf(p[P_LM], If, u[2])
    v[4] = 0.5 * (p[P_LA] * Ia * Ia + p[P_LF] * If * If)


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    derivatives(t, x, u, p, dx)


def build(m: dict, *, name: str = "motor") -> Subsystem:
    """The machine as a subsystem from the resolved ``[motor]`` section ``m``."""
    p = np.array([m["Ra_ohm"], m["La_H"], m["Rf_ohm"], m["Lf_H"], m["Lm_H"]])
    return Subsystem(
        name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
        x0=np.array([m["Ia0_A"], m["If0_A"], 0.0, 0.0]), derivatives=derivatives, outputs_fn=outputs,
        outputs_derivatives_fn=outputs_derivatives, feedthrough=("wm",),
        depends={o: () for o in OUTPUTS if o != "Ui"}, quadrature=STATES[2:],
        # absolute tolerance scales: 30 mA armature (at 0.1 A the current's error per step
        # booked up to 9e-5 of the throughput on UDDS with the rolling tyre's longer
        # steps), 1 mA field, 1 J
        atol=np.array([3e-2, 1e-3, 1.0, 1.0]), meta=dict(energy=ENERGY))
