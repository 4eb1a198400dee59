r"""DC/DC chopper converter between the battery and the motor's two circuits.

.. math::
   :nowrap:

    \begin{align*}
    U_a &= \alpha U, \quad U_f = \beta U
        && \text{(duty cycles } \alpha, \beta) \\
    U I &= U_a I_a + U_f I_f + P_{loss}
        && \text{(converter power balance)} \\
    U &= U_{oc} - U_0 - R_0 I
        && \text{(battery, see battery.py)}
    \end{align*}

Each channel :math:`k` (armature, field) is commanded as an affine function of the
bus voltage, :math:`V_k = c_k + d_k U`, its duty :math:`c_k / U + d_k` limited to
[lo, hi]: a pure duty command is :math:`(c, d) = (0, \alpha)`, a voltage command (from
a current controller) is :math:`(c, d) = (V^*, 0)`, the source's field law
(:math:`R_f I_f`, :math:`\delta`) mixes both. The power balance with the battery, the
reference study's quadratic generalised to any number of converters, is solved by
the DC bus node (:mod:`.bus`).

Converter loss (the reference study's loss function was not published): conduction
losses :math:`P_{loss} = V_{sw} |I_a| + R_{sw} I_a^2`, both configurable, zero for an
ideal converter.

As a subsystem (:func:`build`) the chopper is a port of the DC bus
(:mod:`.bus`, which solves the balance above over every port at once): inputs the
controllers' two channel commands and the motor currents ``Ia``, ``If`` [A];
outputs per channel (``1`` armature, ``2`` field) the command ``c`` [V], ``d``,
the duty range ``lo``, ``hi`` and the current ``I`` [A], and its loss ``P_loss``
[W], whose integral ``E_conv`` [J] is its state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem
from .bus import PORT_IN

SCHEMA = Schema("converter", [
    Param("Vsw_V", 1.0, "V", "switch conduction voltage drop (loss Vsw |Ia|)", lo=0.0),
    Param("Rsw_ohm", 0.005, "Ohm", "switch conduction resistance (loss Rsw Ia^2)", lo=0.0),
], doc="DC/DC chopper converter")


@njit(cache=True)
def conduction_loss(Ia, Vsw, Rsw):
    """P_loss [W] >= 0."""
    return Vsw * abs(Ia) + Rsw * Ia * Ia


# -- the subsystem -----------------------------------------------------------------------
STATES = ("E_conv",)
INPUTS = ("c_a", "d_a", "lo_a", "hi_a", "c_f", "d_f", "lo_f", "hi_f", "Ia", "If")
OUTPUTS = PORT_IN   # a port of the DC bus
UNITS = dict(E_conv="J", c_a="V", d_a="-", lo_a="-", hi_a="-", c_f="V", d_f="-", lo_f="-", hi_f="-",
             Ia="A", If="A", c1="V", d1="-", lo1="-", hi1="-", I1="A", c2="V", d2="-", lo2="-", hi2="-",
             I2="A", P_loss="W")
ENERGY = (("converter loss", "state", "E_conv", 1),)


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    dx[0] = conduction_loss(u[8], p[0], p[1])


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    for i in range(4):
        v[i] = u[i]
        v[5 + i] = u[4 + i]
    v[4] = u[8]
    v[9] = u[9]
    v[10] = conduction_loss(u[8], p[0], p[1])


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    dx[0] = v[10]


def build(c: dict, *, name: str = "chopper") -> Subsystem:
    """The chopper from the resolved ``[converter]`` section."""
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
                     params=np.array([c["Vsw_V"], c["Rsw_ohm"]]), x0=np.zeros(1), derivatives=derivatives,
                     outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives, feedthrough=INPUTS,
                     quadrature=STATES, atol=np.ones(1), meta=dict(energy=ENERGY))
