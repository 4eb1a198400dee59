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
"""

from __future__ import annotations

from numba import njit

from ..params import Param, Schema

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
