r"""Three-phase inverter, average-value model with conduction and switching losses.

The inverter makes the phase voltages the current controller commands, :math:`(v_d,
v_q)`, from the DC link (the controller keeps them within the modulation limit
:math:`|v| \le U / \sqrt 3` of space-vector PWM); on the DC bus (:mod:`.bus`) it is a
port of two channels of fixed voltage, :math:`c_1 = v_d, I_1 = \tfrac32 i_d` and
:math:`c_2 = v_q, I_2 = \tfrac32 i_q`, whose power is the machine's
:math:`\tfrac32 (v_d i_d + v_q i_q)` (amplitude-invariant dq quantities), plus its
loss.

Loss (Casanellas, "Losses in PWM inverters using IGBTs", IEE Proc. Electr. Power
Appl. 141(5), 1994), per IGBT and diode with the peak phase current :math:`\hat I =
|i|`, the modulation index :math:`M = 2 |v| / U` and the power factor
:math:`\cos\varphi = (v \cdot i) / (|v| |i|)`:

.. math::

    P_{cT} &= \left(\tfrac{1}{2\pi} + \tfrac{M \cos\varphi}{8}\right) V_{CE0} \hat I
             + \left(\tfrac18 + \tfrac{M \cos\varphi}{3\pi}\right) r_{CE} \hat I^2 \\
    P_{cD} &= \left(\tfrac{1}{2\pi} - \tfrac{M \cos\varphi}{8}\right) V_{F0} \hat I
             + \left(\tfrac18 - \tfrac{M \cos\varphi}{3\pi}\right) r_F \hat I^2 \\
    P_{sw} &= f_{sw} E_{sw} \frac{\hat I}{\pi I_{ref}} \frac{U}{V_{ref}}

and the inverter's loss is :math:`6 (P_{cT} + P_{cD} + P_{sw})`. :math:`U` here is
the controller's measured DC-link voltage (a filtered state), so that the loss does
not depend on the bus voltage being solved. Defaults: typical automotive IGBT
values (V_CE0 = V_F0 = 0.9 V, r_CE 2 mOhm, r_F 1.5 mOhm, 10 kHz, 30 mJ per
switching period at 400 A and 300 V), order-of-magnitude guidance rather than one
datasheet's.

Subsystem (:func:`build`): inputs ``vd``, ``vq`` [V], ``id``, ``iq`` [A] and the
measured DC-link voltage ``U_meas`` [V]; outputs the bus port (``c1`` ... ``I2``,
``P_loss`` [W]); state the loss integral ``E_inv`` [J].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem
from .bus import PORT_IN as PORT

SCHEMA = Schema("inverter", [
    Param("V_ce0_V", 0.9, "V", "IGBT threshold voltage", lo=0.0),
    Param("r_ce_ohm", 0.002, "Ohm", "IGBT on-state resistance", lo=0.0),
    Param("V_f0_V", 0.9, "V", "diode threshold voltage", lo=0.0),
    Param("r_f_ohm", 0.0015, "Ohm", "diode on-state resistance", lo=0.0),
    Param("f_sw_Hz", 10000.0, "Hz", "switching frequency", lo=0.0),
    Param("E_sw_J", 0.03, "J", "switching energy E_on + E_off + E_rr per period at I_ref_A and V_ref_V", lo=0.0),
    Param("I_ref_A", 400.0, "A", "current of the switching-energy data", lo=0.0, lo_open=True),
    Param("V_ref_V", 300.0, "V", "voltage of the switching-energy data", lo=0.0, lo_open=True),
], doc="three-phase IGBT inverter (average-value model)")

STATES = ("E_inv",)
INPUTS = ("vd", "vq", "id", "iq", "U_meas")
UNITS = dict(E_inv="J", vd="V", vq="V", id="A", iq="A", U_meas="V", c1="V", d1="-", lo1="-", hi1="-",
             I1="A", c2="V", d2="-", lo2="-", hi2="-", I2="A", P_loss="W")
ENERGY = (("inverter loss", "state", "E_inv", 1),)
NO_LIMIT = 1e9   # duty range the bus never reaches: the controller limits the voltage vector


@njit(cache=True, inline="always")
def loss(p, vd, vq, i_d, i_q, U):
    """Inverter loss [W] (``p`` the packed SCHEMA values in order)."""
    I = math.sqrt(i_d * i_d + i_q * i_q)
    if I == 0.0:
        return 0.0
    V = math.sqrt(vd * vd + vq * vq)
    M = min(2.0 * V / U, 2.0 / math.sqrt(3.0)) if U > 0.0 else 0.0
    cphi = (vd * i_d + vq * i_q) / (V * I) if V > 0.0 else 1.0
    mc = M * cphi
    pt = (1.0 / (2.0 * math.pi) + mc / 8.0) * p[0] * I + (0.125 + mc / (3.0 * math.pi)) * p[1] * I * I
    pd = (1.0 / (2.0 * math.pi) - mc / 8.0) * p[2] * I + (0.125 - mc / (3.0 * math.pi)) * p[3] * I * I
    ps = p[4] * p[5] * I / (math.pi * p[6]) * max(U, 0.0) / p[7]
    return 6.0 * (pt + pd + ps)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    dx[0] = loss(p, u[0], u[1], u[2], u[3], u[4])


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    v[0], v[1], v[2], v[3], v[4] = u[0], 0.0, -NO_LIMIT, NO_LIMIT, 1.5 * u[2]
    v[5], v[6], v[7], v[8], v[9] = u[1], 0.0, -NO_LIMIT, NO_LIMIT, 1.5 * u[3]
    v[10] = loss(p, u[0], u[1], u[2], u[3], u[4])


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    dx[0] = v[10]


def build(c: dict, *, name: str = "inverter") -> Subsystem:
    """The inverter from the resolved ``[inverter]`` section."""
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=PORT, units=UNITS,
                     params=np.array([c[q.key] for q in SCHEMA.params]), x0=np.zeros(1),
                     derivatives=derivatives, outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives,
                     feedthrough=INPUTS, quadrature=STATES, atol=np.ones(1), meta=dict(energy=ENERGY))
