"""Single-speed reduction gear and open differential on the driven axle.

    wm = ig (w_left + w_right) / 2             motor speed from the driven wheels
    T_axle = Tm ig eta      if Tm wm >= 0      (motoring: power flows to the wheels)
    T_axle = Tm ig / eta    otherwise          (regenerating: power flows back)

The open differential splits T_axle equally, T_axle / 2 per driven wheel (the
reference study's code gave each wheel the whole axle torque). The gear loss
Tm wm - T_axle (w_left + w_right) / 2 >= 0 is booked by the energy audit.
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
