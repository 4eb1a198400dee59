r"""Single-speed reduction gear and open differential on the driven axle.

.. math::
   :nowrap:

    \begin{align*}
    \omega_m &= i_g \frac{\omega_{left} + \omega_{right}}{2}
        && \text{motor speed from the driven wheels} \\
    T_{axle} &= T_m i_g \eta \quad \text{if } T_m \omega_m \ge 0
        && \text{(motoring: power flows to the wheels)} \\
    T_{axle} &= T_m i_g / \eta \quad \text{otherwise}
        && \text{(regenerating: power flows back)}
    \end{align*}

The open differential splits :math:`T_{axle}` equally, :math:`T_{axle} / 2` per
driven wheel (the reference study's code gave each wheel the whole axle torque). The
gear loss :math:`T_m \omega_m - T_{axle} (\omega_{left} + \omega_{right}) / 2 \ge 0`
is booked by the energy audit.

As a subsystem (:func:`build`): inputs the motor torque ``Tm`` [N m] and the
driven axle's speed ``omega_axle`` [rad/s]; outputs ``T_axle`` [N m], the motor
speed ``wm`` [rad/s] (and ``nm_rpm``, which depend on the speed only, so that the
motor can take its speed from the gear and give it its torque) and the motor's
shaft power ``Pm`` [W]; states the integrals of the gear loss ``E_trans`` and of
the work delivered to the axle ``E_axle_out`` [J] (the power bond to the vehicle).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..params import Param, Schema
from ..subsystem import Subsystem

SCHEMA = Schema("transmission", [
    Param("ratio", 8.25, "-", "reduction ratio ig (motor speed / wheel speed)", lo=0.0, lo_open=True),
    Param("efficiency", 0.98, "-", "gear efficiency eta (both directions)", lo=0.0, lo_open=True, hi=1.0),
], doc="reduction gear and open differential")


@njit(cache=True)
def axle_torque(Tm, wm, ig, eta):
    """Total driven-axle torque [N m] for motor torque Tm [N m] at speed wm [rad/s]."""
    if Tm * wm >= 0.0:
        return Tm * ig * eta
    return Tm * ig / eta


# -- the subsystem -----------------------------------------------------------------------
STATES = ("E_trans", "E_axle_out")
INPUTS = ("Tm", "omega_axle")
OUTPUTS = ("T_axle", "wm", "nm_rpm", "Pm")
UNITS = dict(E_trans="J", E_axle_out="J", Tm="N m", omega_axle="rad/s", T_axle="N m", wm="rad/s",
             nm_rpm="rpm", Pm="W")
ENERGY = (
    ("transmission loss", "state", "E_trans", 1),
    ("bond: axle work delivered", "state", "E_axle_out", 1),
)
@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    Tm, w = u[0], u[1]
    wm = p[0] * w
    T = axle_torque(Tm, wm, p[0], p[1])
    dx[0] = Tm * wm - T * w
    dx[1] = T * w


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    Tm = u[0]
    wm = p[0] * u[1]
    v[0] = axle_torque(Tm, wm, p[0], p[1])
    v[1] = wm
    v[2] = wm * 60.0 / (2.0 * np.pi)
    v[3] = Tm * wm


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    derivatives(t, x, u, p, dx)


def build(tr: dict, *, name: str = "gear") -> Subsystem:
    """The gear and differential from the resolved ``[transmission]`` section."""
    return Subsystem(
        name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
        params=np.array([tr["ratio"], tr["efficiency"]]), x0=np.zeros(2), derivatives=derivatives,
        outputs_fn=outputs, outputs_derivatives_fn=outputs_derivatives, feedthrough=INPUTS,
        depends=dict(wm=("omega_axle",), nm_rpm=("omega_axle",)), quadrature=STATES,
        atol=np.ones(2), meta=dict(energy=ENERGY))
