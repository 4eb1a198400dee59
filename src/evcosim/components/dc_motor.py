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

Defaults: the reference EV study (separately excited DC machine, 320 V armature,
220 V field); Jm is not given there and defaults to 0.05 kg m^2.
"""

from __future__ import annotations

from numba import njit

from ..params import Param, Schema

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
